//! The riser's particle step against the bench scene's, measured in the
//! same process, block by block in turn (issue #13: real scenes within 2x
//! of the bench per element-step).
//!
//! Why in turn: on a shared machine the speed of one thread moves between
//! levels a factor of two apart within minutes, so a riser run and a bench
//! run taken one after the other can land on different levels and their
//! ratio says more about the machine than about the engine. Here every
//! riser block is followed by a bench block, and the ratio is taken between
//! the best blocks of each (both at the machine's faster level) and between
//! their medians.
//!
//! The riser is `foam_case` as shipped (3000 stalks of 8 x 2 mm, 4
//! elements, Gidaspow, Langevin dispersion, Nanbu collisions, the O-grid's
//! walls, recycling outflow), continued from a written time of a coupled
//! run in that time's gas (`gas { type time; }`, frozen) and voidage (the
//! checkpoint's). One riser block is one coupling step of the coupled run,
//! [`cylflow::coupled::advance_coupling_step`] itself, with that time's
//! fields as the solver's export: their load, `subSteps` particle steps,
//! the last keeping the element forces, then the deposit of alpha, the drag
//! fields and the turbulence sources, whose alpha the particles see next.
//! The riser is not reset between blocks: it moves on through the frozen
//! gas, as a statistically steady scene.
//!
//! The bench scene is `step_best`'s ([`step_scene`]: 1000 resting
//! cylinders of 4 elements in a uniform gas, no collisions), 10 steps per
//! block from its lattice.
//!
//! `scripts/bench_riser` prepares the case (a short coupled run, kept under
//! `target/bench-riser`) and runs this with `CYLFLOW_RISER_CASE` (the case)
//! and `CYLFLOW_RISER_TIME` (its written time); `CYLFLOW_BENCH_BLOCKS`
//! blocks of each (default 60), `CYLFLOW_BENCH_THREADS` one thread count
//! (default: 1, then 2), `CYLFLOW_BENCH_RISER_ONLY=1` the riser's blocks
//! alone (for a profiler).

// Only the scene itself: the sizes and the spin are the other benches'.
#[allow(dead_code)]
#[path = "common/step_scene.rs"]
mod step_scene;

use cylflow::coupling::CellFields as ImportFields;
use cylflow::exchange::header::TimeName;
use cylflow::exchange::{ExportView, ImportView, StepInfo};
use cylflow::gas::GasSource;
use cylflow::pipeline::{Engine, StageTimes};
use cylflow::state::Vec3;
use cylflow::substeps::SubSteps;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Bench-scene steps per block (as `step_best`).
const BENCH_STEPS: usize = 10;

