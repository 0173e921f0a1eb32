//! Hoelzer & Sommerfeld (2008), "New simple correlation formula for the drag
//! coefficient of non-spherical particles", Powder Technol. 184, 361-365:
//!
//! `C_D = 8/(Re sqrt(Phi_par)) + 16/(Re sqrt(Phi)) + 3/(sqrt(Re) Phi^(3/4))
//!        + 0.42 * 10^(0.4 (-log10 Phi)^0.2) / Phi_perp`
//!
//! with Re and the reference area on the volume-equivalent diameter d_v
//! (`F = 1/2 C_D rho |u_r| u_r pi d_v^2 / 4`), Phi the sphericity, Phi_perp the
//! crosswise sphericity (cross-section of the equivalent sphere over the
//! particle's projected area normal to the flow) and Phi_par the lengthwise
//! sphericity (cross-section of the equivalent sphere over half the surface
//! area minus the mean longitudinal projected area, i.e. the mean projection
//! on planes containing the flow direction). The last term is `0.42 * 10^...`
//! (not `0.4210^...`, a misreading seen in some implementations): for a
//! sphere all three sphericities are 1 and it gives 0.42.
//!
//! For a cylinder (length L, diameter d, surface A = pi d L + pi d^2/2):
//! - end-on (axis along the flow): projected area pi d^2/4, mean longitudinal
//!   projection L d;
//! - broadside (axis across the flow): projected area L d, mean longitudinal
//!   projection (2/pi)(L d + pi d^2 / 4) (average of L d |sin b| + pi d^2/4 |cos b|
//!   over the roll angle b about the flow direction).
//!
//! The element model uses the end-on value as the along-axis resistance and the
//! broadside value as the across-axis one, so that the drag at incidence alpha
//! follows `C_D(alpha) = C_D(0) cos^2 alpha + C_D(90) sin^2 alpha` and the lift
//! the `sin alpha cos alpha` law (exact in Stokes flow, a good fit at finite Re:
//! Sanjeevi, Kuipers & Padding, Int. J. Multiphase Flow 106 (2018) 325).

use super::{
    ClassConstants, DragLaw, GasLanes, GasState, LANES, Resistance, ResistanceLanes, sphere_area,
};
use std::f64::consts::PI;

/// `C_D Re = a + b sqrt(Re) + c Re` for the two principal orientations.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Coefficients {
    /// Axis along the flow (end-on).
    pub a_par: f64,
    pub c_par: f64,
    /// Axis across the flow (broadside).
    pub a_perp: f64,
    pub c_perp: f64,
    /// Orientation-independent 3 / Phi^(3/4).
    pub b: f64,
}

/// Sphericities of a cylinder: `(Phi, Phi_perp, Phi_par)` for flow along the
/// axis (`broadside = false`) or across it (`broadside = true`).
pub fn cylinder_sphericities(length: f64, diameter: f64, broadside: bool) -> (f64, f64, f64) {
    let (l, d) = (length, diameter);
    let vol = 0.25 * PI * d * d * l;
    let d_v = (6.0 * vol / PI).cbrt();
    let a_eq = sphere_area(d_v);
    let surface = PI * d * l + 0.5 * PI * d * d;
    let phi = PI * d_v * d_v / surface;
    let (projected, longitudinal) = if broadside {
        (l * d, 2.0 / PI * (l * d + 0.25 * PI * d * d))
    } else {
        (0.25 * PI * d * d, l * d)
    };
    (phi, a_eq / projected, a_eq / (0.5 * surface - longitudinal))
}

/// The drag coefficient of the correlation (for checks and tests).
pub fn drag_coefficient(re: f64, phi: f64, phi_perp: f64, phi_par: f64) -> f64 {
    8.0 / (re * phi_par.sqrt())
        + 16.0 / (re * phi.sqrt())
        + 3.0 / (re.sqrt() * phi.powf(0.75))
        + 0.42 * 10f64.powf(0.4 * (-phi.log10()).max(0.0).powf(0.2)) / phi_perp
}

impl Coefficients {
    /// A sphere: Phi = Phi_perp = Phi_par = 1, `C_D Re = 24 + 3 sqrt(Re) + 0.42 Re`
    /// in both directions (the correlation's sphere limit).
    pub fn sphere() -> Self {
        Coefficients {
            a_par: 24.0,
            c_par: 0.42,
            a_perp: 24.0,
            c_perp: 0.42,
            b: 3.0,
        }
    }

    pub fn for_cylinder(length: f64, diameter: f64) -> Self {
        let (phi, perp0, par0) = cylinder_sphericities(length, diameter, false);
        let (_, perp90, par90) = cylinder_sphericities(length, diameter, true);
        let newton = 0.42 * 10f64.powf(0.4 * (-phi.log10()).max(0.0).powf(0.2));
        let a_common = 16.0 / phi.sqrt();
        Coefficients {
            a_par: 8.0 / par0.sqrt() + a_common,
            c_par: newton / perp0,
            a_perp: 8.0 / par90.sqrt() + a_common,
            c_perp: newton / perp90,
            b: 3.0 / phi.powf(0.75),
        }
    }

    /// The same resistance end-on and broadside (a sphere): the split of
    /// [`split`] is then exactly (1, 1), which computing it would give only
    /// to within an ulp, for a square root and a division per element (in
    /// a bed of beads, a tenth of the force stage).
    #[inline(always)]
    pub fn is_isotropic(&self) -> bool {
        self.a_par == self.a_perp && self.c_par == self.c_perp
    }

