//! The particle step of a DENSE scene (issue #12), the real one rather than
//! the bench scene: the Goldschmidt bed (the 15 x 150 x 450 mm box of the
//! MPPICFoam and DPMFoam examples, 1 x 15 x 45 cells of 10 mm, a particle-only
//! plate 10 mm above the floor) with its 24,750 glass beads of 2.5 mm packed
//! into the bottom 15 cm at a solids fraction of 0.6 (about 110 beads per
//! cell), agitated (random velocities of 0.3 m/s per component), in a gas
//! rising at 2 m/s through the bed's voidage, with every stage a bed needs:
//! Gidaspow drag, Nanbu collisions (e 0.97, mu 0.09, as the examples),
//! the packing (default Harris-Crighton constants) and the walls of a box
//! in which every bead is within 7.5 mm of two of them.
//!
//! Throughput as the best of repeated blocks (as `step_best`), each from
//! the same warmed-up state, with the best time of every stage per
//! particle-step, on 1 and 2 threads, at the particle steps the Goldschmidt
//! case runs: 2e-4 s (the examples' fluid step, one sub-step: the case as
//! shipped) and 4e-4 s (what `adjustTimeStep` with `subSteps auto` takes
//! there: 7 sub-steps of coupling steps up to 2.8 ms). The step matters for
//! the cost per particle-step: the collisions sub-cycle to their probability
//! bound, so a longer step has more collision sub-steps in it (at 5e-5 s,
//! the step this bench used to run, the collisions cost a third of what
//! they cost at 4e-4 s).
//!
//! After each bed block a block of the bench scene (`step_best`'s 1000
//! resting cylinders) runs, so that the bed's cost per element-step is set
//! against the bench's at the same machine speed (issue #13: real scenes
//! within 2x of the bench; this machine's speed moves between levels a
//! factor of two apart within minutes).
//!
//! `cargo bench --bench dense_bed`; `CYLFLOW_BENCH_BLOCKS` blocks (default 20).

// The bench scene, timed block by block in turn with the bed (the ratio of
// the two at the same machine speed); its sizes and spin are the other
// benches'.
#[allow(dead_code)]
#[path = "common/step_scene.rs"]
mod step_scene;

use cylflow::contacts::{CollisionModel, CollisionSettings, CollisionStage};
use cylflow::gas::{CellFields, GasProperties, GasSource};
use cylflow::mesh::Mesh;
use cylflow::packing::Packing;
use cylflow::physics::solids_stress::{HarrisCrighton, SolidsStressModel};
use cylflow::pipeline::{Engine, EngineSetup};
use cylflow::state::{Cloud, ParticleClass, Quat, Vec3};
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::time::{Duration, Instant};

const N: usize = 24_750;
const STEPS: usize = 10;
/// The particle steps (s): the case's fixed one and the one `auto` takes.
const DTS: [f64; 2] = [2e-4, 4e-4];
const WARM_UP: usize = 200;

fn scene(threads: usize, dt: f64) -> (rayon::ThreadPool, Engine) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    let mesh = Mesh::box_mesh([1, 15, 45], [-0.0075, -0.075, 0.0], [0.0075, 0.075, 0.45]).unwrap();
    let bead = ParticleClass {
        name: "bead".into(),
        length: 0.0,
        diameter: 0.0025,
        density: 2526.0,
        n_elements: 1,
    };
    let mut cloud = Cloud {
        classes: vec![bead],
        ..Default::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    // Uniform in the bed's 15 x 150 x 135 mm above the plate: theta 0.6.
    let (r, top) = (0.00125, 0.01 + N as f64 * 8.181e-9 / (0.6 * 0.015 * 0.15));
    for i in 0..N {
        let x = Vec3::new(
            -0.0075 + r + (0.015 - 2.0 * r) * rng.random::<f64>(),
            -0.075 + r + (0.15 - 2.0 * r) * rng.random::<f64>(),
            0.01 + r + (top - 0.01 - 2.0 * r) * rng.random::<f64>(),
        );
        let v = Vec3::from_fn(|_, _| 0.3 * rng.sample::<f64, _>(StandardNormal));
        cloud.push(i as u64, 0, x, v, Quat::identity(), Vec3::zeros());
    }
    let n_cells = mesh.n_cells();
    let g = Vec3::new(0.0, 0.0, -9.81);
    let mut fields = CellFields::uniform(
        n_cells,
        Vec3::new(0.0, 0.0, 2.0),
        1.2 * g,
        0.0,
        0.0,
        1.568e-5,
    );
    // The bed's voidage where the beads are.
    let centres = mesh.cell_centres();
    for (a, c) in fields.alpha.iter_mut().zip(centres) {
        *a = if c.z > 0.01 && c.z < top { 0.4 } else { 1.0 };
    }
    let wall: Vec<bool> = (0..mesh.n_faces())
        .map(|f| f >= mesh.n_internal_faces())
        .collect();
    let plates = vec![(Vec3::new(0.0, 0.0, 0.01), Vec3::z())];
    let packing = Packing::new(
        SolidsStressModel::HarrisCrighton(HarrisCrighton::default()),
        &mesh,
        g,
        &wall,
        &plates,
    )
    .unwrap();
    let mut setup = EngineSetup::frozen(
        cloud,
        mesh,
        GasSource::Cells(fields),
        GasProperties {
            rho: 1.2,
            nu: 1.568e-5,
        },
        g,
    )
    .unwrap();
    setup.collisions = CollisionStage::new(
        CollisionSettings {
            collision_model: CollisionModel::NanbuBabovsky,
            restitution: 0.97,
            friction: 0.09,
            ..Default::default()
        },
        n_cells,
    );
    setup.plates = plates;
    let mut e = Engine::new(setup).unwrap();
    e.stages.packing = Some(packing);
    e.options.keep_element_forces = false;
    pool.install(|| {
        for _ in 0..WARM_UP {
            e.step(dt).expect("warm-up step");
        }
    });
    (pool, e)
}

