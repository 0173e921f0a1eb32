//! Drag correlations, one file per model, and the per-class constants they use.
//!
//! Every model returns the resistance of the WHOLE cylinder (kg/s) for motion
//! along its axis (`par`) and across it (`perp`) at a given relative speed
//! `|u_r|`, so that the drag of the whole body is
//! `F = par (u_r . a) a + perp (u_r - (u_r . a) a)`. The element stage divides
//! these by the element count (see [`crate::physics`] for why this is the
//! calibration). `dlog` is the logarithmic derivative `d ln beta / d ln |u_r|`
//! (0 in Stokes flow, 1 in the Newton regime); the integrators use it to
//! linearise the drag about the current velocity (Newton-like, see
//! [`crate::dynamics`]).
//!
//! Isotropic (sphere) correlations (Gidaspow, Di Felice) give a magnitude
//! only; its split along/across the axis is taken from the Hoelzer-Sommerfeld
//! correlation of the same cylinder at the same single-particle Reynolds
//! number ([`hoelzer_sommerfeld::split`]), normalised so that the
//! orientation average `(par + 2 perp)/3` equals the isotropic value.

use crate::state::ParticleClass;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A drag law: the whole-body resistance of a class's particle at relative
/// speed `w` (see the module text). One file per law implements it on a unit
/// struct named as the dictionary spells the model, and one line of
/// `drag_models!` below registers it.
pub trait DragLaw {
    /// The resistance of one particle.
    fn resistance(cc: &ClassConstants, gas: &GasState, w: f64) -> Resistance;

    /// [`Self::resistance`] of `LANES` elements side by side, bit for bit
    /// the scalar law (tested for every registered law). The default
    /// evaluates lane by lane; a law overrides it to vectorise.
    #[inline(always)]
    fn resistance_lanes(cc: &ClassConstants, gas: &GasLanes, w: [f64; LANES]) -> ResistanceLanes
    where
        Self: Sized,
    {
        lane_by_lane::<Self>(cc, gas, w)
    }
}

/// [`DragLaw::resistance`] of each lane in turn.
// The lane loop indexes several arrays side by side.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub(crate) fn lane_by_lane<L: DragLaw>(
    cc: &ClassConstants,
    gas: &GasLanes,
    w: [f64; LANES],
) -> ResistanceLanes {
    let mut r = ResistanceLanes::default();
    for k in 0..LANES {
        let one = L::resistance(cc, &gas.lane(k), w[k]);
        (r.par[k], r.perp[k], r.dlog[k]) = (one.par, one.perp, one.dlog);
    }
    r
}

