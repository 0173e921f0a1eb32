//! Cost of one exchange (export + import) with the real cylflowFoam, beside
//! the cost of one solver step on the same mesh. Run by scripts/bench_exchange
//! (`cargo bench --bench exchange -- [cells...] [--subtract|--no-subtract]`);
//! prints a table.
//!
//! Case. A laminar lid-driven cube cavity (blockMesh, m^3 cells) runs S fluid
//! steps with the engine (this process) answering every export at once with a
//! full no-particle import block (alpha = 1, Ksl = 0).
//!
//! Main figures: measured inside the solver. With coupling interval 1 (an
//! exchange before every step) the couplingHook times its side of every
//! exchange with the wall clock and its CPU clock and logs, at the end, means
//! over the exchanges after the first (warm-up): export (gather + publish),
//! import (read, check, scatter, clamp, Kd, the solver's alphaf/phi update),
//! waiting for this process, and the fluid step without the exchange over the
//! same steps. Own work / step is the ratio of two clocks of one run, which
//! load on the machine shifts far less than either figure. Each run is repeated and the minimum of each figure
//! taken (other load only ever adds time).
//!
//! Engine: this process's work per exchange (reading U, writing all 9 import
//! arrays, publishing), median over the exchanges of a run.
//!
//! Subtraction (the earlier method, kept for comparison, on by default up to
//! 3e5 cells): the same case also runs with interval S (one exchange only);
//! with T the wall time from the first export's arrival to the solver's done,
//! one exchange = (T_1 - T_S) / (S - 1). Two runs whose linear solvers do not
//! iterate identically on a loaded machine make it a poor estimate.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

use cylflow::exchange::{CouplingSettings, Exchange, Transport};

/// The couplingHook's timing summary of one run (ms).
#[derive(Clone, Copy, Debug)]
struct HookTiming {
    export: f64,
    import: f64,
    own: f64,
    own_cpu: f64,
    waiting: f64,
    step: f64,
    step_cpu: f64,
}

/// One measured run.
struct RunTimes {
    /// First export's arrival to the solver's done.
    total: Duration,
    /// Engine work per exchange (export read to import published), median.
    engine: Duration,
    /// The solver's own timing (runs with more than one exchange).
    hook: Option<HookTiming>,
    exports: usize,
}

/// One row of the table.
struct Row {
    cells: usize,
    transport: Transport,
    hook: HookTiming,
    engine: f64,
    /// Subtraction method: (exchange wall, step wall) in ms.
    subtraction: Option<(f64, f64)>,
}

fn main() {
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let force_subtract = raw.iter().any(|a| a == "--subtract");
    let no_subtract = raw.iter().any(|a| a == "--no-subtract");
    // cargo bench adds its own `--bench`: every other dash argument is ignored.
    let args: Vec<&String> = raw.iter().filter(|a| !a.starts_with('-')).collect();
    let sizes: Vec<usize> = if args.is_empty() {
        vec![10_000, 100_000, 1_000_000]
    } else {
        args.iter()
            .map(|a| {
                a.parse::<f64>()
                    .unwrap_or_else(|_| panic!("cell count expected, got '{a}'"))
                    as usize
            })
            .collect()
    };
    common::ensure_built();
    let load_before = load_average();
    let mut rows = Vec::new();
    for &target in &sizes {
        let m = (target as f64).cbrt().round() as usize;
        let n = m * m * m;
        // Fewer steps and repeats on the big meshes (a 1e6-cell step takes seconds).
        let (steps, repeats) = match n {
            0..=30_000 => (20, 5),
            30_001..=300_000 => (10, 3),
            _ => (5, 1),
        };
        let subtract = !no_subtract && (force_subtract || n <= 300_000);
        let case = make_case(m, steps);
        eprintln!("bench: {n} cells ({m}^3), {steps} steps, {repeats} repeats");
        for transport in [Transport::Shm, Transport::File] {
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for _ in 0..repeats {
                a.push(run(&case, transport, 1));
                if subtract {
                    b.push(run(&case, transport, steps as u32));
                }
            }
            assert!(a.iter().all(|r| r.exports == steps));
            assert!(b.iter().all(|r| r.exports == 1));
            let hooks: Vec<HookTiming> = a
                .iter()
                .map(|r| {
                    r.hook
                        .expect("the hook's timing of a run of several exchanges")
                })
                .collect();
            let min =
                |f: &dyn Fn(&HookTiming) -> f64| hooks.iter().map(f).fold(f64::INFINITY, f64::min);
            let hook = HookTiming {
                export: min(&|h| h.export),
                import: min(&|h| h.import),
                own: min(&|h| h.own),
                own_cpu: min(&|h| h.own_cpu),
                waiting: min(&|h| h.waiting),
                step: min(&|h| h.step),
                step_cpu: min(&|h| h.step_cpu),
            };
            let wall = |v: &[RunTimes]| {
                v.iter()
                    .map(|r| r.total.as_secs_f64())
                    .fold(f64::INFINITY, f64::min)
            };
            let subtraction = subtract.then(|| {
                (
                    1e3 * (wall(&a) - wall(&b)) / (steps - 1) as f64,
                    1e3 * wall(&b) / steps as f64,
                )
            });
            let engine = a
                .iter()
                .map(|r| r.engine.as_secs_f64())
                .fold(f64::INFINITY, f64::min);
            rows.push(Row {
                cells: n,
                transport,
                hook,
                engine: 1e3 * engine,
                subtraction,
            });
        }
    }
    print_table(&rows, load_before, load_average());
}

