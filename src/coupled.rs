//! `cylflow run` coupled with cylflowFoam: starts the solver (serial, or
//! under mpirun when the case is decomposed) or attaches to one that a batch
//! script started, then every coupling step reads the gas, advances the
//! particles over the coupling interval in sub-steps, deposits the volume
//! fraction, drag and turbulence sources and hands them back
//! (openfoam/EXCHANGE.md). On any failure both sides stop and the message
//! says which side failed and why.

use crate::coupling::CellFields as ImportFields;
use crate::coupling::DepositStats;
use crate::error::{Error, Result};
use crate::exchange::{CouplingSettings, Exchange, ExportView, ImportView, Transport};
use crate::gas::{GasSource, Interpolation};
use crate::output::Writer;
use crate::pipeline::Engine;
use crate::scene::{Progress, RunOptions, build_engine, restart_file, write_output};
use crate::solver_process::{SolverProcess, decomposed_ranks};
use std::path::Path;
use std::time::{Duration, Instant};

/// The transport the case asks for (`none` without a couplingProperties).
pub fn transport_of(case: &Path) -> Result<Transport> {
    if !case.join("constant").join("couplingProperties").exists() {
        return Ok(Transport::None);
    }
    Ok(CouplingSettings::read(case)?.transport)
}

/// A coupled case without a mesh (a missing or partial constant/polyMesh):
/// the engine would otherwise take it for an unbounded analytic gas.
pub(crate) fn no_mesh_error(case: &Path, transport: Transport) -> Error {
    Error::input(
        case.join("constant").join("polyMesh"),
        "faces",
        format!(
            "transport {} couples to cylflowFoam on the case's mesh; expected \
             constant/polyMesh with points, faces, owner, neighbour and boundary (run blockMesh)",
            transport.name()
        ),
    )
}

/// The entries of `system/controlDict` that decide where the run starts and
/// its steps (the rest of the file is the solver's: when it writes and how
/// it names its times, the engine learns from the solver itself, contract
/// "Written times").
#[derive(Clone, Debug)]
pub(crate) struct ControlDict {
    start_from: String,
    start_time: f64,
    pub(crate) delta_t: f64,
    pub(crate) end_time: f64,
    /// `adjustTimeStep` and its `maxCo` (OpenFOAM's default 1): the solver
    /// then chooses the step, `deltaT` is only the first (contract,
    /// "Adjustable time step").
    pub(crate) adjust_time_step: bool,
    pub(crate) max_co: f64,
}

impl ControlDict {
    /// The length of a coupling step: `interval` fluid steps
    /// (openfoam/EXCHANGE.md), what `subSteps` divides.
    pub(crate) fn coupling_step(&self, settings: &CouplingSettings) -> f64 {
        f64::from(settings.interval) * self.delta_t
    }

    /// The time the gas solver starts from: what OpenFOAM's `startFrom`
    /// resolves to (`startTime`, or the first or latest time directory).
    fn solver_start(&self, case: &Path) -> Result<f64> {
        let times = crate::output::time_directories(case)?;
        Ok(match self.start_from.as_str() {
            "latestTime" => times
                .last()
                .map_or(self.start_time, |t| t.0.max(self.start_time)),
            "firstTime" => times
                .first()
                .map_or(self.start_time, |t| t.0.min(self.start_time)),
            _ => self.start_time,
        })
    }

    /// A restart restores the particles at the checkpoint's time; the gas
    /// solver starts where controlDict says. Different times would couple
    /// the particles of one time to the gas of another (a run that goes on,
    /// wrongly, until the gas blows up), so they must agree.
    fn check_restart(&self, case: &Path, checkpoint: &Path) -> Result<()> {
        let name = checkpoint
            .parent()
            .and_then(|d| d.file_name())
            .and_then(|n| n.to_str())
            .unwrap_or("");
        let Ok(t) = name.parse::<f64>() else {
            return Ok(());
        };
        let gas = self.solver_start(case)?;
        if (gas - t).abs() <= 1e-9 * t.abs().max(self.delta_t) {
            return Ok(());
        }
        Err(Error::input(
            case.join("system").join("controlDict"),
            "startFrom",
            format!(
                "the restart restores the particles at t = {name} s, but the gas solver would \
                 start at t = {} s (`startFrom {};`{}); expected `startFrom latestTime;` with \
                 {name} the latest time, or `startFrom startTime; startTime {name};`",
                crate::times::display_time(gas),
                self.start_from,
                if self.start_from == "startTime" {
                    format!(
                        " `startTime {};`",
                        crate::times::display_time(self.start_time)
                    )
                } else {
                    String::new()
                }
            ),
        ))
    }

