//! The engine's numerical stability stress suite (`cylflow stress`): the
//! particle step driven far beyond the scenes it is tuned on, each scene
//! checked against a stated bound.
//!
//! - **Relaxation** (dt / tau_p 1e-3 to 1e3, L/d 1 to 20, rho_p / rho_g 1 to
//!   1e4): one particle, released at rest in a gas rising at the particle's
//!   own terminal slip w_t, must come to rest. w_t is the root of the force
//!   balance `K(w) w = (m - rho_g V) g` of the drag law (solved here by
//!   bisection, independently of the integrator). The translation is
//!   exponential in the linearised drag, so its fixed point is that balance
//!   at any step: the residual speed must be below 1e-9 w_t (1e-12 m/s when
//!   the particle is neutrally buoyant, w_t = 0).
//! - **Free tumbling** (1e6 steps at high spin): a torque-free cylinder
//!   spinning at 2000 rad/s about its axis and tumbling at 1000 rad/s, 0.02
//!   rad per step. The free symmetric top is solved exactly, so kinetic
//!   energy and world angular momentum may drift only by rounding. The
//!   roundings of a step lean the same way from step to step, so the drift
//!   grows in proportion to the steps (measured: about 1e-16 per step, 1e-12
//!   after 1e4 steps and 1e-10 after 1e6), not as a random walk; the bound is
//!   1e-15 per step, ten times that, far below any error of the method (a
//!   first-order splitting error would be of order (omega dt)^2 = 4e-4).
//! - **Collisions** (e 0 to 1, mu 0 to 1, L/d 1 to 20, a dense pack at
//!   solids fraction 0.3, spins of 1000 rad/s): a closed box of wall faces,
//!   no gravity, a near-vacuum gas. Impacts between particles and with the
//!   walls must never raise the kinetic energy (translation and rotation):
//!   no step may raise it by more than 1e-12 relative (rounding); with e = 1
//!   and mu = 0 the energy must stay within 1e-9 of its start (no impact
//!   loses any; the near-vacuum drag takes less). Every centroid must stay
//!   inside the box, and nothing may become NaN.
//!
//! The short variant (`--short`, the CI test) runs every scene with fewer
//! steps and particles; the full one gives the README's table.

use crate::contacts::walls::WallSettings;
use crate::contacts::{CollisionModel, CollisionSettings, CollisionStage};
use crate::dynamics::advance;
use crate::error::{Error, Result};
use crate::gas::{CellFields, GasProperties, GasSource};
use crate::mesh::Mesh;
use crate::physics::ForceWorkspace;
use crate::physics::drag::terminal::{Settling, terminal_slip};
use crate::physics::drag::{DragModelName, GasState};
use crate::pipeline::{Engine, EngineSetup};
use crate::state::{Cloud, ParticleClass, Quat, Vec3};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::path::Path;

/// One scene of the suite and what it measured.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub scene: &'static str,
    /// The settings that make it hard, as a reader would write them.
    pub setting: String,
    pub steps: u64,
    pub particles: usize,
    /// What was measured, its bound, and whether it held.
    pub measure: &'static str,
    pub value: f64,
    pub bound: f64,
    pub pass: bool,
}

impl Row {
    /// A measurement against its bound: it passes when finite and within.
    fn check(
        scene: &'static str,
        setting: String,
        steps: u64,
        particles: usize,
        measure: &'static str,
        value: f64,
        bound: f64,
    ) -> Row {
        Row {
            scene,
            setting,
            steps,
            particles,
            measure,
            value,
            bound,
            pass: value.is_finite() && value <= bound,
        }
    }
}

const G: f64 = 9.81;
const RHO_GAS: f64 = 1.2;
const NU_GAS: f64 = 1.5e-5;

