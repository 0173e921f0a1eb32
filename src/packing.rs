//! The packing stage of dense beds: the particle normal stress of the
//! MP-PIC method (Snider, J. Comput. Phys. 170 (2001) 523; Harris &
//! Crighton 1994, [`crate::physics::solids_stress`]), applied implicitly
//! as a velocity correction of the solids (O'Rourke & Snider's implicit
//! packing, the `implicit` packing model of OpenFOAM's MPPICFoam, here
//! written for the engine's cells and elements), so that it is stable for
//! every set of constants and time steps, holds a bed at rest and lets a
//! bubbling one move.
//!
//! The paper's stochastic Nanbu pairing has no excluded volume: particles
//! settled on a distributor collapse into one overlapping layer. The solids
//! stress tau(theta), which diverges at close packing, gives the bed the
//! resistance to compression it lacks.
//!
//! # Why not the explicit stress force
//!
//! Applied as a force on each element, `-V_e grad(tau) / theta` (as this
//! engine did before), the stress is unstable: near close packing it is
//! stiff, `d tau / d theta ~ P_s theta^beta / (theta_cp - theta)^2`, a
//! cell's theta jumps by `V_p / V_cell` whenever a particle crosses a face,
//! and beyond theta_cp the slope is capped only by eps. The explicit step is
//! stable only while dt is below the time a stress wave takes to cross a
//! cell, `d / sqrt(tau' / rho_p)`, which goes to zero at close packing: with
//! the constants of OpenFOAM's own MPPICFoam Goldschmidt example (P_s 10 Pa,
//! beta 2, theta_cp 0.65, eps 1e-7) the stress of an overpacked cell reached
//! ~1e8 Pa and the velocity changes grew from step to step: a bead left the
//! 0.15 m box at y = -1.7e8 m after 0.065 s. (A force limited per particle,
//! as MPPICFoam's explicit model does, stays bounded but does not hold a bed
//! at rest and breaks momentum conservation: measured here, 15 % of a
//! bubbling bed's weight carried by the limiter instead of the gas.)
//!
//! # The implicit correction
//!
//! Over a step dt the solids of each cell move with the mean velocity of
//! their elements (mass-weighted, after the kick and the collisions), which
//! predicts each cell's solids fraction at the end of the step,
//! `theta*_c = theta_c - (dt / V_c) sum_f A_f theta_up u_f`, upwind by the
//! face's mean normal velocity u_f. The stress corrects the solids velocity
//! at each internal face by `du_f = -dt (T_b - T_a) / (rho_p theta_up d_f)`
//! (d_f the distance of the cell centres along the face normal; no flux
//! through walls and plates), with T the stress at the END of the step, so
//! that the corrected motion satisfies
//!
//! `theta_c = theta*_c + (dt^2 / (rho_p V_c)) sum_f A_f (T_nb - T_c) / d_f`,
//! `T_c = tau(theta*_c) + tau'(theta*_c) (theta_c - theta*_c)` (linearised),
//! where theta_c is now the fraction at the end of the step,
//!
//! one symmetric positive definite system for T (backward Euler: stable
//! for any dt and any stiffness), solved by preconditioned conjugate
//! gradients. Where the stress is soft (dt below the stress-wave time) this
//! is Snider's explicit acceleration; where it is stiff it is the
//! projection that stops the compression, and a whole column resting on a
//! plate is carried within the step. The correction is a flux form: what
//! leaves one cell enters its neighbour, and the net force of the packing on
//! a bed is the stress on its walls and plates (`T A`).
//!
//! Each element takes the velocity corrections of its cell's faces,
//! weighted by its nearness to each, `w_f = clamp(1 - delta_f / h_f, 0, 1)`
//! (delta_f its distance from the face plane, h_f twice that of the cell
//! centre: on a hex, linear between opposite faces), as Snider interpolates
//! the face gradients to the particles and MPPICFoam's implicit model the
//! normal correction: a dense cell between loose ones spreads into them
//! (the cell-centred Gauss gradient would be blind to the cell's own stress
//! and decouple odd and even cells). A particle takes the mean of its
//! elements (equal volumes): as in MP-PIC, the packing exerts no torque.
//! The correction is added to the velocity and, times dt, to the coming
//! drift (kick, collide, pack, walls, drift: [`crate::pipeline`]), so the
//! wall stage sees the displacement it causes.
//!
//! # Momentum
//!
//! The interpolated corrections move the particles on both sides of a face
//! with the face's velocity, so their momentum is not the stress's impulse:
//! measured on a bubbling bed of Geldart D beads, they added up to a
//! spurious downward force of 7 % of its weight, which the gas then carried
//! (dp 1.05 of the weight). So each cell's corrections get a uniform shift
//! that makes their momentum the impulse of the stress on the cell's faces,
//! `-dt sum_f T_f A_f n_f` (T_f the mean of the two cells' T where both hold
//! solids, none towards an empty cell: a free surface carries no stress; the
//! cell's own T on a wall or plate). The impulses of an internal face cancel,
//! so the packing conserves momentum exactly and its net force on a bed is
//! the stress the walls and plates carry (both are in the end-of-run log).
//!
//! # Counting
//!
//! The fractions the stress sees are counted with each element's volume
//! shared across the faces it straddles (its volume-equivalent sphere's
//! reach beyond a face, linearly: half at the face), so that a cell's theta
//! changes continuously as a particle crosses its face instead of by
//! `V_p / V_cell` at once. Near close packing the stress is so stiff that
//! those jumps kicked a bed at rest (measured: a mean speed of 0.08 m/s in a
//! poured bed of 1 mm beads in 4 mm cells). MP-PIC codes smooth their
//! particle fields for the same reason (MPPICFoam's `dual` averaging). The
//! gas fraction sent to the gas solver is the paper's counting.
//!
//! # Bounded by construction
//!
//! The stress the correction can use is capped: up to theta_cap it is
//! tau(theta*), beyond it it goes on in proportion to theta*, `tau_cap
//! theta* / theta_cap`, with `tau_cap = tau(theta_cap)` the hydrostatic
//! stress at the bottom of the heaviest bed the mesh can hold,
//! `rho_p,max theta_cp |g| H` (H the mesh's extent along gravity): no bed in
//! the mesh needs more to rest. T solves an M-matrix system, so it lies
//! between 0 and the largest stress of the right-hand side, at most a few
//! times tau_cap (theta stays below `1 - alphaMin` in practice), and every
//! correction is bounded by `dt T_max / (rho_p theta d)` per step, whatever
//! P_s, eps, theta_cp and dt are: the eps branch beyond theta_cp (up to
//! 1e8 Pa with eps 1e-7) is never released as velocity. A bed whose impact
//! outweighs the cap (a bed poured from high up) is compressed beyond
//! theta_cap while it lands and spreads the excess back out at the bounded
//! rate of the soft continuation. (Moving such particles apart without a
//! velocity, a relief tried here, made beds worse: the moves lifted
//! particles against gravity without a force, an invisible support, and
//! churned the counted fractions.)
//!
//! # Cost
//!
//! Every DEM sub-step, from the element cells of that step's locate stage:
//! one parallel pass over the elements (solid volume, mass and momentum per
//! cell, summed in fixed chunks of particles and then chunk by chunk in
//! order: the same bits on any thread count), passes over the cells and
//! faces (prediction, system, conjugate gradients over the cells that hold
//! solids, about 3 iterations per step on the Goldschmidt bed, and each
//! parallelepiped cell's correction as a linear field of the position)
//! ([`Packing::prepare`]), and then each particle's correction, block by
//! block in the walls' pass ([`Packing::correct_block`]), into buffers
//! kept between steps (no allocation once their sizes are reached).

