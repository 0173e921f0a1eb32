//! `x^p` for one fixed exponent `p`, about three times faster than `powf`
//! at the same accuracy (a few ulp), for the drag laws' `Re^0.687` and
//! `alpha^-2.65`: one or two calls per element, and glibc's `pow` was a
//! fifth of the whole particle step in a perf profile of
//! `benches/particle_step.rs` (1e5 cylinders, one thread).
//!
//! Method (the classic table-driven power): write `x = 2^e m`, `m` in
//! [1, 2), and split m at the midpoint `c_i` of one of `N` equal subintervals,
//! `m = c_i (1 + r)` with `|r| <= 1 / (2N)`. Then
//!
//! `x^p = (2^e)^p * c_i^p * (1 + r)^p`,
//!
//! the first two factors from tables (each computed once with `powf`), the
//! last from its binomial series to degree 6. With N = 256 the
//! first omitted term is `|C(p, 7)| r^7 <= 18 * (1/512)^7 = 2e-18` for
//! |p| <= 3, below the rounding of the three products (<= 2 ulp together
//! with the tables' own rounding); `r` itself comes from an exact
//! subtraction (Sterbenz) times a rounded reciprocal. Inputs outside
//! `[2^-EXP_RANGE, 2^EXP_RANGE)` (zero, subnormals, infinities, NaN,
//! negatives) go to `powf`, so every input gets `powf`'s answer to a few ulp.
//! `tests` compares with `powf` on 10^6 inputs.

/// Subintervals of the mantissa (a power of two: its index is the top
/// `log2 N` mantissa bits).
const N_BITS: u32 = 8;
const N: usize = 1 << N_BITS;
/// Degree of the binomial series of `(1 + r)^p`.
const DEGREE: usize = 6;
/// Binary exponents served by the table: `-EXP_RANGE..EXP_RANGE`.
const EXP_RANGE: i64 = 60;
/// Length of the `(2^e)^p` table: the next power of two above 2 EXP_RANGE.
const POW2_LEN: usize = 128;
/// Lanes of [`FixedPow::pow_lanes`] (one 4-element cylinder).
pub const LANES: usize = 4;

/// The tables of `x^p` for one `p`.
#[derive(Clone, Debug)]
pub struct FixedPow {
    p: f64,
    /// `(2^e)^p` for `e = -EXP_RANGE .. EXP_RANGE - 1` (padded to a power
    /// of two, so that a masked index needs no bounds check).
    pow2: [f64; POW2_LEN],
    /// `c_i^p` and `1 / c_i` at the midpoints `c_i = 1 + (i + 1/2) / N`.
    mid_pow: [f64; N],
    mid: [f64; N],
    inv_mid: [f64; N],
    /// Binomial coefficients `C(p, k)`, k = 1..=DEGREE.
    binom: [f64; DEGREE],
}

impl FixedPow {
    pub fn new(p: f64) -> Self {
        let mut pow2 = [1.0; POW2_LEN];
        for (t, e) in pow2.iter_mut().zip(-EXP_RANGE..EXP_RANGE) {
            *t = 2f64.powi(e as i32).powf(p);
        }
        let mut mid = [0.0; N];
        let mut mid_pow = [0.0; N];
        let mut inv_mid = [0.0; N];
        for i in 0..N {
            mid[i] = 1.0 + (i as f64 + 0.5) / N as f64;
            mid_pow[i] = mid[i].powf(p);
            inv_mid[i] = 1.0 / mid[i];
        }
        let mut binom = [0.0; DEGREE];
        let mut c = 1.0;
        for (k, b) in binom.iter_mut().enumerate() {
            c *= (p - k as f64) / (k + 1) as f64;
            *b = c;
        }
        FixedPow {
            p,
            pow2,
            mid_pow,
            mid,
            inv_mid,
            binom,
        }
    }

    /// `x^p`, within a few ulp of `x.powf(p)`.
    #[inline(always)]
    pub fn pow(&self, x: f64) -> f64 {
        let bits = x.to_bits();
        // Sign bit set, zero, subnormal, inf/NaN or out of the table: powf.
        if !covers(bits) {
            return x.powf(self.p);
        }
        self.in_table(bits)
    }