/// Every scene of the suite, `short` for the CI-sized variant.
pub fn run_suite(short: bool) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    // Relaxation: dt / tau_p on a rod of L/d 4, then the shapes and the
    // density ratios at dt / tau_p = 1.
    let ratios: &[f64] = if short {
        &[1e-2, 1.0, 1e3]
    } else {
        &[1e-3, 1e-2, 1.0, 1e3]
    };
    for &r in ratios {
        rows.push(relaxation(4.0, 100.0, r)?);
    }
    for &aspect in &[0.0, 1.0, 20.0] {
        rows.push(relaxation(aspect, 100.0, 1.0)?);
    }
    for &density_ratio in &[1.0, 1e4] {
        rows.push(relaxation(4.0, density_ratio, 1.0)?);
    }
    // Free tumbling.
    let steps = if short { 10_000 } else { 1_000_000 };
    for &aspect in &[4.0, 20.0] {
        rows.extend(tumbling(aspect, steps)?);
    }
    // Collisions.
    let steps = if short { 40 } else { 400 };
    let grid: &[(f64, f64, f64)] = if short {
        &[(1.0, 0.0, 4.0), (0.0, 1.0, 4.0), (0.5, 0.5, 20.0)]
    } else {
        &[
            (1.0, 0.0, 1.0),
            (1.0, 0.0, 4.0),
            (1.0, 0.0, 20.0),
            (0.0, 0.0, 4.0),
            (0.0, 1.0, 4.0),
            (0.5, 0.5, 1.0),
            (0.5, 0.5, 20.0),
            (1.0, 1.0, 4.0),
        ]
    };
    for &(e, mu, aspect) in grid {
        rows.extend(collisions(e, mu, aspect, steps, short)?);
    }
    Ok(rows)
}

/// The volume of a 2 mm rod of L/d 4: the single particles' (so that the
/// shapes compare at equal mass).
const ROD_VOLUME: f64 = std::f64::consts::PI * 0.25 * 0.002 * 0.002 * 0.008;

/// A class of aspect ratio L/d (0: a sphere) of the given volume and
/// density ratio `density_ratio` to the gas.
fn class_of(aspect: f64, volume: f64, density_ratio: f64, n_elements: usize) -> ParticleClass {
    let (length, diameter) = if aspect == 0.0 {
        (0.0, (6.0 * volume / std::f64::consts::PI).cbrt())
    } else {
        let d = (4.0 * volume / (std::f64::consts::PI * aspect)).cbrt();
        (aspect * d, d)
    };
    ParticleClass {
        name: "p".into(),
        length,
        diameter,
        density: density_ratio * RHO_GAS,
        n_elements: if aspect == 0.0 { 1 } else { n_elements },
    }
}

fn describe(aspect: f64) -> String {
    if aspect == 0.0 {
        "sphere".into()
    } else {
        format!("L/d {aspect}")
    }
}

/// The one-cell frozen scene of a single particle at the origin, at rest,
/// axis along z, in a gas rising at `u` with the hydrostatic pressure
/// gradient (the buoyancy).
fn single(class: ParticleClass, u: f64) -> Result<Engine> {
    let mesh = Mesh::box_mesh([1, 1, 1], [-1.0, -1.0, -1.0], [1.0, 1.0, 1.0])?;
    let mut cloud = Cloud {
        classes: vec![class],
        ..Default::default()
    };
    cloud.push(
        0,
        0,
        Vec3::zeros(),
        Vec3::zeros(),
        Quat::identity(),
        Vec3::zeros(),
    );
    let g = Vec3::new(0.0, 0.0, -G);
    let fields = CellFields::uniform(1, Vec3::new(0.0, 0.0, u), RHO_GAS * g, 0.0, 0.0, NU_GAS);
    let setup = EngineSetup::frozen(
        cloud,
        mesh,
        GasSource::Cells(fields),
        GasProperties {
            rho: RHO_GAS,
            nu: NU_GAS,
        },
        g,
    )?;
    Engine::new(setup)
}

