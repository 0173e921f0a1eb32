//! The scene a run starts from, built from the case: the mesh, the gas
//! (frozen or a placeholder the coupled run fills), the particles (injected
//! or restored from a checkpoint) and the engine with its stages; and the
//! pieces both the frozen and the coupled run drive it with (progress,
//! output, the checkpoint's engine state).

use crate::config::{CloudProperties, GasKind, InjectionKind, VolumeFraction};
use crate::contacts::CollisionStage;
use crate::coupling::{CouplingSettings, Deposit, Spreading};
use crate::error::{Error, Result};
use crate::gas::{Analytic, CellFields, GasProperties, GasSource};
use crate::mesh::Mesh;
use crate::output::Writer;
use crate::pipeline::{Engine, EngineSetup, Outflow};
use crate::state::{Cloud, Vec3};
use crate::turbulence::Dispersion;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of `cylflow run`.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    pub attach: bool,
    pub frozen: bool,
    pub threads: Option<usize>,
    pub progress: bool,
    /// Restart from this written time (`latestTime` for the last one).
    pub restart: Option<String>,
}

pub use crate::pipeline::EngineState;

/// The run's thread pool: `threads` workers (`--threads`), else rayon's
/// default (`RAYON_NUM_THREADS`, else one per CPU).
pub(crate) fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        b = b.num_threads(n);
    }
    b.build().map_err(|e| {
        Error::Runtime(format!(
            "cannot start {} threads: {e}",
            threads.map_or("the default number of".to_string(), |n| n.to_string())
        ))
    })
}

pub(crate) fn read_mesh(case: &Path) -> Result<Option<Mesh>> {
    let dir = case.join("constant").join("polyMesh");
    if dir.join("faces").exists() || dir.join("faces.gz").exists() {
        Ok(Some(Mesh::read_case(case)?))
    } else {
        Ok(None)
    }
}

pub(crate) fn gas_properties(props: &CloudProperties) -> GasProperties {
    match &props.gas {
        Some(g) => GasProperties {
            rho: g.rho,
            nu: g.nu,
        },
        None => GasProperties {
            rho: 1.2,
            nu: 1.5e-5,
        },
    }
}

/// The frozen gas of `cylinderCloudProperties` (`gas { type uniform|shear|time; }`).
pub(crate) fn frozen_gas(
    case: &Path,
    props: &CloudProperties,
    mesh: Option<&Mesh>,
    gp: GasProperties,
) -> Result<GasSource> {
    let file = CloudProperties::path(case);
    let Some(g) = &props.gas else {
        return Ok(GasSource::Analytic(Analytic::Uniform {
            u: Vec3::zeros(),
            grad_p: gp.rho * props.gravity(),
            k: 0.0,
            epsilon: 0.0,
        }));
    };
    match g.kind {
        GasKind::Uniform => {
            let u = Vec3::from(g.u.unwrap_or_default());
            // Hydrostatic pressure gradient unless given.
            let grad_p = g.grad_p.map(Vec3::from).unwrap_or(gp.rho * props.gravity());
            let (k, eps) = (g.k.unwrap_or(0.0), g.epsilon.unwrap_or(0.0));
            Ok(match mesh {
                Some(m) => {
                    GasSource::Cells(CellFields::uniform(m.n_cells(), u, grad_p, k, eps, gp.nu))
                }
                None => GasSource::Analytic(Analytic::Uniform {
                    u,
                    grad_p,
                    k,
                    epsilon: eps,
                }),
            })
        }
        GasKind::Shear => Ok(GasSource::Analytic(Analytic::SimpleShear {
            shear_rate: g.shear_rate.ok_or_else(|| {
                Error::input(
                    &file,
                    "gas.shearRate",
                    "type shear needs `shearRate <1/s>;`",
                )
            })?,
        })),
        GasKind::Time => {
            let m = mesh.ok_or_else(|| {
                Error::input(
                    &file,
                    "gas.type",
                    "type time needs the case's constant/polyMesh",
                )
            })?;
            let t = g
                .time
                .clone()
                .ok_or_else(|| Error::input(&file, "gas.time", "type time needs `time <name>;`"))?;
            Ok(GasSource::Cells(crate::gas::read_time_directory(
                case,
                &t,
                m,
                gp,
                props.gravity(),
            )?))
        }
    }
}

/// What each class of a built scene asks of the particle step, in class
/// order, the rule `subSteps auto` counts by and the smallest cell edge they
/// were sized with (infinite without a mesh): from the case's drag law,
/// gas, gravity and mesh (the one derivation `cylflow check` and the
/// coupled run share).
pub fn sub_step_needs(
    engine: &Engine,
    props: &CloudProperties,
) -> (
    Vec<crate::substeps::ClassNeeds>,
    crate::substeps::SubStepRule,
    f64,
) {
    let gp = engine.stages.gas_props;
    let dx_min = crate::substeps::smallest_cell_edge(engine.stages.mesh.as_ref());
    let needs = crate::substeps::class_needs(
        &engine.state.cloud.classes,
        props.forces.drag_model,
        (gp.rho, gp.rho * gp.nu),
        props.gravity().norm(),
        dx_min,
    );
    let rule = crate::substeps::SubStepRule::of(needs.iter().copied());
    (needs, rule, dx_min)
}

