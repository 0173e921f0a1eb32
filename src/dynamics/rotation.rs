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
//!
//! Spheres take [`sphere_step_lanes`] instead: with isotropic inertia and
//! damping the frame does not matter, so their spin is advanced in a fixed
//! one and their stored orientation is left as injected.

use super::translation::phi1_lanes;
use crate::lanes::{F, Q, V3};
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

pub use crate::state::axis;

/// Inertia of `N` particles side by side.
#[derive(Clone, Copy, Debug)]
pub struct InertiaLanes<const N: usize> {
    pub transverse: F<N>,
    pub axial: F<N>,
    pub inv_transverse: F<N>,
    pub inv_axial: F<N>,
}

/// Below theta^2 = this, [`half_angle`] takes its series.
const HALF_ANGLE_SERIES_BELOW: f64 = 1e-2;

/// The series branch of [`half_angle`]: cos(x/2) = sum (-1)^n x^2n / (4^n
/// (2n)!), sin(x/2)/x = sum (-1)^n x^2n / (2^(2n+1) (2n+1)!), to x^10, in
/// Estrin's scheme (three levels instead of Horner's six: this sits on the
/// step's critical path).
#[inline(always)]
fn half_angle_series(t2: f64) -> (f64, f64) {
    let t4 = t2 * t2;
    let t8 = t4 * t4;
    let c = (1.0 - t2 * (1.0 / 8.0))
        + t4 * (1.0 / 384.0 - t2 * (1.0 / 46_080.0))
        + t8 * (1.0 / 10_321_920.0 - t2 * (1.0 / 3_715_891_200.0));
    let s = (0.5 - t2 * (1.0 / 48.0))
        + t4 * (1.0 / 3840.0 - t2 * (1.0 / 645_120.0))
        + t8 * (1.0 / 185_794_560.0 - t2 * (1.0 / 81_749_606_400.0));
    (c, s)
}

/// `(cos(theta/2), sin(theta/2)/theta)` for `theta^2 = t2`: the scalar
/// part and the vector-part factor of the quaternion of a rotation by
/// `theta`. Below theta = 0.1 (every step of a particle turning slower than
/// 1000 rad/s at dt = 1e-4 s) their Taylor series to theta^10, whose first
/// omitted terms are below 1e-24 there, far under one ulp: no sqrt, no
/// division, no libm call, and exact at rest.
#[inline(always)]
fn half_angle(t2: f64) -> (f64, f64) {
    if t2 < HALF_ANGLE_SERIES_BELOW {
        half_angle_series(t2)
    } else {
        let theta = t2.sqrt();
        let (s, c) = (0.5 * theta).sin_cos();
        (c, s / theta)
    }
}

/// [`half_angle`] of every lane, bit for bit: the series side by side when
/// every lane is in it, else lane by lane.
#[inline(always)]
fn half_angle_lanes<const N: usize>(t2: F<N>) -> (F<N>, F<N>) {
    let both: [(f64, f64); N] = if t2.all(|x| x < HALF_ANGLE_SERIES_BELOW) {
        t2.0.map(half_angle_series)
    } else {
        t2.0.map(half_angle)
    };
    (F::from_fn(|k| both[k].0), F::from_fn(|k| both[k].1))
}

/// One rotation step of a symmetric top: half kick, exact free motion over
/// `dt`, half kick (module docs), for the body-frame angular velocity
/// `omega_b`, the world-frame torque `torque` held over the step and the
/// body-frame damping `c_t` (transverse), `c_a` (axial) of the
/// linearisation about `omega_b`. Returns the new orientation and body
/// angular velocity. The one-lane case of [`step_lanes`].
#[inline(always)]
pub fn step(
    q0: Quat,
    omega_b: Vec3,
    torque: Vec3,
    c_t: f64,
    c_a: f64,
    inertia: &Inertia,
    dt: f64,
) -> (Quat, Vec3) {
    let one = |v: Vec3| V3::<1>::gather(|_| v);
    let lanes = InertiaLanes {
        transverse: F([inertia.transverse]),
        axial: F([inertia.axial]),
        inv_transverse: F([inertia.inv_transverse]),
        inv_axial: F([inertia.inv_axial]),
    };
    let (q1, w1) = step_lanes(
        &Q::<1>::gather(|_| q0),
        &one(omega_b),
        &one(torque),
        F([c_t]),
        F([c_a]),
        &lanes,
        dt,
    );
    (q1.lane(0), w1.lane(0))
}

