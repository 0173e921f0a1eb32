//! Forces on the cylinders (paper section 2): each cylinder is a chain of
//! equal-volume elements along its axis; every element gets the drag and
//! pressure force of the gas it sits in, and the element forces sum to the
//! force and the torque about the centroid of the rigid body.
//!
//! # Element drag and its calibration
//!
//! Element j (centre `x + s_j a`, `a` the axis) moving at
//! `v_j = v + omega x (s_j a)` in gas velocity `u_j` gets
//!
//! `F_j = K_par/N (w_j . a) a + K_perp/N (w_j - (w_j . a) a)`, `w_j = u_j - v_j`,
//!
//! where `K_par`, `K_perp` are the WHOLE-cylinder resistances of the chosen
//! correlation (see [`drag`]) evaluated at the element's own `|w_j|` and gas
//! state. This is the calibration: dividing the whole-body coefficient by N
//! (an N-independent shape factor, no fitted constant) makes the chain
//! reproduce the whole-cylinder correlation exactly in uniform flow for every
//! N and every orientation, with drag `~ K_par cos^2 + K_perp sin^2` and lift
//! `~ (K_perp - K_par) sin cos` emerging from the sum. Treating each element
//! as an isolated small body instead (each an equal-volume sphere with its
//! own drag) overestimates the Stokes resistances by 50-160 % for p = 2..10
//! at N = 4, more for larger N (measured in `tests/physics_stokes.rs`),
//! because it ignores that the elements shield each other.
//!
//! A chain of point resistances under-represents the resistance to rotation
//! about a transverse axis (its second moment is `K_perp L^2 (1 - 1/N^2)/12`
//! while the Tirado-Garcia de la Torre rotational resistance is about 2-4
//! times that for p = 10..2 at N = 4). With
//! `rotationalResistance on` (default) the missing part
//! `f (zeta_rot - K_perp,Stokes L^2 (1 - 1/N^2)/12)` is added as a torque on
//! the transverse angular velocity relative to the rotation of the gas along
//! the chain (`a x du/ds`, least-squares slope of the sampled gas velocity),
//! and `f zeta_axial` resists spin about the axis (gas spin is not sampled,
//! taken as zero). `f` = (model's `K_perp`) / (Stokes `K_perp`), element
//! average, scales the Stokes values to the current Reynolds number and
//! voidage (f = mu exactly for the Stokes model, which then reproduces all
//! four Tirado-Garcia de la Torre resistances). With it off, the chain alone
//! (a needle, Jeffery's B = 1, for isotropic elements) remains.
//!
//! # Pressure gradient and buoyancy
//!
//! `grad_p` is the physical gas pressure gradient including hydrostatics, so
//! the pressure force `-V_el grad_p` already contains the buoyancy
//! (`-V rho_g g` at rest). With `pressureGradient on` (default) buoyancy must
//! be off; `buoyancy on` (Archimedes `-rho_g V_el g`) is the substitute when the
//! gradient is not used. Both on is rejected by [`ForceSettings::validate`]
//! (double counting). Gravity `m g` acts on the centroid.
//!
//! `cloud.elem_force` is the drag plus the pressure (or buoyancy) force of the
//! gas on the element; gravity and the rotational-resistance torques are not
//! in it. The drag part alone is kept with its coefficients in
//! [`ForceWorkspace::elem_beta`] (`drag`, and `beta` along and across the
//! axis): what the coupling needs for `Ksl` and `Us`; EXCHANGE.md's gas
//! momentum source `Ksl (Us - U)` is drag only, since the gas equation (paper
//! Eq. 2) carries `-phi_g grad p` itself.

pub mod drag;
pub mod elements;
pub mod fixed_pow;
pub(crate) mod forces;
pub mod pitching_torque;
pub mod reference;
pub mod solids_stress;

pub use drag::DragModelName;
pub use elements::DEFAULT_ELEMENTS;
pub use forces::{ForceCtx, GasAt, compute_forces, compute_forces_at};

/// Check that all per-particle arrays of `cloud` have the same length.
pub fn check_cloud(cloud: &Cloud) -> Result<()> {
    cloud.check_lengths()
}

