//! Case settings, in OpenFOAM dictionary syntax under `CASE/constant/`, read
//! through the project's serde deserializer ([`crate::foam`]) so that
//! `foamDictionary -set` drives parameter sweeps of both sides.
//!
//! `constant/cylinderCloudProperties` holds the particle side; the coupling
//! side is `constant/couplingProperties` (shared with cylflowFoam, see
//! `openfoam/EXCHANGE.md`). Every entry is documented in README.md.

use crate::error::{Error, Result};
use crate::state::{ParticleClass, Vec3};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// `constant/cylinderCloudProperties`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "camelCase")]
pub struct CloudProperties {
    /// Root of every random stream (collisions, turbulence, injection).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Gravity (m/s2).
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// Particle sub-steps per fluid (coupling) step: a count or `auto`
    /// ([`crate::substeps`]).
    #[serde(default)]
    pub sub_steps: crate::substeps::SubSteps,
    /// Gas velocity at the elements: `cell` (the paper) or `linear`.
    #[serde(default)]
    pub gas_interpolation: crate::gas::Interpolation,
    /// Gas density and viscosity for frozen-gas runs (coupled runs take rho
    /// from couplingProperties and nu from the solver).
    #[serde(default)]
    pub gas: Option<GasDict>,
    /// Cylinder classes by name.
    pub classes: BTreeMap<String, ClassDict>,
    /// Initial placement.
    pub injection: InjectionDict,
    #[serde(default)]
    pub forces: crate::physics::ForceSettings,
    #[serde(default)]
    pub collisions: crate::contacts::CollisionSettings,
    #[serde(default)]
    pub walls: crate::contacts::walls::WallSettings,
    /// Particle normal stress for dense beds ([`crate::physics::solids_stress`]).
    #[serde(default)]
    pub solids_stress: crate::physics::solids_stress::SolidsStressDict,
    #[serde(default)]
    pub turbulence: TurbulenceDict,
    #[serde(default)]
    pub coupling: CouplingDict,
    /// Particles leaving through an open boundary: `recycle` (back into the
    /// injection box, as a riser's return leg does) or `error` (closed beds).
    #[serde(default)]
    pub outflow: OutflowName,
    /// Where `outflow recycle;` puts the particles back, and how fast: by
    /// default the injection box, at rest. A riser that must forget its
    /// initial placement fills the whole column at t = 0 and feeds the
    /// leaving particles back through a thin layer above the inlet.
    #[serde(default)]
    pub recycle: Option<RecycleDict>,
    /// Patches that are not walls for the gas but are for the particles
    /// (`wallPatches (inlet);`: a distributor plate under a bed).
    #[serde(default)]
    pub wall_patches: Vec<String>,
    /// Particle-only walls that the gas passes through, by name: a porous
    /// distributor plate above the inlet, a screen (`plates { distributor {
    /// point (0 0 0.008); normal (0 0 1); } }`, the normal pointing to the
    /// particles' side).
    #[serde(default)]
    pub plates: BTreeMap<String, PlateDict>,
    /// Frozen-gas runs only: time control (coupled runs follow controlDict).
    #[serde(default)]
    pub run: Option<RunDict>,
}

/// One particle-only plane: a point on it and its normal towards the
/// particles (any length; normalised).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlateDict {
    pub point: [f64; 3],
    pub normal: [f64; 3],
}

impl PlateDict {
    /// The point and the unit normal (towards the particles).
    pub fn plane(&self) -> (Vec3, Vec3) {
        let n = Vec3::from(self.normal);
        (Vec3::from(self.point), n / n.norm())
    }
}

/// `recycle { min (..); max (..); velocity (..); }`: the box that
/// `outflow recycle;` puts leaving particles back into, and their velocity
/// there (default at rest). Orientation and spin are kept, the angular
/// velocity is zeroed, as the injection box does.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecycleDict {
    pub min: [f64; 3],
    pub max: [f64; 3],
    #[serde(default)]
    pub velocity: Option<[f64; 3]>,
}

