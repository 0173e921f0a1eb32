//! How many particle steps a coupling step takes: `subSteps N;` in
//! `constant/cylinderCloudProperties`, or `subSteps auto;`, the fewest that
//! keep every class within [`BOUNDS`] (the rule `cylflow check` prints its
//! advice by).
//!
//! The bounds, per class (its terminal velocity v_t and relaxation time
//! tau_p in still gas under the case's drag law, orientation-averaged,
//! [`crate::physics::drag::terminal`]), for the particle step dt_p. They are
//! estimates from those two scales, not guarantees for every particle: a
//! cylinder falling along its axis is faster than the orientation average
//! (6.1 against 3.6 m/s for the riser's stalk), and a dense bed's particles
//! relax faster than in still gas.
//! - `dt_p / tau_p <= 0.1`: the drag is integrated exactly for a linear law
//!   (any ratio is stable); 0.1 keeps the error of its nonlinearity and of
//!   the gas changing over a step small;
//! - `v_t dt_p / dx_min <= 0.5`: at most half of the smallest cell per step,
//!   so that the locate walk and the wall sweep stay local.
//!
//! Why not the particles' present speeds, as OpenFOAM's `maxCo` reads the
//! gas's: tried on the Goldschmidt bed, whose beads move far slower than
//! their v_t, that took 1-4 sub-steps instead of 1-8 and ran 1.4x faster,
//! but doubled the error of its pressure drop (dp/W 0.873 against 0.937)
//! and let the bed pack to 0.665 against theta_cp 0.62: the packing and the
//! collisions need shorter steps in a dense bed than its slow particles'
//! Courant number says (README, "Settings chosen from the scene").
//!
//! On the run-time-against-error fronts (README, `scripts/pareto`) the
//! sub-steps these give were as accurate as more, within each scene's
//! scatter. `auto` re-evaluates the count at every coupling step from that
//! step's length (a solver with `adjustTimeStep` changes it).

use crate::mesh::Mesh;
use crate::physics::drag::terminal::{Settling, terminal_slip};
use crate::physics::drag::{DragModelName, GasState};
use crate::state::ParticleClass;
use serde::de::{self, Deserializer, Visitor};

/// The bounds of `auto`: (largest dt_p / tau_p, largest particle Courant
/// number v_t dt_p / dx_min).
pub const BOUNDS: (f64, f64) = (0.1, 0.5);

/// The most sub-steps `auto` takes per coupling step: a class whose bounds
/// ask for more (micron particles with tau_p of microseconds) is integrated
/// exactly by the drag's exponential step anyway, and a count without a cap
/// could stall a run on one bad number.
pub const MAX_AUTO: usize = 1000;

/// `subSteps`: a fixed count, or the fewest within [`BOUNDS`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SubSteps {
    Fixed(usize),
    Auto,
}

impl Default for SubSteps {
    /// The documented default (README, "Case settings").
    fn default() -> Self {
        SubSteps::Fixed(4)
    }
}

impl SubSteps {
    /// The sub-steps of a coupling step of length `dt`.
    pub fn count(self, rule: &SubStepRule, dt: f64) -> usize {
        match self {
            SubSteps::Fixed(n) => n,
            SubSteps::Auto => rule.needed(dt),
        }
    }
}

impl std::fmt::Display for SubSteps {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SubSteps::Fixed(n) => write!(f, "{n}"),
            SubSteps::Auto => f.write_str("auto"),
        }
    }
}

