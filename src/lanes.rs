//! Small structure-of-arrays types for running `N` particles side by side
//! through the same arithmetic: [`F`] (N scalars), [`V3`] (N vectors) and
//! [`Q`] (N quaternions), with the operations the integrators need.
//!
//! Why: the rotation step of one particle is a single dependency chain of
//! about 150 cycles (kick, precession, renormalisation, kick) that the
//! out-of-order core cannot overlap with the next particle's (its ~600
//! instructions fill the reorder buffer), so the stage was latency-bound at
//! ~60 ns per particle. Four particles in lock step give four independent
//! chains. The lane arithmetic goes through explicit SSE2 vectors of two
//! lanes (the `wide` crate): left to itself the compiler kept the lanes
//! scalar (its vectoriser starts from consecutive stores, and the lanes end
//! in scattered ones), and four scalar chains spill registers; with the
//! pairs, integrate went from 12.4 to 9.3 ns per element-step (step_best,
//! 1e4 cylinders, 1 thread). With `N = 1` the same code is the scalar step,
//! so a particle gives the same bits whichever way it is advanced (every
//! lane does the same IEEE operations in the same order; SSE2 add, sub and
//! mul are those of f64).

use crate::state::{Quat, Vec3};
use std::ops::{Add, Mul, Sub};

/// `N` scalars.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct F<const N: usize>(pub [f64; N]);

impl<const N: usize> F<N> {
    #[inline(always)]
    pub fn splat(x: f64) -> Self {
        F([x; N])
    }
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        F(std::array::from_fn(f))
    }
    #[inline(always)]
    pub fn map(self, f: impl FnMut(f64) -> f64) -> Self {
        F(self.0.map(f))
    }
    /// Whether every lane satisfies `f`.
    #[inline(always)]
    pub fn all(self, f: impl Fn(f64) -> bool) -> bool {
        // Non-short-circuit: one branch for all lanes.
        self.0.iter().fold(true, |acc, &x| acc & f(x))
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const N: usize> $tr for F<N> {
            type Output = F<N>;
            #[inline(always)]
            fn $f(self, b: F<N>) -> F<N> {
                // Pairs of lanes as explicit SSE2 vectors (`wide`): the
                // compiler's own vectoriser left these lanes scalar (no
                // consecutive stores to start from), and scalar lanes spill.
                let mut r = [0.0; N];
                let mut k = 0;
                while k + 2 <= N {
                    let x = wide::f64x2::new([self.0[k], self.0[k + 1]])
                        $op wide::f64x2::new([b.0[k], b.0[k + 1]]);
                    let x = x.to_array();
                    r[k] = x[0];
                    r[k + 1] = x[1];
                    k += 2;
                }
                if k < N {
                    r[k] = self.0[k] $op b.0[k];
                }
                F(r)
            }
        }
        impl<const N: usize> $tr<f64> for F<N> {
            type Output = F<N>;
            #[inline(always)]
            fn $f(self, b: f64) -> F<N> {
                self $op F::splat(b)
            }
        }
        impl<const N: usize> $tr<F<N>> for f64 {
            type Output = F<N>;
            #[inline(always)]
            fn $f(self, b: F<N>) -> F<N> {
                F::splat(self) $op b
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);

/// `N` vectors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct V3<const N: usize> {
    pub x: F<N>,
    pub y: F<N>,
    pub z: F<N>,
}

impl<const N: usize> V3<N> {
    #[inline(always)]
    pub fn new(x: F<N>, y: F<N>, z: F<N>) -> Self {
        V3 { x, y, z }
    }
    /// Lane `k` of `v(k)`.
    #[inline(always)]
    pub fn gather(mut v: impl FnMut(usize) -> Vec3) -> Self {
        let (mut x, mut y, mut z) = ([0.0; N], [0.0; N], [0.0; N]);
        for k in 0..N {
            let p = v(k);
            (x[k], y[k], z[k]) = (p.x, p.y, p.z);
        }
        V3::new(F(x), F(y), F(z))
    }
    #[inline(always)]
    pub fn lane(&self, k: usize) -> Vec3 {
        Vec3::new(self.x.0[k], self.y.0[k], self.z.0[k])
    }
    #[inline(always)]
    pub fn dot(&self, b: &V3<N>) -> F<N> {
        self.x * b.x + self.y * b.y + self.z * b.z
    }
    #[inline(always)]
    pub fn cross(&self, b: &V3<N>) -> V3<N> {
        V3::new(
            self.y * b.z - self.z * b.y,
            self.z * b.x - self.x * b.z,
            self.x * b.y - self.y * b.x,
        )
    }
    /// Every lane times its own scalar.
    #[inline(always)]
    pub fn scale(&self, s: F<N>) -> V3<N> {
        V3::new(self.x * s, self.y * s, self.z * s)
    }
    /// Every lane times `s`.
    #[inline(always)]
    pub fn times(&self, s: f64) -> V3<N> {
        V3::new(self.x * s, self.y * s, self.z * s)
    }
}

impl<const N: usize> Add for V3<N> {
    type Output = V3<N>;
    #[inline(always)]
    fn add(self, b: V3<N>) -> V3<N> {
        V3::new(self.x + b.x, self.y + b.y, self.z + b.z)
    }
}

impl<const N: usize> Sub for V3<N> {
    type Output = V3<N>;
    #[inline(always)]
    fn sub(self, b: V3<N>) -> V3<N> {
        V3::new(self.x - b.x, self.y - b.y, self.z - b.z)
    }
}

/// `N` quaternions `w + x i + y j + z k` (unit ones for rotations).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Q<const N: usize> {
    pub w: F<N>,
    pub v: V3<N>,
}

