//! The particle step (locate, gather, forces, integrate, walls) gives the
//! same bits on 1 and 2 rayon threads, and the located cells are the
//! brute-force ones: cylinders thrown about a closed box of wall faces fast
//! enough to change cells and hit walls every few steps.

use cylflow::gas::{CellFields, GasProperties, GasSource};
use cylflow::mesh::Mesh;
use cylflow::pipeline::{Engine, EngineSetup};
use cylflow::state::{Cloud, ParticleClass, Quat, Vec3};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

fn engine(n: usize) -> Engine {
    let mesh = Mesh::box_mesh([10, 10, 20], [0.0; 3], [0.1, 0.1, 0.2]).unwrap();
    let mut cloud = Cloud {
        classes: vec![ParticleClass {
            name: "pellet".into(),
            length: 0.006,
            diameter: 0.002,
            density: 800.0,
            n_elements: 4,
        }],
        ..Default::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let mut u = |a: f64, b: f64| a + (b - a) * rng.random::<f64>();
    for i in 0..n {
        let x = Vec3::new(u(0.005, 0.095), u(0.005, 0.095), u(0.005, 0.195));
        let v = Vec3::new(u(-3.0, 3.0), u(-3.0, 3.0), u(-3.0, 3.0));
        let w = Vec3::new(u(-300.0, 300.0), u(-300.0, 300.0), u(-300.0, 300.0));
        let q = Quat::from_scaled_axis(Vec3::new(u(-3.0, 3.0), u(-3.0, 3.0), u(-3.0, 3.0)));
        cloud.push(i as u64, 0, x, v, q, w);
    }
    let n_cells = mesh.n_cells();
    let rho = 1.2;
    let mut gas = CellFields::uniform(
        n_cells,
        Vec3::new(0.0, 0.0, 2.0),
        rho * Vec3::new(0.0, 0.0, -9.81),
        0.0,
        0.0,
        1.5e-5,
    );
    // Dense and dilute cells: both branches of the Gidaspow drag.
    for (c, a) in gas.alpha.iter_mut().enumerate() {
        *a = if c % 3 == 0 {
            0.6
        } else {
            1.0 - 0.01 * (c % 7) as f64
        };
    }
    Engine::new(
        EngineSetup::frozen(
            cloud,
            mesh,
            GasSource::Cells(gas),
            GasProperties { rho, nu: 1.5e-5 },
            Vec3::new(0.0, 0.0, -9.81),
        )
        .unwrap(),
    )
    .unwrap()
}

fn run(threads: usize) -> Engine {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    // 3000 cylinders: several rayon leaves of every stage.
    let mut e = engine(3000);
    pool.install(|| {
        for _ in 0..100 {
            e.step(2e-4).unwrap();
        }
    });
    e
}

#[test]
fn step_is_bitwise_independent_of_threads_and_cells_are_brute_force() {
    let (a, b) = (run(1), run(2));
    let bits = |v: &[Vec3]| {
        v.iter()
            .flat_map(|x| x.iter().map(|c| c.to_bits()))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&a.state.cloud.pos), bits(&b.state.cloud.pos));
    assert_eq!(bits(&a.state.cloud.vel), bits(&b.state.cloud.vel));
    assert_eq!(bits(&a.state.cloud.omega), bits(&b.state.cloud.omega));
    assert_eq!(
        bits(&a.state.cloud.elem_force),
        bits(&b.state.cloud.elem_force)
    );
    let qb = |e: &Engine| {
        e.state
            .cloud
            .q
            .iter()
            .flat_map(|q| q.coords.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    assert_eq!(qb(&a), qb(&b));
    assert_eq!(a.state.cloud.elem_cell, b.state.cloud.elem_cell);
    assert_eq!(a.report.counters.wall_hits, b.report.counters.wall_hits);
    // The scene must exercise the walls (and hence cell changes).
    assert!(
        a.report.counters.wall_hits > 100,
        "{} wall hits",
        a.report.counters.wall_hits
    );
    // Located at the start of the last step: every element in the cell
    // brute force finds for the position it was located at (the box cells
    // partition the domain, so the answer is unique); an element outside the
    // mesh takes its centroid's cell.
    let mesh = a.stages.mesh.as_ref().unwrap();
    for i in 0..a.state.cloud.len() {
        for e in a.state.cloud.elements(i) {
            let expect = mesh
                .locate_brute(&a.state.cloud.elem_pos[e])
                .unwrap_or(a.state.cloud.cell[i]);
            assert_eq!(
                a.state.cloud.elem_cell[e], expect,
                "particle {i} element {e}"
            );
        }
    }
}
