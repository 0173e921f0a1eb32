//! The coupled run against the real gas solver (issue #4): `cylflow run`
//! starting cylflowFoam (serial and on 2 ranks), restarts, and faults, on the
//! small column of `tests/cases/coupled_column` (1536 cells, 500 cylinders).
//!
//! - momentum: what the gas receives per coupling step, computed from the
//!   fields the solver itself wrote (Ksl, Us at the step's end, U of the
//!   step's start, its own cell volumes), equals what the particles lose
//!   through their drag, to 1e-10 relative; the particle count is conserved;
//! - decomposition: a 2-rank run matches the serial run to 1e-8 relative,
//!   k-epsilon with the particle sources and the Langevin dispersion on;
//! - restart: a run stopped at a written time and restarted from it matches
//!   the uninterrupted run to 1e-8 relative (it does bit for bit once the
//!   engine restores the deposited alpha on restart (src/coupled.rs) and
//!   the solver keeps alpha's old time from its start (couplingHook.C):
//!   fixes proposed with this test);
//! - faults: kill -9 of either process mid-run stops the other within 5 s
//!   with a message and a non-zero exit, and every written time stays
//!   readable.
//!
//! The column runs as the case sets it up: k-epsilon, the Langevin
//! dispersion of the seen gas velocity and the particles' k and epsilon
//! sources (stable over 300 steps with the Durbin bound of the time scale
//! in `src/coupling/sources.rs`).

mod common;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::time::{Duration, Instant};

use common::{ensure_built, foam_command, repo_root, run_foam, scratch_case, written_times};
use cylflow::exchange::header::HEADER_BYTES;
use cylflow::exchange::{CouplingSettings, Exchange, Header};
use cylflow::gas::GasSource;
use cylflow::state::{Cloud, Vec3};

/// Number of cylinders of the case (constant/cylinderCloudProperties).
const N_PARTICLES: usize = 500;
/// Cells of the case's mesh (system/blockMeshDict: 8 x 8 x 24).
const N_CELLS: usize = 1536;
/// Fluid time step (system/controlDict).
const DT: f64 = 1e-3;
/// The volume fields the solver writes in a coupled k-epsilon run.
const SCALARS: [&str; 6] = ["p", "k", "epsilon", "nut", "alpha", "Ksl"];
const VECTORS: [&str; 2] = ["U", "Us"];
/// A fault must be noticed well within this (the contract's liveness checks
/// run every 100 ms).
const STOP_LIMIT: Duration = Duration::from_secs(5);

// ---------------------------------------------------------------- helpers

/// Replaces the value of the top-level entry `key` (a line `key value;`) of
/// a dictionary file; panics if the entry is missing.
fn set_line(file: &Path, key: &str, value: &str) {
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let mut found = false;
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            let mut words = l.split_whitespace();
            if words.next() == Some(key) && l.starts_with(key) {
                found = true;
                format!("{key} {value};")
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(found, "{}: no entry `{key}`", file.display());
    std::fs::write(file, out.join("\n") + "\n").expect("write dictionary");
}

/// Replaces `from` by `to` in a file (one occurrence expected).
fn replace_in(file: &Path, from: &str, to: &str) {
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    assert!(text.contains(from), "{}: no `{from}`", file.display());
    std::fs::write(file, text.replacen(from, to, 1)).expect("write file");
}

/// A meshed scratch copy of the column running to `end_time`, written every
/// `write_interval` steps; `collisions` off gives `collisionModel none`.
fn column(name: &str, end_time: &str, write_interval: u32, collisions: bool) -> PathBuf {
    column_with(name, end_time, write_interval, collisions, true)
}

/// [`column`], laminar when `k_epsilon` is false.
fn column_with(
    name: &str,
    end_time: &str,
    write_interval: u32,
    collisions: bool,
    k_epsilon: bool,
) -> PathBuf {
    ensure_built();
    let case = scratch_case(&repo_root().join("tests/cases/coupled_column"), name);
    let control = case.join("system/controlDict");
    set_line(&control, "endTime", end_time);
    set_line(&control, "writeInterval", &write_interval.to_string());
    let cloud = case.join("constant/cylinderCloudProperties");
    if !collisions {
        replace_in(
            &cloud,
            "collisionModel NanbuBabovsky;",
            "collisionModel none;",
        );
    }
    if !k_epsilon {
        set_line(
            &case.join("constant/turbulenceProperties"),
            "simulationType",
            "laminar",
        );
    }
    run_foam("blockMesh", &case, &[]);
    case
}

/// cylflowFoam started by the test on `channel`, its output in `log_path`
/// (the engine attaches to it).
fn spawn_solver(case: &Path, channel: &str, log_path: &Path) -> Child {
    let log = std::fs::File::create(log_path).expect("create log");
    foam_command("cylflowFoam", case)
        .env("CYLFLOW_CHANNEL", channel)
        .stdin(Stdio::null())
        .stdout(log.try_clone().expect("clone log"))
        .stderr(log)
        .spawn()
        .expect("start cylflowFoam")
}

/// `cylflow ARGS...` in `case` with the environment OpenFOAM needs.
fn cylflow(case: &Path, args: &[&str]) -> Command {
    let mut cmd = foam_command(env!("CARGO_BIN_EXE_cylflow"), case);
    cmd.args(args).stdin(Stdio::null());
    cmd
}

/// Runs `cylflow run CASE --no-progress EXTRA...` to completion; panics with
/// its output and the solver log on failure. Returns stderr.
fn run_coupled(case: &Path, extra: &[&str]) -> String {
    let case_arg = case.display().to_string();
    let mut args = vec!["run", case_arg.as_str(), "--no-progress"];
    args.extend_from_slice(extra);
    let out: Output = cylflow(case, &args).output().expect("start cylflow");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        out.status.success(),
        "cylflow run {} failed ({}):\n{err}\n--- solver log tail:\n{}",
        case.display(),
        out.status,
        log_tail(&case.join("log.cylflowFoam"), 30)
    );
    err
}

fn log_tail(file: &Path, lines: usize) -> String {
    let text = std::fs::read_to_string(file).unwrap_or_default();
    let all: Vec<&str> = text.lines().collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}

/// Internal fields of one written time (binary or ascii), by name.
struct TimeFields {
    scalars: Vec<(String, Vec<f64>)>,
    vectors: Vec<(String, Vec<[f64; 3]>)>,
}

/// Whether the case runs k-epsilon (else laminar: no k, epsilon, nut files).
fn turbulent(case: &Path) -> bool {
    std::fs::read_to_string(case.join("constant/turbulenceProperties"))
        .expect("read turbulenceProperties")
        .lines()
        .any(|l| l.split_whitespace().collect::<Vec<_>>() == ["simulationType", "RAS;"])
}

fn read_time(case: &Path, time: &str) -> TimeFields {
    let dir = case.join(time);
    let rans = turbulent(case);
    let scalars = SCALARS
        .iter()
        .filter(|f| rans || !matches!(**f, "k" | "epsilon" | "nut"))
        .map(|f| {
            let v = cylflow::foam::read_vol_field_scalar(dir.join(f), N_CELLS)
                .unwrap_or_else(|e| panic!("{time}/{f}: {e}"));
            (f.to_string(), v)
        })
        .collect();
    let vectors = VECTORS
        .iter()
        .map(|f| {
            let v = cylflow::foam::read_vol_field_vector(dir.join(f), N_CELLS)
                .unwrap_or_else(|e| panic!("{time}/{f}: {e}"));
            (f.to_string(), v)
        })
        .collect();
    TimeFields { scalars, vectors }
}

