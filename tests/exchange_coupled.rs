//! The exchange with the real cylflowFoam, through the real shared-memory and
//! file transports (issue #2). The test process is the engine peer: it spawns
//! cylflowFoam, connects with `cylflow::exchange::Exchange` and feeds
//! prescribed particle fields each coupling step.
//!
//! Physics (each in shm and file mode), against analytic results:
//! (a) uniform Ksl, Us = 0 in a periodic box: the exact Euler-implicit decay;
//! (b) a drag zone in a slip-walled channel: the pressure drop equals the
//!     zone's drag per cross-section;
//! (c) a uniform constant alpha < 1 with Ksl = 0 gives the alpha = 1 flow.
//!
//! Faults, both directions, serial and in 2-rank runs: silent, wrong, failing
//! and killed engines make cylflowFoam stop with a clear FatalError; a killed
//! or absent solver makes the engine's wait end with `Error::Coupling`.

mod common;

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use common::{ensure_built, foam_command, repo_root, run_foam, scratch_case};
use cylflow::error::Error;
use cylflow::exchange::header::{HEADER_BYTES, Header, IMPORT_PER_CELL};
use cylflow::exchange::{CouplingSettings, Exchange, Transport};

/// Set in a child test process that must act as the engine peer (the value is
/// the case directory); the channel comes in `CYLFLOW_CHANNEL`.
const PEER_ENV: &str = "CYLFLOW_EXCHANGE_TEST_PEER";
/// Printed by the peer child once it has answered its steps.
const PEER_MARK: &str = "CYLFLOW-TEST-PEER-ANSWERED";

/// Kinematic conversion of the cases' couplingProperties.
const RHO_GAS: f64 = 1.2;
/// Time step of all test cases (system/controlDict).
const DT: f64 = 1e-3;

// ---------------------------------------------------------------- helpers

/// One prepared scratch case and its unique channel.
struct Run {
    case: PathBuf,
    channel: String,
    transport: Transport,
    ranks: usize,
}

impl Run {
    /// Copies `tests/cases/<src>` to a scratch case, writes its
    /// couplingProperties, meshes it (and decomposes it for 2 ranks).
    fn new(
        src: &str,
        name: &str,
        transport: Transport,
        interval: u32,
        timeout_s: f64,
        ranks: usize,
    ) -> Run {
        ensure_built();
        let case = scratch_case(&repo_root().join("tests").join("cases").join(src), name);
        let transport_word = match transport {
            Transport::Shm => "shm",
            Transport::File => "file",
            Transport::None => "none",
        };
        std::fs::write(
            case.join("constant").join("couplingProperties"),
            format!(
                "FoamFile\n{{\n    version 2.0;\n    format ascii;\n    class dictionary;\n    \
                 location \"constant\";\n    object couplingProperties;\n}}\n\
                 transport {transport_word};\nchannel cylflow;\ndirectory \"coupling\";\n\
                 interval {interval};\ntimeout {timeout_s};\nalphaMin 0.3;\nrhoGas {RHO_GAS};\n"
            ),
        )
        .expect("write couplingProperties");
        run_foam("blockMesh", &case, &[]);
        if ranks > 1 {
            run_foam("decomposePar", &case, &["-force"]);
        }
        let channel = format!("cylflow_test_{name}_{}", std::process::id());
        Run {
            case,
            channel,
            transport,
            ranks,
        }
    }

    /// The engine's settings: the case's, with this run's channel and a
    /// generous connect time-out (the solver may start slowly on a loaded
    /// machine; the solver's own time-out is the one under test).
    fn engine_settings(&self) -> CouplingSettings {
        let mut s = CouplingSettings::read(&self.case).expect("read couplingProperties");
        s.channel = self.channel.clone();
        s.timeout = Duration::from_secs(60);
        s
    }

    fn connect(&self) -> Exchange {
        Exchange::connect(&self.case, &self.engine_settings()).expect("engine connects")
    }