    /// `(C_D Re)` end-on and broadside, and their `d ln / d ln Re`.
    #[inline(always)]
    fn cd_re(&self, re: f64) -> (f64, f64, f64, f64) {
        let sr = re.sqrt();
        let r_par = self.a_par + self.b * sr + self.c_par * re;
        let r_perp = self.a_perp + self.b * sr + self.c_perp * re;
        let half_b = 0.5 * self.b * sr;
        (
            r_par,
            r_perp,
            (half_b + self.c_par * re) / r_par,
            (half_b + self.c_perp * re) / r_perp,
        )
    }
}

/// Whole-body resistances: `beta = F/|u_r| = pi/8 mu d_v (C_D Re)`.
#[inline(always)]
pub fn resistance(c: &Coefficients, d_v: f64, gas: &GasState, w: f64) -> Resistance {
    let re = d_v * w * gas.inv_nu;
    let (r_par, r_perp, k_par, k_perp) = c.cd_re(re);
    let scale = 0.125 * PI * gas.mu * d_v;
    Resistance {
        par: scale * r_par,
        perp: scale * r_perp,
        dlog: (k_par + 2.0 * k_perp) / 3.0,
    }
}

/// Anisotropy factors `(s_par, s_perp)` with `(s_par + 2 s_perp)/3 = 1`, in the
/// ratio of the end-on to broadside Hoelzer-Sommerfeld resistances at `re`.
#[inline(always)]
pub fn split(c: &Coefficients, re: f64) -> (f64, f64) {
    if c.is_isotropic() {
        return (1.0, 1.0);
    }
    let (r_par, r_perp, _, _) = c.cd_re(re);
    let norm = 3.0 / (r_par + 2.0 * r_perp);
    (r_par * norm, r_perp * norm)
}

/// [`split`] of two elements side by side (SSE2 pairs: the same IEEE
/// operations in the same order, so the same bits), at `re`.
#[inline(always)]
pub fn split_pair(c: &Coefficients, re: wide::f64x2) -> (wide::f64x2, wide::f64x2) {
    use wide::f64x2;
    if c.is_isotropic() {
        return (f64x2::splat(1.0), f64x2::splat(1.0));
    }
    let sr = re.sqrt();
    let b_sr = f64x2::splat(c.b) * sr;
    let r_par = f64x2::splat(c.a_par) + b_sr + f64x2::splat(c.c_par) * re;
    let r_perp = f64x2::splat(c.a_perp) + b_sr + f64x2::splat(c.c_perp) * re;
    let norm = f64x2::splat(3.0) / (r_par + f64x2::splat(2.0) * r_perp);
    (r_par * norm, r_perp * norm)
}

/// [`resistance`] of `LANES` elements side by side, bit for bit.
// Lane loops index several arrays side by side.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub fn resistance_lanes(
    c: &Coefficients,
    d_v: f64,
    gas: &GasLanes,
    w: [f64; LANES],
) -> ResistanceLanes {
    let mut r = ResistanceLanes::default();
    for k in 0..LANES {
        let one = resistance(c, d_v, &gas.lane(k), w[k]);
        (r.par[k], r.perp[k], r.dlog[k]) = (one.par, one.perp, one.dlog);
    }
    r
}

/// The `HoelzerSommerfeld` drag model (the registry of [`super`]).
pub struct HoelzerSommerfeld;

impl DragLaw for HoelzerSommerfeld {
    #[inline(always)]
    fn resistance(cc: &ClassConstants, gas: &GasState, w: f64) -> Resistance {
        resistance(&cc.hs, cc.d_v, gas, w)
    }

    #[inline(always)]
    fn resistance_lanes(cc: &ClassConstants, gas: &GasLanes, w: [f64; LANES]) -> ResistanceLanes {
        resistance_lanes(&cc.hs, cc.d_v, gas, w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// For a sphere (all sphericities 1) the Newton term must be exactly 0.42 and
    /// the Stokes terms 24/Re (exact algebra, rounding tolerance).
    #[test]
    fn sphere_limit() {
        let re = 1e7;
        let cd = drag_coefficient(re, 1.0, 1.0, 1.0);
        let expected = 24.0 / re + 3.0 / re.sqrt() + 0.42;
        assert!((cd - expected).abs() < 1e-14);
    }

    /// The sphere coefficients are the correlation at Phi = Phi_perp = Phi_par = 1
    /// (rounding tolerance).
    #[test]
    fn sphere_coefficients_match_formula() {
        let c = Coefficients::sphere();
        for &re in &[0.1, 10.0, 3000.0] {
            let (r_par, r_perp, _, _) = c.cd_re(re);
            let cd = drag_coefficient(re, 1.0, 1.0, 1.0);
            assert!((r_par / (re * cd) - 1.0).abs() < 1e-12);
            assert!((r_perp / (re * cd) - 1.0).abs() < 1e-12);
        }
    }

    /// The coefficient form reproduces drag_coefficient at both orientations.
    #[test]
    fn coefficients_match_formula() {
        let (l, d) = (6e-3, 2e-3);
        let c = Coefficients::for_cylinder(l, d);
        for &re in &[0.1, 10.0, 3000.0] {
            let (r_par, r_perp, _, _) = c.cd_re(re);
            let (p, pp0, pl0) = cylinder_sphericities(l, d, false);
            let (_, pp9, pl9) = cylinder_sphericities(l, d, true);
            assert!((r_par / (re * drag_coefficient(re, p, pp0, pl0)) - 1.0).abs() < 1e-12);
            assert!((r_perp / (re * drag_coefficient(re, p, pp9, pl9)) - 1.0).abs() < 1e-12);
        }
    }
}
