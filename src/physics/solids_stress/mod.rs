//! Enduring contacts for dense beds: a particle normal stress (solids
//! pressure) as used by the MP-PIC method (Snider, J. Comput. Phys. 170
//! (2001) 523), one file per model.
//!
//! The paper's stochastic Nanbu pairing has no excluded volume: particles
//! settled on a distributor collapse into one overlapping layer. A solids
//! stress tau(theta) that diverges at close packing gives the bed the
//! resistance to compression it lacks. Each particle element gets the
//! acceleration of the continuum solids momentum equation (Snider 2001),
//!
//! `a = -grad(tau) / (rho_p theta)`, i.e. the force `F_e = -V_e grad(tau) / theta`
//!
//! on an element of volume V_e, with
//! - theta the per-cell solids fraction: the element volumes counted in
//!   their cell, the deposit's own counting code ([`crate::coupling::bins`],
//!   [`crate::coupling::volume::count_solid_volume`]; the `spread` option of
//!   the gas fraction is not applied here), divided by the cell volume;
//! - grad(tau) at the element from the normal gradients on the faces of its
//!   cell, `(tau_nb - tau_c) / d` (d the distance of the two cell centres
//!   along the face normal; 0 on boundary faces: zero gradient, a wall or
//!   distributor carries the bed's stress through it), interpolated to the
//!   element position (on a hex, linearly between opposite faces;
//!   [`SolidsStress::gradient_at`]), as Snider (2001) evaluates the stress
//!   gradient on cell faces and interpolates it to the particles; theta of
//!   the element's cell in the denominator.
//!
//! Why not the cell-centred Gauss gradient `(1/V_c) sum_f tau_f S_f`
//! ([`SolidsStress::gradient`], kept for output and diagnostics): on a
//! uniform mesh it is the central difference `(tau_{c+1} - tau_{c-1}) / 2h`,
//! blind to the cell's own stress. A dense cell between sparse ones then
//! pushes its neighbours' particles away and keeps its own, which is
//! unstable (odd-even decoupling): with it, the poured bed of
//! `tests/physics_solids_stress.rs` piled cells up beyond theta_cp and blew
//! up within 0.075 s (measured: particles ejected through the walls). The face
//! gradients interpolated to the element see the jump at the cell's own
//! faces and spread a dense cell out.
//!
//! The force is added to the particle's total force and torque (about the
//! centroid, through the element offsets) after the gas force stage; it is
//! NOT in `elem_force`, so the gas does not receive it (it is a particle-
//! particle force).
//!
//! # How often
//!
//! Every DEM sub-step ([`crate::pipeline::Engine::step`]), from the element
//! cells of that step's locate stage: the stress is stiff near theta_cp
//! (d tau / d theta ~ P_s theta^beta / (theta_cp - theta)^2), so a stress
//! frozen over a coupling step would let a bed run into close packing
//! between updates. The cost is one pass over the elements and one over the
//! faces, into buffers sized once (no allocation in a step).

pub mod harris_crighton;

pub use harris_crighton::HarrisCrighton;

use crate::coupling::bins::{CellBins, ElementRecord};
use crate::coupling::volume::count_solid_volume;
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::state::{Cloud, Vec3};
use rayon::prelude::*;
use serde::Deserialize;
use std::path::Path;

/// `solidsStress { model HarrisCrighton; Ps 100; beta 3; thetaCp 0.6; eps 1e-7; }`
/// in `constant/cylinderCloudProperties`; `model none` (default) turns it off.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, rename_all = "camelCase")]
pub struct SolidsStressDict {
    /// `none` or `HarrisCrighton`.
    #[serde(default = "default_model")]
    pub model: String,
    /// Harris-Crighton P_s (Pa).
    #[serde(default, rename = "Ps")]
    pub p_s: Option<f64>,
    #[serde(default)]
    pub beta: Option<f64>,
    #[serde(default)]
    pub theta_cp: Option<f64>,
    #[serde(default)]
    pub eps: Option<f64>,
}

impl Default for SolidsStressDict {
    fn default() -> Self {
        SolidsStressDict {
            model: default_model(),
            p_s: None,
            beta: None,
            theta_cp: None,
            eps: None,
        }
    }
}

fn default_model() -> String {
    "none".into()
}

/// The chosen stress model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SolidsStressModel {
    HarrisCrighton(HarrisCrighton),
}

impl SolidsStressModel {
    /// tau (Pa) at solids fraction theta.
    #[inline]
    pub fn stress(&self, theta: f64) -> f64 {
        match self {
            SolidsStressModel::HarrisCrighton(m) => m.stress(theta),
        }
    }
}