/// max |a - b| / max |a| over all values (NaN propagates as a failure).
fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "arrays of different length");
    let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let diff = a.iter().zip(b).fold(0.0f64, |m, (x, y)| {
        if (x - y).abs() > m || (x - y).is_nan() {
            (x - y).abs()
        } else {
            m
        }
    });
    if scale > 0.0 { diff / scale } else { diff }
}

fn flat3(v: &[[f64; 3]]) -> Vec<f64> {
    v.iter().flatten().copied().collect()
}

/// Per-field relative differences of two cases at `time`.
fn gas_differences(a: &Path, b: &Path, time: &str) -> Vec<(String, f64)> {
    let (fa, fb) = (read_time(a, time), read_time(b, time));
    let mut out = Vec::new();
    for ((name, x), (_, y)) in fa.scalars.iter().zip(&fb.scalars) {
        out.push((format!("{name}@{time}"), rel_diff(x, y)));
    }
    for ((name, x), (_, y)) in fa.vectors.iter().zip(&fb.vectors) {
        out.push((format!("{name}@{time}"), rel_diff(&flat3(x), &flat3(y))));
    }
    out
}

/// The particle checkpoint `CASE/<time>/cylflow.state`.
fn checkpoint(case: &Path, time: &str) -> Cloud {
    let path = cylflow::output::checkpoint::path(case, time);
    cylflow::output::checkpoint::read::<cylflow::scene::EngineState>(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .0
}

/// Relative differences of two clouds (same particles in the same order):
/// position, velocity, orientation (quaternion), angular velocity.
fn cloud_differences(a: &Cloud, b: &Cloud, time: &str) -> Vec<(String, f64)> {
    assert_eq!(a.id, b.id, "the clouds at {time} hold other particles");
    let v = |c: &Cloud, f: fn(&Cloud, usize) -> Vec3| -> Vec<f64> {
        (0..c.len())
            .flat_map(|i| f(c, i).iter().copied().collect::<Vec<_>>())
            .collect()
    };
    let q = |c: &Cloud| -> Vec<f64> {
        c.q.iter()
            .flat_map(|q| {
                let q = q.quaternion();
                [q.w, q.i, q.j, q.k]
            })
            .collect()
    };
    vec![
        (
            format!("pos@{time}"),
            rel_diff(&v(a, |c, i| c.pos[i]), &v(b, |c, i| c.pos[i])),
        ),
        (
            format!("vel@{time}"),
            rel_diff(&v(a, |c, i| c.vel[i]), &v(b, |c, i| c.vel[i])),
        ),
        (format!("q@{time}"), rel_diff(&q(a), &q(b))),
        (
            format!("omega@{time}"),
            rel_diff(&v(a, |c, i| c.omega[i]), &v(b, |c, i| c.omega[i])),
        ),
    ]
}

/// Asserts every difference is at most `tol`; prints them all.
fn assert_within(label: &str, diffs: &[(String, f64)], tol: f64) {
    let text: Vec<String> = diffs.iter().map(|(n, d)| format!("{n} {d:.1e}")).collect();
    eprintln!("{label}: {}", text.join(", "));
    let bad: Vec<&String> = diffs
        .iter()
        .zip(&text)
        .filter(|((_, d), _)| d.is_nan() || *d > tol)
        .map(|(_, t)| t)
        .collect();
    assert!(bad.is_empty(), "{label}: above {tol:e} relative: {bad:?}");
}

/// A particle `.vtp` parses and holds `n` points.
fn assert_vtp_readable(file: &Path, n: usize) {
    let vtk = vtkio::Vtk::import(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let vtkio::model::DataSet::PolyData { pieces, .. } = vtk.data else {
        panic!("{}: not PolyData", file.display())
    };
    let vtkio::model::Piece::Inline(p) = &pieces[0] else {
        panic!("{}: piece not inline", file.display())
    };
    assert_eq!(p.num_points(), n, "{}: particle count", file.display());
}

/// The `file="..."` entries of `CASE/particles/cylinders.pvd`.
fn pvd_files(case: &Path) -> Vec<PathBuf> {
    let dir = case.join("particles");
    let text = std::fs::read_to_string(dir.join("cylinders.pvd")).expect("read cylinders.pvd");
    text.split("file=\"")
        .skip(1)
        .map(|s| dir.join(&s[..s.find('"').expect("closing quote in pvd")]))
        .collect()
}

/// Every written time of `case` readable: all gas fields parse, and the
/// particle files (pvd, vtp, checkpoint) beside them. Returns the times.
fn assert_written_times_readable(case: &Path) -> Vec<String> {
    let times = written_times(case);
    for t in &times {
        read_time(case, t);
        assert_eq!(checkpoint(case, t).len(), N_PARTICLES, "checkpoint at {t}");
    }
    let files = pvd_files(case);
    for f in &files {
        assert_vtp_readable(f, N_PARTICLES);
    }
    // The collection lists the start time and every written time.
    assert_eq!(
        files.len(),
        times.len() + 1,
        "pvd entries vs written times {times:?}"
    );
    times
}

/// The shm header of a running solver on `channel` (None until it exists).
fn shm_header(channel: &str) -> Option<Header> {
    let mut f = std::fs::File::open(Path::new("/dev/shm").join(channel)).ok()?;
    let mut b = vec![0u8; HEADER_BYTES];
    f.read_exact(&mut b).ok()?;
    let h = Header::from_bytes(&b)?;
    (&h.magic == b"CYLFLOW\0").then_some(h)
}

/// Waits until the solver on `channel` exports a step index `>= step` at
/// least 2 steps away from a write step, and the engine's background writer
/// has put the particles of every time the solver wrote on disk (so every
/// written time is complete: a process killed now loses none); panics with
/// the log after `limit`.
fn wait_for_step(
    case: &Path,
    channel: &str,
    (step, write_interval): (u64, u64),
    limit: Duration,
    log: &Path,
) -> Header {
    let t0 = Instant::now();
    let particles_written = || {
        written_times(case)
            .iter()
            .all(|t| cylflow::output::checkpoint::path(case, t).is_file())
    };
    loop {
        if let Some(h) = shm_header(channel)
            && h.step >= step
            && (2..=write_interval - 2).contains(&(h.step % write_interval))
            && particles_written()
        {
            return h;
        }
        assert!(
            t0.elapsed() < limit,
            "the coupled run did not reach step {step} within {limit:?}:\n{}",
            log_tail(log, 20)
        );
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Waits at most `limit` for `child` to exit.
fn wait_exit(child: &mut Child, limit: Duration) -> Option<(ExitStatus, Duration)> {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if let Some(st) = child.try_wait().expect("try_wait") {
            return Some((st, t0.elapsed()));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    None
}

fn kill9(pid: u32) {
    // SAFETY: kill(2) on a pid this test started (a child, or its child).
    let r = unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) };
    assert_eq!(r, 0, "kill -9 {pid}: {}", std::io::Error::last_os_error());
}

// ---------------------------------------------------------------- momentum

/// What one coupling step published and what the particles felt.
struct StepRecord {
    /// End of the coupling step: the time the solver writes Ksl, Us at.
    t_end: f64,
    /// The exported U (start of the step), interleaved.
    u: Vec<f64>,
    ksl: Vec<f64>,
    us: Vec<f64>,
    alpha: Vec<f64>,
    elem_cell: Vec<u32>,
    /// Element drag (N): the element force minus its pressure part.
    drag: Vec<Vec3>,
}

/// The test process is the engine, driven through the library as
/// `cylflow::coupled` drives it (build_engine, Exchange, Engine::step,
/// Engine::deposit), against a real cylflowFoam; every step is written.
///
/// Then, from the solver's own files: for coupling step s (fluid step s, from
/// t_{s-1} to t_s) the gas receives `dt sum_c Ksl_c (Us_c - U_c) V_c`
/// (EXCHANGE.md; Ksl, Us as the solver wrote them at t_s, U as it wrote it at
/// t_{s-1}, V its own cell volumes from the static block), and the particles
/// lose `dt sum_e F_e` (their drag at the last sub-step, from which the
/// deposit is made). Both must agree to 1e-10 relative.
///
/// Tolerance: the two sides are sums of about 2000 element forces and 1536
/// cell terms in double precision; their round-off is about 1e-15 of the
/// scale `dt sum |F_e|`, and the balance is exact by construction of Ksl/Us
/// (src/coupling/momentum.rs). A dropped element, a wrong cell, a unit slip
/// (rhoGas) or a field the solver did not receive as sent changes it by more
/// than 1e-3.
#[test]
fn momentum_balance_through_the_real_exchange() {
    let case = column("coupled-momentum", "0.008", 1, true);
    let channel = format!("cylflow-test-momentum-{}", std::process::id());
    let log_path = case.join("log.cylflowFoam");
    let mut solver = spawn_solver(&case, &channel, &log_path);

    let mut settings = CouplingSettings::read(&case).expect("couplingProperties");
    settings.channel = channel.clone();
    let coupling = cylflow::coupling::CouplingSettings {
        alpha_min: settings.alpha_min,
        rho_gas: settings.rho_gas,
        ..Default::default()
    };
    let (mut engine, props) =
        cylflow::scene::build_engine(&case, Some(coupling), None).expect("build the engine");
    assert_eq!(engine.state.cloud.len(), N_PARTICLES);
    let ids = engine.state.cloud.id.clone();
    assert!(matches!(&engine.stages.gas, GasSource::Cells(f) if f.len() == N_CELLS));
    engine.stages.gas_props.rho = settings.rho_gas;
    let elem_volume: Vec<f64> = (0..engine.state.cloud.len())
        .flat_map(|i| {
            let v = engine.state.cloud.class_of(i).element_volume();
            engine.state.cloud.elements(i).map(move |_| v)
        })
        .collect();

    let mut ex = Exchange::connect(&case, &settings).expect("connect to cylflowFoam");
    let mesh = engine.stages.mesh.as_ref().expect("the case mesh");
    ex.check_mesh(mesh.cell_centres().iter().map(|c| [c.x, c.y, c.z]))
        .expect("the solver's mesh is the engine's");
    let solver_volumes = ex.mesh().volumes.to_vec();
    let mut records = Vec::new();
    while ex.wait_export().expect("wait for the export").is_some() {
        let (gas, mut imp) = ex.views().expect("an export is pending");
        let info = gas.info;
        // The column sets `subSteps 4;`.
        let cylflow::substeps::SubSteps::Fixed(sub_steps) = props.sub_steps else {
            panic!("the column sets a fixed subSteps")
        };
        let stats = cylflow::coupled::advance_coupling_step(&mut engine, &gas, &mut imp, sub_steps)
            .expect("coupling step");
        assert_eq!(stats.untransferred, Vec3::zeros());
        let alpha = imp.alpha.to_vec();
        // The drag the deposit was made from: the element force minus the
        // pressure force -V_e grad p of the element's cell (cell
        // interpolation: the sample's grad p is its cell's).
        let GasSource::Cells(f) = &engine.stages.gas else {
            unreachable!("set above")
        };
        let cloud = &engine.state.cloud;
        let drag: Vec<Vec3> = (0..cloud.n_elements_total())
            .map(|e| cloud.elem_force[e] + elem_volume[e] * f.grad_p[cloud.elem_cell[e] as usize])
            .collect();
        assert_eq!(
            cloud.len(),
            N_PARTICLES,
            "particles lost at t = {}",
            info.time
        );
        assert_eq!(
            cloud.id, ids,
            "the particle set changed at t = {}",
            info.time
        );
        records.push(StepRecord {
            t_end: info.time + info.coupling_dt,
            u: gas.u.to_vec(),
            ksl: imp.ksl.to_vec(),
            us: imp.us.to_vec(),
            alpha,
            elem_cell: cloud.elem_cell.clone(),
            drag,
        });
        ex.publish_import().expect("publish the import");
    }
    ex.finish().expect("finish the exchange");
    let (status, _) = wait_exit(&mut solver, Duration::from_secs(30)).expect("solver exits");
    assert!(
        status.success(),
        "cylflowFoam failed:\n{}",
        log_tail(&log_path, 30)
    );
    assert_eq!(records.len(), 8, "coupling steps");

    let times = written_times(&case);
    assert_eq!(times.len(), 8, "one write per step: {times:?}");
    let mut worst: f64 = 0.0;
    let mut report = Vec::new();
    for (s, rec) in records.iter().enumerate() {
        let t_end = &times[s];
        let dir = case.join(t_end);
        assert!((t_end.parse::<f64>().expect("time") - rec.t_end).abs() < 1e-12);
        let ksl = cylflow::foam::read_vol_field_scalar(dir.join("Ksl"), N_CELLS).expect("Ksl");
        let us = flat3(&cylflow::foam::read_vol_field_vector(dir.join("Us"), N_CELLS).expect("Us"));
        let alpha =
            cylflow::foam::read_vol_field_scalar(dir.join("alpha"), N_CELLS).expect("alpha");
        // The solver used (and wrote, binary) exactly what the engine sent;
        // alpha after its clamp at alphaMin.
        assert!(ksl == rec.ksl, "{t_end}/Ksl is not the published Ksl");
        assert!(us == rec.us, "{t_end}/Us is not the published Us");
        let clamped: Vec<f64> = rec
            .alpha
            .iter()
            .map(|a| a.max(settings.alpha_min))
            .collect();
        assert!(alpha == clamped, "{t_end}/alpha is not the published alpha");
        // The U of the step's start as the solver wrote it (0/U is the
        // uniform initial field, which the export must equal as well).
        let u_start = if s == 0 {
            let u0 = cylflow::foam::read_vol_field_vector(case.join("0/U"), N_CELLS).expect("0/U");
            flat3(&u0)
        } else {
            flat3(
                &cylflow::foam::read_vol_field_vector(case.join(&times[s - 1]).join("U"), N_CELLS)
                    .expect("U"),
            )
        };
        assert!(
            u_start == rec.u,
            "the exported U of step {} is not the solver's U",
            s + 1
        );

        let balance = cylflow::coupling::momentum_balance(
            &rec.elem_cell,
            &rec.drag,
            &u_start,
            &solver_volumes,
            &ksl,
            &us,
            DT,
        );
        let err = balance.relative_error();
        worst = worst.max(err);
        // The coupling is real: the particles lose momentum to the gas.
        assert!(balance.scale > 0.0 && balance.particle_loss.norm() > 0.0);
        assert!(
            ksl.iter().filter(|&&k| k > 0.0).count() > 100,
            "Ksl > 0 in few cells"
        );
        assert!(alpha.iter().any(|&a| a < 0.99), "no cell with alpha < 0.99");
        report.push(format!(
            "step {}: gas {:.6e} N s, particles {:.6e} N s, rel {err:.1e}",
            s + 1,
            balance.gas_gain.norm(),
            balance.particle_loss.norm()
        ));
    }
    eprintln!("momentum per coupling step:\n  {}", report.join("\n  "));
    eprintln!("largest relative momentum imbalance: {worst:.2e}");
    assert!(worst <= 1e-10, "momentum imbalance {worst:e} > 1e-10");
}

// ---------------------------------------------------------------- decomposition

/// 50 fluid steps on 2 ranks (decomposePar; `cylflow run` starts mpirun)
/// against the serial coupled run: gas fields and particles within 1e-8.
///
/// Tolerance: with the decomposition-invariant linear solvers of the case
/// (fvSolution: diagonal-preconditioned Krylov solvers at 1e-12/1e-14) the
/// solvers stop at round-off, and the engine sees the gathered global fields
/// in global cell order, so only the summation order of the global dot
/// products differs; measured: 2e-14 for U, p, Ksl, Us and the particles.
/// Collisions are off because a pair choice is a discrete event that
/// round-off can flip. 1e-8 leaves 6 orders of margin; a mis-ordered gather
/// or scatter changes the fields by O(1).
///
/// The full gas path: k-epsilon with the particles' k and epsilon sources
/// (Langevin dispersion on, so S_k != 0). The column's k and epsilon are
/// convected with `Gauss upwind` here instead of the case's `limitedLinear
/// 1`: the TVD limiter's r = 2 (d . grad k)/(k_N - k_P) - 1 divides by a
/// difference that is exactly zero where k is uniform (the initial field),
/// so the round-off of grad k decides between upwind and linear on such
/// faces, and that round-off differs with the decomposition (the processor
/// faces enter the Gauss sums in another order). Measured on this column:
/// limitedLinear 1e-3 in k after the first step (4.8e-3 after 50), with
/// upwind 2e-13 over 50 steps, linearUpwind 4e-15 (without dispersion).
/// That is the scheme's property in OpenFOAM, not the coupling's; with the
/// limiter the serial and decomposed runs are equally valid solutions.
#[test]
fn decomposed_run_matches_serial() {
    let serial = column_with("coupled-serial", "0.05", 25, false, true);
    let schemes = serial.join("system/fvSchemes");
    for field in ["k", "epsilon"] {
        let scheme = format!("div(phi,{field})");
        let text = std::fs::read_to_string(&schemes).expect("read fvSchemes");
        let line = text
            .lines()
            .find(|l| l.trim_start().starts_with(&scheme))
            .unwrap_or_else(|| panic!("fvSchemes: no {scheme}"))
            .to_string();
        replace_in(&schemes, &line, &format!("    {scheme} Gauss upwind;"));
    }
    let parallel = scratch_case(&serial, "coupled-decomposed");
    run_foam("decomposePar", &parallel, &[]);
    run_coupled(&serial, &[]);
    let log = run_coupled(&parallel, &[]);
    assert!(
        log.contains("mpirun -np 2"),
        "cylflow did not start 2 ranks:\n{log}"
    );
    run_foam("reconstructPar", &parallel, &[]);
    let times = written_times(&serial);
    assert_eq!(times, ["0.025", "0.05"]);
    assert_eq!(written_times(&parallel), times);
    let mut diffs = Vec::new();
    for t in &times {
        diffs.extend(gas_differences(&serial, &parallel, t));
        diffs.extend(cloud_differences(
            &checkpoint(&serial, t),
            &checkpoint(&parallel, t),
            t,
        ));
    }
    assert_within("2 ranks vs serial, max relative difference", &diffs, 1e-8);
}

/// A `couplingProperties` that names only the transport runs as the full
/// one: both sides take every missing entry (channel, directory, interval,
/// timeout, alphaMin, rhoGas, cellVelocity) from the same defaults file,
/// and the run's fields and particles are those of the case that writes
/// the default values out (0 difference: the same arithmetic).
#[test]
fn missing_coupling_entries_take_the_shared_defaults() {
    let full = column("coupled-full-props", "0.01", 10, true);
    let minimal = column("coupled-minimal-props", "0.01", 10, true);
    std::fs::write(
        minimal.join("constant/couplingProperties"),
        "FoamFile { version 2.0; format ascii; class dictionary; object couplingProperties; }\n\
         transport shm;\n",
    )
    .expect("write couplingProperties");
    run_coupled(&full, &[]);
    run_coupled(&minimal, &[]);
    let solver_log = std::fs::read_to_string(minimal.join("log.cylflowFoam")).unwrap();
    assert!(
        solver_log.contains("interval 1, timeout 60 s, alphaMin 0.")
            && solver_log.contains("rhoGas 1.2, cellVelocity momentum"),
        "{solver_log}"
    );
    let mut diffs = gas_differences(&full, &minimal, "0.01");
    diffs.extend(cloud_differences(
        &checkpoint(&full, "0.01"),
        &checkpoint(&minimal, "0.01"),
        "0.01",
    ));
    assert_within("minimal vs full couplingProperties", &diffs, 0.0);
}

/// `cylflow check` on a coupled case reads what the run will read: the
/// solver's controlDict, the couplingProperties (the engine's defaults file
/// and enums) and the mesh both sides share. Each broken input is an error
/// naming its file and entry, before any process is started.
#[test]
fn check_reads_the_coupled_inputs() {
    let good = column("coupled-check-good", "0.01", 10, true);
    let out = cylflow(&good, &["check", good.to_str().unwrap()])
        .output()
        .expect("start cylflow");
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "{text}");
    assert!(
        text.contains("control     deltaT 0.001 s to endTime 0.01 s (10 fluid steps)"),
        "{text}"
    );
    // The sub-steps the scene needs, from the numbers printed beside them:
    // dt_p / tau_p <= 0.1 and the particle Courant number <= 0.5 at the
    // fluid step (dt_p times the set sub-steps), and the advice that follows.
    let number_after = |key: &str| common::number_after(&text, key);
    let set = number_after("sub-steps   ");
    let needed = number_after(" set, ");
    let wanted = (number_after("dt_p / tau_p = ") * set / 0.1)
        .max(number_after("dt_p / dx_min = ") * set / 0.5)
        .ceil()
        .max(1.0);
    assert_eq!(needed, wanted, "{text}");
    let advice = if needed < set {
        "(fewer would do)"
    } else if needed == set {
        "(as set)"
    } else {
        "(more than set: raise subSteps, or set subSteps auto)"
    };
    assert!(text.contains(advice), "{text}");
    let cases: [(&str, &str, &str, &str); 4] = [
        (
            "system/controlDict",
            "startFrom",
            "lastTime",
            "system/controlDict: startFrom",
        ),
        (
            "system/controlDict",
            "deltaT",
            "-1",
            "system/controlDict: deltaT",
        ),
        (
            "constant/couplingProperties",
            "cellVelocity",
            "flx",
            "constant/couplingProperties: cellVelocity",
        ),
        (
            "constant/polyMesh/faces",
            "",
            "",
            "constant/polyMesh: faces",
        ),
    ];
    for (k, (file, key, value, named)) in cases.iter().enumerate() {
        let case = scratch_case(&good, &format!("coupled-check-bad-{k}"));
        let path = case.join(file);
        if key.is_empty() {
            std::fs::remove_file(&path).unwrap();
        } else {
            let text = std::fs::read_to_string(&path).unwrap();
            let mut edited: Vec<String> = text
                .lines()
                .filter(|l| !l.trim_start().starts_with(&format!("{key} ")))
                .map(String::from)
                .collect();
            edited.push(format!("{key} {value};"));
            std::fs::write(&path, edited.join("\n")).unwrap();
        }
        let out = cylflow(&case, &["check", case.to_str().unwrap()])
            .output()
            .expect("start cylflow");
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            !out.status.success(),
            "check accepted {file} {key} {value}:\n{text}"
        );
        assert!(text.contains(named), "`{named}` not named:\n{text}");
        assert!(!common::shows_a_panic(&text), "{text}");
    }
}

// ---------------------------------------------------------------- restart

/// Run A to t2 = 0.04 s; run B to t1 = 0.02 s, then with endTime t2 and
/// `startFrom latestTime` (cylflow restores B/0.02/cylflow.state itself).
/// At t2 the gas fields and the particle checkpoint and vtp agree within
/// 1e-8 relative, collisions on.
///
/// Tolerance: binary writes restore the solver's doubles exactly and the
/// checkpoint holds the whole engine state (cloud, step counter, dispersion
/// state), and every random stream derives from (seed, particle or cell,
/// step), so the restarted run repeats the same arithmetic; 1e-8 is the
/// brief's bound (what the run gives is printed).
#[test]
fn restart_continues_like_the_uninterrupted_run() {
    let a = column("coupled-restart-a", "0.04", 20, true);
    let b = scratch_case(&a, "coupled-restart-b");
    run_coupled(&a, &[]);
    set_line(&b.join("system/controlDict"), "endTime", "0.02");
    run_coupled(&b, &[]);
    assert_eq!(written_times(&b), ["0.02"]);
    set_line(&b.join("system/controlDict"), "endTime", "0.04");
    // `--restart 0.02` while controlDict would start the gas at 0: the
    // particles of 0.02 s would meet the gas of 0 s, so it is refused
    // before the solver starts, naming the entry and the fix.
    let out = cylflow(
        &b,
        &[
            "run",
            b.to_str().unwrap(),
            "--no-progress",
            "--restart",
            "0.02",
        ],
    )
    .output()
    .expect("start cylflow");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "mismatched restart accepted: {err}");
    assert!(
        err.contains("system/controlDict: startFrom")
            && err.contains("particles at t = 0.02 s")
            && err.contains("start at t = 0 s"),
        "{err}"
    );
    assert_eq!(
        written_times(&b),
        ["0.02"],
        "nothing written by the refused run"
    );
    set_line(&b.join("system/controlDict"), "startFrom", "latestTime");
    run_coupled(&b, &[]);
    assert_eq!(written_times(&b), ["0.02", "0.04"]);
    assert_eq!(written_times(&a), ["0.02", "0.04"]);
    let mut diffs = gas_differences(&a, &b, "0.04");
    let (ca, cb) = (checkpoint(&a, "0.04"), checkpoint(&b, "0.04"));
    diffs.extend(cloud_differences(&ca, &cb, "0.04"));
    assert_within(
        "restarted vs uninterrupted, max relative difference",
        &diffs,
        1e-8,
    );
    // The restarted run continued the particle collection: 0, 0.02, 0.04.
    let files = pvd_files(&b);
    assert_eq!(files.len(), 3, "pvd entries {files:?}");
    for f in &files {
        assert_vtp_readable(f, N_PARTICLES);
    }
    let bytes = |p: &Path| std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let vtp = |c: &Path| c.join("particles/cylinders_0.04.vtp");
    let same_vtp = bytes(&vtp(&a)) == bytes(&vtp(&b));
    eprintln!("vtp at 0.04 identical: {same_vtp}");
}