/// Builds the engine of a case: settings, mesh, gas, cloud (injected, or
/// restored from `CASE/<time>/cylflow.state`). With `coupling`, the gas is
/// per-cell fields filled from the solver's exports.
pub fn build_engine(
    case: &Path,
    coupling: Option<CouplingSettings>,
    restart: Option<&Path>,
) -> Result<(Engine, CloudProperties)> {
    let props = CloudProperties::read(case)?;
    let file = CloudProperties::path(case);
    props.forces.validate(
        &props
            .particle_classes()
            .into_iter()
            .map(|c| c.0)
            .collect::<Vec<_>>(),
        &file,
    )?;
    props.collisions.validate(&file)?;
    props.walls.validate(&file)?;
    let mesh = read_mesh(case)?;
    let gp = gas_properties(&props);
    let gas = match (&coupling, mesh.as_ref()) {
        (Some(_), Some(m)) => GasSource::Cells(CellFields::uniform(
            m.n_cells(),
            Vec3::zeros(),
            Vec3::zeros(),
            0.0,
            0.0,
            gp.nu,
        )),
        (Some(_), None) => {
            return Err(Error::input(
                case.join("constant").join("polyMesh"),
                "faces",
                "missing: a coupled run needs the case mesh",
            ));
        }
        (None, _) => frozen_gas(case, &props, mesh.as_ref(), gp)?,
    };
    let dispersion = Dispersion::new(props.turbulence.model);
    let (cloud, state): (Cloud, Option<EngineState>) = match restart {
        Some(p) => {
            let (c, s) = crate::output::checkpoint::read::<EngineState>(p)?;
            (c, Some(s))
        }
        None => (crate::injection::inject(case, &props, mesh.as_ref())?, None),
    };
    // A particle behind a plate would stay there (the plate is a wall from
    // either side): the injection must put every body on the particles' side.
    // (Checked on injection only: a restarted body resting on a plate
    // touches it to round-off.)
    let injected = state.is_none();
    for (name, plate) in props.plates.iter().filter(|_| injected) {
        let (p, n) = plate.plane();
        for i in 0..cloud.len() {
            let c = cloud.class_of(i);
            let reach = 0.5 * c.length * cloud.axis(i).dot(&n).abs() + 0.5 * c.diameter;
            let h = (cloud.pos[i] - p).dot(&n);
            if h < reach {
                return Err(Error::input(
                    &file,
                    format!("plates.{name}"),
                    format!(
                        "particle {} at {:?} reaches {:.3e} m behind the plate (point {:?}, \
                         normal {:?}); expected every particle on the side the normal points to",
                        cloud.id[i],
                        cloud.pos[i].as_slice(),
                        reach - h,
                        p.as_slice(),
                        n.as_slice()
                    ),
                ));
            }
        }
    }
    let n_cells = mesh.as_ref().map(|m| m.n_cells()).unwrap_or(0);
    let mut cs = coupling.unwrap_or_default();
    cs.c_eps3 = props.coupling.c_eps3;
    cs.spreading = match props.coupling.volume_fraction {
        VolumeFraction::Counting => None,
        VolumeFraction::Spread => Some(Spreading {
            strength: props.coupling.spreading_strength,
            passes: props.coupling.spreading_passes,
        }),
    };
    // `outflow recycle;` puts leaving particles into the `recycle` box at
    // its velocity, or else back into the random injection box at rest.
    let outflow = match (&props.recycle, props.injection.min, props.injection.max) {
        _ if props.outflow != crate::config::OutflowName::Recycle => Outflow::Error,
        (Some(r), _, _) => Outflow::Recycle {
            lo: Vec3::from(r.min),
            hi: Vec3::from(r.max),
            velocity: Vec3::from(r.velocity.unwrap_or([0.0; 3])),
        },
        (None, Some(lo), Some(hi)) if props.injection.kind == InjectionKind::Random => {
            Outflow::Recycle {
                lo: Vec3::from(lo),
                hi: Vec3::from(hi),
                velocity: Vec3::zeros(),
            }
        }
        _ => Outflow::Error,
    };
    if let (Some(r), Some(m)) = (&props.recycle, mesh.as_ref()) {
        // The recycle itself tries random points; a box that misses the mesh
        // would fail only when the first particle leaves, maybe hours in.
        let (lo, hi) = (Vec3::from(r.min), Vec3::from(r.max));
        let inside = (0..125).any(|k| {
            let f = |j: usize| (j as f64 + 0.5) / 5.0;
            let (i, j, l) = (k % 5, (k / 5) % 5, k / 25);
            let x = lo + (hi - lo).component_mul(&Vec3::new(f(i), f(j), f(l)));
            m.locate(&x, None).is_some()
        });
        if !inside {
            return Err(Error::input(
                &file,
                "recycle",
                format!(
                    "the box {:?}..{:?} lies outside the mesh (125 points of it tried); \
                     expected a box inside the mesh, e.g. a thin layer above the inlet",
                    r.min, r.max
                ),
            ));
        }
    }
    let spreading = cs.spreading.is_some();
    let mut engine = Engine::new(EngineSetup {
        cloud,
        mesh,
        gas,
        gas_props: gp,
        gravity: props.gravity(),
        seed: props.seed,
        interpolation: props.gas_interpolation,
        force_settings: props.forces.clone(),
        wall_settings: props.walls,
        dispersion,
        collisions: CollisionStage::new(props.collisions.clone(), n_cells),
        deposit: Deposit::new(cs)?,
        outflow,
        spreading,
        extra_wall_patches: props.wall_patches.clone(),
        plates: props.plates.values().map(|p| p.plane()).collect(),
    })?;
    if let Some(model) = props.solids_stress.model(&file)? {
        let Some(mesh) = engine.stages.mesh.as_ref() else {
            return Err(Error::input(
                &file,
                "solidsStress",
                "the solids stress needs the case mesh (constant/polyMesh)",
            ));
        };
        let plates: Vec<_> = props.plates.values().map(|p| p.plane()).collect();
        let mut wall_face = vec![false; mesh.n_faces()];
        for p in mesh.patches() {
            if p.kind == crate::mesh::PatchKind::Wall || props.wall_patches.contains(&p.name) {
                p.faces().for_each(|f| wall_face[f] = true);
            }
        }
        engine.stages.packing = Some(crate::packing::Packing::new(
            model,
            mesh,
            props.gravity(),
            &wall_face,
            &plates,
        )?);
    }
    if let Some(s) = state {
        engine.restore(s);
    }
    Ok((engine, props))
}