/// [`step`] of `N` particles side by side (see [`crate::lanes`] for why).
#[inline(always)]
pub fn step_lanes<const N: usize>(
    q0: &Q<N>,
    omega_b: &V3<N>,
    torque: &V3<N>,
    c_t: F<N>,
    c_a: F<N>,
    inertia: &InertiaLanes<N>,
    dt: f64,
) -> (Q<N>, V3<N>) {
    let (i_t, i_a) = (inertia.transverse, inertia.axial);
    let (inv_t, inv_a) = (inertia.inv_transverse, inertia.inv_axial);
    let h = 0.5 * dt;
    // Kick gains h/I phi1(C h/I), one set for both half kicks.
    let (g_t, g_a) = (inv_t * h, inv_a * h);
    let (g_t, g_a) = (g_t * phi1_lanes(c_t * g_t), g_a * phi1_lanes(c_a * g_a));
    // Body-frame components by diagonal products; the rotations in and out
    // of the body frame depend on q0 or q1 only, so they run side by side
    // and the dependency chain from q0 to q1 stays short (a world-frame
    // version with two rotations was slower: one long chain, 17 against
    // 14 ns per element-step at rest, step_best bench).
    let t_b0 = q0.inverse_rotate(torque);
    // The reference of the linearisation (world frame).
    let w_ref = q0.rotate(omega_b);
    // 1. Half kick; its reference is the current omega, so the damping
    //    term vanishes: omega += g T.
    let w1 = V3::new(
        omega_b.x + g_t * t_b0.x,
        omega_b.y + g_t * t_b0.y,
        omega_b.z + g_a * t_b0.z,
    );
    // 2. Free motion: world angular momentum L = q0 (I w1), precession
    //    about L at |L|/I_t, body spin at omega_3 (I_t - I_a)/I_t.
    let l = q0.rotate(&V3::new(i_t * w1.x, i_t * w1.y, i_a * w1.z));
    let prec = l.scale(inv_t * dt);
    let (pc, ps) = half_angle_lanes(prec.dot(&prec));
    let spheres = (i_t - i_a).all(|d| d == 0.0);
    let q_spin = if spheres {
        // No body spin relative to L (I_t = I_a): q0 exp(0) = q0, the
        // same bits as the product below with spin = 0, at no cost.
        *q0
    } else {
        let spin = w1.z * (i_t - i_a) * inv_t * dt;
        let (sc, ss) = half_angle_lanes(spin * spin);
        let ss = ss * spin;
        // q0 exp(spin e_z): the product with a rotation about z, written
        // out (the other three components of its vector part are zero).
        let (w, u) = (q0.w, q0.v);
        Q {
            w: w * sc - u.z * ss,
            v: V3::new(u.x * sc + u.y * ss, u.y * sc - u.x * ss, w * ss + u.z * sc),
        }
    };
    let q1 = Q {
        w: pc,
        v: prec.scale(ps),
    }
    .mul(&q_spin);
    // A product of unit quaternions: |q1|^2 = 1 + e with e of the order of
    // the rounding, so 1/|q1| = (3 - |q1|^2)/2 + O(e^2) (one Newton step of
    // the inverse square root from 1) renormalises to rounding without a
    // sqrt and a division on the critical path.
    let n = 0.5 * (3.0 - q1.norm_squared());
    let q1 = Q {
        w: q1.w * n,
        v: q1.v.scale(n),
    };
    let l_b = q1.inverse_rotate(&l);
    let t_b = q1.inverse_rotate(torque);
    let r_b = q1.inverse_rotate(&w_ref);
    // 3. Half kick about the reference, in the new orientation:
    //    omega += g (T - C (omega - omega_ref)), omega = I^-1 L.
    let w2 = V3::new(l_b.x * inv_t, l_b.y * inv_t, l_b.z * inv_a);
    let w3 = V3::new(
        w2.x + g_t * (t_b.x - c_t * (w2.x - r_b.x)),
        w2.y + g_t * (t_b.y - c_t * (w2.y - r_b.y)),
        w2.z + g_a * (t_b.z - c_a * (w2.z - r_b.z)),
    );
    (q1, w3)
}