impl SolidsStressDict {
    /// The model the dictionary names (None for `none`); `file` names the
    /// dictionary in errors.
    pub fn model(&self, file: &Path) -> Result<Option<SolidsStressModel>> {
        match self.model.as_str() {
            "none" => Ok(None),
            "HarrisCrighton" => {
                let d = HarrisCrighton::default();
                let m = HarrisCrighton {
                    p_s: self.p_s.unwrap_or(d.p_s),
                    beta: self.beta.unwrap_or(d.beta),
                    theta_cp: self.theta_cp.unwrap_or(d.theta_cp),
                    eps: self.eps.unwrap_or(d.eps),
                };
                m.validate(file)?;
                Ok(Some(SolidsStressModel::HarrisCrighton(m)))
            }
            other => Err(Error::input(
                file,
                "solidsStress.model",
                format!("expected `none` or `HarrisCrighton`, found `{other}`"),
            )),
        }
    }
}

/// The solids-stress stage with its reusable per-cell buffers.
#[derive(Clone, Debug)]
pub struct SolidsStress {
    pub model: SolidsStressModel,
    bins: CellBins,
    records: Vec<ElementRecord>,
    /// Per cell: solid volume (m3), solids fraction, stress (Pa), and the
    /// cell Gauss gradient of tau (Pa/m; filled only by [`Self::gradient`],
    /// for output and diagnostics).
    solid: Vec<f64>,
    pub theta: Vec<f64>,
    pub tau: Vec<f64>,
    pub grad: Vec<Vec3>,
    /// Per internal face: weight of the owner in the face interpolation.
    weight: Vec<f64>,
    /// Per internal face: 1 / (distance of the two cell centres along the
    /// face normal).
    inv_dist: Vec<f64>,
    /// Per face: normal gradient of tau, owner -> neighbour (0 on boundaries).
    pub sn_grad: Vec<f64>,
}

impl SolidsStress {
    /// Buffers and interpolation weights for `mesh`.
    pub fn new(model: SolidsStressModel, mesh: &Mesh) -> Self {
        let n = mesh.n_cells();
        let (owner, neighbour) = (mesh.owner(), mesh.neighbour());
        let (cf, sf, cc) = (mesh.face_centres(), mesh.face_areas(), mesh.cell_centres());
        let weight = (0..mesh.n_internal_faces())
            .map(|f| {
                let nrm = sf[f] / sf[f].norm();
                let d_o = (cf[f] - cc[owner[f] as usize]).dot(&nrm).abs();
                let d_n = (cc[neighbour[f] as usize] - cf[f]).dot(&nrm).abs();
                if d_o + d_n > 0.0 {
                    d_n / (d_o + d_n)
                } else {
                    0.5
                }
            })
            .collect();
        let inv_dist = (0..mesh.n_internal_faces())
            .map(|f| {
                let nrm = sf[f] / sf[f].norm();
                let d = (cc[neighbour[f] as usize] - cc[owner[f] as usize])
                    .dot(&nrm)
                    .abs();
                if d > 0.0 { 1.0 / d } else { 0.0 }
            })
            .collect();
        SolidsStress {
            model,
            inv_dist,
            sn_grad: vec![0.0; mesh.n_faces()],
            bins: CellBins::new(),
            records: Vec::new(),
            solid: vec![0.0; n],
            theta: vec![0.0; n],
            tau: vec![0.0; n],
            grad: vec![Vec3::zeros(); n],
            weight,
        }
    }

    /// Makes the internal faces that lie in one of `plates` (point, unit
    /// normal) walls for the stress, like the mesh's boundary faces (zero
    /// normal gradient): a particle-only distributor plate carries the bed's
    /// stress. Without this the empty cells under the plate (tau = 0) pull
    /// the dense first layer onto the plate through the face gradient, and
    /// with the particles of that layer lying low in their cells the pull
    /// outweighs the push from above: measured on a ramp with the bed on a
    /// plate, a gas pressure drop of 1.47 times the bed weight. Returns the
    /// number of faces so marked.
    pub fn block_plate_faces(&mut self, mesh: &Mesh, plates: &[(Vec3, Vec3)]) -> usize {
        let (cf, sf) = (mesh.face_centres(), mesh.face_areas());
        let mut n = 0;
        for f in 0..self.inv_dist.len() {
            let a = sf[f].norm();
            let size = a.sqrt();
            let on_plate = plates.iter().any(|(p, nrm)| {
                (cf[f] - p).dot(nrm).abs() <= 1e-6 * size && sf[f].cross(nrm).norm() <= 1e-6 * a
            });
            if on_plate {
                self.inv_dist[f] = 0.0;
                n += 1;
            }
        }
        n
    }

