//! The particle state as a structure of arrays (hot data contiguous per
//! quantity, no allocation inside a step).
//!
//! Conventions used by every module:
//! - The cylinder axis is the body z axis (the paper's zeta axis, Fig. 1):
//!   `axis = q * e_z`. Body x, y are transverse.
//! - `q` rotates body-frame vectors into the world frame.
//! - `omega` is the angular velocity in the BODY frame (Euler's equations are
//!   integrated there); use [`Cloud::omega_world`] for the world frame.
//! - Elements of particle `i` are `elem_start[i] .. elem_start[i] + n_elem(i)`;
//!   each element is an equal-volume segment of the cylinder, its centre at
//!   body-frame offset `s * e_z` with `s` from [`ParticleClass::element_offsets`].

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

pub type Vec3 = Vector3<f64>;
pub type Quat = UnitQuaternion<f64>;

/// The body z axis of `q` in the world frame, `q e_z` (the third column of
/// its rotation matrix; 9 operations against nalgebra's general rotation of
/// a vector, 27).
#[inline(always)]
pub fn axis(q: &Quat) -> Vec3 {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    Vec3::new(
        2.0 * (x * z + w * y),
        2.0 * (y * z - w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

/// Properties shared by all cylinders of one class.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ParticleClass {
    pub name: String,
    /// Cylinder length L (m); 0 for a sphere of diameter `diameter` (one
    /// element, see [`ParticleClass::is_sphere`]).
    pub length: f64,
    /// Cylinder diameter d (m).
    pub diameter: f64,
    /// Solid density (kg/m3).
    pub density: f64,
    /// Discrete elements along the axis (the paper's discretisation).
    pub n_elements: usize,
}

impl ParticleClass {
    pub fn radius(&self) -> f64 {
        0.5 * self.diameter
    }
    /// A sphere class: `length == 0` (the `shape sphere;` classes of the
    /// case dictionary); collisions and walls treat it as the sphere of
    /// diameter d too.
    pub fn is_sphere(&self) -> bool {
        self.length == 0.0
    }
    /// pi d^2 L / 4 for a cylinder, pi d^3 / 6 for a sphere.
    pub fn volume(&self) -> f64 {
        if self.is_sphere() {
            return std::f64::consts::PI * self.diameter.powi(3) / 6.0;
        }
        std::f64::consts::PI * self.radius().powi(2) * self.length
    }
    pub fn mass(&self) -> f64 {
        self.density * self.volume()
    }
    /// Solid cylinder: I_axial = m R^2 / 2 ;
    /// solid sphere: 2 m R^2 / 5.
    pub fn inertia_axial(&self) -> f64 {
        if self.is_sphere() {
            return 0.4 * self.mass() * self.radius().powi(2);
        }
        0.5 * self.mass() * self.radius().powi(2)
    }
    /// Solid cylinder: I_transverse = m (3 R^2 + L^2) / 12; solid sphere: 2 m R^2 / 5.
    pub fn inertia_transverse(&self) -> f64 {
        if self.is_sphere() {
            return 0.4 * self.mass() * self.radius().powi(2);
        }
        self.mass() * (3.0 * self.radius().powi(2) + self.length.powi(2)) / 12.0
    }
    /// Body-frame inertia tensor diag(I_t, I_t, I_a).
    pub fn inertia_body(&self) -> Matrix3<f64> {
        let it = self.inertia_transverse();
        Matrix3::from_diagonal(&Vec3::new(it, it, self.inertia_axial()))
    }
    /// Volume of one element (equal-volume segments).
    pub fn element_volume(&self) -> f64 {
        self.volume() / self.n_elements as f64
    }
    /// Axial offsets of the element centres from the centroid: segment
    /// centres of n equal segments, s_j = L ((j + 1/2)/n - 1/2).
    pub fn element_offsets(&self) -> impl Iterator<Item = f64> + '_ {
        let n = self.n_elements as f64;
        (0..self.n_elements).map(move |j| self.length * ((j as f64 + 0.5) / n - 0.5))
    }
    /// Volume-equivalent sphere diameter d_v.
    pub fn equivalent_diameter(&self) -> f64 {
        (6.0 * self.volume() / std::f64::consts::PI).cbrt()
    }
}

/// All cylinders of a run. Every per-particle vector has length `len()`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Cloud {
    pub classes: Vec<ParticleClass>,
    /// Stable particle id (survives restarts, used in output and random streams).
    pub id: Vec<u64>,
    /// Index into `classes`.
    pub class: Vec<u32>,
    /// Centroid position (m).
    pub pos: Vec<Vec3>,
    /// Centroid velocity (m/s).
    pub vel: Vec<Vec3>,
    /// Orientation: body -> world.
    pub q: Vec<Quat>,
    /// Angular velocity in the body frame (rad/s).
    pub omega: Vec<Vec3>,
    /// Mesh cell of the centroid (u32::MAX when unknown).
    pub cell: Vec<u32>,
    /// First element of each particle in the element arrays.
    pub elem_start: Vec<u32>,
    /// Per element: mesh cell (u32::MAX when unknown).
    pub elem_cell: Vec<u32>,
    /// Per element: world position, refreshed by the locate stage.
    pub elem_pos: Vec<Vec3>,
    /// Per element: hydrodynamic force on the element (N), world frame.
    pub elem_force: Vec<Vec3>,
    /// Per particle: total force (N) and torque about the centroid (N m), world frame.
    pub force: Vec<Vec3>,
    pub torque: Vec<Vec3>,
}