/// Velocity of every element (`v + omega x (s_j a)`, world frame) into `out`
/// (indexed like `cloud.elem_force`): with [`ElementBeta::eff`] this gives
/// the coupling's `Ksl = sum beta / V_cell` and `Us = sum beta v_el / sum beta`.
pub fn element_velocities(cloud: &Cloud, out: &mut [Vec3]) -> Result<()> {
    check_cloud(cloud)?;
    if out.len() != cloud.n_elements_total() {
        return Err(Error::Runtime(format!(
            "element_velocities: buffer of {} for {} elements",
            out.len(),
            cloud.n_elements_total()
        )));
    }
    for i in 0..cloud.len() {
        let c = cloud
            .classes
            .get(cloud.class[i] as usize)
            .ok_or_else(|| Error::Runtime(format!("particle {}: unknown class", cloud.id[i])))?;
        let a = cloud.axis(i);
        let om = cloud.omega_world(i);
        let start = cloud.elem_start[i] as usize;
        let slot = out
            .get_mut(start..start + c.n_elements)
            .ok_or_else(|| Error::Runtime(format!("particle {}: element range", cloud.id[i])))?;
        for (o, s) in slot.iter_mut().zip(c.element_offsets()) {
            *o = cloud.vel[i] + om.cross(&(s * a));
        }
    }
    Ok(())
}

use crate::error::{Error, Result};
use crate::state::{Cloud, ParticleClass, Vec3};
use drag::ClassConstants;
use serde::{Deserialize, Deserializer, Serialize};
use std::path::Path;

/// The gas at one element (world frame, SI), filled by the pipeline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GasSample {
    /// Gas velocity (m/s), including any turbulent fluctuation.
    pub u: Vec3,
    /// Gas volume fraction, 0 < alpha <= 1.
    pub alpha: f64,
    /// Gas density (kg/m3).
    pub rho: f64,
    /// Dynamic viscosity (Pa s).
    pub mu: f64,
    /// Physical pressure gradient (Pa/m), hydrostatic part included.
    pub grad_p: Vec3,
    /// Turbulent kinetic energy (m2/s2), for the turbulence module.
    pub k: f64,
    /// Its dissipation rate (m2/s3).
    pub epsilon: f64,
}

impl GasSample {
    /// Quiescent gas in hydrostatic equilibrium (`grad_p = rho g`).
    pub fn at_rest(rho: f64, mu: f64, gravity: Vec3) -> Self {
        GasSample {
            u: Vec3::zeros(),
            alpha: 1.0,
            rho,
            mu,
            grad_p: rho * gravity,
            k: 0.0,
            epsilon: 0.0,
        }
    }
}

/// How the element drag is split between the axial and transverse directions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ElementDrag {
    /// Along/across-axis resistances of the correlation (default).
    #[default]
    Anisotropic,
    /// Both equal to the orientation average (K_par + 2 K_perp)/3 (a needle
    /// chain; for spheres and for the Jeffery B = 1 check). The rotational
    /// deficit torque is still computed from K_perp, so with this option the
    /// transverse rotational resistance is not the calibrated one.
    Isotropic,
}

/// Force-stage settings, read from the case dictionary (camelCase keys).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "camelCase", default)]
pub struct ForceSettings {
    /// `dragModel Gidaspow | DiFelice | HoelzerSommerfeld | Stokes;`
    pub drag_model: DragModelName,
    /// `elementDrag Anisotropic | Isotropic;`
    pub element_drag: ElementDrag,
    /// `pressureGradient on;` the force -V grad p (includes buoyancy).
    #[serde(deserialize_with = "foam_bool")]
    pub pressure_gradient: bool,
    /// `buoyancy off;` Archimedes -rho_g V g, only without pressureGradient.
    #[serde(deserialize_with = "foam_bool")]
    pub buoyancy: bool,
    /// `rotationalResistance on;` the calibrated rotational torques.
    #[serde(deserialize_with = "foam_bool")]
    pub rotational_resistance: bool,
    /// `pitchingTorque none | Zastawny;` the shape-induced torque that turns
    /// cylinders broadside to the relative flow ([`pitching_torque`]).
    pub pitching_torque: pitching_torque::PitchingTorqueModel,
}

impl Default for ForceSettings {
    fn default() -> Self {
        ForceSettings {
            drag_model: DragModelName::Gidaspow,
            element_drag: ElementDrag::Anisotropic,
            pressure_gradient: true,
            buoyancy: false,
            rotational_resistance: true,
            pitching_torque: pitching_torque::PitchingTorqueModel::None,
        }
    }
}

/// OpenFOAM switches: a bool or one of on/off, yes/no, true/false, y/n.
fn foam_bool<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<bool, D::Error> {
    struct V;
    impl serde::de::Visitor<'_> for V {
        type Value = bool;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a switch: on/off, yes/no, true/false")
        }
        fn visit_bool<E: serde::de::Error>(self, v: bool) -> std::result::Result<bool, E> {
            Ok(v)
        }
        fn visit_str<E: serde::de::Error>(self, v: &str) -> std::result::Result<bool, E> {
            match v {
                "on" | "yes" | "true" | "y" | "On" | "Yes" | "True" => Ok(true),
                "off" | "no" | "false" | "n" | "Off" | "No" | "False" => Ok(false),
                _ => Err(E::invalid_value(serde::de::Unexpected::Str(v), &self)),
            }
        }
    }
    d.deserialize_any(V)
}