    /// Reads and checks the entries the coupled run depends on (`cylflow
    /// check` reads it too, so a broken controlDict is found before a run).
    pub(crate) fn read(case: &Path) -> Result<Self> {
        let path = case.join("system").join("controlDict");
        let d = crate::foam::parse_file(&path)?;
        let opt = |key: &str, default: &str| -> Result<String> {
            match d.get(key) {
                Some(_) => d.get_as::<String>(key),
                None => Ok(default.to_string()),
            }
        };
        let c = ControlDict {
            start_from: opt("startFrom", "startTime")?,
            start_time: match d.get("startTime") {
                Some(_) => d.get_as("startTime")?,
                None => 0.0,
            },
            delta_t: d.get_as("deltaT")?,
            end_time: d.get_as("endTime")?,
            adjust_time_step: match d.get("adjustTimeStep") {
                None => false,
                Some(v) => v.as_bool().ok_or_else(|| {
                    Error::input(
                        &path,
                        "adjustTimeStep",
                        format!(
                            "expected a switch (yes or no), found {}",
                            v.as_str()
                                .map_or("no word".to_string(), |w| format!("`{w}`"))
                        ),
                    )
                })?,
            },
            max_co: match d.get("maxCo") {
                Some(_) => d.get_as("maxCo")?,
                None => 1.0,
            },
        };
        if !["firstTime", "startTime", "latestTime"].contains(&c.start_from.as_str()) {
            return Err(Error::input(
                &path,
                "startFrom",
                format!(
                    "expected firstTime, startTime or latestTime, found `{}`",
                    c.start_from
                ),
            ));
        }
        let checked = [
            ("deltaT", c.delta_t),
            ("endTime", c.end_time),
            ("maxCo", if c.adjust_time_step { c.max_co } else { 1.0 }),
        ];
        for (key, v) in checked {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::input(
                    &path,
                    key,
                    format!("expected a positive number, found {v}"),
                ));
            }
        }
        Ok(c)
    }
}

/// The coupled run.
pub fn run(case: &Path, opts: &RunOptions) -> Result<()> {
    let mut settings = CouplingSettings::read(case)?;
    let control = ControlDict::read(case)?;
    // A channel of our own unless attaching to a solver started by a batch
    // script (which then sets CYLFLOW_CHANNEL or the dictionary's channel).
    if !opts.attach {
        settings.channel = format!("cylflow-{}", std::process::id());
    }
    let restart = match (&opts.restart, control.start_from.as_str()) {
        (Some(w), _) => Some(restart_file(case, w)?),
        (None, "latestTime") => restart_file(case, "latestTime").ok(),
        _ => None,
    };
    if let Some(file) = &restart {
        control.check_restart(case, file)?;
    }
    let coupling = crate::coupling::CouplingSettings {
        alpha_min: settings.alpha_min,
        rho_gas: settings.rho_gas,
        ..Default::default()
    };
    let (mut engine, props) = build_engine(case, Some(coupling), restart.as_deref())?;
    if engine.stages.mesh.is_none() {
        return Err(no_mesh_error(case, settings.transport));
    }
    engine.stages.gas_props.rho = settings.rho_gas;

    let mut solver = if opts.attach {
        None
    } else {
        let ranks = decomposed_ranks(case);
        let s = SolverProcess::start(case, &settings.channel, ranks)?;
        eprintln!(
            "cylflow: started `{}` (log in {})",
            s.description,
            s.log.display()
        );
        Some(s)
    };
    let result = coupled_loop(
        case,
        opts,
        &mut engine,
        &props,
        &control,
        &settings,
        &mut solver,
        restart.is_some(),
    );
    match (result, solver.as_mut()) {
        (Ok(()), Some(s)) => {
            if !s.wait() {
                return Err(Error::Coupling(format!(
                    "cylflowFoam exited with an error; last lines of {}:\n{}",
                    s.log.display(),
                    s.log_tail(15)
                )));
            }
            Ok(())
        }
        (Ok(()), None) => Ok(()),
        (Err(e), Some(s)) => {
            // Give the solver a moment to report the engine's failure itself,
            // then make sure it is gone.
            let t0 = Instant::now();
            while s.poll().is_none() && t0.elapsed() < Duration::from_secs(3) {
                std::thread::sleep(Duration::from_millis(20));
            }
            s.kill();
            // A solver that was killed cannot unlink its segment; the
            // channel is this run's own, so nobody else uses it.
            if settings.transport == Transport::Shm {
                let _ = std::fs::remove_file(Path::new("/dev/shm").join(&settings.channel));
            }
            Err(Error::Coupling(format!(
                "{e}\n  (last lines of {}:)\n{}",
                s.log.display(),
                s.log_tail(8)
            )))
        }
        (Err(e), None) => Err(e),
    }
}

