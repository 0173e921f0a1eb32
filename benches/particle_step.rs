//! Throughput of the particle step (locate, gather, forces, integrate,
//! walls; collisions are benchmarked in benches/collide.rs) in element-steps
//! per second, for 1e3 to 1e6 cylinders of 4 elements on 1 and 2 threads.
//! The scene is [`step_scene`]'s (shared with `step_best.rs`, which reports
//! the best of repeated blocks: steadier on a shared machine than a mean).
//!
//! The cloud is put back to its initial lattice every [`RESET_STEPS`] steps
//! (untimed): criterion runs some 10^4 steps of the smallest size but only
//! tens of the largest, and without the reset the 1e3 cylinders had all
//! fallen to the floor (no collisions here) and were measuring a pile
//! resting on a wall (0.45 wall impacts per particle and step) while the 1e6
//! were still in free flight.
//!
//! In its uniform gas a straight cylinder feels no torque, so the cylinders
//! do not turn (their rotation angles are zero; the step costs the same,
//! its series have no shortcut); `CYLFLOW_BENCH_SPIN=1` starts them
//! tumbling. Each iteration is one step; the steps of a sample run on a
//! worker of the pool (one `pool.install` per sample), as `cylflow run`
//! runs its whole time loop: a hand-off into the pool per step cost tens of
//! microseconds on the 2-core test machine, 15 % of a step of 1e3
//! cylinders.
//!
//! `cargo bench --bench particle_step`; `CYLFLOW_BENCH_MAX=100000` limits the sizes.

#[path = "common/step_scene.rs"]
mod step_scene;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::time::{Duration, Instant};

/// Steps after which the cloud is put back to its initial state: 10 ms of
/// simulated time, in which a cylinder starting at rest falls at most 0.5 mm.
const RESET_STEPS: usize = 100;

fn bench(c: &mut Criterion) {
    let spin = step_scene::spin();
    let mut group = c.benchmark_group(if spin {
        "particle_step_tumbling"
    } else {
        "particle_step"
    });
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(5));
    for n in step_scene::sizes() {
        for threads in [1usize, 2] {
            let (pool, mut e, initial) = step_scene::setup(n, threads, spin);
            let mut since_reset = 0;
            group.throughput(Throughput::Elements((step_scene::ELEMENTS * n) as u64));
            group.bench_with_input(BenchmarkId::new(format!("{threads}thr"), n), &n, |b, _| {
                // All steps of a sample on a worker of the pool, as
                // `cylflow run` runs (see the module docs).
                b.iter_custom(|iters| {
                    pool.install(|| {
                        let mut total = Duration::ZERO;
                        for _ in 0..iters {
                            // Back to the lattice every RESET_STEPS steps
                            // (untimed), so that every size measures the
                            // same scene (see the module docs).
                            if since_reset == RESET_STEPS {
                                e.state.cloud.clone_from(&initial);
                                since_reset = 0;
                            }
                            since_reset += 1;
                            let t0 = Instant::now();
                            e.step(1e-4).expect("step");
                            total += t0.elapsed();
                        }
                        total
                    })
                })
            });
            // The engine's own stage timers over all steps of this size
            // (warm-up included): the shares are what to optimise next.
            if e.report.counters.steps > 0 {
                eprintln!(
                    "{threads} thread(s), {n} cylinders, {} steps, {} wall hits:\n{}",
                    e.report.counters.steps,
                    e.report.counters.wall_hits,
                    e.report.times.report()
                );
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
