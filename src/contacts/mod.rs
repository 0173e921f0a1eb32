//! Contacts: the rigid impact law ([`impulse`]) that both kinds share, and
//! its two uses, collisions between particles (the contact geometry and
//! cross-section, [`geometry`], and the stochastic pairing of the modified
//! Nanbu (Babovsky) method, [`nanbu`]) and impacts on the walls and plates
//! ([`walls`]).
//!
//! The paper (section 2) treats inter-particle collisions "by using the
//! Rigid Impact Dynamics and modified Nanbu collision method"; the models
//! and their sources are documented in each submodule.
//!
//! Shapes ([`BodyShape`]): a [`ParticleClass`] is a solid cylinder (mass and
//! inertia from `state.rs`), whose contact geometry is the spherocylinder of
//! the same length and diameter (see [`geometry`]). A class with
//! `length == 0` is a solid SPHERE of diameter `diameter` (mass
//! `rho pi d^3/6`, inertia `m d^2/10`): the validation case of the kinetic
//! theory and Haff's law. The cylinder with `length == diameter` is not a
//! sphere (its inertia is a cylinder's) though it has the sphere's contact
//! geometry.

pub mod geometry;
pub mod impulse;
pub mod nanbu;
pub mod walls;

pub use geometry::{
    Capsule, Contact, cross_section, excluded_surface_area, mean_cross_section,
    sample_sphere_contact, sample_surface_contact,
};
pub use impulse::{ContactBody, Impact, ImpactLaw, collision_matrix, resolve};
pub use nanbu::{
    CollisionCells, CollisionModel, CollisionSettings, CollisionStage, CollisionStats,
};

use crate::state::{ParticleClass, Vec3};

/// Mass properties and contact geometry of one particle class.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyShape {
    pub inv_mass: f64,
    /// Body-frame principal inverse inertia (1/I_t, 1/I_t, 1/I_a).
    pub inv_inertia_body: Vec3,
    /// Half-length of the capsule's axis segment, max(L/2 - R, 0).
    pub half_len: f64,
    pub radius: f64,
    /// Cylinder half-length L/2 (0 for a sphere), for wall contact.
    pub cyl_half_len: f64,
}

impl BodyShape {
    /// Shape of a class (a sphere if `length == 0`, see the module doc).
    pub fn of(class: &ParticleClass) -> Self {
        let r = class.radius();
        if class.is_sphere() {
            let m = class.density * std::f64::consts::PI * class.diameter.powi(3) / 6.0;
            let i = 0.4 * m * r * r;
            BodyShape {
                inv_mass: 1.0 / m,
                inv_inertia_body: Vec3::repeat(1.0 / i),
                half_len: 0.0,
                radius: r,
                cyl_half_len: 0.0,
            }
        } else {
            BodyShape {
                inv_mass: 1.0 / class.mass(),
                inv_inertia_body: Vec3::new(
                    1.0 / class.inertia_transverse(),
                    1.0 / class.inertia_transverse(),
                    1.0 / class.inertia_axial(),
                ),
                half_len: (0.5 * class.length - r).max(0.0),
                radius: r,
                cyl_half_len: 0.5 * class.length,
            }
        }
    }

    pub fn mass(&self) -> f64 {
        1.0 / self.inv_mass
    }

    /// A true sphere (not a stub cylinder, whose capsule is a sphere too
    /// but whose inertia is not isotropic).
    pub fn is_sphere(&self) -> bool {
        self.cyl_half_len == 0.0
    }

    /// The collision matrix of two spheres in contact along their centres'
    /// line, `K = A I + B (I - n n)`, as `(A, B)`: `A = 1/m_1 + 1/m_2`, `B
    /// = R_1^2/I_1 + R_2^2/I_2` (each arm `R n` gives `-[r]x I^-1 [r]x =
    /// (R^2/I) (I - n n)` with isotropic inertia), for
    /// [`impulse::resolve_spheres`].
    pub fn sphere_pair(&self, other: &BodyShape) -> (f64, f64) {
        let bend = |s: &BodyShape| s.radius * s.radius * s.inv_inertia_body.x;
        (self.inv_mass + other.inv_mass, bend(self) + bend(other))
    }

    /// Radius of the smallest sphere about the centroid holding the body.
    pub fn bounding_radius(&self) -> f64 {
        (self.cyl_half_len.powi(2) + self.radius.powi(2))
            .sqrt()
            .max(self.half_len + self.radius)
    }
}