fn relaxation(aspect: f64, density_ratio: f64, dt_over_tau: f64) -> Result<Row> {
    let class = class_of(aspect, ROD_VOLUME, density_ratio, 4);
    // Along its axis: the scene's particle starts and stays axis along z.
    let (w_t, tau) = terminal_slip(
        DragModelName::Gidaspow,
        &class,
        &GasState::new(1.0, RHO_GAS, RHO_GAS * NU_GAS),
        G,
        Settling::Axial,
    );
    let mut e = single(class, w_t)?;
    let dt = dt_over_tau * tau;
    // 30 relaxation times (e^-30 = 1e-13 of the start left), and at least
    // 50 steps for the stiff ones to settle the drag's nonlinearity.
    let steps = ((30.0 / dt_over_tau).ceil() as u64).max(50);
    for _ in 0..steps {
        e.step(dt)?;
    }
    let v = e.state.cloud.vel[0].norm();
    let (value, bound, measure) = if w_t > 0.0 {
        (v / w_t, 1e-9, "residual speed / w_t")
    } else {
        (v, 1e-12, "residual speed (m/s)")
    };
    Ok(Row::check(
        "relaxation",
        format!(
            "{}, rho_p/rho_g {density_ratio:e}, dt/tau_p {dt_over_tau:e}",
            describe(aspect)
        ),
        steps,
        1,
        measure,
        value,
        bound,
    ))
}

fn tumbling(aspect: f64, steps: u64) -> Result<Vec<Row>> {
    let class = class_of(aspect, ROD_VOLUME, 1000.0, 4);
    let (i_t, i_a) = (class.inertia_transverse(), class.inertia_axial());
    let mut c = Cloud {
        classes: vec![class],
        ..Default::default()
    };
    let omega = Vec3::new(1000.0, 0.0, 2000.0);
    let q0 = Quat::from_scaled_axis(Vec3::new(0.3, -0.7, 0.2));
    c.push(0, 0, Vec3::zeros(), Vec3::zeros(), q0, omega);
    let mut ws = ForceWorkspace::new();
    // Zero forces and torques, zero linearisation: the free top.
    ws.prepare(&c);
    let energy = |c: &Cloud| {
        let w = c.omega[0];
        0.5 * (i_t * (w.x * w.x + w.y * w.y) + i_a * w.z * w.z)
    };
    let momentum = |c: &Cloud| {
        let w = c.omega[0];
        c.q[0] * Vec3::new(i_t * w.x, i_t * w.y, i_a * w.z)
    };
    let (e0, l0) = (energy(&c), momentum(&c));
    let dt = 1e-5;
    for _ in 0..steps {
        advance(&mut c, &mut ws, dt)?;
    }
    let de = ((energy(&c) - e0) / e0).abs();
    let dl = (momentum(&c) - l0).norm() / l0.norm();
    let setting = format!("{}, spin 2000 rad/s, tumbling 1000 rad/s", describe(aspect));
    let bound = 1e-15 * steps as f64;
    let row = |measure, value| {
        Row::check(
            "free tumbling",
            setting.clone(),
            steps,
            1,
            measure,
            value,
            bound,
        )
    };
    Ok(vec![
        row("kinetic energy drift", de),
        row("angular momentum drift", dl),
    ])
}

/// Kinetic energy of translation and rotation (J).
fn kinetic_energy(c: &Cloud) -> f64 {
    (0..c.len())
        .map(|i| {
            let k = c.class_of(i);
            let (v, w) = (c.vel[i], c.omega[i]);
            0.5 * k.mass() * v.norm_squared()
                + 0.5 * (k.inertia_transverse() * (w.x * w.x + w.y * w.y))
                + 0.5 * k.inertia_axial() * w.z * w.z
        })
        .sum()
}