/// The registry of drag laws: each line names the model as `dragModel`
/// spells it, and its module (the file `src/physics/drag/<module>.rs`, whose
/// unit struct of the same name implements [`DragLaw`]). It declares the
/// modules, the [`DragModelName`] enum the dictionary parses into (serde
/// lists the names in its error for an unknown one), [`DragModelName::ALL`],
/// and the dispatch of [`resistance`] and [`resistance_lanes`].
macro_rules! drag_models {
    ($( $(#[$attr:meta])* $name:ident in $module:ident, )*) => {
        $( pub mod $module; )*

        /// The drag model chosen by `dragModel` in the case dictionary.
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
        pub enum DragModelName {
            $( $(#[$attr])* $name, )*
        }

        impl DragModelName {
            /// Every registered model, in registration order.
            pub const ALL: &'static [DragModelName] = &[$( DragModelName::$name ),*];
        }

        /// Whole-body resistance of the chosen model at relative speed `w` (m/s).
        #[inline(always)]
        pub fn resistance(
            model: DragModelName,
            cc: &ClassConstants,
            gas: &GasState,
            w: f64,
        ) -> Resistance {
            match model {
                $( DragModelName::$name => <$module::$name as DragLaw>::resistance(cc, gas, w), )*
            }
        }

        /// [`resistance`] of `LANES` elements, bit for bit.
        #[inline(always)]
        pub fn resistance_lanes(
            model: DragModelName,
            cc: &ClassConstants,
            gas: &GasLanes,
            w: [f64; LANES],
        ) -> ResistanceLanes {
            match model {
                $( DragModelName::$name => {
                    <$module::$name as DragLaw>::resistance_lanes(cc, gas, w)
                } )*
            }
        }
    };
}

drag_models! {
    /// Gidaspow (1994): Ergun below gas fraction 0.8, Wen-Yu above.
    #[default]
    Gidaspow in gidaspow,
    /// Di Felice (1994) voidage function on the (0.63 + 4.8/sqrt Re)^2 drag.
    DiFelice in di_felice,
    /// Hoelzer & Sommerfeld (2008), orientation-dependent single-particle drag.
    HoelzerSommerfeld in hoelzer_sommerfeld,
    /// Stokes-flow resistances of a cylinder, Tirado & Garcia de la Torre (1979/80).
    Stokes in stokes,
    /// Schiller & Naumann (1933), isolated-sphere drag without a voidage function.
    SchillerNaumann in schiller_naumann,
}

pub mod terminal;

/// Whole-body resistance for translation (kg/s) at the given relative speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resistance {
    /// Along the axis.
    pub par: f64,
    /// Across the axis.
    pub perp: f64,
    /// `d ln beta / d ln |u_r|`, clamped to [0, 2].
    pub dlog: f64,
}

/// The gas state one element sees (the subset the correlations need).
#[derive(Clone, Copy, Debug)]
pub struct GasState {
    /// Gas volume fraction, 0 < alpha <= 1.
    pub alpha: f64,
    /// Gas density (kg/m3).
    pub rho: f64,
    /// Dynamic viscosity (Pa s).
    pub mu: f64,
    /// `rho / mu` (s/m2), so that every Reynolds number is a product
    /// (`Re = d |u_r| inv_nu`): one division per element instead of one per
    /// correlation term (divisions are the long-latency steps of the force
    /// stage, see benches/particle_step.rs).
    pub inv_nu: f64,
}

impl GasState {
    pub fn new(alpha: f64, rho: f64, mu: f64) -> Self {
        GasState {
            alpha,
            rho,
            mu,
            inv_nu: rho / mu,
        }
    }
}

/// Constants of one particle class used by every correlation (computed once
/// per class and call, never per element).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClassConstants {
    pub n_elements: usize,
    pub length: f64,
    pub diameter: f64,
    pub aspect: f64,
    pub volume: f64,
    pub element_volume: f64,
    pub mass: f64,
    pub inertia_transverse: f64,
    pub inertia_axial: f64,
    /// 1 / mass and 1 / inertias: the integrator multiplies by them.
    pub inv_mass: f64,
    pub inv_inertia_transverse: f64,
    pub inv_inertia_axial: f64,
    /// Volume-equivalent diameter d_v.
    pub d_v: f64,
    /// Sphericity Phi = pi d_v^2 / surface (1 for a sphere): the Ergun
    /// branch of Gidaspow works on Phi d_v ([`gidaspow`]).
    pub sphericity: f64,
    /// The diameter factors of Gidaspow's law for this class.
    pub gidaspow: gidaspow::Constants,
    /// Hoelzer-Sommerfeld coefficients, see [`hoelzer_sommerfeld::Coefficients`].
    pub hs: hoelzer_sommerfeld::Coefficients,
    /// Stokes resistances divided by mu, see [`stokes::Resistances`].
    pub stokes: stokes::Resistances,
    /// Sum over the chain of s_j^2 / N (m^2): the chain's second moment per element.
    pub chain_second_moment: f64,
    /// 1 / N.
    pub inv_n: f64,
    /// 1 / (Stokes K_perp / mu).
    pub inv_stokes_perp: f64,
    /// The element centres' offsets along the axis, `s0 + j ds`, from the
    /// class's own length ([`crate::physics::elements::offset_steps`]): the
    /// locate stage's per-particle division, done once per class.
    pub element_steps: (f64, f64),
}

impl ClassConstants {
    /// A sphere (length 0, one element): isotropic inertia, drag and
    /// rotational resistance, and no axis that anything it feels depends
    /// on. The force stage and the integrator both ask this, so that a
    /// class takes the sphere's arithmetic in both or in neither (a
    /// length-0 class of several elements, which the case dictionaries
    /// reject, would be a chain).
    #[inline(always)]
    pub fn is_sphere(&self) -> bool {
        self.length == 0.0 && self.n_elements == 1
    }

    /// The constants of block `b`'s particle `k` (of `consts`, the
    /// cloud's classes in order) and its element range in the block, for
    /// the block stages that walk a particle's elements.
    #[inline(always)]
    pub fn of_particle<'c>(
        consts: &'c [Self],
        b: &crate::block::Block,
        k: usize,
    ) -> crate::error::Result<(&'c Self, std::ops::Range<usize>)> {
        let cl = consts.get(b.class[k] as usize).ok_or_else(|| {
            crate::error::Error::Runtime(format!("particle {} of unknown class", b.id[k]))
        })?;
        Ok((cl, b.elements(k, cl.n_elements)?))
    }

    pub fn new(c: &ParticleClass) -> Self {
        let shape = if c.is_sphere() {
            Shape::sphere(c)
        } else {
            Shape::cylinder(c)
        };
        let n_f = c.n_elements.max(1) as f64;
        ClassConstants {
            n_elements: c.n_elements,
            length: shape.length,
            diameter: c.diameter,
            aspect: shape.aspect,
            volume: c.volume(),
            element_volume: c.volume() / n_f,
            mass: c.mass(),
            inertia_transverse: c.inertia_transverse(),
            inertia_axial: c.inertia_axial(),
            inv_mass: 1.0 / c.mass(),
            inv_inertia_transverse: 1.0 / c.inertia_transverse(),
            inv_inertia_axial: 1.0 / c.inertia_axial(),
            d_v: shape.d_v,
            sphericity: shape.sphericity,
            gidaspow: gidaspow::Constants::new(shape.d_v, shape.sphericity, c.volume()),
            hs: shape.hs,
            stokes: shape.stokes,
            chain_second_moment: shape.chain_second_moment,
            inv_n: 1.0 / n_f,
            inv_stokes_perp: 1.0 / shape.stokes.perp,
            element_steps: crate::physics::elements::offset_steps(
                c.length,
                1.0 / c.n_elements.max(1) as f64,
            ),
        }
    }
}

/// The shape-dependent part of [`ClassConstants`].
struct Shape {
    length: f64,
    aspect: f64,
    d_v: f64,
    sphericity: f64,
    hs: hoelzer_sommerfeld::Coefficients,
    stokes: stokes::Resistances,
    chain_second_moment: f64,
}

impl Shape {
    fn cylinder(c: &ParticleClass) -> Self {
        let n_f = c.n_elements.max(1) as f64;
        let l = c.length;
        let d_v = c.equivalent_diameter();
        Shape {
            length: l,
            aspect: l / c.diameter,
            d_v,
            sphericity: PI * d_v * d_v / (PI * c.diameter * l + 0.5 * PI * c.diameter * c.diameter),
            hs: hoelzer_sommerfeld::Coefficients::for_cylinder(l, c.diameter),
            stokes: stokes::Resistances::for_cylinder(l, c.diameter),
            // Midpoints of N equal segments: (1/N) sum s_j^2 = L^2 (1 - 1/N^2) / 12.
            chain_second_moment: l * l * (1.0 - 1.0 / (n_f * n_f)) / 12.0,
        }
    }

    /// A sphere class (`length == 0`, one element, see
    /// [`ParticleClass::is_sphere`]): d_v = d, Phi = 1, isotropic
    /// Hoelzer-Sommerfeld coefficients (all sphericities 1, so par = perp and
    /// the isotropic models are not split), Stokes resistances of the sphere
    /// (3 pi d, rotation pi d^3, [`stokes::Resistances::for_sphere`]) and no
    /// chain moment (one element at the centre).
    fn sphere(c: &ParticleClass) -> Self {
        Shape {
            length: 0.0,
            aspect: 0.0,
            d_v: c.diameter,
            sphericity: 1.0,
            hs: hoelzer_sommerfeld::Coefficients::sphere(),
            stokes: stokes::Resistances::for_sphere(c.diameter),
            chain_second_moment: 0.0,
        }
    }
}

/// Lanes of the side-by-side evaluation ([`resistance_lanes`]).
pub use crate::physics::fixed_pow::LANES;

/// The gas of `LANES` elements side by side (structure of arrays).
#[derive(Clone, Copy, Debug, Default)]
pub struct GasLanes {
    pub alpha: [f64; LANES],
    pub rho: [f64; LANES],
    pub mu: [f64; LANES],
    pub inv_nu: [f64; LANES],
}

impl GasLanes {
    /// Lanes `k` and `k + 1` from two samples, each quantity stored as one
    /// pair (see the force stage: pairs read from single stores forward).
    #[inline(always)]
    pub fn set_pair(&mut self, k: usize, a: &super::GasSample, b: &super::GasSample) {
        use wide::f64x2;
        let rho = f64x2::new([a.rho, b.rho]);
        let mu = f64x2::new([a.mu, b.mu]);
        self.alpha[k..k + 2].copy_from_slice(&[a.alpha, b.alpha]);
        self.rho[k..k + 2].copy_from_slice(&rho.to_array());
        self.mu[k..k + 2].copy_from_slice(&mu.to_array());
        // rho / mu as in GasState::new (IEEE division, lane by lane).
        self.inv_nu[k..k + 2].copy_from_slice(&(rho / mu).to_array());
    }
    #[inline(always)]
    pub fn lane(&self, k: usize) -> GasState {
        GasState {
            alpha: self.alpha[k],
            rho: self.rho[k],
            mu: self.mu[k],
            inv_nu: self.inv_nu[k],
        }
    }
}

/// [`Resistance`] of `LANES` elements side by side.
#[derive(Clone, Copy, Debug, Default)]
pub struct ResistanceLanes {
    pub par: [f64; LANES],
    pub perp: [f64; LANES],
    pub dlog: [f64; LANES],
}

/// Split an isotropic resistance `beta` into along/across-axis parts with the
/// Hoelzer-Sommerfeld anisotropy of the same cylinder at the single-particle
/// Reynolds number rho d_v w / mu, keeping (par + 2 perp)/3 = beta.
#[inline(always)]
pub(crate) fn split_isotropic(
    cc: &ClassConstants,
    gas: &GasState,
    w: f64,
    beta: f64,
    dlog: f64,
) -> Resistance {
    let re = cc.d_v * w * gas.inv_nu;
    let (s_par, s_perp) = hoelzer_sommerfeld::split(&cc.hs, re);
    Resistance {
        par: beta * s_par,
        perp: beta * s_perp,
        dlog,
    }
}

/// Cross-sectional area of the volume-equivalent sphere, pi d_v^2 / 4.
#[inline(always)]
pub(crate) fn sphere_area(d_v: f64) -> f64 {
    0.25 * PI * d_v * d_v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::GasSample;
    use crate::state::Vec3;

    fn class(length: f64, diameter: f64) -> ParticleClass {
        ParticleClass {
            name: "c".into(),
            length,
            diameter,
            density: 2500.0,
            n_elements: if length == 0.0 { 1 } else { 3 },
        }
    }

    /// A sphere class: d_v = d, Phi = 1, the Stokes resistances of the sphere
    /// (3 pi d, pi d^3) and isotropic drag from every model (exact up to
    /// rounding).
    #[test]
    fn sphere_constants_and_isotropic_drag() {
        let d = 1e-3;
        let cc = ClassConstants::new(&class(0.0, d));
        assert!((cc.d_v / d - 1.0).abs() < 1e-15);
        assert_eq!(cc.sphericity, 1.0);
        assert!((cc.stokes.perp / (3.0 * PI * d) - 1.0).abs() < 1e-15);
        assert!((cc.stokes.rot_transverse / (PI * d.powi(3)) - 1.0).abs() < 1e-15);
        assert_eq!(cc.chain_second_moment, 0.0);
        let gas = GasState::new(0.6, 1.2, 1.8e-5);
        for &model in DragModelName::ALL {
            let r = resistance(model, &cc, &gas, 0.8);
            assert!((r.par / r.perp - 1.0).abs() < 1e-14, "{model:?}: {r:?}");
        }
    }

    /// The lane version of every model gives each lane the bits of the
    /// scalar one (the force stage uses the lanes, the tests and the
    /// settling iterations the scalar), for a sphere and two rods, with the
    /// lanes filled as the force stage fills them (`set_pair`). Half the
    /// rounds draw gas and speeds anywhere (dense and dilute gas, low and
    /// high Reynolds numbers: every branch of Gidaspow, lane by lane), half
    /// keep all four lanes in Gidaspow's dilute branch below alpha Re =
    /// 1000, where its lanes run in SSE2 pairs; the test counts that those
    /// rounds did.
    #[test]
    fn lanes_match_the_scalar_models_bit_for_bit() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for (l, d) in [(0.0, 1e-3), (6e-3, 2e-3), (30e-3, 3e-3)] {
            let cc = ClassConstants::new(&class(l, d));
            for &model in DragModelName::ALL {
                let mut dilute_rounds = 0;
                for round in 0..1000 {
                    let dilute = round % 2 == 0;
                    let mut gas = GasLanes::default();
                    let mut samples = [GasSample::at_rest(1.2, 1.8e-5, Vec3::zeros()); LANES];
                    let mut w = [0.0; LANES];
                    for (k, g) in samples.iter_mut().enumerate() {
                        // alpha in 0.4..1 or 0.8..1, a quarter exactly 1.
                        let lo = if dilute { 0.8 } else { 0.4 };
                        g.alpha = if uniform() < 0.25 {
                            1.0
                        } else {
                            lo + (1.0 - lo) * uniform()
                        };
                        g.mu = 1.8e-5 * (0.5 + uniform());
                        // Speeds up to 50 m/s, or below alpha Re = 1000.
                        let w_max = if dilute {
                            999.0 * g.mu / (g.rho * cc.d_v)
                        } else {
                            50.0
                        };
                        w[k] = w_max * uniform() * uniform();
                    }
                    for k in (0..LANES).step_by(2) {
                        gas.set_pair(k, &samples[k], &samples[k + 1]);
                    }
                    dilute_rounds += usize::from((0..LANES).all(|k| {
                        let re_g = gas.alpha[k] * cc.d_v * w[k] * gas.inv_nu[k];
                        gas.alpha[k] >= 0.8 && re_g < 1000.0
                    }));
                    let lanes = resistance_lanes(model, &cc, &gas, w);
                    for k in 0..LANES {
                        let g = &samples[k];
                        let state = GasState::new(g.alpha, g.rho, g.mu);
                        let one = resistance(model, &cc, &state, w[k]);
                        let bits = |r: [f64; 3]| r.map(f64::to_bits);
                        assert_eq!(
                            bits([lanes.par[k], lanes.perp[k], lanes.dlog[k]]),
                            bits([one.par, one.perp, one.dlog]),
                            "{model:?}, L = {l}, lane {k}: {:?} vs {one:?}",
                            (lanes.par[k], lanes.perp[k], lanes.dlog[k])
                        );
                    }
                }
                assert!(dilute_rounds >= 500, "{model:?}, L = {l}: {dilute_rounds}");
            }
        }
    }

    /// The orientation split in pairs is the scalar split, bit for bit, over
    /// Reynolds numbers from 1e-6 to 1e5.
    #[test]
    fn split_pair_is_split() {
        let cc = ClassConstants::new(&class(6e-3, 2e-3));
        for i in 0..2000 {
            let re = [1e-6 * 1.02f64.powi(i), 1e5 / 1.013f64.powi(i)];
            let (p, t) = hoelzer_sommerfeld::split_pair(&cc.hs, wide::f64x2::new(re));
            for (k, &r) in re.iter().enumerate() {
                let (sp, st) = hoelzer_sommerfeld::split(&cc.hs, r);
                assert_eq!(
                    (p.to_array()[k].to_bits(), t.to_array()[k].to_bits()),
                    (sp.to_bits(), st.to_bits()),
                    "Re = {r}"
                );
            }
        }
    }

    /// Sphericity of a cylinder: pi d_v^2 over pi d L + pi d^2 / 2 (0.7787 for
    /// L = 3d, 0.8736 for L = d; Wadell's definition).
    #[test]
    fn cylinder_sphericity() {
        let d = 1e-3;
        let phi3 = ClassConstants::new(&class(3.0 * d, d)).sphericity;
        let phi1 = ClassConstants::new(&class(d, d)).sphericity;
        let expect = |p: f64| (1.5 * p).powf(2.0 / 3.0) / (p + 0.5);
        assert!((phi3 - expect(3.0)).abs() < 1e-14 && (phi3 - 0.7787).abs() < 1e-4);
        assert!((phi1 - expect(1.0)).abs() < 1e-14 && (phi1 - 0.8736).abs() < 1e-4);
    }
}