    /// Per-cell theta, tau and the face-normal gradients of tau from the
    /// element cells and volumes.
    pub fn update_fields(
        &mut self,
        mesh: &Mesh,
        elem_cell: &[u32],
        elem_volume: &[f64],
    ) -> Result<()> {
        let n = mesh.n_cells();
        self.bins.build(n, elem_cell)?;
        self.bins.pack(
            |e| ElementRecord {
                volume: elem_volume[e],
                ..Default::default()
            },
            &mut self.records,
        );
        count_solid_volume(&self.bins, &self.records, &mut self.solid);
        let vol = mesh.cell_volumes();
        for ((th, ta), (s, v)) in self
            .theta
            .iter_mut()
            .zip(self.tau.iter_mut())
            .zip(self.solid.iter().zip(vol))
        {
            *th = s / v;
            *ta = self.model.stress(*th);
        }
        let (owner, neighbour) = (mesh.owner(), mesh.neighbour());
        for (f, g) in self.sn_grad.iter_mut().enumerate() {
            *g = match self.inv_dist.get(f) {
                Some(inv) => (self.tau[neighbour[f] as usize] - self.tau[owner[f] as usize]) * inv,
                None => 0.0,
            };
        }
        Ok(())
    }

    /// grad(tau) at `x` in cell `c`: the normal gradients of the cell's faces
    /// (outward from c), each weighted by how near x is to that face,
    /// `w_f = clamp(1 - delta_f / h_f, 0, 1)` with delta_f the distance of x
    /// from the face plane and h_f twice that of the cell centre (on a hex:
    /// linear interpolation between opposite faces). See the module doc.
    pub fn gradient_at(&self, mesh: &Mesh, c: u32, x: &Vec3) -> Vec3 {
        let (owner, cf, sf, cc) = (
            mesh.owner(),
            mesh.face_centres(),
            mesh.face_areas(),
            mesh.cell_centres(),
        );
        let mut g = Vec3::zeros();
        for &f in mesh.cell_faces(c) {
            let f = f as usize;
            let out = if owner[f] == c { 1.0 } else { -1.0 };
            let n = out * sf[f] / sf[f].norm();
            let h = 2.0 * (cf[f] - cc[c as usize]).dot(&n);
            if h <= 0.0 {
                continue;
            }
            let delta = (cf[f] - x).dot(&n);
            let w = (1.0 - delta / h).clamp(0.0, 1.0);
            // Outward normal gradient from c: sn_grad is owner -> neighbour.
            g += (w * out * self.sn_grad[f]) * n;
        }
        g
    }

    /// grad(tau) per cell from `self.tau` by Gauss' theorem (module doc).
    pub fn gradient(&mut self, mesh: &Mesh) {
        let vol = mesh.cell_volumes();
        self.grad.iter_mut().for_each(|g| *g = Vec3::zeros());
        let (owner, neighbour, sf) = (mesh.owner(), mesh.neighbour(), mesh.face_areas());
        for (f, &w) in self.weight.iter().enumerate() {
            let (o, nb) = (owner[f] as usize, neighbour[f] as usize);
            let flux = (w * self.tau[o] + (1.0 - w) * self.tau[nb]) * sf[f];
            self.grad[o] += flux;
            self.grad[nb] -= flux;
        }
        for f in mesh.n_internal_faces()..mesh.n_faces() {
            let o = owner[f] as usize;
            self.grad[o] += self.tau[o] * sf[f];
        }
        for (g, v) in self.grad.iter_mut().zip(vol) {
            *g /= *v;
        }
    }

