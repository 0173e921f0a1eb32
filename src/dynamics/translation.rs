//! Translation with the drag treated exponentially (exponential Euler /
//! ETD1, Cox & Matthews, J. Comput. Phys. 176 (2002) 430).
//!
//! Over a step the force is linearised about the current velocity,
//! `F(v) = F_n - B (v - v_n)`, with `B = B_par a a^T + B_perp (I - a a^T)` (from
//! [`crate::physics::Linearisation`]: the per-element drag coefficients times
//! `1 + d ln beta / d ln |u_r|`, i.e. the derivative of the drag along the
//! relative velocity). `B` is diagonal in the axis frame, so the exact
//! solution of `m dv/dt = F(v)` is, per axis component with `lambda = B/m`:
//!
//! `v_{n+1} = v_n + dt/m phi1(lambda dt) F_n`,
//! `x_{n+1} = x_n + dt v_n + dt^2/m phi2(lambda dt) F_n`,
//!
//! `phi1(z) = (1 - e^-z)/z`, `phi2(z) = (z - 1 + e^-z)/z^2`, which is the
//! brief's `v = u + (v_n - u - a/beta) e^{-beta dt} + ...` written without
//! cancellation. Unconditionally stable; exact for frozen gas and constant
//! drag coefficient; for dt >> m/B the update is a Newton step on the force
//! balance `F(v) = 0`, so the terminal velocity is reached even in the Newton
//! drag regime (where a secant coefficient would make a 2-cycle).
//! Known limitation: started from rest with dt >> m/B, the first step uses
//! the zero-slip (low-Re) coefficient and overshoots to that regime's terminal
//! velocity (40x the true one in the Re ~ 1000 test), then converges in a few
//! steps (`tests/physics_settling.rs`); the forces are evaluated once per step
//! by the pipeline, so no second correlation evaluation is available here.

use crate::state::Vec3;

/// `(1 - e^-x)/x` for x >= 0 (series near 0).
#[inline(always)]
pub fn phi1(x: f64) -> f64 {
    if x < 1e-3 {
        1.0 - 0.5 * x + x * x * (1.0 / 6.0)
    } else {
        -(-x).exp_m1() / x
    }
}

/// `(x - 1 + e^-x)/x^2` for x >= 0 (series near 0).
#[inline(always)]
pub fn phi2(x: f64) -> f64 {
    if x < 1e-3 {
        0.5 - x * (1.0 / 6.0) + x * x * (1.0 / 24.0)
    } else {
        (x + (-x).exp_m1()) / (x * x)
    }
}

/// `(phi1(x), phi2(x))` with one exponential.
#[inline(always)]
pub fn phi12(x: f64) -> (f64, f64) {
    if x < 1e-3 {
        (
            1.0 - 0.5 * x + x * x * (1.0 / 6.0),
            0.5 - x * (1.0 / 6.0) + x * x * (1.0 / 24.0),
        )
    } else {
        let e = (-x).exp_m1();
        let inv = 1.0 / x;
        (-e * inv, (x + e) * inv * inv)
    }
}

/// One exponential step for a particle of mass `1 / inv_mass`; returns the
/// new (position, velocity).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn exponential_step(
    x: Vec3,
    v: Vec3,
    force: Vec3,
    axis: Vec3,
    b_par: f64,
    b_perp: f64,
    inv_mass: f64,
    dt: f64,
) -> (Vec3, Vec3) {
    let f_a = force.dot(&axis) * axis;
    let f_p = force - f_a;
    let inv_m = inv_mass;
    let (za, zp) = (b_par * dt * inv_m, b_perp * dt * inv_m);
    let (p1a, p2a) = phi12(za);
    let (p1p, p2p) = phi12(zp);
    let v1 = v + (dt * inv_m) * (p1a * f_a + p1p * f_p);
    let x1 = x + dt * v + (dt * dt * inv_m) * (p2a * f_a + p2p * f_p);
    (x1, v1)
}