fn collisions(e: f64, mu: f64, aspect: f64, steps: u64, short: bool) -> Result<Vec<Row>> {
    let side: f64 = 0.02;
    // Particles of 1.2e-9 m3 (d_v 1.3 mm): 2000 at the full variant's
    // solids fraction 0.3, 670 at the short one's 0.1.
    let class = class_of(aspect, 1.2e-9, 1000.0, 3);
    let fraction = if short { 0.1 } else { 0.3 };
    let n = (fraction * side.powi(3) / class.volume()).round() as usize;
    let reach = crate::contacts::BodyShape::of(&class).bounding_radius();
    let mesh = Mesh::box_mesh([4, 4, 4], [0.0; 3], [side; 3])?;
    let mut cloud = Cloud {
        classes: vec![class],
        ..Default::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(17);
    let mut u = |a: f64, b: f64| a + (b - a) * rng.random::<f64>();
    for i in 0..n {
        let x = Vec3::from_fn(|_, _| u(reach, side - reach));
        let v = Vec3::from_fn(|_, _| u(-1.0, 1.0));
        let w = Vec3::from_fn(|_, _| u(-1000.0, 1000.0));
        let q = Quat::from_scaled_axis(Vec3::from_fn(|_, _| u(-3.0, 3.0)));
        cloud.push(i as u64, 0, x, v, q, w);
    }
    let n_cells = mesh.n_cells();
    // A near-vacuum: the drag takes a negligible share of the energy.
    let (rho, nu) = (1e-9, NU_GAS);
    let fields = CellFields::uniform(n_cells, Vec3::zeros(), Vec3::zeros(), 0.0, 0.0, nu);
    let mut setup = EngineSetup::frozen(
        cloud,
        mesh,
        GasSource::Cells(fields),
        GasProperties { rho, nu },
        Vec3::zeros(),
    )?;
    setup.collisions = CollisionStage::new(
        CollisionSettings {
            collision_model: CollisionModel::NanbuBabovsky,
            restitution: e,
            friction: mu,
            ..Default::default()
        },
        n_cells,
    );
    setup.wall_settings = WallSettings {
        restitution: e,
        friction: mu,
    };
    let mut engine = Engine::new(setup)?;
    let dt = 1e-4;
    let e0 = kinetic_energy(&engine.state.cloud);
    let (mut prev, mut worst_rise, mut outside) = (e0, 0.0f64, 0usize);
    for _ in 0..steps {
        engine.step(dt)?;
        let now = kinetic_energy(&engine.state.cloud);
        if !now.is_finite() {
            return Err(Error::Runtime(format!(
                "stress: collisions e {e} mu {mu} {}: kinetic energy {now}",
                describe(aspect)
            )));
        }
        worst_rise = worst_rise.max((now - prev) / prev);
        prev = now;
        outside += engine
            .state
            .cloud
            .pos
            .iter()
            .filter(|p| !(p.min() > 0.0 && p.max() < side))
            .count();
    }
    let (hits, wall_hits, stops) = (
        engine.report.counters.collisions,
        engine.report.counters.wall_hits,
        engine.report.counters.wall_stops,
    );
    let setting = format!(
        "{}, e {e}, mu {mu}, solids fraction {fraction}: {hits} impacts, {wall_hits} on walls, \
         {stops} drifts stopped",
        describe(aspect)
    );
    let row = |measure, value, bound| {
        Row::check(
            "collisions",
            setting.clone(),
            steps,
            n,
            measure,
            value,
            bound,
        )
    };
    let mut rows = vec![
        row("largest energy rise in a step", worst_rise.max(0.0), 1e-12),
        row("centroids outside the box", outside as f64, 0.0),
    ];
    if e == 1.0 && mu == 0.0 {
        rows.push(row(
            "energy change, elastic",
            ((prev - e0) / e0).abs(),
            1e-9,
        ));
    }
    if hits == 0 {
        return Err(Error::Runtime(format!(
            "stress: collisions e {e} mu {mu} {}: no impact in {steps} steps (the scene tests nothing)",
            describe(aspect)
        )));
    }
    Ok(rows)
}

/// The rows as a markdown table (the README's).
pub fn markdown(rows: &[Row]) -> String {
    let mut s = String::from(
        "| scene | setting | steps | particles | measure | value | bound | |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {:.2e} | {:.0e} | {} |\n",
            r.scene,
            r.setting,
            r.steps,
            r.particles,
            r.measure,
            r.value,
            r.bound,
            if r.pass { "pass" } else { "FAIL" }
        ));
    }
    s
}

/// Writes `dir/stress.csv` and `dir/stress.md` (each to a temporary file,
/// then renamed).
pub fn write(dir: &Path, rows: &[Row]) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut csv = String::from("scene,setting,steps,particles,measure,value,bound,pass\n");
    for r in rows {
        csv.push_str(&format!(
            "{},\"{}\",{},{},{},{:e},{:e},{}\n",
            r.scene, r.setting, r.steps, r.particles, r.measure, r.value, r.bound, r.pass
        ));
    }
    for (name, text) in [("stress.csv", csv), ("stress.md", markdown(rows))] {
        crate::output::write_atomic(&dir.join(name), text.as_bytes())?;
    }
    Ok(())
}
