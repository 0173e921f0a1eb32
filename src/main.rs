//! The `cylflow` command line.
//!
//! `cylflow run CASE` advances the cylinders of CASE: coupled with cylflowFoam
//! when `constant/couplingProperties` sets a transport (the solver is started
//! by cylflow, or attached to with `--attach` when a batch script started it),
//! or through a frozen gas otherwise. `cylflow check CASE` validates all
//! inputs and prints a summary of the scene.

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "cylflow",
    version,
    about = "CFD-DEM of cylindrical particles coupled to OpenFOAM"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the case (coupled with cylflowFoam, or with a frozen gas).
    Run {
        /// The OpenFOAM case directory.
        case: PathBuf,
        /// Attach to a cylflowFoam started elsewhere (batch jobs) instead of starting it.
        #[arg(long)]
        attach: bool,
        /// Run the particles in the frozen gas of the case even if a transport is set.
        #[arg(long)]
        frozen: bool,
        /// Number of particle threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Plain log lines instead of a progress bar.
        #[arg(long)]
        no_progress: bool,
        /// Restart from a written time (a time name, or `latestTime`).
        #[arg(long, value_name = "TIME")]
        restart: Option<String>,
    },
    /// Validate every input of the case and print a summary of the scene.
    Check {
        /// The OpenFOAM case directory.
        case: PathBuf,
    },
    /// Print the environment the engine gives the gas solver it starts, as
    /// shell exports, for batch jobs that start cylflowFoam themselves
    /// (`eval "$(cylflow solver-env)"`).
    SolverEnv,
    /// Statistics of fluidized-bed runs side by side (cylflow, MPPICFoam,
    /// DPMFoam): dp over the weight, its fluctuation and frequency, the mean
    /// particle height, run time per simulated second; writes
    /// bed_report.csv and dp.png.
    BedReport {
        /// A run: NAME=CASE (repeat for each run).
        #[arg(long = "run", value_name = "NAME=CASE", required = true)]
        runs: Vec<String>,
        /// Buoyant weight of the bed over the cross-section (Pa).
        #[arg(long)]
        weight: f64,
        /// Gas density (kg/m3).
        #[arg(long, default_value_t = 1.2)]
        rho_gas: f64,
        /// Start of the averaging window (s).
        #[arg(long)]
        from: f64,
        /// End of the averaging window (s).
        #[arg(long)]
        to: f64,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Statistics over the written times of a riser run: nutation PDFs,
    /// radial profiles, the gas where cylinders reside, and the numbers
    /// behind the paper's findings (CSV, PNG, summary.txt in CASE/post).
    Post(cylflow::post::Args),
    /// Run time against error over the points of a sweep made by
    /// scripts/pareto (DIR/points.txt, DIR/bed_report.csv): writes
    /// DIR/pareto.csv and DIR/pareto.png with the Pareto front.
    Pareto {
        /// The sweep's directory.
        dir: PathBuf,
        /// The scene's name, for the plot.
        #[arg(long)]
        scene: String,
        /// Errors against dp/W = 1 (a fluidized bed carries its weight).
        #[arg(long, conflicts_with_all = ["reference", "correlation", "terminal_velocity"])]
        weight_target: bool,
        /// Errors against w / w_t = 1: the particles' mean downward speed w
        /// over this terminal velocity w_t (m/s, `cylflow settling`).
        #[arg(long, value_name = "W_T", conflicts_with_all = ["reference", "correlation"])]
        terminal_velocity: Option<f64>,
        /// Errors against dp/dp_c = 1, dp_c the pressure drop of the named
        /// correlation (e.g. Ergun for a packed bed), given to bed-report as
        /// its --weight.
        #[arg(long, value_name = "NAME", conflicts_with = "reference")]
        correlation: Option<String>,
        /// KNOB=RUN: the run each point of KNOB is compared with (`*` for
        /// the others); repeat per knob.
        #[arg(long, value_name = "KNOB=RUN")]
        reference: Vec<String>,
    },
    /// The packed bed of the Ergun checks: writes a lattice of parallel
    /// particles in the cells of the tests' bed_box column as an injection
    /// table (`type file;`) and prints the particle count and Ergun's
    /// pressure drop over the bed (Pa).
    PackedBed {
        /// The table to write (e.g. CASE/bed.txt).
        file: PathBuf,
        /// The class name the table's lines carry.
        #[arg(long)]
        class: String,
        /// Particle length (m); 0 for spheres.
        #[arg(long)]
        length: f64,
        /// Particle diameter (m).
        #[arg(long)]
        diameter: f64,
        /// The first cell layer above the inlet and the number of layers.
        #[arg(long)]
        first_layer: usize,
        #[arg(long)]
        layers: usize,
        /// Particles per cell across their axis (squared) and along it.
        #[arg(long)]
        across: usize,
        #[arg(long)]
        along: usize,
        /// Superficial velocity (m/s), gas density (kg/m3) and kinematic
        /// viscosity (m2/s), for Ergun.
        #[arg(long)]
        u: f64,
        #[arg(long)]
        rho: f64,
        #[arg(long)]
        nu: f64,
    },
    /// The terminal velocity of each class of CASE in still gas, under the
    /// case's drag law, gas and gravity, at the mesh's mean voidage (the
    /// settling column's reference): one line per class, `class NAME
    /// terminal_velocity W relaxation_time TAU voidage ALPHA`.
    Settling {
        /// The OpenFOAM case directory.
        case: PathBuf,
        /// Falling along the axis (axial), or the orientation average of
        /// the resistances (averaged).
        #[arg(long, value_enum, default_value = "averaged")]
        orientation: cylflow::physics::drag::terminal::Settling,
    },
    /// The engine's numerical stability stress suite: relaxation at dt /
    /// tau_p 1e-3 to 1e3, L/d 1 to 20 and rho_p / rho_g 1 to 1e4; free
    /// tumbling over 1e6 steps; collisions at e and mu 0 to 1 in a dense
    /// box. Prints a table, each scene against its bound; exits non-zero if
    /// any fails.
    Stress {
        /// The CI-sized variant (fewer steps and particles).
        #[arg(long)]
        short: bool,
        /// Also write OUT/stress.csv and OUT/stress.md.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    // A reader that closes the pipe early (`cylflow post CASE | head`) ends
    // the process quietly, as it ends any Unix filter, instead of a panic in
    // println! at the next line: Rust ignores SIGPIPE by default.
    // SAFETY: sets the default disposition of one signal before any thread
    // starts; no handler runs Rust code.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // A panic (a bug, never the case's fault) in the log's voice rather
    // than Rust's. The exit stays non-zero: 101 for a panic that reaches
    // main, the writer's error for one on the background writer (which
    // `Writer::check` reports at the next step). Written with `let _ =`: a
    // hook that panicked on a closed stderr would abort.
    std::panic::set_hook(Box::new(|info| {
        use std::io::Write;
        let thread = std::thread::current();
        let mut err = std::io::stderr().lock();
        let _ = writeln!(
            err,
            "{}",
            cylflow::error::panic_report(info.payload(), info.location(), thread.name())
        );
        let trace = std::backtrace::Backtrace::capture();
        if trace.status() == std::backtrace::BacktraceStatus::Captured {
            let _ = writeln!(err, "{trace}");
        }
    }));
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            case,
            attach,
            frozen,
            threads,
            no_progress,
            restart,
        } => cylflow::app::run(
            &case,
            &cylflow::app::RunOptions {
                attach,
                frozen,
                threads,
                progress: !no_progress,
                restart,
            },
        ),
        Command::Check { case } => cylflow::app::check(&case),
        Command::SolverEnv => {
            print!("{}", cylflow::solver_process::solver_env_script());
            Ok(())
        }
        Command::BedReport {
            runs,
            weight,
            rho_gas,
            from,
            to,
            out,
        } => bed_report(&runs, weight, rho_gas, from, to, &out),
        Command::Post(args) => cylflow::post::command(&args),
        Command::Pareto {
            dir,
            scene,
            weight_target,
            terminal_velocity,
            correlation,
            reference,
        } => pareto(
            &dir,
            &scene,
            weight_target,
            terminal_velocity,
            correlation,
            &reference,
        ),
        Command::Stress { short, out } => stress(short, out.as_deref()),
        Command::Settling { case, orientation } => {
            cylflow::report::settling::terminal_velocities(&case, orientation).map(|classes| {
                for c in classes {
                    println!(
                        "class {} terminal_velocity {:.9e} relaxation_time {:.9e} voidage {:.9e}",
                        c.class, c.velocity, c.relaxation_time, c.voidage
                    );
                }
            })
        }
        Command::PackedBed {
            file,
            class,
            length,
            diameter,
            first_layer,
            layers,
            across,
            along,
            u,
            rho,
            nu,
        } => {
            use cylflow::report::packed::{Lattice, write_bed};
            let lattice = Lattice::bed_box(&class, first_layer, layers, across, along);
            write_bed(&lattice, &file, (length, diameter), u, (rho, nu)).map(|(n, dp)| {
                println!("particles {n}\nergun_dp {dp:.9e}");
            })
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cylflow: error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `cylflow bed-report`: parses the runs and prints the table.
fn bed_report(
    runs: &[String],
    weight: f64,
    rho_gas: f64,
    from: f64,
    to: f64,
    out: &std::path::Path,
) -> cylflow::error::Result<()> {
    let mut parsed = Vec::new();
    for r in runs {
        let Some((name, case)) = r.split_once('=') else {
            return Err(cylflow::error::Error::Runtime(format!(
                "bed-report: --run {r}: expected NAME=CASE"
            )));
        };
        parsed.push((name.to_string(), PathBuf::from(case)));
    }
    let o = cylflow::report::bed::ReportOptions {
        weight,
        rho_gas,
        g: 9.81,
        from,
        to,
    };
    let stats = cylflow::report::bed::report(&parsed, &o, out)?;
    print!("{}", cylflow::report::bed::table(&stats));
    println!(
        "written: {}/bed_report.csv, {}/dp.png",
        out.display(),
        out.display()
    );
    Ok(())
}

/// `cylflow stress`: runs the suite, prints its table, fails if a scene does.
fn stress(short: bool, out: Option<&std::path::Path>) -> cylflow::error::Result<()> {
    use cylflow::report::stress;
    let rows = stress::run_suite(short)?;
    print!("{}", stress::markdown(&rows));
    if let Some(dir) = out {
        stress::write(dir, &rows)?;
        println!("written: {0}/stress.csv, {0}/stress.md", dir.display());
    }
    let failed: Vec<String> = rows
        .iter()
        .filter(|r| !r.pass)
        .map(|r| {
            format!(
                "{} ({}): {} {:.3e} > {:.0e}",
                r.scene, r.setting, r.measure, r.value, r.bound
            )
        })
        .collect();
    if failed.is_empty() {
        Ok(())
    } else {
        Err(cylflow::error::Error::Runtime(format!(
            "stress: {} of {} checks failed: {}",
            failed.len(),
            rows.len(),
            failed.join("; ")
        )))
    }
}

/// `cylflow pareto`: parses the references and prints the front.
fn pareto(
    dir: &std::path::Path,
    scene: &str,
    weight_target: bool,
    terminal_velocity: Option<f64>,
    correlation: Option<String>,
    reference: &[String],
) -> cylflow::error::Result<()> {
    use cylflow::report::pareto::{Target, report};
    let target = if weight_target {
        Target::Weight
    } else if let Some(w_t) = terminal_velocity {
        if !(w_t > 0.0 && w_t.is_finite()) {
            return Err(cylflow::error::Error::Runtime(format!(
                "pareto: --terminal-velocity {w_t}: expected a positive speed (m/s)"
            )));
        }
        Target::Settling(w_t)
    } else if let Some(name) = correlation {
        Target::Correlation(name)
    } else {
        let mut refs = std::collections::BTreeMap::new();
        for r in reference {
            let Some((knob, run)) = r.split_once('=') else {
                return Err(cylflow::error::Error::Runtime(format!(
                    "pareto: --reference {r}: expected KNOB=RUN"
                )));
            };
            refs.insert(knob.to_string(), run.to_string());
        }
        if refs.is_empty() {
            return Err(cylflow::error::Error::Runtime(
                "pareto: give --weight-target, --terminal-velocity W_T, --correlation NAME or \
                 at least one --reference KNOB=RUN"
                    .into(),
            ));
        }
        Target::Reference(refs)
    };
    let pts = report(dir, scene, &target)?;
    println!(
        "{:<24} {:>16} {:>10} {:>10}  front",
        "run", "knob=value", "wall (s)", "error"
    );
    for p in &pts {
        println!(
            "{:<24} {:>16} {:>10.1} {:>10.4}  {}",
            p.name,
            format!("{}={}", p.knob, p.value),
            p.wall,
            p.error,
            if p.on_front { "*" } else { "" }
        );
    }
    println!("written: {0}/pareto.csv, {0}/pareto.png", dir.display());
    Ok(())
}