use crate::block::Block;
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::physics::drag::ClassConstants;
use crate::physics::solids_stress::SolidsStressModel;
use crate::state::{Cloud, Vec3};
use nalgebra::Matrix3;
use rayon::prelude::*;

/// Relative residual at which the conjugate gradients stop, and their
/// iteration limit (never reached on the beds of the tests: the limit only
/// bounds the cost of a pathological step, whose partial solution is still
/// bounded by the cap).
const CG_TOLERANCE: f64 = 1e-8;
const CG_MAX_ITERATIONS: usize = 1000;

const NONE: u32 = u32::MAX;

/// An internal face that carries the stress (not in a plate).
#[derive(Clone, Copy, Debug)]
struct Face {
    a: u32,
    b: u32,
    /// Unit normal from a to b.
    n: Vec3,
    area: f64,
    /// 1 / (distance of the cell centres along the normal).
    inv_d: f64,
}

/// A wall or plate face of a cell (for the force it carries).
#[derive(Clone, Copy, Debug)]
struct WallFace {
    cell: u32,
    /// Outward unit normal (out of the particles' side).
    n: Vec3,
    area: f64,
}

/// One face of a cell as the interpolation sees it.
#[derive(Clone, Copy, Debug)]
struct CellFace {
    /// Index into the stress faces; `NONE` for a wall, plate or open face.
    face: u32,
    /// The cell across it (`NONE` if none).
    nb: u32,
    /// +1 if the stress face's normal (a -> b) is this outward normal, -1
    /// if it is the opposite.
    sign: f64,
    /// Outward unit normal (from the cell).
    n: Vec3,
    /// `n . face centre`: the face plane.
    offset: f64,
    /// 1 / h_f, h_f twice the distance of the cell centre from the face plane.
    inv_h: f64,
}

/// A stress face of a cell as the shares see it (`Packing::shares`): the
/// cell's [`CellFace`]s that are stress faces, in the same order, with only
/// what the shares read.
#[derive(Clone, Copy, Debug)]
struct ShareFace {
    /// Outward unit normal (from the cell) and `n . face centre`.
    n: Vec3,
    offset: f64,
    /// The cell across it.
    nb: u32,
}

/// The parts of an element's volume across its cell's faces (see
/// [`Packing::update_fields`]).
#[derive(Clone, Copy, Debug, Default)]
struct Shares {
    nb: [u32; MAX_SHARES],
    share: [f64; MAX_SHARES],
    n: u8,
}

/// Faces an element's volume can reach across at once (three on a hex).
const MAX_SHARES: usize = 4;

/// A cell's correction as a linear field of the position
/// (`Packing::linear_fields`); it holds inside the cell (its inner box,
/// [`Mesh::cell_inner_box`]).
#[derive(Clone, Copy, Debug)]
struct LinearCell {
    at: Vec3,
    grad: Matrix3<f64>,
}

/// The fewest particles of a chunk of `update_fields`' sums.
const CHUNK: usize = 4096;

/// One cell's sums over a chunk of particles: solid volume (m3), mass
/// (kg), momentum (kg m/s), and the mass and first moment of the elements
/// whose centres are in it.
#[derive(Clone, Copy, Debug, Default)]
struct CellSums {
    solid: f64,
    mass: f64,
    momentum: Vec3,
    hard_mass: f64,
    hard_moment: Vec3,
}

impl CellSums {
    #[inline]
    fn add(&mut self, volume: f64, mass: f64, v: Vec3) {
        self.solid += volume;
        self.mass += mass;
        self.momentum += mass * v;
    }

    /// Another chunk's sums of the same cell, added.
    #[inline]
    fn merge(&mut self, o: &CellSums) {
        self.solid += o.solid;
        self.mass += o.mass;
        self.momentum += o.momentum;
        self.hard_mass += o.hard_mass;
        self.hard_moment += o.hard_moment;
    }
}

/// Counters of one packing stage.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PackingStats {
    /// Conjugate-gradient iterations of the stress solve.
    pub iterations: u64,
    /// The largest velocity correction of a face (m/s).
    pub max_correction: f64,
    /// The largest cell solids fraction counted.
    pub max_theta: f64,
    /// The momentum the walls and plates gave the solids through the
    /// stress (kg m/s), and the momentum the particles' corrections added
    /// up to (the same, for a correction that conserves momentum; zero from
    /// [`Packing::prepare`], the sum of [`Packing::correct_block`]'s over
    /// the blocks, which the engine adds).
    pub wall_impulse: Vec3,
    pub impulse: Vec3,
}