/// `outflow recycle | error;`: what happens to a particle whose centroid
/// leaves the mesh through an open boundary. `recycle` needs a `random`
/// injection box to put the particle back into; with a table injection a
/// leaving particle is an error whatever this says.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum OutflowName {
    /// Back into the injection box at rest (a riser's return leg).
    #[default]
    Recycle,
    /// Stop with an error naming the particle (closed beds).
    Error,
}

/// `turbulence { model Langevin; }`: the turbulent dispersion model.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "camelCase")]
pub struct TurbulenceDict {
    /// `none`, `EddyInteraction` or `Langevin` ([`crate::turbulence`]).
    #[serde(default)]
    pub model: crate::turbulence::DispersionModel,
}

impl Default for TurbulenceDict {
    fn default() -> Self {
        TurbulenceDict {
            model: crate::turbulence::DispersionModel::None,
        }
    }
}

/// `coupling { volumeFraction counting; cEps3 1.87; }`: the particle-to-gas side.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "camelCase")]
pub struct CouplingDict {
    /// `counting` (the paper: element volumes counted in their cell) or
    /// `spread` (also over the face neighbours, for cells near particle size).
    #[serde(default)]
    pub volume_fraction: VolumeFraction,
    #[serde(default = "default_strength")]
    pub spreading_strength: f64,
    #[serde(default = "default_passes")]
    pub spreading_passes: u32,
    /// C_eps3 of the epsilon source S_eps = C_eps3 eps/k S_k.
    #[serde(default = "default_ceps3")]
    pub c_eps3: f64,
}

impl Default for CouplingDict {
    fn default() -> Self {
        CouplingDict {
            volume_fraction: VolumeFraction::default(),
            spreading_strength: default_strength(),
            spreading_passes: default_passes(),
            c_eps3: default_ceps3(),
        }
    }
}

/// `coupling { volumeFraction counting | spread; }`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum VolumeFraction {
    /// The paper: each element's volume counted in its cell.
    #[default]
    Counting,
    /// Also spread over the face neighbours (cells near particle size).
    Spread,
}
fn default_strength() -> f64 {
    0.5
}
fn default_passes() -> u32 {
    1
}
fn default_ceps3() -> f64 {
    1.87
}

fn default_seed() -> u64 {
    1
}
fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}
/// One particle class: a cylinder (`length`, `diameter`, `nElements`) or,
/// with `shape sphere;`, a sphere of diameter `diameter` (one element, no
/// `length`; internally a class with `length == 0`,
/// [`ParticleClass::is_sphere`]).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "camelCase")]
pub struct ClassDict {
    /// `cylinder` (default) or `sphere`.
    #[serde(default)]
    pub shape: Shape,
    /// Cylinder length (m); not given for spheres.
    #[serde(default)]
    pub length: Option<f64>,
    pub diameter: f64,
    pub density: f64,
    /// Elements along the axis; default 4 for cylinders (see README:
    /// accuracy measurements), 1 (the only value allowed) for spheres.
    #[serde(default)]
    pub n_elements: Option<usize>,
    /// Number of cylinders of this class (or give totalMass).
    #[serde(default)]
    pub number: Option<usize>,
    /// Total mass of this class (kg), converted to a number of cylinders.
    #[serde(default)]
    pub total_mass: Option<f64>,
}

fn default_elements() -> usize {
    4
}

/// `shape cylinder | sphere;` of a particle class.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum Shape {
    #[default]
    Cylinder,
    Sphere,
}