impl<const N: usize> Q<N> {
    #[inline(always)]
    pub fn gather(mut q: impl FnMut(usize) -> Quat) -> Self {
        let (mut w, mut x, mut y, mut z) = ([0.0; N], [0.0; N], [0.0; N], [0.0; N]);
        for k in 0..N {
            let p = q(k);
            (w[k], x[k], y[k], z[k]) = (p.w, p.i, p.j, p.k);
        }
        Q {
            w: F(w),
            v: V3::new(F(x), F(y), F(z)),
        }
    }
    /// Lane `k`, taken as a unit quaternion as it is (the integrator
    /// renormalises what it turns before it stores; a sphere's orientation
    /// it stores as it read it).
    #[inline(always)]
    pub fn lane(&self, k: usize) -> Quat {
        Quat::new_unchecked(nalgebra::Quaternion::new(
            self.w.0[k],
            self.v.x.0[k],
            self.v.y.0[k],
            self.v.z.0[k],
        ))
    }
    /// `q v q*` of a unit quaternion: `v + w t + u x t`, `t = 2 u x v`
    /// (u the vector part).
    #[inline(always)]
    pub fn rotate(&self, v: &V3<N>) -> V3<N> {
        let t = self.v.cross(v);
        let t = t + t;
        *v + t.scale(self.w) + self.v.cross(&t)
    }
    /// `q* v q`: the rotation by the conjugate.
    #[inline(always)]
    pub fn inverse_rotate(&self, v: &V3<N>) -> V3<N> {
        let t = v.cross(&self.v);
        let t = t + t;
        *v + t.scale(self.w) - self.v.cross(&t)
    }
    /// The Hamilton product `self b`.
    #[inline(always)]
    pub fn mul(&self, b: &Q<N>) -> Q<N> {
        Q {
            w: self.w * b.w - self.v.dot(&b.v),
            v: b.v.scale(self.w) + self.v.scale(b.w) + self.v.cross(&b.v),
        }
    }
    #[inline(always)]
    pub fn norm_squared(&self) -> F<N> {
        self.w * self.w + self.v.dot(&self.v)
    }
    /// The body z axis in the world frame, `q e_z`, of a unit quaternion.
    #[inline(always)]
    pub fn axis(&self) -> V3<N> {
        let (w, x, y, z) = (self.w, self.v.x, self.v.y, self.v.z);
        V3::new(
            2.0 * (x * z + w * y),
            2.0 * (y * z - w * x),
            1.0 - 2.0 * (x * x + y * y),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lane operations agree with nalgebra's to rounding (different
    /// but equivalent formulas): rotations, their inverse, products and axes
    /// of random unit quaternions within 1e-15.
    #[test]
    fn agree_with_nalgebra() {
        let qs: [Quat; 4] = std::array::from_fn(|k| {
            Quat::from_scaled_axis(Vec3::new(0.3 + k as f64, -1.1 * k as f64, 0.7))
        });
        let vs: [Vec3; 4] = std::array::from_fn(|k| Vec3::new(1.0, -2.0 + k as f64, 0.5));
        let q = Q::<4>::gather(|k| qs[k]);
        let v = V3::<4>::gather(|k| vs[k]);
        let (r, ir, a) = (q.rotate(&v), q.inverse_rotate(&v), q.axis());
        let p = q.mul(&Q::<4>::gather(|k| qs[3 - k]));
        for k in 0..4 {
            assert!((r.lane(k) - qs[k] * vs[k]).norm() < 1e-15);
            assert!((ir.lane(k) - qs[k].inverse_transform_vector(&vs[k])).norm() < 1e-15);
            assert!((a.lane(k) - qs[k] * Vec3::z()).norm() < 1e-15);
            let e = (qs[k] * qs[3 - k]).into_inner();
            assert!((p.lane(k).into_inner().coords - e.coords).norm() < 1e-15);
        }
    }
}
