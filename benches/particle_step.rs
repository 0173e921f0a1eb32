//! Throughput of the particle step (locate, gather, forces, integrate,
//! walls; collisions are benchmarked in benches/collide.rs) in element-steps
//! per second, for 1e3 to 1e6 cylinders of 4 elements on 1 and 2 threads.
//! The scene: a closed 0.2 x 0.2 x 0.4 m box of 20 x 20 x 40 cells with all
//! six sides walls, a uniform upward gas (2 m/s), Gidaspow drag, cylinders of
//! 6 x 2 mm on a lattice with random orientations.
//!
//! The cloud is put back to its initial lattice every [`RESET_STEPS`] steps
//! (untimed): criterion runs some 10^4 steps of the smallest size but only
//! tens of the largest, and without the reset the 1e3 cylinders had all
//! fallen to the floor (no collisions here) and were measuring a pile
//! resting on a wall (0.45 wall impacts per particle and step) while the 1e6
//! were still in free flight.
//!
//! In this uniform gas a straight cylinder feels no torque, so the
//! cylinders do not turn and the rotation runs its zero-angle shortcut;
//! `CYLFLOW_BENCH_SPIN=1` starts them tumbling (random angular velocities up
//! to 20 rad/s per axis) to measure the rotation too.
//!
//! `cargo bench --bench particle_step`; `CYLFLOW_BENCH_MAX=100000` limits the sizes.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use cylflow::gas::{CellFields, GasProperties, GasSource};
use cylflow::mesh::Mesh;
use cylflow::pipeline::{Engine, EngineSetup};
use cylflow::state::{Cloud, ParticleClass, Quat, Vec3};
use std::time::{Duration, Instant};

/// Steps after which the cloud is put back to its initial state: 10 ms of
/// simulated time, in which a cylinder starting at rest falls at most 0.5 mm.
const RESET_STEPS: usize = 100;

fn engine(n: usize, spin: bool) -> Engine {
    let mesh = Mesh::box_mesh([20, 20, 40], [0.0, 0.0, 0.0], [0.2, 0.2, 0.4]).expect("box mesh");
    let class = ParticleClass {
        name: "pellet".into(),
        length: 0.006,
        diameter: 0.002,
        density: 800.0,
        n_elements: 4,
    };
    let mut cloud = Cloud {
        classes: vec![class],
        ..Default::default()
    };
    // A lattice filling the box interior (10 mm from the walls).
    let side = (n as f64).cbrt().ceil() as usize;
    let (lo, hi) = (Vec3::new(0.01, 0.01, 0.01), Vec3::new(0.19, 0.19, 0.39));
    let mut rng = cylflow::rng::stream(1, cylflow::rng::Purpose::Injection, 0, 0);
    use rand::RngExt;
    for i in 0..n {
        let (a, b, c) = (i % side, (i / side) % side, i / (side * side));
        let f = |k: usize| (k as f64 + 0.5) / side as f64;
        let x = Vec3::new(
            lo.x + (hi.x - lo.x) * f(a),
            lo.y + (hi.y - lo.y) * f(b),
            lo.z + (hi.z - lo.z) * f(c),
        );
        let q = Quat::from_scaled_axis(
            Vec3::new(
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
            ) * 3.0,
        );
        let omega = if spin {
            Vec3::new(
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
            ) * 40.0
        } else {
            Vec3::zeros()
        };
        cloud.push(i as u64, 0, x, Vec3::zeros(), q, omega);
    }
    let rho = 1.2;
    let gas = GasSource::Cells(CellFields::uniform(
        mesh.n_cells(),
        Vec3::new(0.0, 0.0, 2.0),
        rho * Vec3::new(0.0, 0.0, -9.81),
        0.0,
        0.0,
        1.5e-5,
    ));
    Engine::new(
        EngineSetup::frozen(
            cloud,
            mesh,
            gas,
            GasProperties { rho, nu: 1.5e-5 },
            Vec3::new(0.0, 0.0, -9.81),
        )
        .expect("setup"),
    )
    .expect("engine")
}

fn bench(c: &mut Criterion) {
    let max: usize = std::env::var("CYLFLOW_BENCH_MAX")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1_000_000);
    let spin = std::env::var("CYLFLOW_BENCH_SPIN").is_ok_and(|v| v == "1");
    let mut group = c.benchmark_group(if spin {
        "particle_step_tumbling"
    } else {
        "particle_step"
    });
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(5));
    for &n in [1_000usize, 10_000, 100_000, 1_000_000]
        .iter()
        .filter(|&&n| n <= max)
    {
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            let mut e = engine(n, spin);
            let initial = e.cloud.clone();
            let mut since_reset = 0;
            group.throughput(Throughput::Elements((4 * n) as u64));
            group.bench_with_input(BenchmarkId::new(format!("{threads}thr"), n), &n, |b, _| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        // Back to the lattice every RESET_STEPS steps
                        // (untimed), so that every size measures the same
                        // scene (see the module docs).
                        if since_reset == RESET_STEPS {
                            e.cloud.clone_from(&initial);
                            since_reset = 0;
                        }
                        since_reset += 1;
                        let t0 = Instant::now();
                        pool.install(|| e.step(1e-4).expect("step"));
                        total += t0.elapsed();
                    }
                    total
                })
            });
            // The engine's own stage timers over all steps of this size
            // (warm-up included): the shares are what to optimise next.
            if e.counters.steps > 0 {
                eprintln!(
                    "{threads} thread(s), {n} cylinders, {} steps, {} wall hits:\n{}",
                    e.counters.steps,
                    e.counters.wall_hits,
                    e.times.report()
                );
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
