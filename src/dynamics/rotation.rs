//! Rotation of a symmetric top (I_1 = I_2 = I_t transverse, I_3 = I_a axial)
//! with quaternions and Euler's equations in the body frame.
//!
//! Scheme: Strang splitting of the torque from the free rigid-body motion
//! (the structure of the symplectic splittings of Dullweber, Leimkuhler &
//! McLachlan, J. Chem. Phys. 107 (1997) 5840, and of NO_SQUISH, Miller et
//! al., J. Chem. Phys. 116 (2002) 8649):
//!
//! 1. half kick `dt/2` with the torque,
//! 2. free motion over `dt`, solved EXACTLY for a symmetric top: the body
//!    turns about the fixed world angular momentum L at |L|/I_t and about its
//!    own axis at omega_3 (I_t - I_a)/I_t,
//!    `q(t) = exp(t |L|/I_t L^) q_0 exp(t omega_3 (I_t - I_a)/I_t e_z)`,
//! 3. half kick `dt/2`.
//!
//! The free flow is exact and a composition of unit quaternions (norm kept to
//! rounding; renormalised each step), so torque-free motion conserves energy
//! and angular momentum to rounding. The splitting is second order and
//! time-symmetric for a torque given at the kicks; the pipeline evaluates the
//! forces once per step, so the torque of the step (world frame) is held over
//! both kicks (first order in the torque's own time variation, as any
//! one-evaluation DEM step).
//!
//! Kicks treat the hydrodynamic damping implicitly (exponentially): the torque
//! is linearised about the angular velocity at the force evaluation,
//! `T(omega) = T_n - C (omega - omega_n)` with `C = diag(C_t, C_t, C_a)` in the
//! body frame (same principal axes as the inertia), and each body component is
//! advanced exactly, `omega += h/I phi1(C h/I) (T - C (omega - omega_n))`:
//! stable for any `dt / (I/C)`.

use super::translation::phi1;
use crate::state::{Quat, Vec3};

/// Principal moments of inertia of a symmetric top (kg m2) with their
/// reciprocals: the step multiplies by them (it divided 13 times per
/// particle before; measured 3-5 % of the integrator's time).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    pub transverse: f64,
    pub axial: f64,
    pub inv_transverse: f64,
    pub inv_axial: f64,
}

/// Exact torque-free motion of a symmetric top over `dt`; returns the new
/// orientation and body angular velocity.
#[inline]
pub fn free_symmetric_top(q: Quat, omega_b: Vec3, inertia: &Inertia, dt: f64) -> (Quat, Vec3) {
    let (i_t, i_a) = (inertia.transverse, inertia.axial);
    let (inv_t, inv_a) = (inertia.inv_transverse, inertia.inv_axial);
    let l_b = Vec3::new(i_t * omega_b.x, i_t * omega_b.y, i_a * omega_b.z);
    let l_w = q * l_b;
    let spin = omega_b.z * (i_t - i_a) * inv_t;
    let q1 = Quat::from_scaled_axis(l_w * (dt * inv_t))
        * q
        * Quat::from_scaled_axis(Vec3::z() * (spin * dt));
    let q1 = Quat::new_normalize(q1.into_inner());
    let l_b1 = q1.inverse_transform_vector(&l_w);
    (
        q1,
        Vec3::new(l_b1.x * inv_t, l_b1.y * inv_t, l_b1.z * inv_a),
    )
}

/// Gains `h/I phi1(C h/I)` of a kick of length `h` (transverse, axial):
/// computed once per step and used by both half kicks.
#[inline]
pub fn kick_gains(c_t: f64, c_a: f64, inertia: &Inertia, h: f64) -> (f64, f64) {
    let (g_t, g_a) = (h * inertia.inv_transverse, h * inertia.inv_axial);
    (g_t * phi1(c_t * g_t), g_a * phi1(c_a * g_a))
}

/// Kick in the body frame with linearised damping: body-frame torque `t_b`,
/// reference (force-evaluation) angular velocity `ref_b`, damping `c_t`
/// (transverse) and `c_a` (axial), gains from [`kick_gains`]:
/// `omega += gain (T - C (omega - omega_ref))`, exact for the linear ODE
/// `I domega/dt = T - C (omega - omega_ref)` over the kick.
#[inline]
pub fn damped_kick(
    omega_b: Vec3,
    t_b: Vec3,
    ref_b: Vec3,
    c_t: f64,
    c_a: f64,
    gains: (f64, f64),
) -> Vec3 {
    let (gt, ga) = gains;
    Vec3::new(
        omega_b.x + gt * (t_b.x - c_t * (omega_b.x - ref_b.x)),
        omega_b.y + gt * (t_b.y - c_t * (omega_b.y - ref_b.y)),
        omega_b.z + ga * (t_b.z - c_a * (omega_b.z - ref_b.z)),
    )
}