fn print_table(rows: &[Row], load_before: String, load_after: String) {
    println!();
    println!(
        "Measured in cylflowFoam (ms per exchange or per fluid step, minimum over the repeats):"
    );
    println!(
        "{:>8} | {:>4} | {:>7} | {:>7} | {:>8} | {:>8} | {:>8} | {:>9} | {:>9} | {:>8} | {:>8} | {:>7}",
        "cells",
        "mode",
        "export",
        "import",
        "own",
        "own CPU",
        "waiting",
        "step",
        "step CPU",
        "own/step",
        "CPU/CPU",
        "engine"
    );
    println!("{}", "-".repeat(124));
    for r in rows {
        let h = &r.hook;
        println!(
            "{:>8} | {:>4} | {:>7.3} | {:>7.3} | {:>8.3} | {:>8.3} | {:>8.3} | {:>9.2} | {:>9.2} | {:>7.2}% | {:>7.2}% | {:>7.3}",
            r.cells,
            mode(r.transport),
            h.export,
            h.import,
            h.own,
            h.own_cpu,
            h.waiting,
            h.step,
            h.step_cpu,
            100.0 * h.own / h.step,
            100.0 * h.own_cpu / h.step_cpu,
            r.engine
        );
    }
    println!(
        "\nexport: gather U p grad(p) k epsilon nu + publish (file mode: write + fsync + rename);\n\
         import: read + check + scatter + clamp + Kd + alphaf/phi update; own = export + import (wall), own CPU its CPU time;\n\
         waiting: the solver waiting for the engine's answer; step: one fluid step without the exchange;\n\
         own/step: wall over wall; CPU/CPU: the same in CPU time (less sensitive to other load);\n\
         engine: this process's work per exchange (read U, write the import block, publish).\n\
         target: own/step <= 5 % in shm mode at 1e5 cells."
    );
    if rows.iter().any(|r| r.subtraction.is_some()) {
        println!(
            "\nSubtraction method (earlier estimate, wall, (T_1 - T_S) / (S - 1) beside T_S / S;\n\
             two separate runs, whose difference other load on the machine easily swamps):"
        );
        for r in rows {
            if let Some((exch, step)) = r.subtraction {
                println!(
                    "{:>8} | {:>4} | exchange {:>8.2} ms | step {:>8.2} ms | {:>6.2}%",
                    r.cells,
                    mode(r.transport),
                    exch,
                    step,
                    100.0 * exch / step
                );
            }
        }
    }
    println!("\nload average (1, 5, 15 min): before {load_before}, after {load_after}");
}

fn mode(t: Transport) -> String {
    format!("{t:?}").to_lowercase()
}

/// The first three fields of /proc/loadavg (how busy the machine was).
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

