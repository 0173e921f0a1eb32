//! The fused particle step (locate, forces, integrate and walls per block of
//! particles, `Engine::fuse_stages`) against the same stages run one after
//! the other over all particles: each particle's stages read only its own
//! state and the gas, so the two schedules must give the same bits, with
//! wall impacts and particles leaving through an open boundary (the path
//! where a block stops after the locate and the outflow policy puts the
//! particle back) included, on 1 and 2 threads.

use cylflow::gas::{CellFields, GasProperties, GasSource};
use cylflow::mesh::{Mesh, Patch, PatchKind};
use cylflow::pipeline::{Engine, EngineSetup, Outflow};
use cylflow::state::{Cloud, ParticleClass, Quat, Vec3};
use rand::RngExt;

/// A 0.1 x 0.1 x 0.2 m box of 10 x 10 x 20 cells, walls on five sides and
/// an open top (`zMax` a plain patch).
fn open_top_box() -> Mesh {
    let m = Mesh::box_mesh([10, 10, 20], [0.0; 3], [0.1, 0.1, 0.2]).expect("box mesh");
    let points: Vec<[f64; 3]> = m.points().iter().map(|p| [p.x, p.y, p.z]).collect();
    let faces: Vec<Vec<u32>> = (0..m.n_faces() as u32)
        .map(|f| m.face(f).to_vec())
        .collect();
    let patches = m
        .patches()
        .iter()
        .map(|p| {
            let mut p: Patch = p.clone();
            if p.name == "zMax" {
                p.kind = PatchKind::Patch;
                p.type_name = "patch".into();
            }
            p
        })
        .collect();
    Mesh::from_parts(points, &faces, m.owner(), m.neighbour(), patches).expect("open-top box")
}

/// 2000 cylinders of 6 x 2 mm (4 elements) anywhere in the box, with random
/// orientations, velocities up to 10 m/s per axis and angular velocities up
/// to 200 rad/s, in an upward gas of 8 m/s: within 300 steps of 0.1 ms some
/// hit the walls and some leave through the top, to be recycled into the
/// bottom.
fn engine(fuse: bool) -> Engine {
    let mesh = open_top_box();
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
    let mut rng = cylflow::rng::stream(7, cylflow::rng::Purpose::Injection, 0, 0);
    let mut r = |s: f64| (rng.random::<f64>() - 0.5) * s;
    for i in 0..2000 {
        let x = Vec3::new(0.05 + r(0.09), 0.05 + r(0.09), 0.1 + r(0.19));
        let q = Quat::from_scaled_axis(Vec3::new(r(6.0), r(6.0), r(6.0)));
        let v = Vec3::new(r(20.0), r(20.0), r(20.0));
        let w = Vec3::new(r(400.0), r(400.0), r(400.0));
        cloud.push(i, 0, x, v, q, w);
    }
    let rho = 1.2;
    let gas = GasSource::Cells(CellFields::uniform(
        mesh.n_cells(),
        Vec3::new(0.0, 0.0, 8.0),
        rho * Vec3::new(0.0, 0.0, -9.81),
        0.0,
        0.0,
        1.5e-5,
    ));
    let setup = EngineSetup {
        outflow: Outflow::Recycle {
            lo: Vec3::new(0.01, 0.01, 0.01),
            hi: Vec3::new(0.09, 0.09, 0.03),
        },
        ..EngineSetup::frozen(
            cloud,
            mesh,
            gas,
            GasProperties { rho, nu: 1.5e-5 },
            Vec3::new(0.0, 0.0, -9.81),
        )
        .expect("setup")
    };
    let mut e = Engine::new(setup).expect("engine");
    e.fuse_stages = fuse;
    e
}

/// Every stored number of the particle state, as bits.
fn state_bits(c: &Cloud) -> Vec<u64> {
    let v3 = |v: &[Vec3]| {
        v.iter()
            .flat_map(|x| x.iter().map(|y| y.to_bits()))
            .collect::<Vec<_>>()
    };
    let mut b = Vec::new();
    for a in [
        &c.pos,
        &c.vel,
        &c.omega,
        &c.force,
        &c.torque,
        &c.elem_pos,
        &c.elem_force,
    ] {
        b.extend(v3(a));
    }
    b.extend(
        c.q.iter()
            .flat_map(|q| q.coords.iter().map(|y| y.to_bits())),
    );
    b.extend(c.cell.iter().chain(&c.elem_cell).map(|&x| u64::from(x)));
    b
}

fn run(fuse: bool, threads: usize, keep_elements: bool) -> (Vec<u64>, u64, u64) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    let mut e = engine(fuse);
    e.keep_element_forces = keep_elements;
    pool.install(|| {
        for _ in 0..300 {
            e.step(1e-4).expect("step");
        }
    });
    (
        state_bits(&e.cloud),
        e.counters.wall_hits,
        e.counters.recycled,
    )
}

#[test]
fn fused_and_staged_steps_give_the_same_bits() {
    for keep in [true, false] {
        let staged = run(false, 2, keep);
        // The scene exercises both rare paths: wall impacts and recycling
        // (so that the comparison covers them, not only free flight).
        assert!(staged.1 > 100, "only {} wall hits", staged.1);
        assert!(staged.2 > 10, "only {} particles recycled", staged.2);
        for threads in [1, 2] {
            let fused = run(true, threads, keep);
            assert_eq!(
                (fused.1, fused.2),
                (staged.1, staged.2),
                "wall hits and recycled particles, fused on {threads} thread(s) vs staged"
            );
            let differ = fused
                .0
                .iter()
                .zip(&staged.0)
                .filter(|(a, b)| a != b)
                .count();
            assert_eq!(
                differ, 0,
                "{differ} numbers differ, fused on {threads} thread(s) vs staged (keep elements {keep})"
            );
        }
    }
}