impl ForceSettings {
    /// Check the settings against the particle classes; `file` names the
    /// dictionary in the error.
    pub fn validate(&self, classes: &[ParticleClass], file: &Path) -> Result<()> {
        if self.pressure_gradient && self.buoyancy {
            return Err(Error::input(
                file,
                "buoyancy",
                "buoyancy is already part of the pressure-gradient force -V grad p; \
                 expected `buoyancy off;` with `pressureGradient on;`",
            ));
        }
        for c in classes {
            if c.is_sphere() {
                if !(c.diameter > 0.0 && c.density > 0.0 && c.n_elements == 1) {
                    return Err(Error::input(
                        file,
                        format!("particle class {}", c.name),
                        "a sphere needs diameter, density > 0 and exactly one element",
                    ));
                }
                // Stokes' law 3 pi mu d U for the Stokes model (stokes::Resistances::for_sphere).
                continue;
            }
            if !(c.length > 0.0 && c.diameter > 0.0 && c.density > 0.0 && c.n_elements >= 1) {
                return Err(Error::input(
                    file,
                    format!("particle class {}", c.name),
                    "expected length, diameter, density > 0 and at least one element",
                ));
            }
            let p = c.length / c.diameter;
            let (lo, hi) = drag::stokes::ASPECT_RANGE;
            if self.drag_model == DragModelName::Stokes && !(lo..=hi).contains(&p) {
                return Err(Error::input(
                    file,
                    "dragModel",
                    format!(
                        "Stokes (Tirado-Garcia de la Torre) needs aspect ratio {lo}..{hi}, \
                         class {} has L/d = {p}",
                        c.name
                    ),
                ));
            }
        }
        Ok(())
    }
}

pub use crate::block::{ElementBeta, Linearisation};

/// Buffers of the force stage, allocated once and reused every step.
#[derive(Clone, Debug, Default)]
pub struct ForceWorkspace {
    /// Per element (same indexing as `cloud.elem_force`).
    pub elem_beta: Vec<ElementBeta>,
    /// Per particle.
    pub lin: Vec<Linearisation>,
    /// Per particle: the displacement of the coming drift (see
    /// [`crate::block::Block::drift`]).
    pub drift: Vec<Vec3>,
    /// Per particle and per element: the locate stage's remembered balls
    /// ([`crate::block::Anchor`]; kept between steps, not part of the state:
    /// a new slot starts empty and costs a full locate; a slot that passes
    /// to another particle keeps its ball, which is the cell's, not the
    /// particle's).
    pub anchor: Vec<crate::block::Anchor>,
    pub elem_anchor: Vec<crate::block::Anchor>,
    /// Per particle class.
    pub class_constants: Vec<ClassConstants>,
    /// Leave `cloud.elem_force` and `elem_beta` as they are (the sums,
    /// torques and linearisation are computed all the same): only the
    /// deposit into the gas reads them, once per coupling step, so the
    /// sub-steps between deposits and frozen-gas runs need not store 48
    /// bytes per element (see [`crate::pipeline::StepOptions::keep_element_forces`]).
    pub skip_elements: bool,
    /// The classes `class_constants` were computed from: [`Self::prepare`]
    /// runs once a step, and rebuilds them only when these change.
    constants_of: Vec<crate::state::ParticleClass>,
}

impl ForceWorkspace {
    pub fn new() -> Self {
        Self::default()
    }

    /// The arrays a pass over blocks of `cloud` works on, and the class
    /// constants (after [`Self::prepare`]).
    pub fn split<'a>(
        &'a mut self,
        cloud: &'a mut Cloud,
    ) -> (crate::block::BlockParts<'a>, &'a [ClassConstants]) {
        (
            crate::block::BlockParts {
                cloud,
                lin: &mut self.lin,
                elem_beta: &mut self.elem_beta,
                drift: &mut self.drift,
                anchor: &mut self.anchor,
                elem_anchor: &mut self.elem_anchor,
            },
            &self.class_constants,
        )
    }

    /// Size the buffers for `cloud` (no allocation when the sizes are unchanged).
    pub fn prepare(&mut self, cloud: &Cloud) {
        self.elem_beta
            .resize(cloud.n_elements_total(), ElementBeta::default());
        self.lin.resize(cloud.len(), Linearisation::default());
        self.drift.resize(cloud.len(), Vec3::zeros());
        self.anchor
            .resize(cloud.len(), crate::block::Anchor::default());
        self.elem_anchor
            .resize(cloud.n_elements_total(), crate::block::Anchor::default());
        if self.constants_of != cloud.classes {
            self.class_constants.clear();
            self.class_constants
                .extend(cloud.classes.iter().map(ClassConstants::new));
            self.constants_of.clone_from(&cloud.classes);
        }
    }
}