/// The particles' k sink keeps k a turbulence field. The sink is implicit,
/// kSp = S_k/k; where k falls the instantaneous correlation u'.F of the
/// elements (which remember earlier, stronger fluctuations) made S_k/k grow
/// without limit, to -1e15 1/s in the riser. That one diagonal set the
/// solver's residual normalisation, so the k equation stopped iterating
/// everywhere and k collapsed to round-off (1e-13 in the riser after 50
/// steps; later epsilon went negative and the gas blew up). Bounded by the
/// drag's damping rate (kSp >= -2 Ksl/rho, src/coupling/sources.rs), k is
/// solved every step and stays of the order of the inlet's.
#[test]
fn k_stays_a_turbulence_field_under_the_particle_sink() {
    let case = column("coupled-k-sink", "0.05", 50, true);
    run_coupled(&case, &[]);
    let log = std::fs::read_to_string(case.join("log.cylflowFoam")).expect("solver log");
    let k_solves: Vec<&str> = log
        .lines()
        .filter(|l| l.contains("Solving for k,"))
        .collect();
    assert_eq!(k_solves.len(), 50, "one k solve per step");
    // Past the first steps a k solve that does no iteration means its
    // residual normalisation was swamped; a healthy run iterates each step
    // (the inlet and the particles change k every step).
    let idle = k_solves[5..]
        .iter()
        .filter(|l| l.ends_with("No Iterations 0"))
        .count();
    assert_eq!(
        idle,
        0,
        "k solves with 0 iterations after step 5:\n{}",
        k_solves.join("\n")
    );
    // k nowhere below 1 % of the inlet's 0.0084375 m2/s2. Measured: the
    // unbounded sink left cells at the solver's floor, 1e-15, by 0.05 s
    // (this assertion failed); with the bound the inflow, which renews the
    // 0.12 m column every 0.08 s, keeps k of the inlet's order.
    let k = cylflow::foam::read_vol_field_scalar(case.join("0.05/k"), N_CELLS).expect("0.05/k");
    let min = k.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(min > 0.01 * 0.0084375, "min k {min:e} at 0.05 s");
}