impl<'de> serde::Deserialize<'de> for SubSteps {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = SubSteps;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a whole number >= 1 or `auto`")
            }
            fn visit_u64<E: de::Error>(self, n: u64) -> Result<SubSteps, E> {
                match usize::try_from(n) {
                    Ok(n) if n >= 1 => Ok(SubSteps::Fixed(n)),
                    _ => Err(E::custom(format!(
                        "expected a whole number >= 1 or `auto`, found {n}"
                    ))),
                }
            }
            fn visit_i64<E: de::Error>(self, n: i64) -> Result<SubSteps, E> {
                match u64::try_from(n) {
                    Ok(n) => self.visit_u64(n),
                    Err(_) => Err(E::custom(format!(
                        "expected a whole number >= 1 or `auto`, found {n}"
                    ))),
                }
            }
            /// A whole number written as a float or with dimensions
            /// (`subSteps [0 0 0 0 0 0 0] 4;`, which the dictionary reader
            /// hands on as a float).
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<SubSteps, E> {
                if x.fract() == 0.0 && x >= 1.0 && x <= u32::MAX as f64 {
                    Ok(SubSteps::Fixed(x as usize))
                } else {
                    Err(E::custom(format!(
                        "expected a whole number >= 1 or `auto`, found {x}"
                    )))
                }
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<SubSteps, E> {
                if s == "auto" {
                    Ok(SubSteps::Auto)
                } else {
                    Err(E::custom(format!(
                        "expected a whole number >= 1 or `auto`, found `{s}`"
                    )))
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// What one class asks of the particle step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClassNeeds {
    /// Terminal velocity (m/s) and relaxation time (s) in still gas.
    pub terminal_velocity: f64,
    pub relaxation_time: f64,
    /// The sub-steps per second of fluid time the bounds ask for.
    pub rate: f64,
}

impl ClassNeeds {
    /// The needs of `class` under `model` in a gas of density `rho` and
    /// viscosity `mu`, gravity `g`, smallest cell edge `dx_min` (infinite
    /// without a mesh).
    pub fn of(
        model: DragModelName,
        class: &ParticleClass,
        (rho, mu): (f64, f64),
        g: f64,
        dx_min: f64,
    ) -> Self {
        let (v_t, tau) = terminal_slip(
            model,
            class,
            &GasState::new(1.0, rho, mu),
            g,
            Settling::Averaged,
        );
        let (max_ratio, max_courant) = BOUNDS;
        // Rates, so that a count follows from any step length; a class that
        // does not settle (v_t 0) or has no finite tau asks for nothing.
        let relax = if tau.is_finite() && tau > 0.0 {
            1.0 / (max_ratio * tau)
        } else {
            0.0
        };
        let cross = if v_t.is_finite() && dx_min.is_finite() && dx_min > 0.0 {
            v_t / (max_courant * dx_min)
        } else {
            0.0
        };
        ClassNeeds {
            terminal_velocity: v_t,
            relaxation_time: tau,
            rate: relax.max(cross),
        }
    }
}

/// The smallest cell's edge, the cube root of the smallest cell volume: the
/// dx_min of the Courant bound (infinite without a mesh).
pub fn smallest_cell_edge(mesh: Option<&Mesh>) -> f64 {
    mesh.map_or(f64::INFINITY, |m| {
        m.cell_volumes()
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .cbrt()
    })
}

/// The needs of each class, in the order of `classes`.
pub fn class_needs(
    classes: &[ParticleClass],
    model: DragModelName,
    gas: (f64, f64),
    g: f64,
    dx_min: f64,
) -> Vec<ClassNeeds> {
    classes
        .iter()
        .map(|c| ClassNeeds::of(model, c, gas, g, dx_min))
        .collect()
}

/// The sub-steps a scene needs per second of fluid time: the largest rate
/// of its classes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubStepRule {
    pub rate: f64,
}

impl SubStepRule {
    pub fn of(classes: impl IntoIterator<Item = ClassNeeds>) -> Self {
        SubStepRule {
            rate: classes.into_iter().map(|c| c.rate).fold(0.0, f64::max),
        }
    }

    /// The fewest sub-steps of a coupling step of length `dt` within the
    /// bounds, at least 1 and at most [`MAX_AUTO`].
    pub fn needed(&self, dt: f64) -> usize {
        self.needed_uncapped(dt).min(MAX_AUTO)
    }

    /// [`Self::needed`] without the cap (saturating at `usize::MAX`).
    pub fn needed_uncapped(&self, dt: f64) -> usize {
        let n = (dt * self.rate).ceil();
        if n.is_finite() && n >= 1.0 {
            // `as` saturates beyond usize::MAX.
            n as usize
        } else if n.is_finite() {
            1
        } else {
            usize::MAX
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<SubSteps, String> {
        #[derive(serde::Deserialize)]
        #[serde(rename_all = "camelCase")]
        struct D {
            sub_steps: SubSteps,
        }
        crate::foam::from_str::<D>(text, "cylinderCloudProperties")
            .map(|d| d.sub_steps)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn sub_steps_are_a_count_or_auto() {
        assert_eq!(parse("subSteps 3;"), Ok(SubSteps::Fixed(3)));
        assert_eq!(parse("subSteps auto;"), Ok(SubSteps::Auto));
        assert_eq!(parse("subSteps [0 0 0 0 0 0 0] 4;"), Ok(SubSteps::Fixed(4)));
        assert_eq!(parse("subSteps 2.0;"), Ok(SubSteps::Fixed(2)));
        for bad in [
            "subSteps 0;",
            "subSteps -2;",
            "subSteps fast;",
            "subSteps 1.5;",
            "subSteps 0.0;",
            "subSteps 1e30;",
        ] {
            let e = parse(bad).unwrap_err();
            assert!(e.contains("whole number >= 1 or `auto`"), "{bad}: {e}");
        }
    }

    /// A Stokes sphere: tau = rho_p d^2 / (18 mu) and v_t = tau g (rho_p >>
    /// rho_g aside, exactly the Stokes law with buoyancy), so the rate is
    /// max(10 / tau, 2 v_t / dx) and the count for a step dt is its ceiling.
    #[test]
    fn auto_takes_the_fewest_within_the_bounds() {
        let bead = ParticleClass {
            name: "bead".into(),
            length: 0.0,
            diameter: 1e-4,
            density: 2500.0,
            n_elements: 1,
        };
        let (rho, mu, g) = (1.2, 1.8e-5, 9.81);
        let tau = 2500.0 * 1e-8 / (18.0 * mu);
        let v_t = (2500.0 - rho) * 1e-8 * g / (18.0 * mu);
        // A coarse mesh: the relaxation decides; a fine one: the Courant.
        for (dx, rate) in [(1.0, 10.0 / tau), (1e-4, 2.0 * v_t / 1e-4)] {
            let c = ClassNeeds::of(DragModelName::Stokes, &bead, (rho, mu), g, dx);
            assert!((c.relaxation_time / tau - 1.0).abs() < 1e-9, "{c:?}");
            assert!((c.rate / rate - 1.0).abs() < 1e-9, "{c:?} vs {rate}");
            let rule = SubStepRule::of([c]);
            let dt = 1e-3;
            let n = SubSteps::Auto.count(&rule, dt);
            assert_eq!(n, (dt * rate).ceil() as usize);
            let dt_p = dt / n as f64;
            assert!(dt_p / tau <= BOUNDS.0 + 1e-12 && v_t * dt_p / dx <= BOUNDS.1 + 1e-12);
            // One fewer would break a bound.
            if n > 1 {
                let dt_p = dt / (n - 1) as f64;
                assert!(dt_p / tau > BOUNDS.0 || v_t * dt_p / dx > BOUNDS.1);
            }
        }
        assert_eq!(SubSteps::Fixed(4).count(&SubStepRule { rate: 1e9 }, 1.0), 4);
        assert_eq!(SubStepRule { rate: 0.0 }.needed(1e-3), 1);
        assert_eq!(SubStepRule { rate: 1e12 }.needed(1e-3), MAX_AUTO);
        assert_eq!(
            SubStepRule { rate: 1e12 }.needed_uncapped(1e-3),
            1_000_000_000
        );
    }
}
