//! Gidaspow drag (D. Gidaspow, *Multiphase Flow and Fluidization*, Academic
//! Press 1994, ch. 5; the K_sg of the paper's Eq. 2, its ref. \[17\]):
//!
//! - gas fraction `alpha_g < 0.8`, Ergun (1952):
//!   `K = 150 alpha_s^2 mu / (alpha_g (Phi d)^2) + 1.75 alpha_s rho |u_r| / (Phi d)`;
//! - `alpha_g >= 0.8`, Wen & Yu (1966):
//!   `K = 3/4 C_D alpha_s alpha_g rho |u_r| alpha_g^-2.65 / d`, with the
//!   Schiller-Naumann `C_D = 24/(alpha_g Re) (1 + 0.15 (alpha_g Re)^0.687)`
//!   for `alpha_g Re < 1000`, else 0.44, `Re = rho d |u_r| / mu`.
//!
//! K is per unit mixture volume; a particle of volume V gets
//! `F = K V / alpha_s u_r` so that the elements of a cell sum to `K V_cell u_r`.
//! We evaluate `K / alpha_s` directly, which stays finite as `alpha_s -> 0`
//! (Wen-Yu) and avoids dividing by zero. The diameter d is the particle's
//! volume-equivalent diameter d_v; the orientation dependence is added by the
//! Hoelzer-Sommerfeld split (see [`super`]). The switch at 0.8 is
//! discontinuous as in the original.
//!
//! # Shape: sphericity in the Ergun branch, not in the Wen-Yu branch
//!
//! Ergun's packed-bed law is written for non-spherical particles on the
//! surface-volume diameter `Phi d_v` (Ergun, Chem. Eng. Prog. 48 (1952) 89;
//! Kunii & Levenspiel, *Fluidization Engineering*, 2nd ed. 1991, eq. 3.5;
//! Gidaspow 1994 writes his Ergun branch with `phi_s d_p` too), Phi the
//! sphericity (surface of the volume-equivalent sphere over the particle's
//! surface): the viscous term scales with the wetted surface per volume
//! squared, `(6 / (Phi d_v))^2`, the inertial one with its first power. Without
//! Phi a bed of L = 3d rods (Phi = 0.78) would get 0.62 of its Ergun drop.
//!
//! The Wen-Yu branch keeps d_v without Phi: it is a single-particle drag
//! (Schiller-Naumann on the volume-equivalent sphere) times the voidage
//! function `alpha_g^-2.65` (Wen & Yu, Chem. Eng. Prog. Symp. Ser. 62 (1966)
//! 100, fitted on Richardson-Zaki sedimentation of spheres). Putting Phi d_v
//! there would make a dilute cylinder's Stokes drag 1/Phi^2 (1.65 for L = 3d)
//! times the sphere's, while the Stokes resistance of such rods is 13 % above
//! the d_v sphere's (Tirado & Garcia de la Torre, orientation average
//! (F_par + 2 F_perp)/3 = 17.6 mu U d against 3 pi mu U d_v = 15.6 mu U d,
//! see [`super::stokes`]): the dilute limit has to stay the
//! single-particle law, which the settling tests check through the whole
//! engine. The price is a larger jump at alpha_g = 0.8 for non-spheres
//! (factor 1/Phi^2 on the viscous part), as large in relative terms as the
//! original's jump for spheres at high Re; none for spheres (Phi = 1).

use super::{
    ClassConstants, DragLaw, GasLanes, GasState, LANES, Resistance, ResistanceLanes,
    hoelzer_sommerfeld, lane_by_lane, split_isotropic,
};
use super::schiller_naumann as sn;
use crate::physics::fixed_pow::FixedPow;
use std::sync::LazyLock;

/// `x^0.687` (Schiller-Naumann) and `x^-2.65` (Wen-Yu's voidage function)
/// by table ([`FixedPow`]: powf's answer to a few ulp, three times faster).
static RE_POW: LazyLock<FixedPow> = LazyLock::new(|| FixedPow::new(sn::EXPONENT));
static VOID_POW: LazyLock<FixedPow> = LazyLock::new(|| FixedPow::new(-2.65));

/// The factors of [`beta`] that depend on the particle only (volume-
/// equivalent diameter d, sphericity Phi, volume V), computed once per class
/// so that the per-element evaluation has no division by a constant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Constants {
    /// d (m), for the Reynolds number.
    d: f64,
    /// 150 V / (Phi d)^2: Ergun's viscous term per `alpha_s mu / alpha_g`.
    ergun_viscous: f64,
    /// 1.75 V / (Phi d): Ergun's inertial term per `rho |u_r|`.
    ergun_inertial: f64,
    /// 18 V / d^2: the Stokes drag of Wen-Yu per `mu alpha_g^-2.65`.
    stokes: f64,
    /// 0.75 * 0.44 V / d: Wen-Yu's Newton regime per `alpha_g rho |u_r| alpha_g^-2.65`.
    newton: f64,
}