    /// Starts cylflowFoam (serial, or mpirun -np 2) with its log in the case.
    fn spawn_solver(&self) -> Solver {
        let log_path = self.case.join("log.cylflowFoam");
        let log = File::create(&log_path).expect("create log");
        let log2 = log.try_clone().expect("clone log");
        let mut cmd = if self.ranks == 1 {
            foam_command("cylflowFoam", &self.case)
        } else {
            let exe = repo_root().join("build").join("bin").join("cylflowFoam");
            let mut c = foam_command("mpirun", &self.case);
            c.args(["-np", &self.ranks.to_string(), "--oversubscribe"])
                .arg(exe)
                .arg("-parallel");
            c
        };
        let child = cmd
            .env("CYLFLOW_CHANNEL", &self.channel)
            .stdin(Stdio::null())
            .stdout(Stdio::from(log))
            .stderr(Stdio::from(log2))
            .spawn()
            .expect("spawn cylflowFoam");
        Solver {
            child,
            log: log_path,
            shm: (self.transport == Transport::Shm)
                .then(|| PathBuf::from("/dev/shm").join(&self.channel)),
        }
    }
}

/// A running cylflowFoam; killed (and its segment removed) if the test ends
/// early.
struct Solver {
    child: Child,
    log: PathBuf,
    shm: Option<PathBuf>,
}

