//! The terminal slip of a particle settling in still gas under a drag law:
//! the one solver of `cylflow check` (its sub-step advice) and of the
//! stress suite (its relaxation scene's reference).

use super::{ClassConstants, DragModelName, GasState, resistance};
use crate::state::ParticleClass;

/// Which resistance holds the settling particle up (`cylflow settling
/// --orientation axial|averaged`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Settling {
    /// Falling along its axis: `K_par`.
    Axial,
    /// The orientation average `(K_par + 2 K_perp) / 3` (a tumbling
    /// particle, or the estimate when the orientation is not known).
    Averaged,
}

/// The slip `w_t` with `K(w_t) w_t = (m - rho_g V) g`, by bisection (`K(w) w`
/// grows with `w` for every registered law), and the relaxation time
/// `m / K(w_t)`. A particle no heavier than the gas does not settle:
/// `(0, m / K(0+))`. Infinite when no finite slip carries the weight (a
/// gas without viscosity or density).
pub fn terminal_slip(
    model: DragModelName,
    class: &ParticleClass,
    gas: &GasState,
    g: f64,
    settling: Settling,
) -> (f64, f64) {
    let cc = ClassConstants::new(class);
    let k = |w: f64| {
        let r = resistance(model, &cc, gas, w);
        match settling {
            Settling::Axial => r.par,
            Settling::Averaged => (r.par + 2.0 * r.perp) / 3.0,
        }
    };
    let weight = (class.mass() - gas.rho * class.volume()) * g;
    if !(weight > 0.0) {
        return (0.0, class.mass() / k(1e-9));
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while k(hi) * hi < weight {
        hi *= 2.0;
        if !hi.is_finite() || hi > 1e30 {
            return (f64::INFINITY, f64::INFINITY);
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if k(mid) * mid < weight {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let w = 0.5 * (lo + hi);
    (w, class.mass() / k(w))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Stokes' settling sphere: w_t = (rho_p - rho_g) g d^2 / (18 mu) and
    /// tau = rho_p d^2 / (18 mu) exactly (the Stokes law is linear; the
    /// bisection ends within a few ulps of the root).
    #[test]
    fn a_stokes_sphere_settles_at_stokes_velocity() {
        let class = ParticleClass {
            name: "bead".into(),
            length: 0.0,
            diameter: 1e-5,
            density: 2500.0,
            n_elements: 1,
        };
        let (rho, mu, g) = (1.2, 1.8e-5, 9.81);
        let gas = GasState::new(1.0, rho, mu);
        let (w, tau) = terminal_slip(DragModelName::Stokes, &class, &gas, g, Settling::Averaged);
        let d2 = class.diameter * class.diameter;
        let w_stokes = (class.density - rho) * g * d2 / (18.0 * mu);
        let tau_stokes = class.density * d2 / (18.0 * mu);
        assert!((w / w_stokes - 1.0).abs() < 1e-12, "{w} vs {w_stokes}");
        assert!(
            (tau / tau_stokes - 1.0).abs() < 1e-12,
            "{tau} vs {tau_stokes}"
        );
    }
}