impl ClassDict {
    /// The engine's class of this entry, named `name`.
    pub fn particle_class(&self, name: &str) -> ParticleClass {
        ParticleClass {
            name: name.to_string(),
            length: self.length(),
            diameter: self.diameter,
            density: self.density,
            n_elements: self.elements(),
        }
    }
    /// The number of particles of `total_mass` (kg), to the nearest.
    pub fn number_for_mass(&self, total_mass: f64) -> usize {
        (total_mass / self.particle_class("").mass()).round() as usize
    }
    pub fn is_sphere(&self) -> bool {
        self.shape == Shape::Sphere
    }
    /// The class's length: 0 for a sphere.
    pub fn length(&self) -> f64 {
        if self.is_sphere() {
            0.0
        } else {
            self.length.unwrap_or(f64::NAN)
        }
    }
    /// The element count: given, or 4 for cylinders and 1 for spheres.
    pub fn elements(&self) -> usize {
        self.n_elements.unwrap_or(if self.is_sphere() {
            1
        } else {
            default_elements()
        })
    }
}

/// Gas for frozen runs.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "camelCase")]
pub struct GasDict {
    #[serde(default = "default_rho")]
    pub rho: f64,
    #[serde(default = "default_nu")]
    pub nu: f64,
    /// `uniform`, `shear`, or `time` (read U, p, k, epsilon from a time directory).
    #[serde(default, rename = "type")]
    pub kind: GasKind,
    /// Gas velocity, `U (0 0 1);` as in OpenFOAM.
    #[serde(default, rename = "U")]
    pub u: Option<[f64; 3]>,
    #[serde(default)]
    pub grad_p: Option<[f64; 3]>,
    #[serde(default)]
    pub k: Option<f64>,
    #[serde(default)]
    pub epsilon: Option<f64>,
    #[serde(default)]
    pub shear_rate: Option<f64>,
    #[serde(default)]
    pub time: Option<String>,
}

fn default_rho() -> f64 {
    1.2
}
fn default_nu() -> f64 {
    1.5e-5
}
/// `gas { type uniform | shear | time; }` of a frozen-gas run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum GasKind {
    /// `U`, `gradP`, `k`, `epsilon` the same everywhere.
    #[default]
    Uniform,
    /// Simple shear `u = shearRate y e_x` (no mesh).
    Shear,
    /// U, p, k, epsilon of a time directory of the case.
    Time,
}

/// Initial placement of the cylinders.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "camelCase")]
pub struct InjectionDict {
    /// `random` (no overlaps, inside a box and inside the mesh) or `file`.
    #[serde(rename = "type")]
    pub kind: InjectionKind,
    /// Box corners for `random`.
    #[serde(default)]
    pub min: Option<[f64; 3]>,
    #[serde(default)]
    pub max: Option<[f64; 3]>,
    /// `random` (isotropic), `vertical` (axis along z) or `horizontal`.
    #[serde(default)]
    pub orientation: Orientation,
    #[serde(default)]
    pub velocity: Option<[f64; 3]>,
    /// For `file`: whitespace table `class x y z ax ay az [vx vy vz]`, relative to the case.
    #[serde(default)]
    pub file: Option<PathBuf>,
}

/// `injection { type random | file; }`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum InjectionKind {
    /// Random positions without overlaps inside a box and the mesh.
    Random,
    /// A table of positions and axes.
    File,
}

/// `injection { orientation random | vertical | horizontal; }`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum Orientation {
    /// Isotropic axes.
    #[default]
    Random,
    /// Axes along z.
    Vertical,
    /// Axes in the x-y plane, random azimuth.
    Horizontal,
}

/// Time control of frozen-gas runs.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "camelCase")]
pub struct RunDict {
    pub end_time: f64,
    pub delta_t: f64,
    pub write_interval: f64,
}

/// The most steps a frozen-gas run may take: about a day at 10 us per step
/// for a small cloud; more is a mistyped `deltaT`, not a plan.
const MAX_RUN_STEPS: f64 = 1e10;

impl CloudProperties {
    pub fn path(case: &Path) -> PathBuf {
        case.join("constant").join("cylinderCloudProperties")
    }