impl Constants {
    /// For volume-equivalent diameter `d`, sphericity `phi` (1 for a
    /// sphere; used by the Ergun branch only, see the module doc) and
    /// particle volume `volume`.
    pub fn new(d: f64, phi: f64, volume: f64) -> Self {
        let d_sv = phi * d;
        Constants {
            d,
            ergun_viscous: 150.0 * volume / (d_sv * d_sv),
            ergun_inertial: 1.75 * volume / d_sv,
            stokes: 18.0 * volume / (d * d),
            newton: 0.75 * sn::CD_NEWTON * volume / d,
        }
    }
}

/// Returns `(beta, dlog)`: the whole-particle coefficient `beta = K V / alpha_s`
/// (kg/s) and `d ln beta / d ln |u_r|`, for the particle of `c`.
#[inline(always)]
pub fn beta(c: &Constants, gas: &GasState, w: f64) -> (f64, f64) {
    let ag = gas.alpha;
    if ag < 0.8 {
        ergun(c, ag, gas.mu, gas.rho, w)
    } else {
        let re_g = ag * c.d * w * gas.inv_nu;
        // alpha_g^-2.65 (skipped in the dilute limit, where it is exactly 1).
        let void = if ag < 1.0 { VOID_POW.pow(ag) } else { 1.0 };
        if re_g < sn::RE_NEWTON {
            wen_yu_viscous(c, gas.mu, void, RE_POW.pow(re_g))
        } else {
            // 3/4 0.44 alpha_g rho |u_r| alpha_g^-2.65 / d.
            (c.newton * ag * gas.rho * w * void, 1.0)
        }
    }
}

/// The dense branch of [`beta`]: Ergun on the surface-volume diameter Phi d,
/// `K V/alpha_s = V [150 alpha_s mu/(alpha_g (Phi d)^2) + 1.75 rho |u_r| / (Phi d)]`.
#[inline(always)]
fn ergun(c: &Constants, ag: f64, mu: f64, rho: f64, w: f64) -> (f64, f64) {
    let visc = c.ergun_viscous * (1.0 - ag) * mu / ag;
    let inert = c.ergun_inertial * rho * w;
    let k = visc + inert;
    (k, if k > 0.0 { inert / k } else { 0.0 })
}

/// [`beta`] of `LANES` elements side by side, bit for bit, when all are in
/// the dense (Ergun, `alpha_g < 0.8`) branch, or all in the dilute (Wen-Yu,
/// `alpha_g >= 0.8`) branch below `alpha_g Re = 1000`; `None` otherwise (the
/// caller then takes them one by one). The dense branch is the one of a
/// fluidized bed's particles (nearly all of the Goldschmidt bed's): taken
/// one by one there, with a square root and two divisions per lane for the
/// split, it had been the largest part of the bed's force stage.
// Lane loops index several arrays side by side.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub fn beta_lanes(
    c: &Constants,
    gas: &GasLanes,
    w: [f64; LANES],
) -> Option<([f64; LANES], [f64; LANES])> {
    if gas.alpha.iter().all(|&a| a < 0.8) {
        let (mut b, mut dlog) = ([0.0; LANES], [0.0; LANES]);
        for k in 0..LANES {
            (b[k], dlog[k]) = ergun(c, gas.alpha[k], gas.mu[k], gas.rho[k], w[k]);
        }
        return Some((b, dlog));
    }
    let mut re_g = [0.0; LANES];
    let mut wen_yu = true;
    for k in 0..LANES {
        re_g[k] = gas.alpha[k] * c.d * w[k] * gas.inv_nu[k];
        wen_yu &= gas.alpha[k] >= 0.8 && re_g[k] < sn::RE_NEWTON;
    }
    if !wen_yu {
        return None;
    }
    // alpha_g^-2.65, exactly 1 in the dilute limit as in `beta`.
    let void = if gas.alpha.iter().all(|&a| a >= 1.0) {
        [1.0; LANES]
    } else {
        let p = VOID_POW.pow_lanes(gas.alpha);
        let mut v = [1.0; LANES];
        for k in 0..LANES {
            if gas.alpha[k] < 1.0 {
                v[k] = p[k];
            }
        }
        v
    };
    let pw = RE_POW.pow_lanes(re_g);
    let (mut b, mut dlog) = ([0.0; LANES], [0.0; LANES]);
    for k in 0..LANES {
        (b[k], dlog[k]) = wen_yu_viscous(c, gas.mu[k], void[k], pw[k]);
    }
    Some((b, dlog))
}

