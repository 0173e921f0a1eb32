//! No particle crosses a wall or a plate, whatever the force (issue #12):
//! the integrator only computes each particle's drift, the impulses of the
//! step (collisions, packing, walls) change it, and the wall stage sweeps
//! the very displacement the particle then makes (`pipeline`, `walls`).
//!
//! The scene is built to break a stage that checked the velocity only: a
//! closed box of mesh faces with a particle-only plate across it, spheres
//! and rods shaken by a gas whose pressure gradient would accelerate them
//! at ~1000 g (downwards, then sideways), with large steps (a sphere's drift
//! per step is up to several of its radii), collisions and the dense-bed
//! packing on. After every step every centroid must be inside the box and
//! above the plate, and no sphere may overlap a wall or the plate by more
//! than round-off.

use cylflow::contacts::{CollisionModel, CollisionSettings, CollisionStage};
use cylflow::gas::{CellFields, GasProperties, GasSource};
use cylflow::mesh::Mesh;
use cylflow::packing::Packing;
use cylflow::physics::solids_stress::{HarrisCrighton, SolidsStressModel};
use cylflow::pipeline::{Engine, EngineSetup};
use cylflow::state::{Cloud, ParticleClass, Quat, Vec3};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

const BOX: f64 = 0.02;
const PLATE_Z: f64 = 0.004;

fn scene() -> Engine {
    let mesh = Mesh::box_mesh([5, 5, 10], [0.0; 3], [BOX, BOX, 2.0 * BOX]).unwrap();
    let classes = vec![
        ParticleClass {
            name: "bead".into(),
            length: 0.0,
            diameter: 1e-3,
            density: 1000.0,
            n_elements: 1,
        },
        ParticleClass {
            name: "rod".into(),
            length: 3e-3,
            diameter: 1e-3,
            density: 1000.0,
            n_elements: 3,
        },
    ];
    let mut cloud = Cloud {
        classes,
        ..Default::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(12);
    let mut u = |a: f64, b: f64| a + (b - a) * rng.random::<f64>();
    for i in 0..200u64 {
        let x = Vec3::new(
            u(0.003, BOX - 0.003),
            u(0.003, BOX - 0.003),
            u(PLATE_Z + 0.003, 2.0 * BOX - 0.003),
        );
        let q = Quat::from_scaled_axis(Vec3::new(u(-3.0, 3.0), u(-3.0, 3.0), u(-3.0, 3.0)));
        let v = Vec3::new(u(-2.0, 2.0), u(-2.0, 2.0), u(-2.0, 2.0));
        cloud.push(i, (i % 2) as u32, x, v, q, Vec3::zeros());
    }
    let n_cells = mesh.n_cells();
    // Physical pressure gradient of 1e7 Pa/m upwards: a force of -V grad p,
    // 1e4 m/s2 downwards on a particle of 1000 kg/m3.
    let gas = GasSource::Cells(CellFields::uniform(
        n_cells,
        Vec3::zeros(),
        Vec3::new(0.0, 0.0, 1e7),
        0.0,
        0.0,
        1.5e-5,
    ));
    let wall: Vec<bool> = (0..mesh.n_faces())
        .map(|f| f >= mesh.n_internal_faces())
        .collect();
    let plates = vec![(Vec3::new(0.0, 0.0, PLATE_Z), Vec3::z())];
    let packing = Packing::new(
        SolidsStressModel::HarrisCrighton(HarrisCrighton::default()),
        &mesh,
        Vec3::new(0.0, 0.0, -9.81),
        &wall,
        &plates,
    )
    .unwrap();
    let mut setup = EngineSetup::frozen(
        cloud,
        mesh,
        gas,
        GasProperties {
            rho: 1.2,
            nu: 1.5e-5,
        },
        Vec3::new(0.0, 0.0, -9.81),
    )
    .unwrap();
    setup.collisions = CollisionStage::new(
        CollisionSettings {
            collision_model: CollisionModel::NanbuBabovsky,
            restitution: 0.97,
            friction: 0.1,
            ..Default::default()
        },
        n_cells,
    );
    setup.plates = plates;
    let mut engine = Engine::new(setup).unwrap();
    engine.stages.packing = Some(packing);
    engine
}

/// Every centroid inside the box and above the plate; spheres overlap no
/// wall (1e-9 m: round-off of the sweep's gap).
fn check(engine: &Engine, step: usize) {
    let c = &engine.state.cloud;
    for i in 0..c.len() {
        let x = c.pos[i];
        assert!(
            x.iter().all(|v| v.is_finite()),
            "step {step}: particle {i} at {x:?}"
        );
        assert!(
            (0.0..BOX).contains(&x.x)
                && (0.0..BOX).contains(&x.y)
                && x.z > PLATE_Z
                && x.z < 2.0 * BOX,
            "step {step}: particle {i} (class {}) left the box or crossed the plate: {x:?}",
            c.class[i]
        );
        if c.class[i] == 0 {
            let r = 0.5e-3 - 1e-9;
            let inside = x.x > r && x.x < BOX - r && x.y > r && x.y < BOX - r;
            assert!(
                inside && x.z > PLATE_Z + r && x.z < 2.0 * BOX - r,
                "step {step}: sphere {i} overlaps a wall: {x:?}"
            );
        }
    }
}

#[test]
fn no_particle_crosses_a_wall_or_the_plate_whatever_the_force() {
    let mut engine = scene();
    // dt = 2e-3 s: the gas force alone moves a free particle by
    // a dt^2 / 2 = 2 cm per step, four times the box's cell.
    let dt = 2e-3;
    for step in 0..80 {
        if step == 40 {
            // Sideways now, and upwards: against the side walls and the lid.
            if let GasSource::Cells(f) = &mut engine.stages.gas {
                f.grad_p.fill(Vec3::new(-7e6, 3e6, -5e6));
            }
        }
        engine.step(dt).unwrap();
        check(&engine, step);
    }
    let c = engine.report.counters;
    eprintln!(
        "{} wall impacts, {} collisions, {} stopped drifts",
        c.wall_hits, c.collisions, c.wall_stops
    );
    // The walls did the work (the test would be empty otherwise), and the
    // last resort of the wall stage was needed.
    assert!(
        c.wall_hits > 2_000 && c.wall_stops > 0,
        "{} wall impacts, {} stopped drifts",
        c.wall_hits,
        c.wall_stops
    );
}
