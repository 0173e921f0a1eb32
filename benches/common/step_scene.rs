//! The particle_step scene, shared by `particle_step.rs` (criterion: mean
//! and spread) and `step_best.rs` (best of repeated blocks): a closed
//! 0.2 x 0.2 x 0.4 m box of 20 x 20 x 40 cells with all six sides walls, a
//! uniform upward gas (2 m/s), Gidaspow drag, cylinders of 6 x 2 mm (4
//! elements) on a lattice 10 mm clear of the walls with random
//! orientations, at rest or (`spin`) tumbling with random angular
//! velocities up to 20 rad/s per axis. In the uniform gas a straight
//! cylinder feels no torque, so without `spin` the cylinders do not turn.
//! The steps do not keep the element forces (only a deposit reads them,
//! [`StepOptions::keep_element_forces`]) unless `CYLFLOW_BENCH_KEEP=1`.

use cylflow::gas::{CellFields, GasProperties, GasSource};
use cylflow::mesh::Mesh;
use cylflow::pipeline::{Engine, EngineSetup};
use cylflow::state::{Cloud, ParticleClass, Quat, Vec3};

/// The sizes of the benchmark (cylinders), up to `CYLFLOW_BENCH_MAX`.
pub fn sizes() -> Vec<usize> {
    let max: usize = std::env::var("CYLFLOW_BENCH_MAX")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1_000_000);
    [1_000usize, 10_000, 100_000, 1_000_000]
        .into_iter()
        .filter(|&n| n <= max)
        .collect()
}

/// `CYLFLOW_BENCH_SPIN=1`: the tumbling scene.
pub fn spin() -> bool {
    std::env::var("CYLFLOW_BENCH_SPIN").is_ok_and(|v| v == "1")
}

/// A `threads`-thread pool, the engine with `n` cylinders and a copy of its
/// initial cloud (to put the lattice back between timed blocks).
pub fn setup(n: usize, threads: usize, spin: bool) -> (rayon::ThreadPool, Engine, Cloud) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    let e = engine(n, spin);
    let initial = e.state.cloud.clone();
    (pool, e, initial)
}

/// Elements per cylinder.
pub const ELEMENTS: usize = 4;

/// One timed block of the scene, as the benches that set another scene
/// against it run it: the lattice put back (untimed), then `steps` steps of
/// 1e-4 s on `pool`. Returns ns of wall time per element-step.
// Not every bench that includes this file uses it.
#[allow(dead_code)]
pub fn timed_block(pool: &rayon::ThreadPool, e: &mut Engine, lattice: &Cloud, steps: usize) -> f64 {
    e.state.cloud.clone_from(lattice);
    let t0 = std::time::Instant::now();
    pool.install(|| {
        for _ in 0..steps {
            e.step(1e-4).expect("bench step");
        }
    });
    t0.elapsed().as_secs_f64() * 1e9 / (ELEMENTS * e.state.cloud.len() * steps) as f64
}

/// The engine with `n` cylinders.
pub fn engine(n: usize, spin: bool) -> Engine {
    let mesh = Mesh::box_mesh([20, 20, 40], [0.0, 0.0, 0.0], [0.2, 0.2, 0.4]).expect("box mesh");
    let class = ParticleClass {
        name: "pellet".into(),
        length: 0.006,
        diameter: 0.002,
        density: 800.0,
        n_elements: ELEMENTS,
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
    let mut e = Engine::new(
        EngineSetup::frozen(
            cloud,
            mesh,
            gas,
            GasProperties { rho, nu: 1.5e-5 },
            Vec3::new(0.0, 0.0, -9.81),
        )
        .expect("setup"),
    )
    .expect("engine");
    e.options.keep_element_forces = keep_element_forces();
    e.options.fuse_stages = !std::env::var("CYLFLOW_BENCH_STAGED").is_ok_and(|v| v == "1");
    e
}

/// `CYLFLOW_BENCH_KEEP=1`: every step keeps the element forces, as the
/// last sub-step of a coupling step does (the deposit reads them); by
/// default the steps do not, as the other sub-steps and frozen-gas runs.
pub fn keep_element_forces() -> bool {
    std::env::var("CYLFLOW_BENCH_KEEP").is_ok_and(|v| v == "1")
}