    /// Reads and validates `constant/cylinderCloudProperties`.
    pub fn read(case: &Path) -> Result<Self> {
        let path = Self::path(case);
        let props: CloudProperties = crate::foam::read_dict(&path)?;
        props.validate(&path)?;
        Ok(props)
    }

    fn validate(&self, path: &Path) -> Result<()> {
        let bad = |entry: String, msg: &str| Err(Error::input(path, entry, msg));
        if self.classes.is_empty() {
            return bad("classes".into(), "expected at least one particle class");
        }
        for (name, p) in &self.plates {
            if !p.point.iter().all(|x| x.is_finite()) {
                return bad(
                    format!("plates.{name}.point"),
                    "expected a finite point (m)",
                );
            }
            let n = Vec3::from(p.normal).norm();
            if !(n.is_finite() && n > 0.0) {
                return bad(
                    format!("plates.{name}.normal"),
                    "expected a non-zero finite normal pointing to the particles' side",
                );
            }
        }
        for (name, c) in &self.classes {
            match c.shape {
                Shape::Cylinder => {
                    if c.length.is_none() {
                        return bad(
                            format!("classes.{name}.length"),
                            "expected the cylinder length (m) (or `shape sphere;`)",
                        );
                    }
                }
                Shape::Sphere => {
                    if c.length.is_some() {
                        return bad(
                            format!("classes.{name}.length"),
                            "a sphere has no length; expected only `diameter` with `shape sphere;`",
                        );
                    }
                    if c.elements() != 1 {
                        return bad(
                            format!("classes.{name}.nElements"),
                            "a sphere is one element; expected `nElements 1;` or none",
                        );
                    }
                }
            }
            // (A sphere has no length to check.)
            let length = (!c.is_sphere()).then(|| ("length", c.length(), 1e-7, 10.0, "m"));
            // Positive, and within what a particle of a gas-solid flow can
            // be: far outside, the products of the force and mass terms
            // overflow or underflow (a 1e-300 m diameter, a 1e308 kg/m3
            // density) and the run fails steps later with inf or NaN.
            for (key, v, lo, hi, unit) in length.into_iter().chain([
                ("diameter", c.diameter, 1e-7, 10.0, "m"),
                // Up to 1e12: far beyond any material, so that a bed can be
                // held in place by a huge density (the packed-bed tests).
                ("density", c.density, 1e-3, 1e12, "kg/m3"),
            ]) {
                if !(v.is_finite() && v > 0.0) {
                    return bad(
                        format!("classes.{name}.{key}"),
                        &format!("expected a positive number, found {v}"),
                    );
                }
                if !(lo..=hi).contains(&v) {
                    return bad(
                        format!("classes.{name}.{key}"),
                        &format!("expected {lo:e} to {hi:e} {unit}, found {v:e}"),
                    );
                }
            }
            if c.elements() == 0 || c.elements() > 64 {
                return bad(
                    format!("classes.{name}.nElements"),
                    "expected a whole number from 1 to 64",
                );
            }
            if c.number.is_some() == c.total_mass.is_some() {
                return bad(
                    format!("classes.{name}"),
                    "expected exactly one of `number` and `totalMass`",
                );
            }
            if let Some(m) = c.total_mass
                && !(m.is_finite() && m > 0.0)
            {
                return bad(
                    format!("classes.{name}.totalMass"),
                    "expected a positive mass (kg)",
                );
            }
            if let Some(m) = c.total_mass
                && m.is_finite()
            {
                let one = c.particle_class(name).mass();
                if c.number_for_mass(m) == 0 {
                    return bad(
                        format!("classes.{name}.totalMass"),
                        &format!(
                            "{m:e} kg is less than half of one particle ({one:.3e} kg): \
                             the class would have no particle; expected at least {one:.3e} kg"
                        ),
                    );
                }
            }
        }
        match self.injection.kind {
            InjectionKind::Random => {
                let (Some(lo), Some(hi)) = (self.injection.min, self.injection.max) else {
                    return bad(
                        "injection".into(),
                        "type random needs `min (x y z);` and `max (x y z);`",
                    );
                };
                if (0..3).any(|i| lo[i] >= hi[i]) {
                    return bad(
                        "injection.max".into(),
                        "expected max > min in every direction",
                    );
                }
            }
            InjectionKind::File => {
                if self.injection.file.is_none() {
                    return bad("injection.file".into(), "type file needs `file \"name\";`");
                }
            }
        }
        self.solids_stress.model(path)?;
        if let Some(g) = &self.gas {
            for (key, v, unit) in [("rho", g.rho, "kg/m3"), ("nu", g.nu, "m2/s")] {
                if !(v.is_finite() && v > 0.0) {
                    return bad(
                        format!("gas.{key}"),
                        &format!("expected a positive {unit}, found {v}"),
                    );
                }
            }
            let vectors = [("U", g.u), ("gradP", g.grad_p)];
            for (key, v) in vectors {
                if let Some(v) = v
                    && !v.iter().all(|x| x.is_finite() && x.abs() < 1e6)
                {
                    return bad(
                        format!("gas.{key}"),
                        &format!("expected finite components below 1e6, found {v:?}"),
                    );
                }
            }
            for (key, v) in [
                ("k", g.k),
                ("epsilon", g.epsilon),
                ("shearRate", g.shear_rate),
            ] {
                if let Some(v) = v
                    && !(v.is_finite() && v >= 0.0)
                {
                    return bad(
                        format!("gas.{key}"),
                        &format!("expected a finite number >= 0, found {v}"),
                    );
                }
            }
        }
        if let Some(v) = self.injection.velocity
            && !v.iter().all(|x| x.is_finite() && x.abs() < 1e4)
        {
            return bad(
                "injection.velocity".into(),
                &format!("expected finite components below 1e4 m/s, found {v:?}"),
            );
        }
        if let Some(r) = &self.recycle {
            if self.outflow != OutflowName::Recycle {
                return bad(
                    "recycle".into(),
                    "a recycle box without `outflow recycle;`: expected `outflow recycle;` \
                     or no `recycle` entry",
                );
            }
            if !(r.min.iter().chain(&r.max).all(|x| x.is_finite())
                && (0..3).all(|i| r.min[i] < r.max[i]))
            {
                return bad(
                    "recycle.max".into(),
                    &format!(
                        "expected finite corners with max > min in every direction, found \
                         min {:?}, max {:?}",
                        r.min, r.max
                    ),
                );
            }
            if let Some(v) = r.velocity
                && !v.iter().all(|x| x.is_finite() && x.abs() < 1e4)
            {
                return bad(
                    "recycle.velocity".into(),
                    &format!("expected finite components below 1e4 m/s, found {v:?}"),
                );
            }
        }
        if let Some(r) = &self.run {
            for (key, v) in [
                ("endTime", r.end_time),
                ("deltaT", r.delta_t),
                ("writeInterval", r.write_interval),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return bad(
                        format!("run.{key}"),
                        &format!("expected a positive time in seconds, found {v}"),
                    );
                }
            }
            let steps = r.end_time / r.delta_t;
            if steps < 1.0 - 1e-9 {
                return bad(
                    "run.deltaT".into(),
                    &format!(
                        "deltaT {} s exceeds endTime {} s: the run would take no step; \
                         expected deltaT <= endTime",
                        crate::times::display_time(r.delta_t),
                        crate::times::display_time(r.end_time)
                    ),
                );
            }
            if steps > MAX_RUN_STEPS {
                return bad(
                    "run.deltaT".into(),
                    &format!(
                        "deltaT {} s takes {steps:.3e} steps to endTime {} s; expected at \
                         most {MAX_RUN_STEPS:e} steps (a larger deltaT)",
                        crate::times::display_time(r.delta_t),
                        crate::times::display_time(r.end_time)
                    ),
                );
            }
        }
        Ok(())
    }

    pub fn gravity(&self) -> Vec3 {
        Vec3::from(self.gravity)
    }

    /// The particle classes in name order with their counts.
    pub fn particle_classes(&self) -> Vec<(ParticleClass, usize)> {
        self.classes
            .iter()
            .map(|(name, c)| {
                let class = c.particle_class(name);
                let n = match (c.number, c.total_mass) {
                    (Some(n), _) => n,
                    (None, Some(m)) => c.number_for_mass(m),
                    (None, None) => 0,
                };
                (class, n)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(classes: &str) -> Result<CloudProperties> {
        let text = format!(
            "classes {{ {classes} }}\ninjection {{ type random; min (0 0 0); max (1 1 1); }}\n"
        );
        let path = Path::new("constant/cylinderCloudProperties");
        let p: CloudProperties = crate::foam::from_str(&text, path)?;
        p.validate(path)?;
        Ok(p)
    }

    fn input_error(classes: &str) -> (String, String) {
        match parse(classes) {
            Err(Error::Input { entry, message, .. }) => (entry, message),
            other => panic!("expected an input error, got {other:?}"),
        }
    }

    /// `shape sphere;` gives a one-element class with length 0, volume
    /// pi d^3 / 6 and the solid-sphere inertia 2 m R^2 / 5 (exact up to rounding).
    #[test]
    fn sphere_class() {
        let p = parse("bead { shape sphere; diameter 1e-3; density 2500; number 3; }").unwrap();
        let (c, n) = &p.particle_classes()[0];
        assert_eq!(*n, 3);
        assert!(c.is_sphere());
        assert_eq!(c.n_elements, 1);
        let v = std::f64::consts::PI * 1e-9 / 6.0;
        assert!((c.volume() / v - 1.0).abs() < 1e-14);
        assert!((c.equivalent_diameter() / 1e-3 - 1.0).abs() < 1e-14);
        let i = 0.4 * c.mass() * 0.25e-6;
        assert!((c.inertia_axial() / i - 1.0).abs() < 1e-14);
        assert!((c.inertia_transverse() / i - 1.0).abs() < 1e-14);
    }

    /// A cylinder class is unchanged: default 4 elements, volume pi d^2 L / 4.
    #[test]
    fn cylinder_class_defaults() {
        let p = parse("rod { length 3e-3; diameter 1e-3; density 2500; number 1; }").unwrap();
        let (c, _) = &p.particle_classes()[0];
        assert!(!c.is_sphere());
        assert_eq!(c.n_elements, 4);
    }

    #[test]
    fn bad_sphere_and_shape_input() {
        let (e, m) =
            input_error("bead { shape sphere; length 1e-3; diameter 1e-3; density 1; number 1; }");
        assert_eq!(e, "classes.bead.length");
        assert!(m.contains("no length"), "{m}");
        let (e, m) =
            input_error("bead { shape sphere; nElements 2; diameter 1e-3; density 1; number 1; }");
        assert_eq!(e, "classes.bead.nElements");
        assert!(m.contains("one element"), "{m}");
        let (e, m) = input_error("bead { shape cube; diameter 1e-3; density 1; number 1; }");
        assert_eq!(e, "classes.bead.shape");
        assert!(
            m.contains("expected one of: cylinder, sphere") && m.contains("'cube'"),
            "{m}"
        );
        let (e, m) = input_error("rod { diameter 1e-3; density 1; number 1; }");
        assert_eq!(e, "classes.rod.length");
        assert!(m.contains("cylinder length"), "{m}");
        let (e, _) = input_error("bead { shape sphere; diameter -1; density 1; number 1; }");
        assert_eq!(e, "classes.bead.diameter");
    }
}