/// A laminar lid-driven cube cavity of m^3 cells (Re = 100, Courant 0.5)
/// that runs `steps` time steps (the mesh is kept between invocations).
fn make_case(m: usize, steps: usize) -> PathBuf {
    let case = common::repo_root()
        .join("target")
        .join("bench-exchange")
        .join(format!("cavity{m}"));
    for d in ["0", "constant", "system"] {
        std::fs::create_dir_all(case.join(d)).expect("case dirs");
    }
    let head = |class: &str, obj: &str| {
        format!(
            "FoamFile\n{{\n    version 2.0;\n    format ascii;\n    class {class};\n    object {obj};\n}}\n"
        )
    };
    let dt = 0.5 * 0.1 / m as f64;
    let end = steps as f64 * dt;
    let files = [
        (
            "system/controlDict",
            format!(
                "{}application cylflowFoam;\nstartFrom startTime;\nstartTime 0;\nstopAt endTime;\n\
                 endTime {end};\ndeltaT {dt};\nwriteControl timeStep;\nwriteInterval 1000000;\n\
                 writeFormat binary;\nwritePrecision 17;\nwriteCompression off;\ntimeFormat general;\n\
                 timePrecision 9;\nrunTimeModifiable false;\n\
                 DebugSwitches {{ couplingHook 1; }}\n",
                head("dictionary", "controlDict")
            ),
        ),
        (
            "system/blockMeshDict",
            format!(
                "{}convertToMeters 0.1;\nvertices ((0 0 0) (1 0 0) (1 1 0) (0 1 0) (0 0 1) (1 0 1) \
                 (1 1 1) (0 1 1));\nblocks (hex (0 1 2 3 4 5 6 7) ({m} {m} {m}) simpleGrading (1 1 1));\n\
                 boundary (\n lid {{ type wall; faces ((3 7 6 2)); }}\n walls {{ type wall; faces \
                 ((0 4 7 3) (1 2 6 5) (0 1 5 4) (0 3 2 1) (4 5 6 7)); }}\n);\n",
                head("dictionary", "blockMeshDict")
            ),
        ),
        (
            "system/fvSchemes",
            format!(
                "{}ddtSchemes {{ default Euler; }}\ngradSchemes {{ default Gauss linear; }}\n\
                 divSchemes {{ default none; div(phi,U) Gauss linear;\n \
                 div(((alpha*nuEff)*dev2(T(grad(U))))) Gauss linear;\n \
                 div((nuEff*dev2(T(grad(U))))) Gauss linear; }}\n\
                 laplacianSchemes {{ default Gauss linear corrected; }}\n\
                 interpolationSchemes {{ default linear; }}\nsnGradSchemes {{ default corrected; }}\n",
                head("dictionary", "fvSchemes")
            ),
        ),
        (
            "system/fvSolution",
            format!(
                "{}solvers {{\n p {{ solver GAMG; smoother GaussSeidel; tolerance 1e-06; relTol 0.05; }}\n \
                 pFinal {{ $p; relTol 0; }}\n U {{ solver smoothSolver; smoother symGaussSeidel; \
                 tolerance 1e-05; relTol 0; }}\n}}\nPISO {{ nCorrectors 2; nNonOrthogonalCorrectors 0; \
                 pRefCell 0; pRefValue 0; }}\n",
                head("dictionary", "fvSolution")
            ),
        ),
        (
            "constant/transportProperties",
            format!(
                "{}transportModel Newtonian;\nnu 0.001;\n",
                head("dictionary", "transportProperties")
            ),
        ),
        (
            "constant/turbulenceProperties",
            format!(
                "{}simulationType laminar;\n",
                head("dictionary", "turbulenceProperties")
            ),
        ),
        (
            "0/U",
            format!(
                "{}dimensions [0 1 -1 0 0 0 0];\ninternalField uniform (0 0 0);\nboundaryField {{\n \
                 lid {{ type fixedValue; value uniform (1 0 0); }}\n walls {{ type noSlip; }}\n}}\n",
                head("volVectorField", "U")
            ),
        ),
        (
            "0/p",
            format!(
                "{}dimensions [0 2 -2 0 0 0 0];\ninternalField uniform 0;\nboundaryField {{\n \
                 \".*\" {{ type zeroGradient; }}\n}}\n",
                head("volScalarField", "p")
            ),
        ),
    ];
    for (path, text) in files {
        std::fs::write(case.join(path), text).expect("write case file");
    }
    if !case.join("constant/polyMesh/owner").is_file() {
        common::run_foam("blockMesh", &case, &[]);
    }
    case
}