fn main() {
    let blocks: usize = std::env::var("CYLFLOW_BENCH_BLOCKS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20);
    println!(
        "dense_bed ({N} beads, Goldschmidt box): particle-steps per second, best and median of \
         blocks of {STEPS} steps"
    );
    for (threads, dt) in [1usize, 2]
        .into_iter()
        .flat_map(|t| DTS.into_iter().map(move |dt| (t, dt)))
    {
        let (pool, mut e) = scene(threads, dt);
        let mut bench = step_scene::engine(1000, false);
        let lattice = bench.state.cloud.clone();
        let mut bench_ns = Vec::with_capacity(blocks);
        let warm = e.state.cloud.clone();
        let clock0 = e.state.clock;
        let steps = (N * STEPS) as f64;
        let mut totals = Vec::with_capacity(blocks);
        let mut best = [f64::INFINITY; 6];
        for _ in 0..blocks {
            e.state.cloud.clone_from(&warm);
            e.state.clock = clock0;
            let before = e.report.times;
            let t0 = Instant::now();
            pool.install(|| {
                for _ in 0..STEPS {
                    e.step(dt).expect("step");
                }
            });
            totals.push(t0.elapsed().as_secs_f64());
            let per = |a: Duration, b: Duration| (a - b).as_secs_f64() * 1e9 / steps;
            let now = [
                per(e.report.times.locate, before.locate),
                per(
                    e.report.times.forces + e.report.times.gather,
                    before.forces + before.gather,
                ),
                per(e.report.times.integrate, before.integrate),
                per(e.report.times.collide, before.collide),
                per(e.report.times.packing, before.packing),
                per(e.report.times.walls, before.walls),
            ];
            for (b, x) in best.iter_mut().zip(now) {
                *b = b.min(x);
            }
            bench_ns.push(step_scene::timed_block(&pool, &mut bench, &lattice, STEPS));
        }
        bench_ns.sort_by(f64::total_cmp);
        totals.sort_by(f64::total_cmp);
        let (b, m) = (totals[0], totals[totals.len() / 2]);
        println!(
            "{threads} thread(s), dt {dt:.0e} s: best {:5.2} M/s ({:5.2} M/s per thread), median {:5.2} M/s; best \
             stage wall time per particle-step (ns): locate {:.1}, forces {:.1}, integrate {:.1}, \
             collide {:.1}, packing {:.1}, walls and drift {:.1}",
            steps / b / 1e6,
            steps / b / 1e6 / threads as f64,
            steps / m / 1e6,
            best[0],
            best[1],
            best[2],
            best[3],
            best[4],
            best[5],
        );
        // The bed's one element per bead: a particle-step is an element-step.
        let bed_best = b * 1e9 / steps;
        println!(
            "    the bench scene in turn (1000 resting cylinders, as step_best): best {:.0} ns per \
             element-step, the bed's best {bed_best:.0}: bed / bench {:.2}x",
            bench_ns[0],
            bed_best / bench_ns[0],
        );
    }
}