/// The stages of the riser's table, by name, from a difference of timers.
fn stages(a: &StageTimes, b: &StageTimes) -> [(&'static str, Duration); 9] {
    [
        ("locate", a.locate - b.locate),
        ("gather", a.gather - b.gather),
        ("forces", a.forces - b.forces),
        ("integrate", a.integrate - b.integrate),
        ("collide", a.collide - b.collide),
        ("walls", a.walls - b.walls),
        ("packing", a.packing - b.packing),
        ("deposit", a.deposit - b.deposit),
        ("exchange", a.exchange - b.exchange),
    ]
}

/// That time's gas as the solver exports it (EXCHANGE.md: vectors
/// interleaved, the pressure gradient kinematic and without gravity), from
/// the frozen cell fields.
struct Export {
    u: Vec<f64>,
    p: Vec<f64>,
    gradp: Vec<f64>,
    k: Vec<f64>,
    epsilon: Vec<f64>,
    nu: Vec<f64>,
}

fn export_of(e: &Engine) -> Export {
    let GasSource::Cells(f) = &e.stages.gas else {
        fail("the riser case's gas is not cell fields: it needs `gas { type time; time <t>; }`");
    };
    let (rho, g) = (e.stages.gas_props.rho, e.stages.gravity);
    let flat = |v: &[Vec3]| v.iter().flat_map(|x| [x.x, x.y, x.z]).collect::<Vec<f64>>();
    let kinematic = f.kinematic_grad_p(rho, g);
    Export {
        u: flat(&f.u),
        p: vec![0.0; f.k.len()],
        gradp: flat(&kinematic),
        k: f.k.clone(),
        epsilon: f.epsilon.clone(),
        nu: f.nu.clone(),
    }
}

fn fail(msg: &str) -> ! {
    eprintln!("riser_best: {msg}");
    std::process::exit(1)
}

/// One coupling step of the riser at `time`, as the coupled run takes it.
fn coupling_step(
    e: &mut Engine,
    gas: &Export,
    import: &mut [f64],
    (time, coupling_dt, sub_steps): (f64, f64, usize),
) {
    let n = gas.k.len();
    let info = StepInfo {
        seq: 1,
        step: 0,
        time,
        dt: coupling_dt,
        interval: 1,
        coupling_dt,
        rho_gas: e.stages.gas_props.rho,
        turbulent: true,
        end_time: f64::INFINITY,
        time_name: TimeName([0; 32]),
        written: false,
        adjustable: false,
    };
    let export = ExportView {
        info,
        u: &gas.u,
        p: &gas.p,
        gradp: &gas.gradp,
        k: &gas.k,
        epsilon: &gas.epsilon,
        nu: &gas.nu,
    };
    let blocks = ImportFields::from_import_block(import, n)
        .unwrap_or_else(|err| fail(&format!("import block: {err}")));
    let mut imp = ImportView {
        alpha: blocks.alpha,
        ksl: blocks.ksl,
        us: blocks.us,
        ksu: blocks.k_su,
        ksp: blocks.k_sp,
        eps_su: blocks.eps_su,
        eps_sp: blocks.eps_sp,
    };
    cylflow::coupled::advance_coupling_step(e, &export, &mut imp, sub_steps)
        .unwrap_or_else(|err| fail(&format!("riser coupling step: {err}")));
}

fn main() {
    let Some(case) = std::env::var_os("CYLFLOW_RISER_CASE").map(PathBuf::from) else {
        println!(
            "riser_best: skipped (it needs a written time of the coupled riser: run \
             scripts/bench_riser, which prepares one and runs this bench)"
        );
        return;
    };
    let time = std::env::var("CYLFLOW_RISER_TIME").unwrap_or_else(|_| "0.1".into());
    let blocks: usize = std::env::var("CYLFLOW_BENCH_BLOCKS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(60);
    let restart = case.join(&time).join("cylflow.state");
    let coupling_dt =
        cylflow::coupled::coupling_step_of(&case).unwrap_or_else(|err| fail(&format!("{err}")));
    println!(
        "riser_best: the riser of {} from t = {time} s against the bench scene (1000 resting \
         cylinders), blocks in turn, {blocks} of each; ns of wall time per element-step",
        case.display()
    );
    // `CYLFLOW_BENCH_THREADS`: one thread count only (for a profiler).
    let counts: Vec<usize> = match std::env::var("CYLFLOW_BENCH_THREADS") {
        Ok(v) => vec![
            v.parse()
                .unwrap_or_else(|_| fail("CYLFLOW_BENCH_THREADS: expected a count")),
        ],
        Err(_) => vec![1, 2],
    };
    // `CYLFLOW_BENCH_RISER_ONLY=1`: no bench blocks (for a profile of the riser).
    let riser_only = std::env::var("CYLFLOW_BENCH_RISER_ONLY").is_ok_and(|v| v == "1");
    for threads in counts {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        let (mut riser, props) = cylflow::scene::build_engine(&case, None, Some(&restart))
            .unwrap_or_else(|err| fail(&format!("{err}")));
        let SubSteps::Fixed(sub_steps) = props.sub_steps else {
            fail("the riser case has `subSteps auto`: the bench needs a fixed count");
        };
        let gas = export_of(&riser);
        let mut time = riser.time();
        let mut step = |e: &mut Engine, import: &mut [f64]| {
            coupling_step(e, &gas, import, (time, coupling_dt, sub_steps));
            time += coupling_dt;
        };
        let mut import = vec![0.0; 9 * gas.k.len()];
        let riser_elements = (riser.state.cloud.n_elements_total() * sub_steps) as f64;
        let mut bench = step_scene::engine(1000, false);
        let lattice = bench.state.cloud.clone();
        // Warm up both (caches, the pools' threads, the riser's voidage).
        pool.install(|| {
            for _ in 0..5 {
                step(&mut riser, &mut import);
                for _ in 0..BENCH_STEPS {
                    bench.step(1e-4).expect("bench step");
                }
            }
        });
        let (mut r_ns, mut b_ns) = (Vec::new(), Vec::new());
        let mut best_stages = [("", f64::INFINITY); 9];
        for _ in 0..blocks {
            let before = riser.report.times;
            let t0 = Instant::now();
            pool.install(|| step(&mut riser, &mut import));
            r_ns.push(t0.elapsed().as_secs_f64() * 1e9 / riser_elements);
            for (b, (name, d)) in best_stages
                .iter_mut()
                .zip(stages(&riser.report.times, &before))
            {
                *b = (name, b.1.min(d.as_secs_f64() * 1e9 / riser_elements));
            }
            if riser_only {
                continue;
            }
            b_ns.push(step_scene::timed_block(
                &pool,
                &mut bench,
                &lattice,
                BENCH_STEPS,
            ));
        }
        r_ns.sort_by(f64::total_cmp);
        b_ns.sort_by(f64::total_cmp);
        if riser_only {
            b_ns.push(f64::NAN);
        }
        let (rb, rm) = (r_ns[0], r_ns[r_ns.len() / 2]);
        let (bb, bm) = (b_ns[0], b_ns[b_ns.len() / 2]);
        println!(
            "{threads} thread(s): riser best {rb:.0} (median {rm:.0}), bench best {bb:.0} \
             (median {bm:.0}): riser / bench {:.2}x at the best blocks, {:.2}x at the medians; \
             {:.2} M riser element-steps/s per core at its best",
            rb / bb,
            rm / bm,
            1e3 / rb / threads as f64,
        );
        let list: Vec<String> = best_stages
            .iter()
            .filter(|(_, v)| *v > 0.05)
            .map(|(n, v)| format!("{n} {v:.1}"))
            .collect();
        println!("    riser's best stage times: {}", list.join(", "));
    }
}