/// The packing stage with its per-cell buffers.
#[derive(Clone, Debug)]
pub struct Packing {
    pub model: SolidsStressModel,
    faces: Vec<Face>,
    walls: Vec<WallFace>,
    cell_faces: Vec<CellFace>,
    /// `cell_start[c] .. cell_start[c + 1]` indexes `cell_faces` for cell c.
    cell_start: Vec<u32>,
    /// The stress faces of each cell, `share_start[c] .. share_start[c + 1]`:
    /// the shares' loop over a cell's faces without the walls, plates and
    /// open faces, and in 40 bytes a face instead of 56 (in the dense bed,
    /// where every cell has two walls, the shares were half the stage).
    share_faces: Vec<ShareFace>,
    share_start: Vec<u32>,
    /// The mesh's extent along gravity (m) and |g| (m/s2), for the cap.
    height: f64,
    g: f64,
    /// The cap's solids fraction, for the largest particle density
    /// `cap_density` it was computed for.
    theta_cap: f64,
    cap_density: f64,
    /// Per cell: solid volume (m3), solids fraction, solids mass (kg), mean
    /// velocity (m/s), predicted fraction, stress at the end of the step (Pa).
    solid: Vec<f64>,
    pub theta: Vec<f64>,
    mass: Vec<f64>,
    pub mean_velocity: Vec<Vec3>,
    predicted: Vec<f64>,
    pub stress: Vec<f64>,
    /// The largest stress of the right-hand side (Pa): the solution's bound.
    rhs_max: f64,
    /// Per face: the velocity correction along its normal (m/s).
    pub correction: Vec<f64>,
    /// Per cell: the shift that conserves momentum (m/s), the mass of the
    /// elements in it (kg) and its first moment (kg m).
    shift: Vec<Vec3>,
    /// Per cell whose face weights stay within [0, 1] everywhere in it (a
    /// parallelepiped): the linear field an element's correction is, shift
    /// included (`linear_fields`), and the box inside the cell where it
    /// applies; `None` for the other cells.
    linear: Vec<Option<LinearCell>>,
    /// The point the linear fields are written about (the mesh's centre:
    /// no digits lost on a mesh far from the origin).
    origin: Vec3,
    hard_moment: Vec<Vec3>,
    /// Per element: its reach across a face (m) and, in a scene of one
    /// chunk (`update_fields`), its shares, see `shares`; the classes the
    /// reaches are for.
    elem_reach: Vec<f64>,
    elem_shares: Vec<Shares>,
    /// The per-cell sums of each chunk of particles (`update_fields`).
    acc: Vec<CellSums>,
    reach_of: Vec<crate::state::ParticleClass>,
    hard_mass: Vec<f64>,
    /// Conjugate-gradient work vectors (per cell) and the matrix diagonal.
    diag: Vec<f64>,
    rhs: Vec<f64>,
    cg_r: Vec<f64>,
    cg_z: Vec<f64>,
    cg_p: Vec<f64>,
    cg_q: Vec<f64>,
    /// Per face: the coupling coefficient dt^2 A / (rho d) (m4 s2 / kg).
    coupling: Vec<f64>,
}