    /// Updates the fields and adds `-V_e grad(tau) / theta` of every element
    /// to its particle's force, and its moment about the centroid to the
    /// torque (after the force stage, before the integrator).
    pub fn apply(&mut self, mesh: &Mesh, elem_volume: &[f64], cloud: &mut Cloud) -> Result<()> {
        if elem_volume.len() != cloud.n_elements_total() {
            return Err(Error::Runtime(format!(
                "solids stress: {} element volumes for {} elements",
                elem_volume.len(),
                cloud.n_elements_total()
            )));
        }
        self.update_fields(mesh, &cloud.elem_cell, elem_volume)?;
        let Cloud {
            classes,
            class,
            pos,
            elem_start,
            elem_cell,
            elem_pos,
            force,
            torque,
            ..
        } = cloud;
        let this = &*self;
        // Per particle, independent: the same result for any thread count.
        force
            .par_iter_mut()
            .zip(torque.par_iter_mut())
            .enumerate()
            .for_each(|(i, (fi, ti))| {
                let start = elem_start[i] as usize;
                let n_el = classes[class[i] as usize].n_elements;
                let (mut f, mut t) = (Vec3::zeros(), Vec3::zeros());
                for e in start..start + n_el {
                    let c = elem_cell[e];
                    if c == u32::MAX {
                        continue;
                    }
                    let grad = this.gradient_at(mesh, c, &elem_pos[e]);
                    // theta > 0: the element itself is in the cell.
                    let fe = -(elem_volume[e] / this.theta[c as usize]) * grad;
                    f += fe;
                    t += (elem_pos[e] - pos[i]).cross(&fe);
                }
                *fi += f;
                *ti += t;
            });
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::{ParticleClass, Quat};

    fn model() -> SolidsStressModel {
        SolidsStressModel::HarrisCrighton(HarrisCrighton {
            p_s: 5.0,
            beta: 3.0,
            theta_cp: 0.6,
            eps: 1e-2,
        })
    }

    /// A 3 x 3 x 6 box of 4 mm cells with tau = 7 + b z at the cell centres.
    fn linear_tau(b: f64) -> (Mesh, SolidsStress) {
        let mesh = Mesh::box_mesh([3, 3, 6], [0.0; 3], [0.012, 0.012, 0.024]).unwrap();
        let mut ss = SolidsStress::new(model(), &mesh);
        for (t, x) in ss.tau.iter_mut().zip(mesh.cell_centres()) {
            *t = 7.0 + b * x.z;
        }
        (mesh, ss)
    }

    /// Gauss with linear face values reproduces the gradient of a linear
    /// field exactly in interior cells; a cell on a zero-gradient boundary
    /// normal to the gradient gets half of it (its boundary face carries the
    /// cell value, a one-sided difference over half the distance).
    #[test]
    fn gauss_gradient_of_a_linear_field() {
        let b = 250.0;
        let (mesh, mut ss) = linear_tau(b);
        ss.gradient(&mesh);
        for (c, g) in ss.grad.iter().enumerate() {
            let (i, j, k) = (c % 3, (c / 3) % 3, c / 9);
            let expected_z = if k == 0 || k == 5 { 0.5 * b } else { b };
            assert!((g.z - expected_z).abs() < 1e-9 * b, "cell {c}: {g:?}");
            // Across z: uniform field, zero whatever the boundary.
            assert!(
                g.x.abs() < 1e-9 * b && g.y.abs() < 1e-9 * b,
                "cell {i} {j} {k}"
            );
        }
    }

    /// The face-gradient interpolation: for a linear tau every internal face
    /// has the normal gradient b and the weights of opposite faces sum to 1,
    /// so the gradient at any point of an interior cell is exactly b; in the
    /// bottom cell it rises linearly from 0 at the floor (zero-gradient face)
    /// to b at its top face.
    #[test]
    fn face_gradient_at_points() {
        let b = 250.0;
        let (mesh, mut ss) = linear_tau(b);
        let (owner, neighbour) = (mesh.owner(), mesh.neighbour());
        for f in 0..mesh.n_internal_faces() {
            ss.sn_grad[f] =
                (ss.tau[neighbour[f] as usize] - ss.tau[owner[f] as usize]) * ss.inv_dist[f];
        }
        // Interior cell (1, 1, 2): z in [0.008, 0.012].
        let c = 1 + 3 * (1 + 3 * 2);
        for x in [
            Vec3::new(0.0041, 0.0077, 0.0081),
            Vec3::new(0.006, 0.006, 0.01),
            Vec3::new(0.0079, 0.0043, 0.0119),
        ] {
            let g = ss.gradient_at(&mesh, c, &x);
            assert!((g - Vec3::new(0.0, 0.0, b)).norm() < 1e-9 * b, "{g:?}");
        }
        // Bottom cell (1, 1, 0): z in [0, 0.004], weight of the top face z / h.
        let c = 1 + 3;
        for z in [0.0005, 0.002, 0.0035] {
            let g = ss.gradient_at(&mesh, c, &Vec3::new(0.006, 0.006, z));
            assert!((g.z - b * z / 0.004).abs() < 1e-9 * b, "z {z}: {g:?}");
            assert!(g.x.abs() < 1e-9 * b && g.y.abs() < 1e-9 * b);
        }
    }

    /// theta from the counted element volumes, tau from the model, and the
    /// element force -V_e grad(tau) / theta added to the particle force
    /// (two spheres in the bottom cell of two stacked cells, one in the top,
    /// all at the cell centres, where the face gradients interpolate to half
    /// of each face's: the Gauss value): each force is the formula written out, and their sum is the net stress
    /// the zero-gradient boundaries exert, `-sum_c V_c grad_c` = minus the
    /// boundary integral of tau = `(tau_0 - tau_1) A` upwards (the side
    /// faces cancel): the floor pushes the fuller bottom cell up, as a
    /// distributor carries a bed.
    #[test]
    fn element_force_from_the_counted_fraction() {
        let mesh = Mesh::box_mesh([1, 1, 2], [0.0; 3], [0.004, 0.004, 0.008]).unwrap();
        let mut ss = SolidsStress::new(model(), &mesh);
        let bead = ParticleClass {
            name: "bead".into(),
            length: 0.0,
            diameter: 0.003,
            density: 2500.0,
            n_elements: 1,
        };
        let mut cloud = Cloud {
            classes: vec![bead],
            ..Default::default()
        };
        for (id, z) in [(0, 0.002), (1, 0.006)] {
            cloud.push(
                id,
                0,
                Vec3::new(0.002, 0.002, z),
                Vec3::zeros(),
                Quat::identity(),
                Vec3::zeros(),
            );
        }
        // Two extra elements' worth of volume in the bottom cell: count it
        // through a third, overlapping particle there.
        cloud.push(
            2,
            0,
            Vec3::new(0.002, 0.002, 0.002),
            Vec3::zeros(),
            Quat::identity(),
            Vec3::zeros(),
        );
        for i in 0..3 {
            cloud.elem_pos[i] = cloud.pos[i];
            cloud.elem_cell[i] = if cloud.pos[i].z < 0.004 { 0 } else { 1 };
        }
        let v = cloud.classes[0].volume();
        let vols = vec![v; 3];
        ss.apply(&mesh, &vols, &mut cloud).unwrap();
        let vc = 0.004f64.powi(3);
        let (t0, t1) = (2.0 * v / vc, v / vc);
        assert!((ss.theta[0] - t0).abs() < 1e-15 && (ss.theta[1] - t1).abs() < 1e-15);
        let m = model();
        let face = 0.5 * (m.stress(t0) + m.stress(t1));
        let area = 0.004 * 0.004;
        // Bottom cell: boundary face below carries tau_0 (cancels its own
        // bottom), the internal face on top the mean.
        let g0 = (face - m.stress(t0)) * area / vc;
        let g1 = (m.stress(t1) - face) * area / vc;
        let f0 = -v / t0 * g0;
        let f1 = -v / t1 * g1;
        assert!(
            (cloud.force[0].z / f0 - 1.0).abs() < 1e-12,
            "{:?} {f0}",
            cloud.force[0]
        );
        assert!((cloud.force[1].z / f1 - 1.0).abs() < 1e-12);
        let total = cloud.force.iter().map(|f| f.z).sum::<f64>();
        let expected = (m.stress(t0) - m.stress(t1)) * area;
        assert!(
            expected > 0.0 && (total / expected - 1.0).abs() < 1e-12,
            "{total}"
        );
        assert!(cloud.force.iter().all(|f| f.x == 0.0 && f.y == 0.0));
        assert!(cloud.torque.iter().all(|t| t.norm() == 0.0));
    }

    #[test]
    fn dictionary_errors() {
        let file = Path::new("constant/cylinderCloudProperties");
        let d = SolidsStressDict::default();
        assert_eq!(d.model(file).unwrap(), None);
        let bad = SolidsStressDict {
            model: "Snider".into(),
            ..Default::default()
        };
        match bad.model(file) {
            Err(Error::Input { entry, message, .. }) => {
                assert_eq!(entry, "solidsStress.model");
                assert!(message.contains("HarrisCrighton") && message.contains("Snider"));
            }
            other => panic!("{other:?}"),
        }
        let bad = SolidsStressDict {
            model: "HarrisCrighton".into(),
            theta_cp: Some(1.2),
            ..Default::default()
        };
        match bad.model(file) {
            Err(Error::Input { entry, .. }) => assert_eq!(entry, "solidsStress.thetaCp"),
            other => panic!("{other:?}"),
        }
    }
}