impl Cloud {
    /// All per-particle arrays of the cloud must have the same length, and
    /// so must all per-element arrays.
    pub fn check_lengths(&self) -> crate::error::Result<()> {
        let n = self.len();
        let lens = [
            self.id.len(),
            self.class.len(),
            self.vel.len(),
            self.q.len(),
            self.omega.len(),
            self.cell.len(),
            self.elem_start.len(),
            self.force.len(),
            self.torque.len(),
        ];
        let ne = self.elem_cell.len();
        if lens.iter().any(|&l| l != n) || self.elem_force.len() != ne || self.elem_pos.len() != ne
        {
            return Err(crate::error::Error::Runtime(format!(
                "cloud arrays of inconsistent length: {n} positions, per-particle lengths {lens:?} \
                 (id, class, vel, q, omega, cell, elem_start, force, torque); {ne} element cells, \
                 {} element forces, {} element positions",
                self.elem_force.len(),
                self.elem_pos.len()
            )));
        }
        Ok(())
    }

    pub fn len(&self) -> usize {
        self.pos.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
    pub fn n_elements_total(&self) -> usize {
        self.elem_cell.len()
    }
    /// What the cloud's particles are called in messages: `cylinders`,
    /// `spheres`, or `particles` for a mix of both.
    pub fn noun(&self) -> &'static str {
        let spheres = self.classes.iter().filter(|c| c.is_sphere()).count();
        match spheres {
            0 => "cylinders",
            n if n == self.classes.len() => "spheres",
            _ => "particles",
        }
    }
    pub fn class_of(&self, i: usize) -> &ParticleClass {
        &self.classes[self.class[i] as usize]
    }
    /// Unit axis vector of particle i in the world frame.
    pub fn axis(&self, i: usize) -> Vec3 {
        axis(&self.q[i])
    }
    pub fn omega_world(&self, i: usize) -> Vec3 {
        self.q[i] * self.omega[i]
    }
    /// Range of element indices of particle i.
    pub fn elements(&self, i: usize) -> std::ops::Range<usize> {
        let s = self.elem_start[i] as usize;
        s..s + self.class_of(i).n_elements
    }
    /// Append one particle; returns its index.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        id: u64,
        class: u32,
        pos: Vec3,
        vel: Vec3,
        q: Quat,
        omega: Vec3,
    ) -> usize {
        let n_el = self.classes[class as usize].n_elements;
        self.id.push(id);
        self.class.push(class);
        self.pos.push(pos);
        self.vel.push(vel);
        self.q.push(q);
        self.omega.push(omega);
        self.cell.push(u32::MAX);
        self.elem_start.push(self.elem_cell.len() as u32);
        self.elem_cell.extend(std::iter::repeat_n(u32::MAX, n_el));
        self.elem_pos
            .extend(std::iter::repeat_n(Vec3::zeros(), n_el));
        self.elem_force
            .extend(std::iter::repeat_n(Vec3::zeros(), n_el));
        self.force.push(Vec3::zeros());
        self.torque.push(Vec3::zeros());
        self.len() - 1
    }
}