/// The particles and the checkpoint into the solver's time directory `name`,
/// or the message that both sides stop with.
fn write_at(
    engine: &mut Engine,
    out: &mut Writer,
    name: &crate::exchange::header::TimeName,
) -> std::result::Result<(), String> {
    let dir = name.dir().map_err(|e| {
        format!(
            "the particle engine {}",
            crate::output::writer::write_failure(engine.time(), e)
        )
    })?;
    // The writer's errors name the time that failed (an earlier write time
    // than this one, when the background writer failed meanwhile).
    write_output(engine, out, dir).map_err(|e| format!("the particle engine {e}"))
}

/// Connects once the solver has published its segment (or `mesh.bin`),
/// watching the solver process meanwhile, so that a solver that dies while
/// starting is reported at once instead of after the whole time-out.
fn connect(
    case: &Path,
    settings: &CouplingSettings,
    solver: &mut Option<SolverProcess>,
) -> Result<Exchange> {
    let marker = match settings.transport {
        Transport::File => settings.file_dir(case).join("mesh.bin"),
        _ => Path::new("/dev/shm").join(&settings.channel),
    };
    let t0 = Instant::now();
    while !marker.exists() && t0.elapsed() < settings.timeout {
        if let Some(s) = solver.as_mut()
            && let Some(ok) = s.poll()
        {
            return Err(Error::Coupling(format!(
                "cylflowFoam exited ({}) before the exchange started",
                if ok { "with status 0" } else { "with an error" }
            )));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    // The segment exists (or the time-out is over, and connect says so).
    Exchange::connect(case, settings)
}

/// The coupling step of a case (s): `interval` fluid steps of its
/// controlDict's `deltaT` (with `adjustTimeStep`, its first step).
pub fn coupling_step_of(case: &Path) -> Result<f64> {
    let control = ControlDict::read(case)?;
    let settings = crate::exchange::CouplingSettings::read(case)?;
    Ok(control.coupling_step(&settings))
}

/// One coupling step of the engine, stages 2-7 of [`crate::pipeline`]
/// around the exchange: load the solver's export into the gas the elements
/// see, advance the particles over the coupling interval in `sub_steps`
/// steps, deposit alpha, Ksl, Us and the k-epsilon sources into the import
/// block, and let the particles see the deposited alpha from now on.
pub fn advance_coupling_step(
    engine: &mut Engine,
    gas: &ExportView,
    imp: &mut ImportView,
    sub_steps: usize,
) -> Result<DepositStats> {
    let info = gas.info;
    let t_load = Instant::now();
    let gravity = engine.stages.gravity;
    if let GasSource::Cells(f) = &mut engine.stages.gas {
        f.load_export(
            info.rho_gas,
            gas.u,
            gas.gradp,
            gas.k,
            gas.epsilon,
            gas.nu,
            gravity,
        );
        if engine.stages.interpolation == Interpolation::Linear
            && let Some(m) = engine.stages.mesh.as_ref()
        {
            f.update_gradients(m);
        }
    }
    engine.report.times.exchange += t_load.elapsed();
    let dt = info.coupling_dt / sub_steps as f64;
    // The sub-steps count from the solver's time of the export.
    engine.state.clock.anchor(info.time, 0, dt);
    for k in 1..=sub_steps {
        // The deposit below reads the element forces of the last sub-step
        // only.
        engine.options.keep_element_forces = k == sub_steps;
        engine.step(dt)?;
    }
    let mut fields = ImportFields {
        alpha: &mut *imp.alpha,
        ksl: &mut *imp.ksl,
        us: &mut *imp.us,
        k_su: &mut *imp.ksu,
        k_sp: &mut *imp.ksp,
        eps_su: &mut *imp.eps_su,
        eps_sp: &mut *imp.eps_sp,
    };
    let stats = engine.deposit(
        gas.u,
        gas.k,
        gas.epsilon,
        gas.nu,
        info.turbulent,
        &mut fields,
    )?;
    let alpha: &[f64] = fields.alpha;
    engine.set_alpha(alpha);
    Ok(stats)
}

#[allow(clippy::too_many_arguments)]
fn coupled_loop(
    case: &Path,
    opts: &RunOptions,
    engine: &mut crate::pipeline::Engine,
    props: &crate::config::CloudProperties,
    control: &ControlDict,
    settings: &CouplingSettings,
    solver: &mut Option<SolverProcess>,
    restarted: bool,
) -> Result<()> {
    let run_start = Instant::now();
    let mut ex = connect(case, settings, solver)?;
    let mesh = engine.stages.mesh.as_ref().expect("checked above");
    if ex.n_cells() != mesh.n_cells() {
        let msg = format!(
            "the solver has {} cells, constant/polyMesh of {} has {}",
            ex.n_cells(),
            case.display(),
            mesh.n_cells()
        );
        ex.fail(&msg);
        return Err(Error::Coupling(msg));
    }
    if let Err(e) = ex.check_mesh(mesh.cell_centres().iter().map(|c| [c.x, c.y, c.z])) {
        ex.fail(&e.to_string());
        return Err(e);
    }
    // `subSteps auto`: the rule, from the classes and the mesh; the count
    // follows each coupling step's length.
    let (_, rule, _) = crate::scene::sub_step_needs(engine, props);
    let coupling_dt = control.coupling_step(settings);
    let mut sub_steps = SubStepLog::new(props.sub_steps, rule, coupling_dt);
    let first_count = sub_steps.first;
    eprintln!(
        "cylflow: coupled through {} ({} cells), {} {}, {}",
        ex.location().display(),
        ex.n_cells(),
        engine.state.cloud.len(),
        engine.state.cloud.noun(),
        match props.sub_steps {
            crate::substeps::SubSteps::Fixed(n) => format!("{n} sub-steps per coupling step"),
            crate::substeps::SubSteps::Auto => format!(
                "subSteps auto: {first_count} sub-step{} per coupling step of {} s (dt_p / tau_p \
                 <= {} and particle Courant <= {}, estimated per class from its terminal velocity \
                 and relaxation time)",
                if first_count == 1 { "" } else { "s" },
                crate::times::display_time(coupling_dt),
                crate::substeps::BOUNDS.0,
                crate::substeps::BOUNDS.1
            ),
        }
    );
    sub_steps.cap_warning(coupling_dt);
    let sub_step_bound = sub_step_bound(props.sub_steps, &rule);
    let inv_edge = inverse_cell_edges(mesh);
    // Whether the solver of the pending export adjusts its step.
    let mut adjustable = false;
    let mut out = Writer::new(case)?;
    let mut progress: Option<Progress> = None;
    let mut first = true;
    loop {
        let t_wait = Instant::now();
        let got = ex.wait_export()?;
        engine.report.times.gas_wait += t_wait.elapsed();
        if got.is_none() {
            break;
        }
        // A failure names its time, and whether the particles failed to
        // advance or to be written.
        let step_result = (|| -> std::result::Result<(), String> {
            let (gas, mut imp) = ex.views().expect("an export is pending");
            let info = gas.info;
            adjustable = info.adjustable;
            // The particles at the start (not after a restart: they are the
            // checkpoint's), and wherever the solver wrote its fields. The
            // engine learns of a write with the next export (right whatever
            // the solver's writeControl and timeFormat); the solver waits
            // for the copy the background writer takes
            // (crate::output::writer), a few ms, not for the files (unless
            // the writer is still busy with the write time before).
            let write_here = if first { !restarted } else { info.written };
            if first {
                if !restarted {
                    engine.state.clock.anchor(info.time, 0, f64::NAN);
                }
                progress = Some(Progress::new(info.time, info.end_time, opts.progress));
                first = false;
            }
            // A background write that failed stops the run now, not at the
            // next write time.
            out.check()
                .map_err(|e| format!("the particle engine {e}"))?;
            if write_here {
                write_at(engine, &mut out, &info.time_name)?;
            }
            let count = sub_steps.count(info.time, info.coupling_dt);
            advance_coupling_step(engine, &gas, &mut imp, count).map_err(|e| {
                format!(
                    "the particle engine failed at t = {} s: {e}",
                    crate::times::display_time(engine.time())
                )
            })?;
            if let Some(p) = progress.as_mut() {
                p.update(
                    engine.time(),
                    &format!("{} collisions", engine.report.counters.collisions),
                );
            }
            Ok(())
        })();
        if let Err(msg) = step_result {
            ex.fail(&msg);
            return Err(Error::Runtime(msg));
        }
        let t_pub = Instant::now();
        // Only a solver that adjusts its step reads the bound.
        ex.set_max_coupling_dt(if adjustable {
            combined_bound(
                max_coupling_dt(&engine.state.cloud, &inv_edge, settings.max_particle_co),
                sub_step_bound,
            )
        } else {
            0.0
        });
        ex.publish_import()?;
        engine.report.times.exchange += t_pub.elapsed();
    }
    // The end of the last coupling step has no export after it: the solver
    // said in its done status whether it wrote there.
    if let Some(w) = ex.written_at_end() {
        if (w.time - engine.time()).abs() <= 1e-9 * control.delta_t.max(w.time.abs()) {
            if let Err(msg) = write_at(engine, &mut out, &w.name) {
                ex.fail(&msg);
                return Err(Error::Runtime(msg));
            }
        } else {
            eprintln!(
                "cylflow: warning: the solver wrote its last fields at t = {} s, between two \
                 coupling steps; the particles are at t = {} s and were not written there",
                crate::times::display_time(w.time),
                crate::times::display_time(engine.time())
            );
        }
    }
    if let Some(p) = &progress {
        p.finish();
    }
    sub_steps.summary();
    // The last write times may still be on their way to the disk: the run
    // ends once they are, and a failure among them fails it (the solver is
    // told if it still waits; at the very end it has finished already).
    let written = match out.finish() {
        Ok(w) => w,
        Err(e) => {
            let msg = format!("the particle engine {e}");
            ex.fail(&msg);
            return Err(Error::Runtime(msg));
        }
    };
    ex.finish()?;
    eprintln!(
        "cylflow: done at t = {} s: {}\n{}\nstage times:\n{}",
        crate::times::display_time(engine.time()),
        engine.counters_report(),
        engine.schedule_report(),
        engine.report.times.report()
    );
    eprintln!("cylflow: particles in {written}");
    // A solver this run started on one rank (not one a batch script
    // started) that took most of the run while cores were idle.
    if solver.is_some() {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        if let Some(hint) = gas_decomposition_hint(
            engine.report.times.gas_wait.as_secs_f64(),
            run_start.elapsed().as_secs_f64(),
            decomposed_ranks(case),
            cores,
        ) {
            eprintln!("cylflow: note: {hint}");
        }
    }
    Ok(())
}

/// The sub-steps of each coupling step and what the log says of them: with
/// `subSteps auto` the count follows the coupling step's length, and under
/// a varying step it is logged only when it leaves the range taken so far
/// (else every flip between n and n + 1 would be), the range at the end.
struct SubStepLog {
    sub_steps: crate::substeps::SubSteps,
    rule: crate::substeps::SubStepRule,
    /// The count at controlDict's deltaT (a restart of an adjusting run need
    /// not start from it).
    first: usize,
    /// The fewest and most taken.
    taken: Option<(usize, usize)>,
}

impl SubStepLog {
    fn new(
        sub_steps: crate::substeps::SubSteps,
        rule: crate::substeps::SubStepRule,
        coupling_dt: f64,
    ) -> Self {
        let first = sub_steps.count(&rule, coupling_dt);
        SubStepLog {
            sub_steps,
            rule,
            first,
            taken: None,
        }
    }

    /// The count for a coupling step of `dt` from `time`, logged when new.
    fn count(&mut self, time: f64, dt: f64) -> usize {
        let count = self.sub_steps.count(&self.rule, dt);
        let (lo, hi) = self.taken.unwrap_or((self.first, self.first));
        if !(lo..=hi).contains(&count) {
            eprintln!(
                "cylflow: subSteps auto: {count} sub-step{} from t = {} s (coupling step {} s)",
                if count == 1 { "" } else { "s" },
                crate::times::display_time(time),
                crate::times::display_time(dt)
            );
            self.cap_warning(dt);
        }
        self.taken = Some(match self.taken {
            None => (count, count),
            Some((lo, hi)) => (lo.min(count), hi.max(count)),
        });
        count
    }

    /// `subSteps auto` at its cap for a coupling step of `dt`: a warning
    /// that says what the bounds asked for.
    fn cap_warning(&self, dt: f64) {
        let asked = self.rule.needed_uncapped(dt);
        if self.sub_steps == crate::substeps::SubSteps::Auto && asked > crate::substeps::MAX_AUTO {
            eprintln!(
                "cylflow: warning: subSteps auto: the bounds ask for {asked} sub-steps per \
                 coupling step of {} s; capped at {} (the drag's exponential step stays exact \
                 for a linear law; set subSteps to a count to go beyond)",
                crate::times::display_time(dt),
                crate::substeps::MAX_AUTO
            );
        }
    }

    /// The range taken, if the count varied.
    fn summary(&self) {
        if let Some((lo, hi)) = self.taken
            && lo != hi
        {
            eprintln!("cylflow: subSteps auto took {lo} to {hi} sub-steps per coupling step");
        }
    }
}

/// The longest coupling step the particles allow at their present speeds:
/// the one in which no particle crosses more than `max_co` cells, its cell's
/// edge the cube root of its volume and its speed the fastest point of its
/// axis, |v| + |omega| L / 2 (0: no bound, no particle moving or located).
///
/// The solver's `adjustTimeStep` takes it with its own gas Courant bound
/// (contract, "Adjustable time step"). Why a cell per coupling step: the gas
/// holds each cell's alpha, Ksl and Us of Eq. 1-2 fixed over the step, so a
/// particle that crosses more cells than that in one step deposits its drag
/// and volume at its end, skipping the cells it passed (the settling
/// column's error against the terminal velocity was 0.04 %, 0.09 % and 0.25
/// % at 0.8, 1.9 and 3.8 cells per step; the default's 4 sub-steps at
/// 0.4 cells, 0.46 %, within the seeds' 0.56-0.83 %).
///
/// `inv_edge` holds each cell's `V^(-1/3)` ([`inverse_cell_edges`]): a cube
/// root per particle and coupling step was 0.75 ms of each 7 ms step of the
/// Goldschmidt bed's 24,750 beads.
pub fn max_coupling_dt(cloud: &crate::state::Cloud, inv_edge: &[f64], max_co: f64) -> f64 {
    // The largest rate of cell crossings, 1/s.
    let rate = (0..cloud.len())
        .filter_map(|i| {
            let inv = *inv_edge.get(cloud.cell[i] as usize)?;
            let arm = 0.5 * cloud.classes.get(cloud.class[i] as usize)?.length;
            // A degenerate cell (no volume) gives no finite rate: skipped
            // rather than taken for "no bound".
            Some((cloud.vel[i].norm() + cloud.omega[i].norm() * arm) * inv)
                .filter(|r| r.is_finite())
        })
        .fold(0.0, f64::max);
    if rate > 0.0 && rate.is_finite() {
        max_co / rate
    } else {
        0.0
    }
}

/// The coupling step a fixed `subSteps n` allows an adjusting solver: n
/// sub-steps within the engine's own bounds (`rule`); infinite for `auto`,
/// which takes as many as the step needs.
pub(crate) fn sub_step_bound(
    sub_steps: crate::substeps::SubSteps,
    rule: &crate::substeps::SubStepRule,
) -> f64 {
    match sub_steps {
        crate::substeps::SubSteps::Fixed(n) if rule.rate > 0.0 => n as f64 / rule.rate,
        _ => f64::INFINITY,
    }
}

/// Each cell's inverse edge `V^(-1/3)`, for [`max_coupling_dt`].
pub fn inverse_cell_edges(mesh: &crate::mesh::Mesh) -> Vec<f64> {
    mesh.cell_volumes().iter().map(|v| 1.0 / v.cbrt()).collect()
}

/// The tighter of the particles' bound and the sub-steps' (either may be
/// none: 0 or infinite), 0 for none.
fn combined_bound(particles: f64, sub_steps: f64) -> f64 {
    let particles = if particles > 0.0 {
        particles
    } else {
        f64::INFINITY
    };
    let b = particles.min(sub_steps);
    if b.is_finite() { b } else { 0.0 }
}

/// The advice after a coupled run whose serial gas solver took at least
/// half of the wall time on a machine with more cores: the gas and the
/// particles take turns every coupling step, so while the serial solver
/// runs, the engine's other cores are idle. Decomposed over 2 ranks, the
/// riser of foam_case ran 1.7-2x faster on 2 cores (foam_case/README.md).
fn gas_decomposition_hint(gas_wait: f64, wall: f64, ranks: usize, cores: usize) -> Option<String> {
    let share = gas_wait / wall;
    (ranks <= 1 && cores >= 2 && share >= 0.5 && share.is_finite()).then(|| {
        format!(
            "the gas solver took {:.0} % of this run's wall time on one rank while the \
             machine has {cores} cores, idle meanwhile; decompose the case \
             (system/decomposeParDict, then decomposePar) and the next run starts the solver \
             on its ranks (foam_case/Allrun does)",
            100.0 * share
        )
    })
}

#[cfg(test)]
mod tests {
    use super::{combined_bound, gas_decomposition_hint};

    /// The bound told to the solver: the tighter of the two, either of which
    /// may be none (0 from the particles, infinite from `subSteps auto`).
    #[test]
    fn the_coupling_bound_is_the_tighter_one_or_none() {
        assert_eq!(combined_bound(2e-3, 3e-3), 2e-3);
        assert_eq!(combined_bound(4e-3, 3e-3), 3e-3);
        assert_eq!(combined_bound(0.0, 3e-3), 3e-3);
        assert_eq!(combined_bound(2e-3, f64::INFINITY), 2e-3);
        assert_eq!(combined_bound(0.0, f64::INFINITY), 0.0);
    }

    /// The hint: a serial solver with most of the wall time on a machine
    /// with idle cores; nothing for a decomposed solver, one core, or a
    /// run the particles dominate.
    #[test]
    fn a_serial_gas_that_dominates_on_idle_cores_is_pointed_out() {
        let hint = gas_decomposition_hint(39.3, 46.8, 0, 2).expect("a hint");
        assert!(
            hint.contains("84 %") && hint.contains("2 cores") && hint.contains("decomposePar"),
            "{hint}"
        );
        assert_eq!(gas_decomposition_hint(39.3, 46.8, 2, 2), None);
        assert_eq!(gas_decomposition_hint(39.3, 46.8, 0, 1), None);
        assert_eq!(gas_decomposition_hint(10.0, 46.8, 0, 2), None);
        assert_eq!(gas_decomposition_hint(0.0, 0.0, 0, 2), None);
    }
}