impl Packing {
    /// The stage for `mesh` under `gravity`: `wall_face[f]` tells which
    /// boundary faces are walls for the particles (wall patches and
    /// `wallPatches`), `plates` (point, unit normal) the particle-only
    /// planes whose internal faces are walls on both sides.
    pub fn new(
        model: SolidsStressModel,
        mesh: &Mesh,
        gravity: Vec3,
        wall_face: &[bool],
        plates: &[(Vec3, Vec3)],
    ) -> Result<Self> {
        if wall_face.len() != mesh.n_faces() {
            return Err(Error::Runtime(format!(
                "packing: {} wall flags for {} faces",
                wall_face.len(),
                mesh.n_faces()
            )));
        }
        let n = mesh.n_cells();
        let (owner, neighbour) = (mesh.owner(), mesh.neighbour());
        let (cf, sf, cc) = (mesh.face_centres(), mesh.face_areas(), mesh.cell_centres());
        let on_plate = |f: usize| {
            let a = sf[f].norm();
            let size = a.sqrt();
            plates.iter().any(|(p, nrm)| {
                (cf[f] - p).dot(nrm).abs() <= 1e-6 * size && sf[f].cross(nrm).norm() <= 1e-6 * a
            })
        };
        let mut faces = Vec::new();
        let mut walls = Vec::new();
        let mut face_index = vec![NONE; mesh.n_faces()];
        for f in 0..mesh.n_faces() {
            let area = sf[f].norm();
            if !(area > 0.0) {
                continue;
            }
            let n_out = sf[f] / area;
            let o = owner[f];
            if f < mesh.n_internal_faces() {
                let nb = neighbour[f];
                if on_plate(f) {
                    walls.push(WallFace {
                        cell: o,
                        n: n_out,
                        area,
                    });
                    walls.push(WallFace {
                        cell: nb,
                        n: -n_out,
                        area,
                    });
                    continue;
                }
                let d = (cc[nb as usize] - cc[o as usize]).dot(&n_out);
                if !(d > 0.0) {
                    continue;
                }
                face_index[f] = faces.len() as u32;
                faces.push(Face {
                    a: o,
                    b: nb,
                    n: n_out,
                    area,
                    inv_d: 1.0 / d,
                });
            } else if wall_face[f] {
                walls.push(WallFace {
                    cell: o,
                    n: n_out,
                    area,
                });
            }
        }
        let mut cell_faces = Vec::new();
        let mut cell_start = Vec::with_capacity(n + 1);
        cell_start.push(0);
        for c in 0..n as u32 {
            for &f in mesh.cell_faces(c) {
                let f = f as usize;
                let out = if owner[f] == c { 1.0 } else { -1.0 };
                let a = sf[f].norm();
                if !(a > 0.0) {
                    continue;
                }
                let nrm = out * sf[f] / a;
                let h = 2.0 * (cf[f] - cc[c as usize]).dot(&nrm);
                if !(h > 0.0) {
                    continue;
                }
                let (nb, sign) = match face_index[f] {
                    NONE => (NONE, 0.0),
                    k => {
                        let fk = &faces[k as usize];
                        if fk.a == c { (fk.b, 1.0) } else { (fk.a, -1.0) }
                    }
                };
                cell_faces.push(CellFace {
                    face: face_index[f],
                    nb,
                    sign,
                    n: nrm,
                    offset: nrm.dot(&cf[f]),
                    inv_h: 1.0 / h,
                });
            }
            cell_start.push(cell_faces.len() as u32);
        }
        let mut share_faces = Vec::with_capacity(cell_faces.len());
        let mut share_start = Vec::with_capacity(n + 1);
        share_start.push(0);
        for c in 0..n {
            let cfs = &cell_faces[cell_start[c] as usize..cell_start[c + 1] as usize];
            share_faces.extend(cfs.iter().filter(|f| f.face != NONE).map(|f| ShareFace {
                n: f.n,
                offset: f.offset,
                nb: f.nb,
            }));
            share_start.push(share_faces.len() as u32);
        }
        let linear = (0..n)
            .map(|c| {
                let cfs = &cell_faces[cell_start[c] as usize..cell_start[c + 1] as usize];
                weights_stay_within(mesh, c as u32, cfs).then(|| LinearCell {
                    at: Vec3::zeros(),
                    grad: Matrix3::zeros(),
                })
            })
            .collect();
        let g = gravity.norm();
        let height = if g > 0.0 {
            let gh = gravity / g;
            let (lo, hi) = mesh
                .points()
                .iter()
                .map(|p| p.dot(&gh))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                    (lo.min(x), hi.max(x))
                });
            hi - lo
        } else {
            0.0
        };
        let nf = faces.len();
        Ok(Packing {
            model,
            faces,
            walls,
            cell_faces,
            cell_start,
            share_faces,
            share_start,
            height,
            g,
            theta_cap: model.close_packing(),
            cap_density: f64::NAN,
            solid: vec![0.0; n],
            theta: vec![0.0; n],
            mass: vec![0.0; n],
            mean_velocity: vec![Vec3::zeros(); n],
            predicted: vec![0.0; n],
            stress: vec![0.0; n],
            rhs_max: 0.0,
            correction: vec![0.0; nf],
            hard_moment: vec![Vec3::zeros(); n],
            elem_reach: Vec::new(),
            elem_shares: Vec::new(),
            acc: Vec::new(),
            reach_of: Vec::new(),
            shift: vec![Vec3::zeros(); n],
            linear,
            origin: mesh.bbox().centre(),
            hard_mass: vec![0.0; n],
            diag: vec![0.0; n],
            rhs: vec![0.0; n],
            cg_r: vec![0.0; n],
            cg_z: vec![0.0; n],
            cg_p: vec![0.0; n],
            cg_q: vec![0.0; n],
            coupling: vec![0.0; nf],
        })
    }

    /// The cap's stress (Pa) for particles of density up to `rho_max`: the
    /// hydrostatic stress of a bed at close packing filling the mesh's
    /// height (at least the stress at theta_cp minus 0.01, so that a
    /// weightless case still resists compression).
    pub fn stress_cap(&self, rho_max: f64) -> f64 {
        let cp = self.model.close_packing();
        (rho_max * cp * self.g * self.height).max(self.model.stress(cp - 0.01))
    }

    /// The solids fraction beyond which the excess is moved apart.
    pub fn theta_cap(&self) -> f64 {
        self.theta_cap
    }

    /// Per-cell solid volume, theta, mass and mean velocity from the
    /// element cells and volumes and the particle velocities.
    pub fn update_fields(&mut self, mesh: &Mesh, cloud: &Cloud, elem_volume: &[f64]) -> Result<()> {
        let n = mesh.n_cells();
        if elem_volume.len() != cloud.n_elements_total() || self.solid.len() != n {
            return Err(Error::Runtime(format!(
                "packing: {} element volumes for {} elements, buffers for {} cells of {n}",
                elem_volume.len(),
                cloud.n_elements_total(),
                self.solid.len()
            )));
        }
        let rho_max = cloud.classes.iter().map(|c| c.density).fold(0.0, f64::max);
        if rho_max != self.cap_density {
            self.theta_cap = self.model.fraction_at(self.stress_cap(rho_max));
            self.cap_density = rho_max;
        }
        // Per element: the radius of its volume-equivalent sphere, how far
        // its volume reaches across a face (rebuilt when the cloud changes).
        if self.elem_reach.len() != cloud.n_elements_total() || self.reach_of != cloud.classes {
            let reach: Vec<f64> = cloud.classes.iter().map(element_reach).collect();
            self.elem_reach.clear();
            for i in 0..cloud.len() {
                let r = reach[cloud.class[i] as usize];
                self.elem_reach.extend(cloud.elements(i).map(|_| r));
            }
            self.reach_of.clone_from(&cloud.classes);
        }
        if let Some(e) = cloud
            .elem_cell
            .iter()
            .position(|&c| c != NONE && c as usize >= n)
        {
            return Err(Error::Runtime(format!(
                "packing: element {e} is in cell {}, the mesh has {n} cells",
                cloud.elem_cell[e]
            )));
        }
        if n == 0 {
            return Ok(());
        }
        // The sums over the particles in fixed chunks, each into its own
        // per-cell sums, in parallel, then chunk by chunk in order: the same
        // bits on any thread count. A chunk is at least twice the cells, so
        // that the chunks' sums cost at most half a pass over the particles.
        // A scene with fewer particles than that is one chunk, summed
        // serially; its shares are then worked out first, in parallel (with
        // several chunks, inline: 12 ns per particle-step less on the dense
        // bed than through the buffer).
        let chunk = (2 * n).max(CHUNK);
        let n_chunks = cloud.len().div_ceil(chunk).max(1);
        let mut elem_shares = std::mem::take(&mut self.elem_shares);
        if n_chunks == 1 {
            elem_shares.resize(cloud.n_elements_total(), Shares::default());
            let this = &*self;
            let (cells, pos) = (&cloud.elem_cell, &cloud.elem_pos);
            elem_shares.par_iter_mut().enumerate().for_each(|(e, sh)| {
                let c = cells[e];
                *sh = if c == NONE {
                    Shares::default()
                } else {
                    this.shares(c as usize, &pos[e], this.elem_reach[e])
                };
            });
        } else {
            elem_shares.clear();
        }
        let mut acc = std::mem::take(&mut self.acc);
        acc.resize(n_chunks * n, CellSums::default());
        {
            let (this, shares) = (&*self, &elem_shares);
            acc.par_chunks_mut(n).enumerate().for_each(|(k, sums)| {
                sums.fill(CellSums::default());
                let end = ((k + 1) * chunk).min(cloud.len());
                for i in k * chunk..end {
                    let rho = cloud.class_of(i).density;
                    let v = cloud.vel[i];
                    for e in cloud.elements(i) {
                        let c = cloud.elem_cell[e];
                        if c == NONE {
                            continue;
                        }
                        let c = c as usize;
                        let x = &cloud.elem_pos[e];
                        let sh = if shares.is_empty() {
                            this.shares(c, x, this.elem_reach[e])
                        } else {
                            shares[e]
                        };
                        let (ve, m) = (elem_volume[e], rho * elem_volume[e]);
                        let mut own = 1.0;
                        for j in 0..sh.n as usize {
                            let share = sh.share[j];
                            sums[sh.nb[j] as usize].add(share * ve, share * m, v);
                            own -= share;
                        }
                        let s = &mut sums[c];
                        s.add(own * ve, own * m, v);
                        s.hard_mass += m;
                        s.hard_moment += m * x;
                    }
                }
            });
        }
        let per_cell = (
            &mut self.solid[..],
            &mut self.mass[..],
            &mut self.mean_velocity[..],
            &mut self.hard_mass[..],
            &mut self.hard_moment[..],
        );
        per_cell.into_par_iter().enumerate().for_each(
            |(c, (solid, mass, mv, hard_mass, hard_moment))| {
                let mut t = CellSums::default();
                for k in 0..n_chunks {
                    t.merge(&acc[k * n + c]);
                }
                (*solid, *mass, *mv) = (t.solid, t.mass, t.momentum);
                (*hard_mass, *hard_moment) = (t.hard_mass, t.hard_moment);
            },
        );
        self.acc = acc;
        self.elem_shares = elem_shares;
        let vol = mesh.cell_volumes();
        for (c, v) in vol.iter().enumerate() {
            self.theta[c] = self.solid[c] / v;
            if self.mass[c] > 0.0 {
                self.mean_velocity[c] /= self.mass[c];
            }
        }
        Ok(())
    }

    /// The shares of an element at `x` in cell `c` whose volume reaches
    /// `reach` from its centre that lie across the cell's stress faces: for
    /// a face at distance delta < reach, `s = (reach - delta) / (2 reach)`
    /// (half at the face, linear in between), combined over the faces as a
    /// tensor product (on a hex, the element's neighbour across face k
    /// gets `s_k prod_{j != k} (1 - s_j)`; the diagonal remainder stays in
    /// c). So a cell's counted fraction changes continuously as a particle
    /// crosses its face, instead of by `V_p / V_cell` at once: the jump that,
    /// through the stiff stress near close packing, kicked the particles of
    /// a resting bed (measured: a mean speed of 0.08 m/s in a poured bed of
    /// 1 mm beads in 4 mm cells, 0.017 with the shares). As the averaging of
    /// MP-PIC codes (MPPICFoam's `dual`) smooths the particle fields. The
    /// gas fraction sent to the gas solver is the paper's counting.
    // Inlined into the sums' loop (#[inline] alone left it a call: about
    // 2 ns per bead-step in `cargo bench --bench dense_bed`, one thread). A
    // branch-free form (share 0 for a face out of reach, counted by a
    // compare) was measured 13 ns per bead-step slower there: the division
    // and the chain through `keep` on every face cost more than the
    // mispredicted branches.
    #[inline(always)]
    fn shares(&self, c: usize, x: &Vec3, reach: f64) -> Shares {
        let faces =
            &self.share_faces[self.share_start[c] as usize..self.share_start[c + 1] as usize];
        let mut s = Shares::default();
        let mut keep = 1.0f64;
        for f in faces {
            // (At most MAX_SHARES faces: more cannot be within reach at once
            // on a hex; a further one's share stays in c.)
            if s.n as usize == MAX_SHARES {
                break;
            }
            let delta = f.offset - f.n.dot(x);
            if delta < reach {
                let share = (0.5 * (reach - delta) / reach).clamp(0.0, 0.5);
                let nb = f.nb;
                let k = s.n as usize;
                (s.nb[k], s.share[k]) = (nb, share);
                keep *= 1.0 - share;
                s.n += 1;
            }
        }
        for k in 0..s.n as usize {
            s.share[k] *= keep / (1.0 - s.share[k]);
        }
        s
    }

    /// The mean solids density of cell c (kg/m3; 0 if empty).
    #[inline]
    fn density(&self, c: usize) -> f64 {
        if self.solid[c] > 0.0 {
            self.mass[c] / self.solid[c]
        } else {
            0.0
        }
    }

    /// The predicted fractions, the system for T and its solution.
    fn solve(&mut self, mesh: &Mesh, dt: f64) -> u64 {
        let vol = mesh.cell_volumes();
        // Prediction by the uncorrected mean motion (upwind fluxes).
        self.predicted.copy_from_slice(&self.theta);
        for f in &self.faces {
            let (a, b) = (f.a as usize, f.b as usize);
            let (ma, mb) = (self.mass[a], self.mass[b]);
            let u = match (ma > 0.0, mb > 0.0) {
                (true, true) => 0.5 * (self.mean_velocity[a] + self.mean_velocity[b]),
                (true, false) => self.mean_velocity[a],
                (false, true) => self.mean_velocity[b],
                (false, false) => continue,
            };
            let un = u.dot(&f.n);
            let up = if un > 0.0 { a } else { b };
            let flux = dt * f.area * self.theta[up] * un;
            self.predicted[a] -= flux / vol[a];
            self.predicted[b] += flux / vol[b];
        }
        // The system (module doc): rows of the cells with solids (after the
        // prediction); T = 0 elsewhere.
        let cap = self.theta_cap;
        let model = self.model;
        for p in &mut self.predicted {
            *p = p.max(0.0);
        }
        let tau_cap = model.stress(cap);
        self.rhs_max = 0.0;
        for (c, &v) in vol.iter().enumerate() {
            let th = self.predicted[c];
            // Beyond the cap the stress goes on in proportion to theta:
            // bounded (at most a few times tau_cap, theta <= 1 - alphaMin
            // in practice) and soft, so that a bed that ran into the cap
            // (the impact of a falling bed outweighs its weight) spreads
            // its excess back out at a bounded rate instead of keeping it.
            let (tau, dtau) = if th > cap {
                (tau_cap * th / cap, tau_cap / cap)
            } else {
                (model.stress(th), model.stress_derivative(th))
            };
            if th > 0.0 && dtau > 0.0 && self.mass[c] > 0.0 {
                self.diag[c] = v / dtau;
                self.rhs[c] = v * tau / dtau;
                self.stress[c] = tau;
                self.rhs_max = self.rhs_max.max(tau);
            } else {
                self.diag[c] = f64::INFINITY;
                self.rhs[c] = 0.0;
                self.stress[c] = 0.0;
            }
        }
        for (k, f) in self.faces.iter().enumerate() {
            let (a, b) = (f.a as usize, f.b as usize);
            let (ra, rb) = (self.density(a), self.density(b));
            let rho = match (ra > 0.0, rb > 0.0) {
                (true, true) => 0.5 * (ra + rb),
                (true, false) => ra,
                (false, true) => rb,
                (false, false) => 0.0,
            };
            let k_f = if rho > 0.0 {
                dt * dt * f.area * f.inv_d / rho
            } else {
                0.0
            };
            self.coupling[k] = k_f;
            if self.diag[a].is_finite() {
                self.diag[a] += k_f;
            }
            if self.diag[b].is_finite() {
                self.diag[b] += k_f;
            }
        }
        self.conjugate_gradients()
    }

    /// y = A x over the active rows (inactive rows: y = 0; their x is 0).
    fn apply_matrix(&self, x: &[f64], y: &mut [f64]) {
        for (c, yc) in y.iter_mut().enumerate() {
            *yc = if self.diag[c].is_finite() {
                self.diag[c] * x[c]
            } else {
                0.0
            };
        }
        for (k, f) in self.faces.iter().enumerate() {
            let (a, b) = (f.a as usize, f.b as usize);
            if self.diag[a].is_finite() && self.diag[b].is_finite() {
                let kf = self.coupling[k];
                y[a] -= kf * x[b];
                y[b] -= kf * x[a];
            }
        }
    }

    /// Jacobi-preconditioned conjugate gradients for T (in `self.stress`,
    /// started from tau(theta*)); returns the iterations.
    fn conjugate_gradients(&mut self) -> u64 {
        let n = self.stress.len();
        let mut r = std::mem::take(&mut self.cg_r);
        let mut z = std::mem::take(&mut self.cg_z);
        let mut p = std::mem::take(&mut self.cg_p);
        let mut q = std::mem::take(&mut self.cg_q);
        self.apply_matrix(&self.stress, &mut q);
        let mut norm_b = 0.0;
        for c in 0..n {
            r[c] = self.rhs[c] - q[c];
            norm_b += self.rhs[c] * self.rhs[c];
        }
        let precond = |c: usize, d: &[f64]| {
            if d[c].is_finite() && d[c] > 0.0 {
                1.0 / d[c]
            } else {
                0.0
            }
        };
        for c in 0..n {
            z[c] = r[c] * precond(c, &self.diag);
            p[c] = z[c];
        }
        let mut rz: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
        let tol2 = CG_TOLERANCE * CG_TOLERANCE * norm_b;
        let mut it = 0;
        while it < CG_MAX_ITERATIONS {
            let rr: f64 = r.iter().map(|x| x * x).sum();
            if !(rr > tol2) {
                break;
            }
            self.apply_matrix(&p, &mut q);
            let pq: f64 = p.iter().zip(&q).map(|(a, b)| a * b).sum();
            if !(pq > 0.0) {
                break;
            }
            let alpha = rz / pq;
            for c in 0..n {
                self.stress[c] += alpha * p[c];
                r[c] -= alpha * q[c];
                z[c] = r[c] * precond(c, &self.diag);
            }
            let rz_new: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
            let beta = rz_new / rz;
            rz = rz_new;
            for c in 0..n {
                p[c] = z[c] + beta * p[c];
            }
            it += 1;
        }
        // The bounds the exact solution has (module doc), whatever the
        // iteration left: 0 <= T <= the largest right-hand side.
        let tmax = self.rhs_max;
        for t in &mut self.stress {
            *t = t.clamp(0.0, tmax);
        }
        self.cg_r = r;
        self.cg_z = z;
        self.cg_p = p;
        self.cg_q = q;
        it as u64
    }

    /// The face velocity corrections from T; returns the largest.
    fn face_corrections(&mut self, dt: f64) -> f64 {
        let mut max = 0.0f64;
        for (k, f) in self.faces.iter().enumerate() {
            let (a, b) = (f.a as usize, f.b as usize);
            let dtau = self.stress[b] - self.stress[a];
            // The solids come from the higher-stress side.
            let up = if dtau < 0.0 { a } else { b };
            let (th, rho) = (self.theta[up], self.density(up));
            self.correction[k] = if dtau != 0.0 && th > 0.0 && rho > 0.0 {
                -dt * dtau * f.inv_d / (rho * th)
            } else {
                0.0
            };
            max = max.max(self.correction[k].abs());
        }
        max
    }

    /// The velocity correction of an element at `x` in cell `c`.
    #[inline]
    fn element_correction(&self, c: usize, x: &Vec3) -> Vec3 {
        let mut dv = Vec3::zeros();
        for f in &self.cell_faces[self.cell_start[c] as usize..self.cell_start[c + 1] as usize] {
            if f.face == NONE {
                continue;
            }
            let du = self.correction[f.face as usize];
            if du == 0.0 {
                continue;
            }
            let w = (1.0 - (f.offset - f.n.dot(x)) * f.inv_h).clamp(0.0, 1.0);
            // du is along the face's a -> b normal, f.n is outward from c.
            let sign = f.sign;
            dv += (w * du * sign) * f.n;
        }
        dv
    }

    /// Per cell whose weights stay within [0, 1] (`linear`): the element
    /// correction of `element_correction` plus the shift as one linear
    /// field of the position about `origin` x_0, `at + grad (x - x_0)`, with
    /// `at = shift + sum_f (1 - (offset_f - n_f . x_0) / h_f) du_f sign_f n_f`
    /// and `grad = sum_f du_f sign_f n_f n_f^T / h_f`: the same correction
    /// (up to rounding) for an element inside the cell, for 12 numbers per
    /// cell instead of a pass over the cell's faces per element, which was
    /// 30 of the dense bed's 80 ns per particle-step in this stage.
    fn linear_fields(&mut self) {
        let x0 = self.origin;
        for c in 0..self.linear.len() {
            if self.linear[c].is_none() || !(self.hard_mass[c] > 0.0) {
                continue;
            }
            let (mut at, mut grad) = (self.shift[c], Matrix3::<f64>::zeros());
            for f in &self.cell_faces[self.cell_start[c] as usize..self.cell_start[c + 1] as usize]
            {
                if f.face == NONE {
                    continue;
                }
                let du = self.correction[f.face as usize] * f.sign;
                if du == 0.0 {
                    continue;
                }
                at += ((1.0 - (f.offset - f.n.dot(&x0)) * f.inv_h) * du) * f.n;
                grad += (du * f.inv_h) * (f.n * f.n.transpose());
            }
            if let Some(l) = &mut self.linear[c] {
                (l.at, l.grad) = (at, grad);
            }
        }
    }

    /// The velocity change of an element at `x` in cell `c`: the cell's
    /// linear field where no weight can leave [0, 1], inside the cell (its
    /// inner box); elsewhere, as for an element outside its cell (outside
    /// the mesh, given its centroid's cell by the locate), the clamped
    /// weights face by face, and the shift.
    #[inline]
    fn element_velocity_change(&self, mesh: &Mesh, c: usize, x: &Vec3) -> Vec3 {
        match &self.linear[c] {
            Some(l) if mesh.cell_inner_box(c as u32).contains(x) => {
                l.at + l.grad * (x - self.origin)
            }
            _ => self.element_correction(c, x) + self.shift[c],
        }
    }

    /// Per cell the uniform shift that makes the momentum its elements get
    /// equal the impulse of the stress on the cell's faces (`shift`; module
    /// doc).
    fn conserve_momentum(&mut self, dt: f64) {
        // The stress's impulse on each cell: -dt sum_f T_f A_f n_f over its
        // faces, T_f the mean of the two cells' T where both hold solids
        // (none towards an empty cell: a free surface carries no stress),
        // the cell's own T on a wall or plate.
        self.shift.fill(Vec3::zeros());
        for f in &self.faces {
            let (a, b) = (f.a as usize, f.b as usize);
            if self.mass[a] > 0.0 && self.mass[b] > 0.0 {
                let j = (dt * f.area * 0.5 * (self.stress[a] + self.stress[b])) * f.n;
                self.shift[a] -= j;
                self.shift[b] += j;
            }
        }
        for w in &self.walls {
            let c = w.cell as usize;
            self.shift[c] -= (dt * w.area * self.stress[c]) * w.n;
        }
        // Less the momentum of the interpolated corrections, over the mass
        // of the elements in the cell. The weights are linear in position,
        // so their mass-weighted sum over the cell's elements is the weight
        // at the elements' mass centroid times their mass: no pass over the
        // elements (exact on hexes, where no element's weight is clamped).
        for c in 0..self.shift.len() {
            let m = self.hard_mass[c];
            if !(m > 0.0) {
                self.shift[c] = Vec3::zeros();
                continue;
            }
            let centroid = self.hard_moment[c] / m;
            let mut p = Vec3::zeros();
            for f in &self.cell_faces[self.cell_start[c] as usize..self.cell_start[c + 1] as usize]
            {
                if f.face == NONE {
                    continue;
                }
                let du = self.correction[f.face as usize];
                let sign = f.sign;
                let w = 1.0 - (f.offset - f.n.dot(&centroid)) * f.inv_h;
                p += (m * w * du * sign) * f.n;
            }
            self.shift[c] = (self.shift[c] - p) / m;
        }
    }

    /// The stage's part over all particles at once: the cell fields, the
    /// implicit stress and the face corrections with their momentum shift
    /// (the particles' corrections follow block by block,
    /// [`Self::correct_block`], in the pass of the walls, so that each
    /// particle's velocity and drift are read and written once for both).
    /// The stats' `impulse` is the blocks' to add.
    pub fn prepare(
        &mut self,
        mesh: &Mesh,
        elem_volume: &[f64],
        cloud: &Cloud,
        dt: f64,
    ) -> Result<PackingStats> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(Error::Runtime(format!(
                "packing: time step {dt}, expected > 0"
            )));
        }
        self.update_fields(mesh, cloud, elem_volume)?;
        let iterations = self.solve(mesh, dt);
        let max_correction = self.face_corrections(dt);
        let mut wall_impulse = Vec3::zeros();
        for w in &self.walls {
            wall_impulse -= (dt * w.area * self.stress[w.cell as usize]) * w.n;
        }
        self.conserve_momentum(dt);
        self.linear_fields();
        Ok(PackingStats {
            iterations,
            max_correction,
            max_theta: self.theta.iter().copied().fold(0.0, f64::max),
            wall_impulse,
            impulse: Vec3::zeros(),
        })
    }

    /// Each particle of block `b` takes the mean of its elements'
    /// corrections (after [`Self::prepare`] in this step), added to its
    /// velocity and, times `dt`, to its coming drift; returns the momentum
    /// the corrections add up to (kg m/s).
    pub fn correct_block(
        &self,
        mesh: &Mesh,
        consts: &[ClassConstants],
        b: &mut Block,
        dt: f64,
    ) -> Result<Vec3> {
        let mut impulse = Vec3::zeros();
        for k in 0..b.len() {
            let (cl, range) = ClassConstants::of_particle(consts, b, k)?;
            let mut dv = Vec3::zeros();
            for (&cell, x) in b.elem_cell[range.clone()].iter().zip(&b.elem_pos[range]) {
                if cell != NONE {
                    dv += self.element_velocity_change(mesh, cell as usize, x);
                }
            }
            let dv = dv * cl.inv_n;
            b.vel[k] += dv;
            b.drift[k] += dv * dt;
            impulse += cl.mass * dv;
        }
        Ok(impulse)
    }
}