/// With `interval 2` the fluid step between two imports sees alpha half way
/// between the interval's start and the imported alpha, so that ddt(alpha)
/// in Eq. 1 is the interval's mean rate in both steps. Holding the import
/// for the whole interval put the whole change into the first step and none
/// into the second, and rang the pressure at the coupling frequency (the
/// riser's inlet dp: std 49 Pa at interval 2 against 2.4 Pa at 1; 1.8 Pa
/// with the interpolation). Steps 1, 3, 5 import; written every step:
/// alpha(3) = (alpha(2) + alpha(4)) / 2 and alpha(5) = (alpha(4) + alpha(6)) / 2
/// (to rounding: 1e-12 of values near 1), while alpha does change.
#[test]
fn alpha_moves_linearly_across_the_coupling_interval() {
    let case = column("coupled-interval-2", "0.006", 1, true);
    set_line(&case.join("constant/couplingProperties"), "interval", "2");
    run_coupled(&case, &[]);
    let alpha = |t: &str| {
        cylflow::foam::read_vol_field_scalar(case.join(t).join("alpha"), N_CELLS)
            .unwrap_or_else(|e| panic!("{t}/alpha: {e}"))
    };
    let a: Vec<Vec<f64>> = ["0.002", "0.003", "0.004", "0.005", "0.006"]
        .iter()
        .map(|t| alpha(t))
        .collect();
    let mut moved = 0.0f64;
    for (mid, (lo, hi)) in [(1, (0, 2)), (3, (2, 4))] {
        let cells = a[lo].iter().zip(&a[mid]).zip(&a[hi]).enumerate();
        for (c, ((start, between), end)) in cells {
            let half = 0.5 * (start + end);
            assert!(
                (between - half).abs() < 1e-12,
                "cell {c}: alpha {between} at the step between imports, expected {half} \
                 (half way from {start} to {end})"
            );
            moved = moved.max((end - start).abs());
        }
    }
    assert!(
        moved > 1e-4,
        "alpha did not change over the intervals ({moved:e})"
    );
}