impl Solver {
    /// Waits at most `limit` for the exit; panics with the log if it hangs.
    fn wait(&mut self, limit: Duration) -> (ExitStatus, String, Duration) {
        let t = Instant::now();
        loop {
            if let Some(st) = self.child.try_wait().expect("try_wait") {
                return (st, self.log(), t.elapsed());
            }
            if t.elapsed() > limit {
                let _ = self.child.kill();
                let _ = self.child.wait();
                panic!("cylflowFoam did not exit within {limit:?}:\n{}", self.log());
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Waits for a clean exit.
    fn wait_success(&mut self) -> String {
        let (st, log, _) = self.wait(Duration::from_secs(120));
        assert!(st.success(), "cylflowFoam failed:\n{log}");
        log
    }

    fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }
}

impl Drop for Solver {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
        if let Some(p) = &self.shm {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// Largest |a - b| over the largest |b|: a relative error that does not blow
/// up where a field passes through zero (the pressure at the outlet).
fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    diff / scale
}

// ------------------------------------------------------- (a) box decay

/// (a) Uniform Ksl with Us = 0 in a fully periodic 4x4x4 box, laminar, with
/// uniform initial velocity U0: U stays uniform (no gradients, no pressure),
/// so Eq. 2 reduces to alpha dU/dt = -Ksl/rhoGas U, and cylflowFoam's Euler
/// implicit step gives exactly u_(n+1) = u_n / (1 + dt Ksl/(alpha rhoGas)).
/// Ksl changes every coupling step (20 s kg/m3/s) and is held over the
/// interval of 2 fluid steps; alpha = 0.6 checks that the drag divides by
/// alpha. The tolerance 1e-10 relative is round-off of 20 steps with the
/// linear solvers converged to 1e-14 (the relation itself is exact).
fn periodic_box_decay(transport: Transport, name: &str) {
    let run = Run::new("exchange_box", name, transport, 2, 20.0, 1);
    let mut solver = run.spawn_solver();
    let mut ex = run.connect();
    // The static block: a 4x4x4 blockMesh grid of 1 cm cells (x fastest).
    assert_eq!(ex.n_cells(), 64);
    ex.check_mesh((0..64).map(|c| {
        let (i, j, k) = (c % 4, (c / 4) % 4, c / 16);
        [
            0.01 * (i as f64 + 0.5),
            0.01 * (j as f64 + 0.5),
            0.01 * (k as f64 + 0.5),
        ]
    }))
    .expect("the solver's centres are the analytic grid's");
    assert!(ex.mesh().volumes.iter().all(|v| (v - 1e-6).abs() < 1e-18));

    let alpha = 0.6;
    let mut u = [1.0, 0.5, -0.25];
    let mut worst = 0.0f64;
    let mut steps = 0;
    while let Some(exp) = ex.wait_export().expect("export") {
        let s = exp.info.seq;
        assert_eq!(exp.info.step, 2 * (s - 1), "time index of step {s}");
        assert_eq!(exp.info.interval, 2);
        assert!((exp.info.coupling_dt - 2.0 * DT).abs() < 1e-15);
        assert!((exp.info.time - exp.info.step as f64 * DT).abs() < 1e-12);
        assert_eq!(exp.info.rho_gas, RHO_GAS);
        assert!(!exp.info.turbulent);
        for cell in exp.u3() {
            for d in 0..3 {
                worst = worst.max((cell[d] - u[d]).abs() / u[d].abs());
            }
        }
        assert!(exp.nu.iter().all(|&nu| nu == 1.5e-5));
        let ksl = 20.0 * s as f64;
        let (_, imp) = ex.views().expect("pending");
        imp.alpha.fill(alpha);
        imp.ksl.fill(ksl);
        imp.us.fill(0.0);
        ex.publish_import().expect("publish");
        for _ in 0..2 {
            for c in &mut u {
                *c /= 1.0 + DT * ksl / (alpha * RHO_GAS);
            }
        }
        steps = s;
    }
    ex.finish().expect("finish");
    solver.wait_success();
    assert_eq!(steps, 10, "20 fluid steps at interval 2");
    // The decay over the run is large (a factor ~20), so a missing or
    // misplaced factor would show up far above the tolerance.
    assert!(u[0] < 0.1, "{u:?}");
    eprintln!("(a) {name}: max relative error of U vs the Euler relation = {worst:e}");
    assert!(worst < 1e-10, "max relative error {worst:e}");
}

#[test]
fn periodic_box_drag_decay_shm() {
    periodic_box_decay(Transport::Shm, "exchange_decay_shm");
}

#[test]
fn periodic_box_drag_decay_file() {
    periodic_box_decay(Transport::File, "exchange_decay_file");
}

// ------------------------------------------------ (b) drag zone pressure drop

/// (b) A drag zone in a 2D channel (0.2 m x 0.02 m, 80 x 4 cells, slip walls,
/// inlet 0.5 m/s, outlet p = 0): Ksl = 12 kg/m3/s with Us = (0.1, 0, 0) in
/// the cells with 0.08 < x < 0.12 m, zero elsewhere. With no wall shear the
/// steady momentum balance of the zone is Delta p A = integral of
/// Ksl/rhoGas (U - Us) dV (kinematic p), so the pressure drop between the
/// cells just upstream and just downstream of the zone must equal that
/// integral over the cross-section A. 1% is the tolerance; what is
/// left is the first-order error of the cell-centred velocity correction
/// U = HbyA - rAU grad p (the default `cellVelocity momentum`) at the
/// zone's two edges, where the drag jumps: 1.6% with 5 mm cells, 0.74% with
/// the 2.5 mm cells used here (0.026% with `cellVelocity flux`).
fn drag_zone_pressure_drop(transport: Transport, name: &str, ranks: usize) {
    let run = Run::new("exchange_channel", name, transport, 1, 20.0, ranks);
    let mut solver = run.spawn_solver();
    let mut ex = run.connect();
    let n = ex.n_cells();
    let centres: Vec<[f64; 3]> = bytemuck::cast_slice(ex.mesh().centres).to_vec();
    let volumes = ex.mesh().volumes.to_vec();
    let in_zone: Vec<bool> = centres.iter().map(|c| c[0] > 0.08 && c[0] < 0.12).collect();
    let nz = in_zone.iter().filter(|&&z| z).count();
    let ny = 4;
    let x_up = centres
        .iter()
        .map(|c| c[0])
        .filter(|&x| x < 0.08)
        .fold(f64::MIN, f64::max);
    let x_down = centres
        .iter()
        .map(|c| c[0])
        .filter(|&x| x > 0.12)
        .fold(f64::MAX, f64::min);
    assert_eq!((n, nz), (320, 64), "80 x 4 cells, 16 columns in the zone");
    let (ksl, us) = (12.0, 0.1);
    let area = 0.02 * 0.01;
    let mut history = Vec::new();
    while let Some(exp) = ex.wait_export().expect("export") {
        // Pressure drop between the columns next to the zone (x = 0.0775 and
        // x = 0.1225 m), and the zone's drag per cross-section.
        let column = |x: f64| {
            let cells: Vec<usize> = (0..n)
                .filter(|&i| (centres[i][0] - x).abs() < 1e-9)
                .collect();
            assert_eq!(cells.len(), ny);
            cells.iter().map(|&i| exp.p[i]).sum::<f64>() / ny as f64
        };
        let dp = column(x_up) - column(x_down);
        let drag: f64 = (0..n)
            .filter(|&i| in_zone[i])
            .map(|i| ksl / RHO_GAS * (exp.u[3 * i] - us) * volumes[i])
            .sum::<f64>()
            / area;
        history.push((dp, drag));
        let (_, imp) = ex.views().expect("pending");
        for (i, &z) in in_zone.iter().enumerate() {
            imp.ksl[i] = if z { ksl } else { 0.0 };
            imp.us[3 * i] = if z { us } else { 0.0 };
        }
        ex.publish_import().expect("publish");
    }
    ex.finish().expect("finish");
    solver.wait_success();
    assert_eq!(history.len(), 40);
    let (dp, drag) = history[39];
    let (dp_prev, _) = history[38];
    let err = (dp - drag).abs() / drag;
    // With the face velocity, which continuity fixes at the inlet's 0.5 m/s:
    // 10 /s * (0.5 - 0.1) m/s * 0.04 m = 0.16 m2/s2.
    let err_flux = (dp - 0.16).abs() / 0.16;
    eprintln!(
        "(b) {name}: pressure drop {dp:.9} m2/s2, zone drag / area {drag:.9}, relative \
         error {err:e} (vs 0.16 from the face velocity: {err_flux:e}); change over the last \
         step {:e}",
        (dp - dp_prev).abs() / dp
    );
    assert!(
        (dp - dp_prev).abs() / dp < 1e-6,
        "not steady: {dp_prev} -> {dp}"
    );
    assert!(err < 0.01, "relative error {err}");
    assert!(
        err_flux < 0.01,
        "relative error {err_flux} vs the face velocity"
    );
}

#[test]
fn drag_zone_pressure_drop_shm() {
    drag_zone_pressure_drop(Transport::Shm, "exchange_dragzone_shm", 1);
}

#[test]
fn drag_zone_pressure_drop_file() {
    drag_zone_pressure_drop(Transport::File, "exchange_dragzone_file", 1);
}

/// The same in a 2-rank run: the zone is chosen by global cell centres, so a
/// wrong gather/scatter order would move it and change the pressure drop.
#[test]
fn drag_zone_pressure_drop_two_ranks_shm() {
    drag_zone_pressure_drop(Transport::Shm, "exchange_dragzone_np2", 2);
}

// ---------------------------------------------- (c) constant alpha invariance

/// Runs the no-slip duct (impulsive start: developing boundary layers) with
/// uniform alpha and no drag; returns the exported (U, p) of every step.
fn duct_history(transport: Transport, name: &str, alpha: f64) -> Vec<(Vec<f64>, Vec<f64>)> {
    let run = Run::new("exchange_duct", name, transport, 1, 20.0, 1);
    let mut solver = run.spawn_solver();
    let mut ex = run.connect();
    let mut history = Vec::new();
    while let Some(exp) = ex.wait_export().expect("export") {
        history.push((exp.u.to_vec(), exp.p.to_vec()));
        let (_, mut imp) = ex.views().expect("pending");
        imp.reset();
        imp.alpha.fill(alpha);
        ex.publish_import().expect("publish");
    }
    ex.finish().expect("finish");
    solver.wait_success();
    history
}

/// (c) With alpha uniform and constant in space and time and Ksl = 0, every
/// term of Eq. 1-2 carries the same factor alpha (ddt(alpha U), div(alpha phi
/// U), alpha nu, alpha grad p; ddt(alpha) = 0), so U and p equal the alpha = 1
/// solution. alpha = 0.7 is not a power of 2, so the scaling is not exact in
/// floating point: 1e-10 relative (to each field's maximum) is round-off
/// after 20 steps with the linear solvers converged to 1e-14.
fn constant_alpha_invariance(transport: Transport, tag: &str) {
    let reference = duct_history(transport, &format!("exchange_alpha1_{tag}"), 1.0);
    let scaled = duct_history(transport, &format!("exchange_alpha07_{tag}"), 0.7);
    assert_eq!(reference.len(), 20);
    assert_eq!(scaled.len(), 20);
    let (mut eu, mut ep) = (0.0f64, 0.0f64);
    // Step 1 exports the initial fields; from step 2 on they are solutions.
    for ((u1, p1), (ua, pa)) in reference.iter().zip(&scaled).skip(1) {
        eu = eu.max(rel_err(ua, u1));
        ep = ep.max(rel_err(pa, p1));
    }
    // The flow is not trivial: the final pressure drop is well above zero.
    let p_last = &reference[19].1;
    assert!(p_last.iter().cloned().fold(0.0, f64::max) > 1e-3);
    eprintln!("(c) {tag}: max relative difference alpha 0.7 vs 1: U {eu:e}, p {ep:e}");
    assert!(eu < 1e-10 && ep < 1e-10, "U {eu:e}, p {ep:e}");
}

#[test]
fn constant_alpha_gives_the_alpha_one_flow_shm() {
    constant_alpha_invariance(Transport::Shm, "shm");
}

#[test]
fn constant_alpha_gives_the_alpha_one_flow_file() {
    constant_alpha_invariance(Transport::File, "file");
}

// ------------------------------------------------------------------ faults

/// What the engine peer does wrong.
#[derive(Clone, Copy, Debug)]
enum Fault {
    /// Never connects.
    NeverConnects,
    /// Connects, receives step 1, never answers.
    StopsAnswering,
    /// Answers step 1 correctly, then puts `value` into `field` at `cell`.
    BadValue {
        field: &'static str,
        cell: usize,
        value: f64,
    },
    /// File mode: answers step 1 with an import file 8 bytes short.
    ShortFile,
    /// Answers 2 steps from a child process that is then killed with -9.
    Killed,
    /// Calls `Exchange::fail` at step 2.
    Fails,
}

/// The solver's time-out in the fault runs (the issue asks for 2 s).
const FAULT_TIMEOUT: f64 = 2.0;

fn fault_run(name: &str, fault: Fault, transport: Transport, ranks: usize) {
    if let Ok(case) = std::env::var(PEER_ENV) {
        // We are the peer child of a `Killed` run.
        peer_child(Path::new(&case));
        return;
    }
    // 5 coupling steps, far more than any fault needs.
    let run = Run::new("exchange_box", name, transport, 4, FAULT_TIMEOUT, ranks);
    let mut solver = run.spawn_solver();
    // When the fault happened: the solver's reaction is timed from here.
    let mut t0 = Instant::now();
    let expect_in_log: String;
    let mut ex: Option<Exchange> = None;
    // Far beyond any reaction time: a hang fails the test with the log.
    let mut limit = Duration::from_secs(60);
    match fault {
        Fault::NeverConnects => {
            expect_in_log = format!("no answer from the engine within {FAULT_TIMEOUT} s");
            // The time-out plus start-up (mpirun included), never a hang.
            limit = Duration::from_secs(30);
        }
        Fault::StopsAnswering => {
            let mut e = run.connect();
            assert!(e.wait_export().expect("step 1").is_some());
            t0 = Instant::now();
            expect_in_log = format!("no answer from the engine within {FAULT_TIMEOUT} s");
            ex = Some(e);
        }
        Fault::BadValue { field, cell, value } => {
            let mut e = run.connect();
            answer(&mut e, 1);
            assert!(e.wait_export().expect("step 2").is_some());
            let imp = e.import_mut();
            let target = match field {
                "alpha" => &mut imp.alpha[cell],
                "Ksl" => &mut imp.ksl[cell],
                "kSp" => &mut imp.ksp[cell],
                other => panic!("no such test field {other}"),
            };
            *target = value;
            t0 = Instant::now();
            e.publish_import().expect("publish");
            expect_in_log = format!("imported field {field}: cell {cell} ");
            // The engine hears that the solver stopped: its next wait ends
            // with an Error::Coupling, in a serial run with the solver's
            // message. (In a 2-rank run cylflowFoam's other rank may abort
            // the master before it has written status 3 and the message,
            // a race on the solver side; then the engine reports the death.)
            let err = e.wait_export().expect_err("solver failed");
            assert!(matches!(err, Error::Coupling(_)), "{err}");
            let text = err.to_string();
            if ranks == 1 {
                assert!(text.contains(&expect_in_log), "{err}");
            } else {
                assert!(
                    text.contains(&expect_in_log) || text.contains("peer died"),
                    "{err}"
                );
            }
        }
        Fault::ShortFile => {
            let mut e = run.connect();
            assert!(e.wait_export().expect("step 1").is_some());
            let n = e.n_cells();
            let mut h = Header::for_file(n, IMPORT_PER_CELL);
            h.engine_seq = 1;
            let block = vec![0.0f64; IMPORT_PER_CELL * n - 1];
            let path = e.location().join("import.1.bin");
            let tmp = e.location().join("import.1.bin.tmp");
            let mut bytes = h.as_bytes().to_vec();
            bytes.extend_from_slice(bytemuck::cast_slice(&block));
            std::fs::write(&tmp, &bytes).expect("write tmp");
            std::fs::rename(&tmp, &path).expect("rename");
            t0 = Instant::now();
            expect_in_log = format!(
                "import.1.bin: size {} bytes, expected {}",
                bytes.len(),
                HEADER_BYTES + 8 * IMPORT_PER_CELL * n
            );
            ex = Some(e);
        }
        Fault::Killed => {
            let mut peer = Command::new(std::env::current_exe().expect("test exe"))
                .args([name, "--exact", "--nocapture", "--test-threads=1"])
                .env(PEER_ENV, &run.case)
                .env("CYLFLOW_CHANNEL", &run.channel)
                .stdout(Stdio::piped())
                .stderr(Stdio::inherit())
                .spawn()
                .expect("spawn peer");
            let out = peer.stdout.take().expect("peer stdout");
            let mut answered = false;
            for line in BufReader::new(out).lines() {
                if line.expect("peer line").contains(PEER_MARK) {
                    answered = true;
                    break;
                }
            }
            assert!(answered, "the peer child ended without answering");
            peer.kill().expect("kill -9 the peer");
            t0 = Instant::now();
            peer.wait().expect("reap the peer");
            expect_in_log = "peer died".into();
            // Detection within the 100 ms liveness check, not the time-out.
            limit = Duration::from_secs(20);
        }
        Fault::Fails => {
            let mut e = run.connect();
            answer(&mut e, 1);
            assert!(e.wait_export().expect("step 2").is_some());
            t0 = Instant::now();
            e.fail("particle engine: lost a particle in cell 3 (test)");
            expect_in_log =
                "the particle engine failed: particle engine: lost a particle in cell 3".into();
        }
    }
    let (st, log, _) = solver.wait(limit);
    let took = t0.elapsed();
    drop(ex);
    assert!(!st.success(), "cylflowFoam should have failed:\n{log}");
    assert!(log.contains("FOAM FATAL ERROR"), "no FatalError:\n{log}");
    assert!(
        log.contains(&expect_in_log),
        "expected '{expect_in_log}' in the log:\n{log}"
    );
    eprintln!("{name}: cylflowFoam stopped {took:?} after the fault with '{expect_in_log}'");
    if matches!(fault, Fault::NeverConnects | Fault::StopsAnswering) {
        // Not before the configured time-out.
        assert!(took >= Duration::from_secs_f64(FAULT_TIMEOUT), "{took:?}");
    }
    if let Transport::Shm = transport {
        // The solver unlinks its segment on the way out (done or error).
        assert!(
            !Path::new("/dev/shm").join(&run.channel).exists(),
            "segment left behind"
        );
    }
}

/// Answers coupling step `s` with the no-particle state.
fn answer(ex: &mut Exchange, s: u64) {
    let exp = ex.wait_export().expect("export").expect("not done");
    assert_eq!(exp.info.seq, s);
    ex.import_mut().reset();
    ex.publish_import().expect("publish");
}

/// The peer child of a `Killed` run: answers 2 steps, says so, then waits to
/// be killed (it gives up by itself after 60 s).
fn peer_child(case: &Path) {
    let mut settings = CouplingSettings::read(case).expect("peer settings");
    // The solver's time-out is under test, not ours: be patient with a
    // solver slowed down by a loaded machine.
    settings.timeout = Duration::from_secs(60);
    let mut ex = Exchange::connect(case, &settings).expect("peer connects");
    answer(&mut ex, 1);
    answer(&mut ex, 2);
    println!("{PEER_MARK}");
    std::thread::sleep(Duration::from_secs(60));
}

macro_rules! fault_tests {
    ($($name:ident: $fault:expr, $transport:ident, $ranks:expr;)*) => {
        $(
            #[test]
            fn $name() {
                fault_run(stringify!($name), $fault, Transport::$transport, $ranks);
            }
        )*
    };
}

const NAN_KSL: Fault = Fault::BadValue {
    field: "Ksl",
    cell: 5,
    value: f64::NAN,
};
const ALPHA_ABOVE_ONE: Fault = Fault::BadValue {
    field: "alpha",
    cell: 37,
    value: 1.5,
};

fault_tests! {
    fault_engine_never_connects_shm: Fault::NeverConnects, Shm, 1;
    fault_engine_never_connects_file: Fault::NeverConnects, File, 1;
    fault_engine_stops_answering_shm: Fault::StopsAnswering, Shm, 1;
    fault_engine_stops_answering_file: Fault::StopsAnswering, File, 1;
    fault_nan_ksl_shm: NAN_KSL, Shm, 1;
    fault_nan_ksl_file: NAN_KSL, File, 1;
    fault_alpha_above_one_shm: ALPHA_ABOVE_ONE, Shm, 1;
    fault_alpha_above_one_file: ALPHA_ABOVE_ONE, File, 1;
    fault_positive_ksp_shm: Fault::BadValue { field: "kSp", cell: 63, value: 0.5 }, Shm, 1;
    fault_short_import_file: Fault::ShortFile, File, 1;
    fault_engine_killed_shm: Fault::Killed, Shm, 1;
    fault_engine_killed_file: Fault::Killed, File, 1;
    fault_engine_fails_shm: Fault::Fails, Shm, 1;
    fault_engine_fails_file: Fault::Fails, File, 1;
    fault_np2_engine_never_connects_shm: Fault::NeverConnects, Shm, 2;
    fault_np2_engine_stops_answering_file: Fault::StopsAnswering, File, 2;
    fault_np2_nan_ksl_shm: NAN_KSL, Shm, 2;
    fault_np2_alpha_above_one_file: ALPHA_ABOVE_ONE, File, 2;
    fault_np2_short_import_file: Fault::ShortFile, File, 2;
    fault_np2_engine_killed_shm: Fault::Killed, Shm, 2;
    fault_np2_engine_killed_file: Fault::Killed, File, 2;
}

// --------------------------------------------- the engine's side of faults

/// The solver is killed with -9 after answering 2 steps: the engine's wait
/// must end with `Error::Coupling` ("peer died") within 5 s, by the liveness
/// check (at most every 100 ms), long before the 60 s time-out. In a serial
/// run the solver is our unreaped child (a zombie): that must count as dead.
fn solver_killed(transport: Transport, name: &str, ranks: usize) {
    // 20 steps at interval 1: the run is far from over when it is killed.
    let run = Run::new("exchange_box", name, transport, 1, 20.0, ranks);
    let mut solver = run.spawn_solver();
    let mut ex = run.connect();
    answer(&mut ex, 1);
    answer(&mut ex, 2);
    let pid = ex.solver_pid();
    assert_ne!(pid, 0);
    let t = Instant::now();
    if ranks == 1 {
        assert_eq!(pid, solver.child.id());
        solver.child.kill().expect("kill -9 cylflowFoam");
    } else {
        // The master rank (not mpirun) talks to us: kill it.
        // SAFETY: plain kill(2) of a pid we just read.
        let rc = unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) };
        assert_eq!(rc, 0, "kill -9 master rank {pid}");
    }
    let err = loop {
        match ex.wait_export() {
            Err(e) => break e,
            // The export of step 3 may already have been published.
            Ok(Some(_)) => {
                ex.import_mut().reset();
                ex.publish_import().expect("publish");
            }
            Ok(None) => panic!("a killed solver cannot finish"),
        }
    };
    let took = t.elapsed();
    eprintln!("{name}: engine wait ended after {took:?}: {err}");
    assert!(matches!(err, Error::Coupling(_)), "{err}");
    assert!(err.to_string().contains("peer died"), "{err}");
    assert!(took < Duration::from_secs(5), "{took:?}");
    drop(ex);
    let (st, _, _) = solver.wait(Duration::from_secs(30));
    assert!(!st.success());
}

#[test]
fn engine_detects_killed_solver_shm() {
    solver_killed(Transport::Shm, "exchange_solverkill_shm", 1);
}

#[test]
fn engine_detects_killed_solver_file() {
    solver_killed(Transport::File, "exchange_solverkill_file", 1);
}

#[test]
fn engine_detects_killed_solver_np2_shm() {
    solver_killed(Transport::Shm, "exchange_solverkill_np2", 2);
}

/// No solver at all: the connect ends with the time-out error of the
/// contract after `timeout` (2 s here), in both transports.
#[test]
fn engine_times_out_when_the_solver_never_starts() {
    for transport in [Transport::Shm, Transport::File] {
        let case = repo_root()
            .join("target")
            .join("test-cases")
            .join(format!("exchange_nosolver_{transport:?}"));
        let _ = std::fs::remove_dir_all(&case);
        std::fs::create_dir_all(&case).expect("case dir");
        let settings = CouplingSettings {
            transport,
            channel: format!("cylflow_test_nosolver_{}", std::process::id()),
            timeout: Duration::from_secs(2),
            ..CouplingSettings::default()
        };
        let t = Instant::now();
        let err = Exchange::connect(&case, &settings)
            .err()
            .expect("no solver");
        let took = t.elapsed();
        assert!(matches!(err, Error::Coupling(_)), "{err}");
        assert!(
            err.to_string().contains(
                "no answer from cylflowFoam within 2 s (timeout in constant/couplingProperties)"
            ),
            "{err}"
        );
        // One back-off step (<= 10 ms) past the time-out, plus scheduling.
        assert!(
            took >= Duration::from_secs(2) && took < Duration::from_secs(3),
            "{took:?}"
        );
    }
}