    /// `x^p` of an `x = f64::from_bits(bits)` in the table (positive, with
    /// a binary exponent in `-EXP_RANGE..EXP_RANGE`).
    #[inline(always)]
    fn in_table(&self, bits: u64) -> f64 {
        // 0 <= e + EXP_RANGE < 2 EXP_RANGE <= POW2_LEN for a value in the
        // table, so the mask changes nothing but proves the index in bounds.
        let e = (((bits >> 52) & 0x7ff) as i64 - 1023 + EXP_RANGE) as usize & (POW2_LEN - 1);
        let m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
        let i = ((bits >> (52 - N_BITS)) as usize) & (N - 1);
        let r = (m - self.mid[i]) * self.inv_mid[i];
        let b = &self.binom;
        let series =
            1.0 + r * (b[0] + r * (b[1] + r * (b[2] + r * (b[3] + r * (b[4] + r * b[5])))));
        self.pow2[e] * self.mid_pow[i] * series
    }

    /// [`Self::pow`] of `LANES` values, bit for bit: when every value is in
    /// the table the lanes run branch-free side by side (the force stage's
    /// four elements of a cylinder, which the compiler then vectorises),
    /// otherwise lane by lane through `pow`.
    #[inline(always)]
    pub fn pow_lanes(&self, x: [f64; LANES]) -> [f64; LANES] {
        let bits = x.map(f64::to_bits);
        // Non-short-circuit: one branch for all lanes.
        if !bits.iter().fold(true, |all, &b| all & covers(b)) {
            return x.map(|v| self.pow(v));
        }
        bits.map(|b| self.in_table(b))
    }
}

/// Whether the tables serve `f64::from_bits(bits)`: positive, normal, with a
/// binary exponent in `-EXP_RANGE..EXP_RANGE`.
#[inline(always)]
fn covers(bits: u64) -> bool {
    let e = ((bits >> 52) & 0x7ff) as i64 - 1023;
    bits >> 63 == 0 && (-EXP_RANGE..EXP_RANGE).contains(&e)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Within 4 ulp (9e-16 relative) of powf for the drag laws' exponents
    /// over their ranges (Re from 1e-8 to 1e4, alpha from 1e-3 to 1) and for
    /// exponents of either sign up to 3 in magnitude: three rounded products
    /// and two table entries that are powf's own (each <= 1 ulp) bound the
    /// error by ~5 ulp; the series' truncation is 2e-18 (module docs).
    #[test]
    fn matches_powf() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        for (p, lo, hi) in [
            (0.687, 1e-8f64, 1e4f64),
            (-2.65, 1e-3, 1.0),
            (3.0, 1e-6, 1e6),
            (-0.5, 1e-6, 1e6),
        ] {
            let f = FixedPow::new(p);
            let mut worst: f64 = 0.0;
            for _ in 0..250_000 {
                let x = (lo.ln() + (hi.ln() - lo.ln()) * rng.random::<f64>()).exp();
                let exact = x.powf(p);
                worst = worst.max((f.pow(x) / exact - 1.0).abs());
            }
            assert!(worst < 1e-15, "p = {p}: worst relative error {worst:e}");
        }
    }

    /// The lanes give `pow`'s answers bit for bit, in the table and out of
    /// it (a lane outside sends all four through `pow`).
    #[test]
    fn lanes_match_scalar() {
        let f = FixedPow::new(0.687);
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        for round in 0..10_000 {
            let mut x = [0.0; LANES].map(|_| (30.0 * (rng.random::<f64>() - 0.5)).exp());
            if round % 7 == 0 {
                x[round % LANES] = [0.0, 1e-300, f64::INFINITY, -2.0][round % 4];
            }
            let lanes = f.pow_lanes(x);
            for (l, v) in lanes.iter().zip(x) {
                let s = f.pow(v);
                assert!(
                    l.to_bits() == s.to_bits() || (l.is_nan() && s.is_nan()),
                    "{v}"
                );
            }
        }
    }

    /// Outside the table the answer is powf's, bit for bit; at table edges
    /// and at the subinterval edges it is still within tolerance.
    #[test]
    fn edges_fall_back_or_stay_accurate() {
        let f = FixedPow::new(0.687);
        for x in [0.0, -1.0, f64::INFINITY, 1e-300, 1e300, 5e-324] {
            let (a, b) = (f.pow(x), x.powf(0.687));
            assert!(a == b || (a.is_nan() && b.is_nan()), "{x}: {a} vs {b}");
        }
        for e in [-EXP_RANGE, -1, 0, 1, EXP_RANGE - 1] {
            for i in [0usize, 1, N - 1] {
                let x = 2f64.powi(e as i32) * (1.0 + i as f64 / N as f64);
                for y in [x, x * (1.0 + 1e-16), x * (1.0 - 1e-16)] {
                    assert!((f.pow(y) / y.powf(0.687) - 1.0).abs() < 1e-15, "{y}");
                }
            }
        }
    }
}