/// `(beta, dlog)` of the Wen-Yu branch below `alpha_g Re = 1000` from the
/// voidage factor `void = alpha_g^-2.65` and `pw = (alpha_g Re)^0.687`:
/// 3/4 C_D rho |u_r| / d with C_D = 24/(alpha_g Re)(1 + 0.15 (alpha_g Re)^0.687)
/// = 18 mu / (alpha_g d^2) (1 + ...); times alpha_g^-1.65 gives alpha_g^-2.65.
#[inline(always)]
fn wen_yu_viscous(c: &Constants, mu: f64, void: f64, pw: f64) -> (f64, f64) {
    let t = sn::COEFFICIENT * pw;
    let one_t = 1.0 + t;
    (c.stokes * mu * void * one_t, sn::EXPONENT * t / one_t)
}

/// The `Gidaspow` drag model (the registry of [`super`]).
pub struct Gidaspow;

impl DragLaw for Gidaspow {
    #[inline(always)]
    fn resistance(cc: &ClassConstants, gas: &GasState, w: f64) -> Resistance {
        let (beta, dlog) = beta(&cc.gidaspow, gas, w);
        split_isotropic(cc, gas, w, beta, dlog)
    }

    /// One branch for all lanes, side by side, split as `split_isotropic`
    /// in pairs of lanes (the same bits); lanes that mix branches go one by
    /// one.
    #[inline(always)]
    fn resistance_lanes(cc: &ClassConstants, gas: &GasLanes, w: [f64; LANES]) -> ResistanceLanes {
        let Some((beta, dlog)) = beta_lanes(&cc.gidaspow, gas, w) else {
            return lane_by_lane::<Self>(cc, gas, w);
        };
        use wide::f64x2;
        let pair = |a: &[f64; LANES], k: usize| f64x2::new([a[k], a[k + 1]]);
        let mut r = ResistanceLanes {
            dlog,
            ..Default::default()
        };
        for k in (0..LANES).step_by(2) {
            let re = f64x2::splat(cc.d_v) * pair(&w, k) * pair(&gas.inv_nu, k);
            let (s_par, s_perp) = hoelzer_sommerfeld::split_pair(&cc.hs, re);
            let b = pair(&beta, k);
            r.par[k..k + 2].copy_from_slice(&(b * s_par).to_array());
            r.perp[k..k + 2].copy_from_slice(&(b * s_perp).to_array());
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// In the dilute limit Wen-Yu is Schiller-Naumann: F = 3 pi mu d U (1 + 0.15 Re^0.687)
    /// for a sphere of diameter d (exact identity, tolerance is rounding),
    /// whatever the sphericity (it enters the Ergun branch only).
    #[test]
    fn dilute_limit_is_schiller_naumann() {
        let gas = GasState::new(1.0, 1.2, 1.8e-5);
        let d: f64 = 2e-3;
        let v = std::f64::consts::PI * d.powi(3) / 6.0;
        let w = 0.7;
        let re = gas.rho * d * w / gas.mu;
        let f_sn = 3.0 * std::f64::consts::PI * gas.mu * d * w * (1.0 + 0.15 * re.powf(0.687));
        let (b, _) = beta(&Constants::new(d, 0.7, v), &gas, w);
        assert!((b * w / f_sn - 1.0).abs() < 1e-12);
    }

    /// The Ergun branch is Ergun's law on Phi d: per unit bed volume
    /// K u_r = 150 mu alpha_s^2 u_r / (alpha_g (Phi d)^2) + 1.75 rho alpha_s u_r^2 / (Phi d)
    /// (Gidaspow's form; with u_r = U / alpha_g it is Ergun's dp/L). Exact
    /// identity, tolerance is rounding.
    #[test]
    fn ergun_branch_uses_phi_d() {
        let gas = GasState::new(0.45, 1.2, 1.8e-5);
        let (d, phi, w): (f64, f64, f64) = (2e-3, 0.78, 0.3);
        let v = std::f64::consts::PI * d.powi(3) / 6.0;
        let a_s: f64 = 1.0 - gas.alpha;
        let d_sv = phi * d;
        let k = 150.0 * a_s * a_s * gas.mu / (gas.alpha * d_sv * d_sv)
            + 1.75 * a_s * gas.rho * w / d_sv;
        let (b, _) = beta(&Constants::new(d, phi, v), &gas, w);
        assert!((b / (k * v / a_s) - 1.0).abs() < 1e-12);
    }
}