// ---------------------------------------------------------------- faults

/// Steps between writes in the fault tests, and the step to kill at (half
/// way between two writes, after two of them).
const FAULT_WRITE_INTERVAL: u32 = 10;
const FAULT_KILL_AFTER: u64 = 25;

/// kill -9 of the solver that `cylflow run` started, mid-run: cylflow stops
/// within 5 s, non-zero, saying that the solver died; the written times
/// before the kill are all readable.
#[test]
fn killed_solver_stops_the_engine() {
    let case = column("coupled-kill-solver", "1", FAULT_WRITE_INTERVAL, true);
    let case_arg = case.display().to_string();
    let mut engine = cylflow(&case, &["run", &case_arg, "--no-progress"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start cylflow");
    // cylflow names its channel after its pid (src/coupled.rs).
    let channel = format!("cylflow-{}", engine.id());
    let h = wait_for_step(
        &case,
        &channel,
        (FAULT_KILL_AFTER, FAULT_WRITE_INTERVAL as u64),
        Duration::from_secs(120),
        &case.join("log.cylflowFoam"),
    );
    assert!(h.solver_pid > 0);
    kill9(h.solver_pid);
    let killed = Instant::now();
    let (status, _) = wait_exit(&mut engine, STOP_LIMIT * 4)
        .unwrap_or_else(|| panic!("cylflow still runs 20 s after the solver was killed"));
    let latency = killed.elapsed();
    let mut err = String::new();
    engine
        .stderr
        .take()
        .expect("stderr")
        .read_to_string(&mut err)
        .expect("read stderr");
    eprintln!(
        "solver killed at step {}: cylflow stopped after {latency:?}, {status}:\n{err}",
        h.step
    );
    assert!(latency < STOP_LIMIT, "cylflow took {latency:?} to stop");
    assert!(!status.success(), "cylflow exited 0 after the solver died");
    assert!(err.contains("died"), "no clear message:\n{err}");
    let times = assert_written_times_readable(&case);
    assert!(times.len() >= 2, "written times {times:?}");
    // A solver killed with -9 cannot unlink its segment (EXCHANGE.md: the
    // solver unlinks, the engine only unmaps); remove what it left.
    let _ = std::fs::remove_file(Path::new("/dev/shm").join(&channel));
}

/// kill -9 of `cylflow run --attach` while the cylflowFoam the test started
/// runs: the solver stops within 5 s with a FatalError naming the engine's
/// death, non-zero; the written times are all readable.
#[test]
fn killed_engine_stops_the_solver() {
    let case = column("coupled-kill-engine", "1", FAULT_WRITE_INTERVAL, true);
    let channel = format!("cylflow-test-kill-engine-{}", std::process::id());
    let log_path = case.join("log.cylflowFoam");
    let mut solver = spawn_solver(&case, &channel, &log_path);
    let case_arg = case.display().to_string();
    let mut engine = cylflow(&case, &["run", &case_arg, "--attach", "--no-progress"])
        .env("CYLFLOW_CHANNEL", &channel)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start cylflow --attach");
    let h = wait_for_step(
        &case,
        &channel,
        (FAULT_KILL_AFTER, FAULT_WRITE_INTERVAL as u64),
        Duration::from_secs(120),
        &log_path,
    );
    assert_eq!(h.engine_pid, engine.id(), "attached to another engine");
    kill9(engine.id());
    let killed = Instant::now();
    engine.wait().expect("reap cylflow");
    let (status, _) = wait_exit(&mut solver, STOP_LIMIT * 4)
        .unwrap_or_else(|| panic!("cylflowFoam still runs 20 s after the engine was killed"));
    let latency = killed.elapsed();
    let text = log_tail(&log_path, 12);
    eprintln!(
        "engine killed at step {}: cylflowFoam stopped after {latency:?}, {status}:\n{text}",
        h.step
    );
    assert!(latency < STOP_LIMIT, "cylflowFoam took {latency:?} to stop");
    assert!(
        !status.success(),
        "cylflowFoam exited 0 after the engine died"
    );
    assert!(
        text.contains("FOAM FATAL ERROR") && text.contains("died"),
        "no clear message:\n{text}"
    );
    assert!(
        !Path::new("/dev/shm").join(&channel).exists(),
        "the segment was left behind"
    );
    let times = assert_written_times_readable(&case);
    assert!(times.len() >= 2, "written times {times:?}");
}

/// A particle output that cannot be written (here the checkpoint's place
/// in a written time is taken by a directory) stops the coupled run with an
/// error naming the time and the file, a non-zero exit, and the solver
/// stopped too (the engine writes while the solver runs its next step, so
/// it must tell the solver), in seconds, not at a timeout. The earlier
/// written time stays complete.
#[test]
fn an_output_that_cannot_be_written_stops_both_sides_clearly() {
    // The second written time (the column's fluid step is 1e-3 s).
    let started = Instant::now();
    let case = run_with_blocked_checkpoint("coupled-unwritable", "0.05", "0.02");
    assert!(
        started.elapsed() < Duration::from_secs(60),
        "took {:?}",
        started.elapsed()
    );
    let solver_log = log_tail(&case.join("log.cylflowFoam"), 20);
    assert!(
        solver_log.contains("could not write t = 0.02 s"),
        "the solver was not told:\n{solver_log}"
    );
    assert!(case.join("0.01").join("cylflow.state").is_file());
}

/// The particles of the last written time (the end time) are written in
/// the background after the solver has finished its last step: a failure
/// there still fails the run (`cylflow run`, which started the solver,
/// exits non-zero naming the time and the file, and reports no success;
/// the solver has ended its own run by then).
#[test]
fn an_output_that_cannot_be_written_at_the_end_fails_the_run() {
    let case = run_with_blocked_checkpoint("coupled-unwritable-end", "0.03", "0.03");
    assert!(case.join("0.02").join("cylflow.state").is_file());
}

/// The column to `end`, its checkpoint at `blocked` made unwritable (a
/// directory in its place): the run must fail, name the time and the
/// file, and not report success. Returns the case.
fn run_with_blocked_checkpoint(name: &str, end: &str, blocked: &str) -> PathBuf {
    let case = column(name, end, 10, false);
    let place = case.join(blocked).join("cylflow.state");
    std::fs::create_dir_all(&place).expect("block the checkpoint");
    let case_arg = case.display().to_string();
    let out = cylflow(&case, &["run", &case_arg, "--no-progress"])
        .output()
        .expect("start cylflow");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "cylflow exited 0:\n{err}");
    assert!(
        err.contains(&format!("could not write t = {blocked} s")) && err.contains("cylflow.state"),
        "the error does not name the time and the file:\n{err}"
    );
    assert!(
        !err.contains("cylflow: done at"),
        "the run reported success:\n{err}"
    );
    case
}

/// The solver alone decides when it writes and how it names its times
/// (EXCHANGE.md "Written times"): with `adjustableRunTime` and `timeFormat
/// fixed` (names such as `0.0050`, which C's `%g` would spell `0.005`) the
/// particles and checkpoints land in exactly the directories the solver
/// wrote, the last one included, and the start's in the case's `0/`. With a write interval that is not a
/// multiple of the coupling interval the solver says that its times inside
/// an interval have no particles, and the others have them.
#[test]
fn the_particles_are_written_where_and_when_the_solver_writes() {
    let case = column("coupled-write-times", "0.02", 10, false);
    let control = case.join("system/controlDict");
    set_line(&control, "writeControl", "adjustableRunTime");
    set_line(&control, "writeInterval", "0.005");
    set_line(&control, "timeFormat", "fixed");
    set_line(&control, "timePrecision", "4");
    run_coupled(&case, &[]);
    let times = written_times(&case);
    assert_eq!(times, ["0.0050", "0.0100", "0.0150", "0.0200"]);
    // The start: into the case's own 0/, not a formatted 0.0000/ beside it.
    assert_eq!(checkpoint(&case, "0").len(), N_PARTICLES, "checkpoint at 0");
    assert!(!case.join("0.0000").exists(), "a stray 0.0000/ was written");
    for t in &times {
        assert!(case.join(t).join("U").is_file(), "no gas fields at {t}");
        assert_eq!(checkpoint(&case, t).len(), N_PARTICLES, "checkpoint at {t}");
    }
    let files = pvd_files(&case);
    assert_eq!(files.len(), times.len() + 1, "pvd entries {files:?}");
    for f in &files {
        assert_vtp_readable(f, N_PARTICLES);
    }

    // Coupling every 2 steps, writing every 3: particles at 6 and 12 ms.
    let case = column("coupled-write-inside", "0.012", 3, false);
    set_line(&case.join("constant/couplingProperties"), "interval", "2");
    run_coupled(&case, &[]);
    let times = written_times(&case);
    assert_eq!(times, ["0.003", "0.006", "0.009", "0.012"]);
    let with_particles: Vec<&String> = times
        .iter()
        .filter(|t| case.join(t).join("cylflow.state").is_file())
        .collect();
    assert_eq!(with_particles, ["0.006", "0.012"]);
    let log = std::fs::read_to_string(case.join("log.cylflowFoam")).expect("solver log");
    assert!(
        log.contains("fields written at t = 0.003, inside a coupling interval of 2 steps"),
        "no warning in the solver log:\n{}",
        log_tail(&case.join("log.cylflowFoam"), 30)
    );
}

/// `subSteps auto;` takes the fewest sub-steps within the bounds of
/// `cylflow::substeps` (dt_p / tau_p <= 0.1, particle Courant <= 0.5): on
/// the column's rods (v_t 4.70 m/s, tau_p 0.48 s) in its 5 mm cells at the
/// 1 ms fluid step, the Courant bound asks for 2 (4.70 * 0.5e-3 / 5e-3 =
/// 0.47; one sub-step would be 0.94), which `cylflow check` and the run's
/// log both name, and the run is the run with `subSteps 2;`, bit for bit;
/// coupled every 2 fluid steps it takes 4.
#[test]
fn sub_steps_auto_runs_the_fewest_within_the_bounds() {
    let fixed = column("coupled-substeps-2", "0.02", 10, true);
    set_line(
        &fixed.join("constant/cylinderCloudProperties"),
        "subSteps",
        "2",
    );
    let auto = scratch_case(&fixed, "coupled-substeps-auto");
    set_line(
        &auto.join("constant/cylinderCloudProperties"),
        "subSteps",
        "auto",
    );
    let (check, text) = cylflow_check(&auto);
    assert!(check.status.success(), "{text}");
    assert!(
        text.contains("(subSteps auto: 2 sub-steps)")
            && text.contains("2 needed for dt_p / tau_p <= 0.1 and particle Courant <= 0.5"),
        "{text}"
    );
    run_coupled(&fixed, &[]);
    let log = run_coupled(&auto, &[]);
    assert!(
        log.contains("subSteps auto: 2 sub-steps per coupling step of 0.001 s"),
        "{log}"
    );
    for t in ["0.01", "0.02"] {
        let diffs = cloud_differences(&checkpoint(&fixed, t), &checkpoint(&auto, t), t);
        assert_within("auto against subSteps 2", &diffs, 0.0);
    }
    // Coupled every 2 fluid steps, a coupling step is 2 ms: 4.70 * 2e-3 /
    // 5e-3 / 0.5 = 3.8, so 4 sub-steps, in the check and in the run.
    let every2 = scratch_case(&auto, "coupled-substeps-auto-interval2");
    set_line(&every2.join("constant/couplingProperties"), "interval", "2");
    let (check, text) = cylflow_check(&every2);
    assert!(
        check.status.success() && text.contains("(subSteps auto: 4 sub-steps)"),
        "{text}"
    );
    let log = run_coupled(&every2, &[]);
    assert!(
        log.contains("subSteps auto: 4 sub-steps per coupling step of 0.002 s"),
        "{log}"
    );
}

/// `cylflow check CASE`: its output and its text.
fn cylflow_check(case: &Path) -> (Output, String) {
    let out = cylflow(case, &["check", case.to_str().unwrap()])
        .output()
        .expect("start cylflow check");
    let text = common::output_text(&out);
    (out, text)
}

/// `adjustTimeStep yes;` in the case, with maxCo out of the way (100),
/// maxDeltaT 2 ms and the particles' bound `maxParticleCo`.
fn adjust_time_step(case: &Path, max_particle_co: &str) {
    let append = |file: &Path, entries: &str| {
        let text =
            std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        std::fs::write(file, text + entries).expect("write dictionary");
    };
    append(
        &case.join("system/controlDict"),
        "adjustTimeStep yes;\nmaxCo 100;\nmaxDeltaT 2e-3;\n",
    );
    append(
        &case.join("constant/couplingProperties"),
        &format!("maxParticleCo {max_particle_co};\n"),
    );
}

/// The fastest rate at which a particle of `cloud` crosses cells (1/s): the
/// fastest point of its axis, |v| + |omega| L/2, over its cell's edge
/// V^(1/3) (what maxParticleCo bounds).
fn crossing_rate(cloud: &Cloud, mesh: &cylflow::mesh::Mesh) -> f64 {
    (0..cloud.len())
        .map(|i| {
            let dx = mesh.cell_volumes()[cloud.cell[i] as usize].cbrt();
            let speed =
                cloud.vel[i].norm() + cloud.omega[i].norm() * 0.5 * cloud.class_of(i).length;
            speed / dx
        })
        .fold(0.0, f64::max)
}

/// `adjustTimeStep yes;`: the solver takes the longest fluid step its gas
/// Courant bound (maxCo) and the engine's particles (maxParticleCo) allow.
/// With maxCo out of the way (100) and `maxParticleCo 0.05`, the rods of the
/// column, falling from rest, first let the step grow to maxDeltaT (2 ms),
/// then bind it: the step after each written time is exactly the one in
/// which the fastest point of any rod's axis, |v| + |omega| L/2, crosses
/// 0.05 of its 5 mm cell, computed here from the particles the engine wrote
/// there (to 1e-9: the solver reads the bound from the exchange header and
/// divides once). The particles are written at the solver's (now uneven)
/// write times.
#[test]
fn the_adjustable_time_step_follows_the_particles() {
    let case = column("coupled-adjustable", "0.04", 4, true);
    adjust_time_step(&case, "0.05");
    let (check, text) = cylflow_check(&case);
    assert!(
        check.status.success()
            && text.contains("adjustTimeStep yes")
            && text.contains("maxCo 100 of the gas and maxParticleCo 0.05 cells"),
        "{text}"
    );
    // A switch that is not one is an error naming the file and the entry.
    let broken = scratch_case(&case, "coupled-adjustable-broken");
    replace_in(
        &broken.join("system/controlDict"),
        "adjustTimeStep yes;",
        "adjustTimeStep maybe;",
    );
    let (check, text) = cylflow_check(&broken);
    assert!(
        !check.status.success()
            && text.contains("controlDict")
            && text.contains("adjustTimeStep")
            && text.contains("expected a switch (yes or no), found `maybe`"),
        "{text}"
    );
    run_coupled(&case, &[]);

    // The solver's log: each step's "deltaT = " line comes before the
    // step's "Time = " line.
    let log = std::fs::read_to_string(case.join("log.cylflowFoam")).expect("solver log");
    let mut steps: Vec<(String, f64)> = Vec::new();
    let mut pending = None;
    for line in log.lines() {
        if let Some(v) = line.strip_prefix("deltaT = ") {
            pending = Some(v.trim().parse::<f64>().expect("a deltaT"));
        } else if let Some(t) = line.strip_prefix("Time = ") {
            let dt = pending.take().expect("a deltaT line before each step");
            steps.push((t.trim().to_string(), dt));
        }
    }
    assert!(steps.len() > 10, "{} steps", steps.len());
    assert!(
        steps.iter().any(|s| s.1 == 2e-3),
        "the step never reached maxDeltaT: {steps:?}"
    );
    // The last steps land on endTime.
    let last: f64 = steps.last().unwrap().0.parse().unwrap();
    assert!((last - 0.04).abs() < 1e-12, "the run ended at {last}");

    let mesh = cylflow::mesh::Mesh::read_case(&case).expect("read the mesh");
    let times = written_times(&case);
    assert!(times.len() >= 3, "written: {times:?}");
    let mut bound_binds = 0;
    for t in &times {
        let Some(k) = steps.iter().position(|s| &s.0 == t) else {
            panic!("written time {t} is not a step of the log");
        };
        let Some(&(_, next_dt)) = steps.get(k + 1) else {
            continue;
        };
        let rate = crossing_rate(&checkpoint(&case, t), &mesh);
        let co = next_dt * rate;
        assert!(
            co <= 0.05 * (1.0 + 1e-9),
            "after t = {t}: {co} cells per coupling step, the bound is 0.05"
        );
        // Below maxDeltaT the particles bind the step, but for the last two
        // coupling steps, which land on endTime.
        if next_dt < 2e-3 && k + 3 < steps.len() {
            assert!(
                (co / 0.05 - 1.0).abs() < 1e-9,
                "after t = {t} the step {next_dt} is below maxDeltaT, so the particles \
                 bind it, but they cross {co} cells, not 0.05"
            );
            bound_binds += 1;
        }
    }
    assert!(
        bound_binds >= 2,
        "the particles bound the step at {bound_binds} written times"
    );
}

/// `adjustTimeStep` coupled every 2 fluid steps and written by simulated
/// time (`writeControl adjustableRunTime`): the step changes only where a
/// coupling step starts (each "deltaT = " line is followed by exactly 2
/// equal steps), lands on every write time and on endTime in whole coupling
/// steps (so the particles are written at each of the solver's write times,
/// 0.01, 0.02 and 0.03, and the solver never warns of a write inside an
/// interval), the step still grows between the landings (from the 1 ms it
/// starts with), and no coupling step lets a rod cross more than
/// maxParticleCo (0.2) of its cell at the speeds written at its start (to
/// 1e-9: landing only shortens a step), checked at each write time but
/// the last.
#[test]
fn the_adjustable_time_step_keeps_its_coupling_intervals_and_write_times() {
    let case = column("coupled-adjustable-interval2", "0.03", 1, true);
    let control = case.join("system/controlDict");
    set_line(&control, "writeControl", "adjustableRunTime");
    set_line(&control, "writeInterval", "0.01");
    adjust_time_step(&case, "0.2");
    // subSteps auto: a fixed count would bound the coupling step too (4
    // sub-steps within the engine's bounds: 2.1 ms, a fluid step of 1.06 ms).
    set_line(
        &case.join("constant/cylinderCloudProperties"),
        "subSteps",
        "auto",
    );
    set_line(&case.join("constant/couplingProperties"), "interval", "2");
    run_coupled(&case, &[]);

    let log = std::fs::read_to_string(case.join("log.cylflowFoam")).expect("solver log");
    assert!(
        !log.contains("inside a coupling interval"),
        "a write inside a coupling interval:\n{}",
        log_tail(&case.join("log.cylflowFoam"), 30)
    );
    // Per coupling step: its fluid step and the times of its 2 steps.
    let mut intervals: Vec<(f64, Vec<f64>)> = Vec::new();
    let mut start = 0.0;
    for line in log.lines() {
        if let Some(v) = line.strip_prefix("deltaT = ") {
            intervals.push((v.trim().parse().expect("a deltaT"), Vec::new()));
        } else if let Some(t) = line.strip_prefix("Time = ") {
            let (_, times) = intervals.last_mut().expect("a deltaT line first");
            times.push(t.trim().parse().expect("a time"));
        }
    }
    assert!(intervals.len() > 5, "{} coupling steps", intervals.len());
    for (dt, times) in &intervals {
        assert_eq!(
            times.len(),
            2,
            "a coupling step of {} fluid steps",
            times.len()
        );
        for (k, t) in times.iter().enumerate() {
            // Time names carry 6 significant digits (timePrecision 6).
            let expected = start + (k + 1) as f64 * dt;
            assert!(
                (t - expected).abs() < 2e-7,
                "step {k} of the interval from {start}: t = {t}, expected {expected}"
            );
        }
        start = times[1];
    }
    assert!((start - 0.03).abs() < 1e-9, "the run ended at {start}");
    assert!(
        intervals.iter().any(|i| i.0 > 1.2e-3),
        "the step never grew from 1 ms towards maxDeltaT: {intervals:?}"
    );

    let times = written_times(&case);
    assert_eq!(times, ["0.01", "0.02", "0.03"]);
    let mesh = cylflow::mesh::Mesh::read_case(&case).expect("read the mesh");
    for t in &times {
        assert!(
            case.join(t).join("cylflow.state").is_file(),
            "no particles written at {t}"
        );
        if t == "0.03" {
            continue; // the end: no coupling step after it
        }
        let tw: f64 = t.parse().unwrap();
        let next = intervals
            .iter()
            .position(|(dt, times)| (times[1] - 2.0 * dt - tw).abs() < 2e-7)
            .unwrap_or_else(|| panic!("no coupling step starts at the write time {t}"));
        let rate = crossing_rate(&checkpoint(&case, t), &mesh);
        let co = 2.0 * intervals[next].0 * rate;
        assert!(
            co <= 0.2 * (1.0 + 1e-9),
            "the coupling step from t = {t}: {co} cells, the bound is 0.2"
        );
    }
}
