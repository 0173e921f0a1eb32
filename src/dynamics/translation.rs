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

use crate::lanes::{F, V3};

/// Below this `x` the phi functions take their Taylor polynomials of
/// degree 8 (`PHI1`, `PHI2`): the first omitted terms, `x^9/10!` and
/// `x^9/11!`, stay below 2.8e-16 and 2.5e-17 there (at most about 2 ulp
/// of phi1 ~ 1, under one of phi2 ~ 1/2), while the closed form of phi2 loses about
/// `4e-16/x` to cancellation. No exponential below it: a dense bed at a 0.4
/// ms step has its drag's and its rotational damping's `x` about 1e-3,
/// where a three-term series used to end (its error 4e-11 there), and one
/// lane of four above that sent the group to four scalar `expm1` calls (2 %
/// of a coupled Goldschmidt run, perf).
const SERIES_BELOW: f64 = 0.1;

/// Below this `x` degree 4 is as exact (first omitted terms below
/// 1.4e-18), at half the multiplications: the lanes of a bed of beads at
/// the examples' step are mostly here.
const SHORT_BELOW: f64 = 1e-3;

/// `(-1)^k / (k + 1)!` and `(-1)^k / (k + 2)!`, k = 0..8.
const PHI1: [f64; 9] = [
    1.0,
    -1.0 / 2.0,
    1.0 / 6.0,
    -1.0 / 24.0,
    1.0 / 120.0,
    -1.0 / 720.0,
    1.0 / 5040.0,
    -1.0 / 40320.0,
    1.0 / 362880.0,
];
const PHI2: [f64; 9] = [
    1.0 / 2.0,
    -1.0 / 6.0,
    1.0 / 24.0,
    -1.0 / 120.0,
    1.0 / 720.0,
    -1.0 / 5040.0,
    1.0 / 40320.0,
    -1.0 / 362880.0,
    1.0 / 3628800.0,
];

/// `sum_k c[k] x^k`, Horner.
#[inline(always)]
fn horner(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |p, &ck| p * x + ck)
}

/// The polynomial with coefficients `c` ([`PHI1`], [`PHI2`]) at `x`, of
/// degree 4 below [`SHORT_BELOW`] and 8 below [`SERIES_BELOW`]; None above,
/// where the closed forms take over.
#[inline(always)]
fn poly(x: f64, c: &[f64; 9]) -> Option<f64> {
    if x < SHORT_BELOW {
        Some(horner(&c[..5], x))
    } else if x < SERIES_BELOW {
        Some(horner(c, x))
    } else {
        None
    }
}

/// `(1 - e^-x)/x` for x >= 0 (polynomials below [`SERIES_BELOW`]).
#[inline(always)]
pub fn phi1(x: f64) -> f64 {
    poly(x, &PHI1).unwrap_or_else(|| -(-x).exp_m1() / x)
}

/// `(phi1(x), phi2(x))` with one exponential, `phi2(x) = (x - 1 + e^-x)/x^2`
/// (polynomials below [`SERIES_BELOW`]).
#[inline(always)]
pub fn phi12(x: f64) -> (f64, f64) {
    match (poly(x, &PHI1), poly(x, &PHI2)) {
        (Some(p1), Some(p2)) => (p1, p2),
        _ => {
            let e = (-x).exp_m1();
            let inv = 1.0 / x;
            (-e * inv, (x + e) * inv * inv)
        }
    }
}

/// Each lane's polynomial of [`phi1`] or [`phi12`] with coefficients `c`,
/// side by side (branch-free): degree 4 if every lane is below
/// [`SHORT_BELOW`]; else both degrees for every lane, each lane taking the
/// one its own `x` takes (so a lane gets the bits it gets alone: the
/// coupled bed's groups straddle 1e-3, and lane-by-lane branches there cost
/// a quarter of the integration). None if a lane needs the closed form.
#[inline(always)]
fn poly_lanes<const N: usize>(x: F<N>, c: &[f64; 9]) -> Option<F<N>> {
    if x.all(|v| v < SHORT_BELOW) {
        Some(x.map(|v| horner(&c[..5], v)))
    } else if x.all(|v| v < SERIES_BELOW) {
        let (short, long) = (x.map(|v| horner(&c[..5], v)), x.map(|v| horner(c, v)));
        Some(F::from_fn(|k| {
            if x.0[k] < SHORT_BELOW {
                short.0[k]
            } else {
                long.0[k]
            }
        }))
    } else {
        None
    }
}

/// [`phi1`] of every lane, bit for bit: the polynomials side by side
/// ([`poly_lanes`]) when every lane is below [`SERIES_BELOW`], else lane by
/// lane.
#[inline(always)]
pub fn phi1_lanes<const N: usize>(x: F<N>) -> F<N> {
    poly_lanes(x, &PHI1).unwrap_or_else(|| x.map(phi1))
}

/// [`phi12`] of every lane, bit for bit (as [`phi1_lanes`]).
#[inline(always)]
fn phi12_lanes<const N: usize>(x: F<N>) -> (F<N>, F<N>) {
    match (poly_lanes(x, &PHI1), poly_lanes(x, &PHI2)) {
        (Some(p1), Some(p2)) => (p1, p2),
        _ => {
            let both: [(f64, f64); N] = x.0.map(phi12);
            (F::from_fn(|k| both[k].0), F::from_fn(|k| both[k].1))
        }
    }
}

