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
//! checkpoint's). One riser block is one coupling step as the coupled run
//! does it ([`cylflow::coupled::advance_coupling_step`]): `subSteps`
//! particle steps, the last keeping the element forces, then the deposit of
//! alpha, the drag fields and the turbulence sources, whose alpha the
//! particles see next. The riser is not reset between blocks: it moves on
//! through the frozen gas, as a statistically steady scene.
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
use cylflow::gas::GasSource;
use cylflow::pipeline::{Engine, StageTimes};
use cylflow::substeps::SubSteps;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Bench-scene steps per block (as `step_best`).
const BENCH_STEPS: usize = 10;

/// The stages of the riser's table, by name, from a difference of timers.
fn stages(a: &StageTimes, b: &StageTimes) -> [(&'static str, Duration); 8] {
    [
        ("locate", a.locate - b.locate),
        ("gather", a.gather - b.gather),
        ("forces", a.forces - b.forces),
        ("integrate", a.integrate - b.integrate),
        ("collide", a.collide - b.collide),
        ("walls", a.walls - b.walls),
        ("packing", a.packing - b.packing),
        ("deposit", a.deposit - b.deposit),
    ]
}

/// The gas arrays the deposit reads (as the solver's export: U interleaved,
/// k, epsilon, nu), from the frozen cell fields.
struct Export {
    u: Vec<f64>,
    k: Vec<f64>,
    epsilon: Vec<f64>,
    nu: Vec<f64>,
}

fn export_of(e: &Engine) -> Export {
    let GasSource::Cells(f) = &e.stages.gas else {
        fail("the riser case's gas is not cell fields: it needs `gas { type time; time <t>; }`");
    };
    Export {
        u: f.u.iter().flat_map(|u| [u.x, u.y, u.z]).collect(),
        k: f.k.clone(),
        epsilon: f.epsilon.clone(),
        nu: f.nu.clone(),
    }
}

fn fail(msg: &str) -> ! {
    eprintln!("riser_best: {msg}");
    std::process::exit(1)
}

/// One coupling step of the riser: `sub_steps` steps and the deposit.
fn coupling_step(e: &mut Engine, gas: &Export, import: &mut [f64], dt: f64, sub_steps: usize) {
    for k in 1..=sub_steps {
        e.options.keep_element_forces = k == sub_steps;
        e.step(dt)
            .unwrap_or_else(|err| fail(&format!("riser step: {err}")));
    }
    let n = gas.k.len();
    let mut fields = ImportFields::from_import_block(import, n)
        .unwrap_or_else(|err| fail(&format!("import block: {err}")));
    e.deposit(&gas.u, &gas.k, &gas.epsilon, &gas.nu, true, &mut fields)
        .unwrap_or_else(|err| fail(&format!("riser deposit: {err}")));
    let alpha = fields.alpha.to_vec();
    e.set_alpha(&alpha);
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
        let dt = coupling_dt / sub_steps as f64;
        let gas = export_of(&riser);
        let mut import = vec![0.0; 9 * gas.k.len()];
        let riser_elements = (riser.state.cloud.n_elements_total() * sub_steps) as f64;
        let (bench_pool, mut bench, lattice) = step_scene::setup(1000, threads, false);
        drop(bench_pool);
        // Warm up both (caches, the pools' threads, the riser's voidage).
        pool.install(|| {
            for _ in 0..5 {
                coupling_step(&mut riser, &gas, &mut import, dt, sub_steps);
                for _ in 0..BENCH_STEPS {
                    bench.step(1e-4).expect("bench step");
                }
            }
        });
        let (mut r_ns, mut b_ns) = (Vec::new(), Vec::new());
        let mut best_stages = [("", f64::INFINITY); 8];
        for _ in 0..blocks {
            let before = riser.report.times;
            let t0 = Instant::now();
            pool.install(|| coupling_step(&mut riser, &gas, &mut import, dt, sub_steps));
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