/// One coupled run of all the case's steps with `interval`.
fn run(case: &Path, transport: Transport, interval: u32) -> RunTimes {
    let word = if transport == Transport::Shm {
        "shm"
    } else {
        "file"
    };
    std::fs::write(
        case.join("constant/couplingProperties"),
        format!(
            "FoamFile\n{{\n    version 2.0;\n    format ascii;\n    class dictionary;\n    object \
             couplingProperties;\n}}\ntransport {word};\nchannel cylflow;\ndirectory \"coupling\";\n\
             interval {interval};\ntimeout 600;\nalphaMin 0.3;\nrhoGas 1.2;\n"
        ),
    )
    .expect("couplingProperties");
    let channel = format!("cylflow_bench_{}", std::process::id());
    let log = std::fs::File::create(case.join("log.cylflowFoam")).expect("log");
    let log2 = log.try_clone().expect("log");
    let mut child = common::foam_command("cylflowFoam", case)
        .env("CYLFLOW_CHANNEL", &channel)
        .stdout(Stdio::from(log))
        .stderr(Stdio::from(log2))
        .spawn()
        .expect("spawn cylflowFoam");
    let mut settings = CouplingSettings::read(case).expect("settings");
    settings.channel = channel;
    let mut ex = Exchange::connect(case, &settings).expect("connect");
    let mut first = None;
    let mut engine = Vec::new();
    let mut exports = 0;
    let end = loop {
        match ex.wait_export().expect("export") {
            Some(exp) => {
                let t = Instant::now();
                first.get_or_insert(t);
                exports += 1;
                // Read the gas velocity as the engine does (every value).
                black_box(exp.u.iter().sum::<f64>());
                let (_, mut imp) = ex.views().expect("pending");
                imp.reset();
                ex.publish_import().expect("publish");
                engine.push(t.elapsed());
            }
            None => break Instant::now(),
        }
    };
    ex.finish().expect("finish");
    let st = child.wait().expect("solver exit");
    assert!(
        st.success(),
        "cylflowFoam failed, see {}",
        case.join("log.cylflowFoam").display()
    );
    engine.sort();
    // Keep the last log of each kind of run for inspection.
    let log = case.join("log.cylflowFoam");
    std::fs::copy(
        &log,
        case.join(format!("log.cylflowFoam.{word}.interval{interval}")),
    )
    .expect("copy the solver log");
    RunTimes {
        total: end - first.expect("one export at least"),
        engine: engine[engine.len() / 2],
        hook: hook_timing(&case.join("log.cylflowFoam")),
        exports,
    }
}

/// The couplingHook's summary line of a solver log, e.g.
/// `couplingHook timing: 19 exchanges after the first; ms per exchange:
/// export 1.2 import 0.4 (own work 1.6, CPU 1.5) waiting 2.1; ms per fluid
/// step without exchange: 239.0 (CPU 230.1)` (one line); None for a run of
/// one exchange, which has no timed exchange.
fn hook_timing(log: &Path) -> Option<HookTiming> {
    let text = std::fs::read_to_string(log).expect("solver log");
    let line = text
        .lines()
        .find(|l| l.starts_with("couplingHook timing:"))
        .unwrap_or_else(|| panic!("no couplingHook timing line in {}", log.display()));
    if !line.contains("exchanges after the first") {
        return None;
    }
    let tokens: Vec<&str> = line
        .split(|c: char| c.is_whitespace() || "(),;:".contains(c))
        .filter(|t| !t.is_empty())
        .collect();
    // The numbers that follow the word `key`, in order.
    let after = |key: &str| -> Vec<f64> {
        tokens
            .windows(2)
            .filter(|w| w[0] == key)
            .filter_map(|w| w[1].parse().ok())
            .collect()
    };
    let one = |key: &str, which: usize| -> f64 {
        *after(key)
            .get(which)
            .unwrap_or_else(|| panic!("'{key}' in the timing line: {line}"))
    };
    Some(HookTiming {
        export: one("export", 0),
        import: one("import", 0),
        own: one("work", 0),
        own_cpu: one("CPU", 0),
        waiting: one("waiting", 0),
        step: one("exchange", 0),
        step_cpu: one("CPU", 1),
    })
}