/// One exponential step for `N` particles side by side, each of mass
/// `1 / inv_mass`; returns (the displacement over the step, the new
/// velocities). The pipeline applies the displacement after the impulses
/// of the step (collisions, packing, walls: [`crate::pipeline`]), which
/// add `dt` times their velocity change to it.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn exponential_step_lanes<const N: usize>(
    v: &V3<N>,
    force: &V3<N>,
    axis: &V3<N>,
    b_par: F<N>,
    b_perp: F<N>,
    inv_mass: F<N>,
    dt: f64,
) -> (V3<N>, V3<N>) {
    let f_a = axis.scale(force.dot(axis));
    let f_p = *force - f_a;
    let (za, zp) = (b_par * dt * inv_mass, b_perp * dt * inv_mass);
    let (p1a, p2a) = phi12_lanes(za);
    // Isotropic drag (spheres): the same exponentials, not computed twice.
    let (p1p, p2p) = if (0..N).all(|k| za.0[k] == zp.0[k]) {
        (p1a, p2a)
    } else {
        phi12_lanes(zp)
    };
    let v1 = *v + (f_a.scale(p1a) + f_p.scale(p1p)).scale(inv_mass * dt);
    let dx = v.times(dt) + (f_a.scale(p2a) + f_p.scale(p2p)).scale(inv_mass * (dt * dt));
    (dx, v1)
}

/// [`exponential_step_lanes`] of `N` spheres, whose drag is isotropic
/// (`b = b_par = b_perp`): no axis to split the force along, one set of
/// exponentials.
#[inline(always)]
pub fn isotropic_step_lanes<const N: usize>(
    v: &V3<N>,
    force: &V3<N>,
    b: F<N>,
    inv_mass: F<N>,
    dt: f64,
) -> (V3<N>, V3<N>) {
    let (p1, p2) = phi12_lanes(b * dt * inv_mass);
    let v1 = *v + force.scale(p1 * inv_mass * dt);
    let dx = v.times(dt) + force.scale(p2 * inv_mass * (dt * dt));
    (dx, v1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The series to 40 terms, summed from the smallest: exact to about
    /// an ulp for x <= 1 (the terms fall by x/(k + 2) at least).
    fn reference(x: f64, shift: u32) -> f64 {
        let mut terms = Vec::new();
        let mut t = 1.0 / (1..=shift).map(f64::from).product::<f64>();
        for k in 0..40 {
            terms.push(t);
            t *= -x / f64::from(k + 1 + shift);
        }
        terms.iter().rev().sum()
    }

    /// Four lanes side by side give each lane the bits it gets alone,
    /// whichever ranges the lanes straddle (a particle's result must not
    /// depend on its neighbours in a group: the groups follow the blocks,
    /// which follow the thread count).
    #[test]
    fn lanes_give_each_lane_its_own_bits() {
        let xs = [0.0, 3e-4, 9.99e-4, 1e-3, 2e-3, 0.05, 0.0999, 0.1, 0.7, 30.0];
        for a in xs {
            for b in xs {
                let x = F::<4>::from_fn(|k| [a, b, 0.5 * (a + b), a * b][k]);
                let (p1, p2) = phi12_lanes(x);
                let q1 = phi1_lanes(x);
                for k in 0..4 {
                    let (s1, s2) = phi12(x.0[k]);
                    assert_eq!(
                        (p1.0[k].to_bits(), p2.0[k].to_bits()),
                        (s1.to_bits(), s2.to_bits())
                    );
                    assert_eq!(q1.0[k].to_bits(), phi1(x.0[k]).to_bits());
                }
            }
        }
    }

    /// Below the switch the polynomials (degree 4 below 1e-3, 8 above) are
    /// the functions to round-off (truncation under 2.8e-16, Horner's
    /// rounding a few ulps: 6e-16 absolute for values of 1/2 to 1); above
    /// it the closed forms agree with the reference within their
    /// cancellation (phi2: about 4e-16/x), and both switches are
    /// continuous to that.
    #[test]
    fn phi_polynomials_are_the_functions_to_round_off() {
        for i in 0..=2000 {
            let x = SERIES_BELOW * f64::from(i) / 2000.0 * (1.0 - 1e-12);
            let (p1, p2) = phi12(x);
            assert_eq!(p1, phi1(x));
            assert!((p1 - reference(x, 1)).abs() < 6e-16, "phi1({x}): {p1}");
            assert!((p2 - reference(x, 2)).abs() < 6e-16, "phi2({x}): {p2}");
        }
        for i in 0..=100 {
            let x = SERIES_BELOW + (1.0 - SERIES_BELOW) * f64::from(i) / 100.0;
            let (p1, p2) = phi12(x);
            assert!((p1 - reference(x, 1)).abs() < 1e-15, "phi1({x}): {p1}");
            assert!(
                (p2 - reference(x, 2)).abs() < 1e-15 + 5e-16 / x,
                "phi2({x}): {p2}"
            );
        }
        for at in [SHORT_BELOW, SERIES_BELOW] {
            let (below, above) = (phi12(at * (1.0 - 1e-15)), phi12(at));
            assert!((below.0 - above.0).abs() < 1e-15 && (below.1 - above.1).abs() < 6e-15);
        }
    }
}