/// Finds the checkpoint to restart from: `latestTime` or a time name.
pub fn restart_file(case: &Path, which: &str) -> Result<PathBuf> {
    let name = if which == "latestTime" {
        let latest = crate::output::time_directories(case)?
            .into_iter()
            .rev()
            .filter_map(|(_, dir)| Some(dir.file_name()?.to_str()?.to_string()))
            .find(|n| crate::output::checkpoint::path(case, n).is_file());
        latest.ok_or_else(|| {
            Error::input(
                case,
                "restart",
                "no time directory with a cylflow.state checkpoint",
            )
        })?
    } else {
        which.to_string()
    };
    let p = crate::output::checkpoint::path(case, &name);
    if !p.is_file() {
        return Err(Error::input(
            &p,
            "restart",
            "no checkpoint at this time; expected a time written by cylflow run",
        ));
    }
    Ok(p)
}

/// A progress bar on a terminal, plain log lines otherwise.
pub struct Progress {
    bar: Option<ProgressBar>,
    end: f64,
    next_log: f64,
    start: Instant,
}

impl Progress {
    pub fn new(start_time: f64, end: f64, enabled: bool) -> Self {
        let bar = (enabled && std::io::stderr().is_terminal()).then(|| {
            let b = ProgressBar::new(1_000_000);
            b.set_style(
                ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {bar:40} {percent:>3}% t = {msg} ETA {eta}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            b
        });
        Progress {
            bar,
            end,
            next_log: start_time,
            start: Instant::now(),
        }
    }

    pub fn update(&mut self, t: f64, extra: &str) {
        let frac = (t / self.end).clamp(0.0, 1.0);
        match &self.bar {
            Some(b) => {
                b.set_position((frac * 1e6) as u64);
                b.set_message(format!("{t:.4} s {extra}"));
            }
            None => {
                if t >= self.next_log {
                    let el = self.start.elapsed().as_secs_f64();
                    let eta = if frac > 0.0 {
                        el * (1.0 - frac) / frac
                    } else {
                        0.0
                    };
                    eprintln!(
                        "cylflow: t = {t:.4} s of {:.4} s ({:.0} %), elapsed {el:.1} s, ETA {eta:.1} s {extra}",
                        self.end,
                        100.0 * frac
                    );
                    self.next_log = t + 0.1 * self.end;
                }
            }
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// Hands the VTK file, the pvd and the checkpoint of the current time over
/// to the background writer, for the time directory `name` (in a coupled
/// run the solver's own name of the time it wrote, so that they sit beside
/// its fields).
pub fn write_output(engine: &mut Engine, out: &mut Writer, name: &str) -> Result<()> {
    let t0 = Instant::now();
    // A copy for the background writer (crate::output::writer): the output
    // stage's time is the copy's and the hand-off's.
    let handed = out.submit(engine.state.cloud.clone(), engine.checkpoint_state(), name);
    engine.report.times.output += t0.elapsed();
    handed
}