/// How far an element's volume reaches across a face (m): the radius of
/// its volume-equivalent sphere.
fn element_reach(class: &crate::state::ParticleClass) -> f64 {
    (0.75 * class.element_volume() / std::f64::consts::PI).cbrt()
}

/// Whether every face weight `1 - (offset - n.x) / h` of cell `c` stays
/// within [0, 1] at the cell's vertices, and so (being linear) everywhere
/// in a convex cell: true on parallelepipeds (the box meshes of beds),
/// where `element_correction`'s clamp never acts.
fn weights_stay_within(mesh: &Mesh, c: u32, faces: &[CellFace]) -> bool {
    const TOL: f64 = 1e-9;
    mesh.cell_faces(c).iter().all(|&f| {
        mesh.face(f).iter().all(|&v| {
            let p = mesh.points()[v as usize];
            faces.iter().filter(|cf| cf.face != NONE).all(|cf| {
                let w = 1.0 - (cf.offset - cf.n.dot(&p)) * cf.inv_h;
                (-TOL..=1.0 + TOL).contains(&w)
            })
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::solids_stress::HarrisCrighton;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn packing(mesh: &Mesh) -> Packing {
        let wall: Vec<bool> = (0..mesh.n_faces())
            .map(|f| f >= mesh.n_internal_faces())
            .collect();
        let model = SolidsStressModel::HarrisCrighton(HarrisCrighton::default());
        Packing::new(model, mesh, Vec3::new(0.0, 0.0, -9.81), &wall, &[]).unwrap()
    }

    /// On a box mesh every cell is linear, and the cell's linear field
    /// gives each position the per-face correction plus the shift: to
    /// rounding (1e-12 of the largest correction; the two sum the same
    /// terms in another order).
    #[test]
    fn the_linear_field_of_a_box_cell_is_its_face_by_face_correction() {
        let mesh = Mesh::box_mesh([3, 4, 5], [0.0, 0.0, 0.0], [0.03, 0.02, 0.05]).unwrap();
        let mut p = packing(&mesh);
        assert!(p.linear.iter().all(Option::is_some));
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        for du in &mut p.correction {
            *du = rng.random::<f64>() - 0.5;
        }
        for s in &mut p.shift {
            *s = Vec3::from_fn(|_, _| rng.random::<f64>() - 0.5);
        }
        for m in &mut p.hard_mass {
            *m = 1.0;
        }
        p.linear_fields();
        for (c, b) in (0..mesh.n_cells()).map(|c| (c, mesh.cell_bbox(c as u32))) {
            for _ in 0..20 {
                let x =
                    Vec3::from_fn(|k, _| b.min[k] + (b.max[k] - b.min[k]) * rng.random::<f64>());
                let face_by_face = p.element_correction(c, &x) + p.shift[c];
                let linear = p.element_velocity_change(&mesh, c, &x);
                assert!((face_by_face - linear).norm() < 1e-12, "cell {c} at {x:?}");
                // Outside the cell (an element outside the mesh keeps its
                // centroid's cell): the clamped weights, not the linear
                // field's extrapolation.
                let out = x + Vec3::new(0.0, 0.0, 0.05);
                assert_eq!(
                    p.element_velocity_change(&mesh, c, &out),
                    p.element_correction(c, &out) + p.shift[c]
                );
            }
        }
    }

    /// The per-cell sums are summed in fixed chunks of particles (several
    /// here: 10,000 beads in 60 cells), so that they come out the same bits
    /// on 1, 2 and 3 threads; and they are the element-by-element sums, to
    /// rounding (1e-12 relative).
    #[test]
    fn the_cell_sums_are_the_same_bits_on_any_thread_count() {
        let mesh = Mesh::box_mesh([3, 4, 5], [0.0, 0.0, 0.0], [0.03, 0.04, 0.05]).unwrap();
        let mut cloud = Cloud {
            classes: vec![crate::state::ParticleClass {
                name: "bead".into(),
                length: 0.0,
                diameter: 0.002,
                density: 2500.0,
                n_elements: 1,
            }],
            ..Default::default()
        };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        for i in 0..10_000 {
            let x = Vec3::new(0.03, 0.04, 0.05).component_mul(&Vec3::from_fn(|_, _| rng.random()));
            let v = Vec3::from_fn(|_, _| rng.random::<f64>() - 0.5);
            cloud.push(i, 0, x, v, crate::state::Quat::identity(), Vec3::zeros());
        }
        for e in 0..cloud.n_elements_total() {
            cloud.elem_pos[e] = cloud.pos[e];
            cloud.elem_cell[e] = mesh.locate(&cloud.pos[e], None).unwrap();
        }
        let volume = vec![cloud.classes[0].element_volume(); cloud.n_elements_total()];
        assert!(cloud.len() > 2 * CHUNK.max(2 * mesh.n_cells()));
        let fields = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut p = packing(&mesh);
            pool.install(|| p.update_fields(&mesh, &cloud, &volume))
                .unwrap();
            (p.theta, p.mean_velocity, p.hard_moment)
        };
        let one = fields(1);
        assert_eq!(one, fields(2));
        assert_eq!(one, fields(3));
        // Element by element, in particle order.
        let p = packing(&mesh);
        let (mut solid, mut momentum) = (
            vec![0.0; mesh.n_cells()],
            vec![Vec3::zeros(); mesh.n_cells()],
        );
        for (i, &ve) in volume.iter().enumerate() {
            let (c, m) = (cloud.elem_cell[i] as usize, 2500.0 * ve);
            let sh = p.shares(c, &cloud.elem_pos[i], element_reach(&cloud.classes[0]));
            let mut own = 1.0;
            for j in 0..sh.n as usize {
                solid[sh.nb[j] as usize] += sh.share[j] * ve;
                momentum[sh.nb[j] as usize] += (sh.share[j] * m) * cloud.vel[i];
                own -= sh.share[j];
            }
            solid[c] += own * ve;
            momentum[c] += (own * m) * cloud.vel[i];
        }
        for c in 0..mesh.n_cells() {
            let theta = solid[c] / mesh.cell_volumes()[c];
            assert!((one.0[c] - theta).abs() <= 1e-12 * theta, "cell {c}");
            let u = momentum[c] / (2500.0 * solid[c]);
            assert!(
                (one.1[c] - u).norm() <= 1e-12 * u.norm().max(1e-3),
                "cell {c}"
            );
        }
    }

    /// A cell whose face weights leave [0, 1] inside it (a hex with one
    /// corner pulled out) keeps the face-by-face correction with its clamp.
    #[test]
    fn a_distorted_cell_keeps_the_clamped_correction() {
        let bx = Mesh::box_mesh([2, 1, 1], [0.0, 0.0, 0.0], [0.02, 0.01, 0.01]).unwrap();
        let mut points: Vec<[f64; 3]> = bx.points().iter().map(|p| [p.x, p.y, p.z]).collect();
        // The corner of cell 0 at the origin, pulled out along -x.
        let corner = points
            .iter()
            .position(|p| p.iter().all(|&x| x == 0.0))
            .unwrap();
        points[corner][0] = -0.008;
        let faces: Vec<Vec<u32>> = (0..bx.n_faces() as u32)
            .map(|f| bx.face(f).to_vec())
            .collect();
        let mesh = Mesh::from_parts(
            points,
            &faces,
            bx.owner(),
            bx.neighbour(),
            bx.patches().to_vec(),
        )
        .unwrap();
        let linear: Vec<bool> = packing(&mesh).linear.iter().map(Option::is_some).collect();
        assert_eq!(linear, [false, true]);
    }
}