/// One rotation step of `N` spheres of moment of inertia `1 / inv_inertia`
/// and rotational damping `c` (a sphere's I_t = I_a and C_t = C_a, to the
/// bit: every tensor of the step is a multiple of the identity): the body
/// frame is not turned.
///
/// Why: a sphere's orientation enters nothing it feels or does (its drag,
/// its contacts and its walls read its centre, radius and angular
/// velocity), and with isotropic inertia and damping Euler's equations are
/// the same in any frame, so the angular velocity in a fixed frame (the
/// body frame at the start) evolves exactly as in the turning one. That
/// leaves a linear equation with constant coefficients per component,
/// `I d omega/dt = T_b - C (omega - omega_n)`, whose exponential step
/// `omega += dt/I phi1(C dt/I) T_b` is exact for the torque held over the
/// step. It is what the two damped half kicks of [`step_lanes`] compose to
/// for a sphere (`2 g - C g^2 = dt/I phi1(C dt/I)` with `g = h/I phi1(C
/// h/I)`), so the answer is the same up to rounding; the gain is the work:
/// it skips the free flow, the renormalisation and five of the six frame
/// rotations of [`step_lanes`]. On the Goldschmidt bed's 24,750 beads the
/// integrate stage went from 40-42 to 20-21 ns per bead (`cargo bench
/// --bench dense_bed`, one thread, 2e-4 s). The stored orientation
/// of a sphere stays the one it was injected with.
///
/// Returns the new body angular velocity (the orientation is `q0`).
#[inline(always)]
pub fn sphere_step_lanes<const N: usize>(
    q0: &Q<N>,
    omega_b: &V3<N>,
    torque: &V3<N>,
    c: F<N>,
    inv_inertia: F<N>,
    dt: f64,
) -> V3<N> {
    let g = inv_inertia * dt;
    let g = g * phi1_lanes(c * g);
    *omega_b + q0.inverse_rotate(torque).scale(g)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// For a sphere (I_t = I_a, C_t = C_a) the fixed-frame step gives the
    /// world spin of the general step, whose two damped half kicks compose
    /// to the same exponential (`sphere_step_lanes`' docs): within 1e-14
    /// relative over damping from 1e-4 to 30 per step, with and without a
    /// torque (rounding of the general step's six frame rotations and its
    /// two kicks), four lanes at once.
    #[test]
    fn sphere_step_is_the_general_step_of_a_sphere() {
        let q0 = Q::<4>::gather(|k| {
            Quat::from_scaled_axis(Vec3::new(0.3 + k as f64, -1.1, 0.7 * k as f64))
        });
        let w0 = V3::<4>::gather(|k| Vec3::new(120.0, -40.0 * k as f64, 15.0 + k as f64));
        let (i, dt) = (2.5e-10, 1e-4);
        for x in [1e-4, 0.3, 30.0] {
            let c = F::<4>::splat(x * i / dt);
            for t in [0.0, 3e-8] {
                let torque = V3::<4>::gather(|k| Vec3::new(t, -2.0 * t, t * k as f64));
                let inertia = InertiaLanes {
                    transverse: F::splat(i),
                    axial: F::splat(i),
                    inv_transverse: F::splat(1.0 / i),
                    inv_axial: F::splat(1.0 / i),
                };
                let w_s = sphere_step_lanes(&q0, &w0, &torque, c, F::splat(1.0 / i), dt);
                let (q1, w_g) = step_lanes(&q0, &w0, &torque, c, c, &inertia, dt);
                for k in 0..4 {
                    let (a, b) = (q0.lane(k) * w_s.lane(k), q1.lane(k) * w_g.lane(k));
                    assert!(
                        (a - b).norm() <= 1e-14 * b.norm(),
                        "x = {x}, torque {t}, lane {k}: {a:?} against {b:?}"
                    );
                }
            }
        }
    }

    /// The series branch of `half_angle` against libm on both sides of its
    /// switch at theta = 0.1: within 2 ulp (the series' truncation error is
    /// below 1e-24, so only the rounding of its few operations remains).
    #[test]
    fn half_angle_series_matches_sin_cos() {
        for theta in [1e-9, 1e-6, 1e-3, 0.01, 0.05, 0.0999, 0.1, 0.3] {
            let (c, s) = half_angle(theta * theta);
            let (s_ref, c_ref) = (0.5 * theta).sin_cos();
            assert!((c - c_ref).abs() <= 4.5e-16 * c_ref, "cos at {theta}");
            let s_ref = s_ref / theta;
            assert!((s - s_ref).abs() <= 4.5e-16 * s_ref, "sin at {theta}");
        }
        assert_eq!(half_angle(0.0), (1.0, 0.5));
    }

    /// Four particles side by side give each particle's one-lane bits,
    /// with every lane in the series branches and with one lane out of them
    /// (a fast spin: lane-by-lane fallback).
    #[test]
    fn lanes_match_one_by_one() {
        let inertia = Inertia {
            transverse: 2.0,
            axial: 0.5,
            inv_transverse: 0.5,
            inv_axial: 2.0,
        };
        for fast in [0.0, 3000.0] {
            let qs: [Quat; 4] = std::array::from_fn(|k| {
                Quat::from_scaled_axis(Vec3::new(0.2 * k as f64, 1.0, -0.4))
            });
            let ws: [Vec3; 4] = std::array::from_fn(|k| {
                Vec3::new(3.0 * k as f64, -1.0, 2.0 + if k == 2 { fast } else { 0.0 })
            });
            let ts: [Vec3; 4] = std::array::from_fn(|k| Vec3::new(0.1, 0.2 * k as f64, -0.3));
            let lanes = InertiaLanes {
                transverse: F::splat(2.0),
                axial: F::splat(0.5),
                inv_transverse: F::splat(0.5),
                inv_axial: F::splat(2.0),
            };
            let (q4, w4) = step_lanes(
                &Q::<4>::gather(|k| qs[k]),
                &V3::gather(|k| ws[k]),
                &V3::gather(|k| ts[k]),
                F::splat(0.3),
                F::splat(0.05),
                &lanes,
                1e-3,
            );
            for k in 0..4 {
                let (q1, w1) = step(qs[k], ws[k], ts[k], 0.3, 0.05, &inertia, 1e-3);
                let bits = |q: Quat| q.coords.map(f64::to_bits);
                assert_eq!(bits(q4.lane(k)), bits(q1), "lane {k}, spin {fast}");
                assert_eq!(w4.lane(k).map(f64::to_bits), w1.map(f64::to_bits));
            }
        }
    }

    /// The renormalisation of a step keeps the quaternion unit to rounding
    /// over many steps of a fast tumble (the Newton step contracts any
    /// deviation e to O(e^2), so rounding cannot accumulate).
    #[test]
    fn tumbling_keeps_unit_norm() {
        let inertia = Inertia {
            transverse: 2.0,
            axial: 0.5,
            inv_transverse: 0.5,
            inv_axial: 2.0,
        };
        let (mut q, mut w) = (Quat::identity(), Vec3::new(30.0, -20.0, 50.0));
        for _ in 0..100_000 {
            (q, w) = step(q, w, Vec3::zeros(), 0.0, 0.0, &inertia, 1e-3);
        }
        assert!((q.quaternion().norm() - 1.0).abs() < 1e-14);
    }
}
