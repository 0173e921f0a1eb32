//! The particle step's throughput as the BEST of repeated blocks, with the
//! best time of every stage: on a shared 2-core machine the mean of
//! `particle_step` (criterion) swings by +-30 % with the other processes'
//! load, while the best of many short blocks moves by a few per cent, which
//! is what an optimisation needs to be judged by. Same scene
//! ([`step_scene`]); each block starts from the fresh lattice (untimed
//! reset) and times `STEPS` steps.
//!
//! `cargo bench --bench step_best`; `CYLFLOW_BENCH_MAX`, `CYLFLOW_BENCH_SPIN`
//! as for `particle_step`; `CYLFLOW_BENCH_BLOCKS` blocks per point
//! (default: 40 at 1e3 down to 4 at 1e6).

#[path = "common/step_scene.rs"]
mod step_scene;

use std::time::{Duration, Instant};

/// Steps per timed block.
const STEPS: usize = 10;

fn main() {
    // `cargo bench` passes `--bench`; nothing else is taken.
    let spin = step_scene::spin();
    let blocks_env: Option<usize> = std::env::var("CYLFLOW_BENCH_BLOCKS")
        .ok()
        .and_then(|v| v.parse().ok());
    println!(
        "step_best ({} scene): element-steps per second, best and median of blocks of {STEPS} steps",
        if spin { "tumbling" } else { "resting" }
    );
    for n in step_scene::sizes() {
        let blocks = blocks_env.unwrap_or(match n {
            0..=1_000 => 40,
            1_001..=10_000 => 20,
            10_001..=100_000 => 10,
            _ => 4,
        });
        for threads in [1usize, 2] {
            let (pool, mut e, initial) = step_scene::setup(n, threads, spin);
            let elements = (step_scene::ELEMENTS * n * STEPS) as f64;
            let mut totals = Vec::with_capacity(blocks);
            let mut stage_best = [f64::INFINITY; 4];
            for _ in 0..blocks {
                e.state.cloud.clone_from(&initial);
                let before = e.report.times;
                let t0 = Instant::now();
                pool.install(|| {
                    for _ in 0..STEPS {
                        e.step(1e-4).expect("step");
                    }
                });
                totals.push(t0.elapsed().as_secs_f64());
                let per = |a: Duration, b: Duration| (a - b).as_secs_f64() * 1e9 / elements;
                let now = [
                    per(e.report.times.locate, before.locate),
                    per(
                        e.report.times.forces + e.report.times.gather,
                        before.forces + before.gather,
                    ),
                    per(e.report.times.integrate, before.integrate),
                    per(e.report.times.walls, before.walls),
                ];
                for (b, x) in stage_best.iter_mut().zip(now) {
                    *b = b.min(x);
                }
            }
            totals.sort_by(f64::total_cmp);
            let (best, median) = (totals[0], totals[totals.len() / 2]);
            println!(
                "{n:>8} cylinders, {threads} thread(s): best {:6.2} M/s ({:5.2} M/s per thread), median {:6.2} M/s; \
                 best stage wall time per element-step (ns): locate {:.1}, gather+forces {:.1}, integrate {:.1}, walls {:.1}",
                elements / best / 1e6,
                elements / best / 1e6 / threads as f64,
                elements / median / 1e6,
                stage_best[0],
                stage_best[1],
                stage_best[2],
                stage_best[3],
            );
        }
    }
}
