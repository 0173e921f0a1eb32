//! The fused particle step (locate, forces, integrate and walls per block of
//! particles, `StepOptions::fuse_stages`) against the same stages run one after
//! the other over all particles: each particle's stages read only its own
//! state and the gas, so the two schedules must give the same bits, with
//! wall impacts and particles leaving through an open boundary (the path
//! where a block stops after the locate and the outflow policy puts the
//! particle back) included, on 1 and 2 threads, for two particle classes,
//! dense and dilute gas, cell and linear interpolation, two drag models,
//! with and without collisions, with turbulent dispersion (whose gather
//! over all particles splits the pass).

use cylflow::contacts::{CollisionSettings, CollisionStage};
use cylflow::gas::{CellFields, GasProperties, GasSource, Interpolation};
use cylflow::mesh::{Mesh, Patch, PatchKind};
use cylflow::packing::Packing;
use cylflow::physics::DragModelName;
use cylflow::physics::solids_stress::{HarrisCrighton, SolidsStressModel};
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

/// The ways the scene is varied: the interpolation of the gas velocity,
/// the drag model, collisions (then only locate, forces and integrate run
/// block by block, the walls after the collisions), and whether the steps
/// keep the element forces.
#[derive(Clone, Copy, Debug)]
struct Variant {
    linear: bool,
    drag: DragModelName,
    collisions: bool,
    keep_elements: bool,
    pitching: bool,
    /// Turbulent dispersion (k and epsilon in the gas): the gather stage
    /// over all particles splits the locate from the forces.
    dispersion: bool,
    /// The packing correction (default Harris-Crighton): its part over all
    /// particles between the collisions and the walls, its per-particle
    /// part in the walls' pass when fused, a pass of its own when staged.
    packing: bool,
}

/// 2000 cylinders anywhere in the box, two in three of 6 x 2 mm (4
/// elements), one in three of 12 x 2 mm (7 elements), with random
/// orientations, velocities up to 10 m/s per axis and angular velocities up
/// to 200 rad/s, in an upward gas of about 8 m/s that varies from cell to
/// cell (velocity, its gradient for the linear interpolation, and the
/// volume fraction 0.5 to 1, so that the drag laws take their dense and
/// dilute branches): within 300 steps of 0.1 ms some hit the walls and some
/// leave through the top, to be recycled into the bottom.
fn engine(v: Variant, fuse: bool) -> Engine {
    let mesh = open_top_box();
    let class = |name: &str, length: f64, n_elements: usize| ParticleClass {
        name: name.into(),
        length,
        diameter: 0.002,
        density: 800.0,
        n_elements,
    };
    let mut cloud = Cloud {
        classes: vec![class("pellet", 0.006, 4), class("rod", 0.012, 7)],
        ..Default::default()
    };
    let mut rng = cylflow::rng::stream(7, cylflow::rng::Purpose::Injection, 0, 0);
    let mut r = |s: f64| (rng.random::<f64>() - 0.5) * s;
    for i in 0..2000 {
        let x = Vec3::new(0.05 + r(0.09), 0.05 + r(0.09), 0.1 + r(0.19));
        let q = Quat::from_scaled_axis(Vec3::new(r(6.0), r(6.0), r(6.0)));
        let vel = Vec3::new(r(20.0), r(20.0), r(20.0));
        let w = Vec3::new(r(400.0), r(400.0), r(400.0));
        cloud.push(i, u32::from(i % 3 == 2), x, vel, q, w);
    }
    let rho = 1.2;
    let n = mesh.n_cells();
    let (k, epsilon) = if v.dispersion {
        (0.5, 20.0)
    } else {
        (0.0, 0.0)
    };
    let mut f = CellFields::uniform(
        n,
        Vec3::new(0.0, 0.0, 8.0),
        rho * Vec3::new(0.0, 0.0, -9.81),
        k,
        epsilon,
        1.5e-5,
    );
    for c in 0..n {
        f.alpha[c] = [1.0, 0.95, 0.85, 0.7, 0.5][c % 5];
        f.u[c] += Vec3::new((c % 7) as f64 * 0.3, (c % 11) as f64 * 0.1, 0.0);
        f.grad_u[c][(0, 1)] = 30.0 * ((c % 13) as f64 - 6.0);
        f.grad_u[c][(2, 2)] = 10.0 * ((c % 5) as f64 - 2.0);
    }
    let mut setup = EngineSetup {
        outflow: Outflow::Recycle {
            lo: Vec3::new(0.01, 0.01, 0.01),
            hi: Vec3::new(0.09, 0.09, 0.03),
            velocity: Vec3::zeros(),
        },
        ..EngineSetup::frozen(
            cloud,
            mesh,
            GasSource::Cells(f),
            GasProperties { rho, nu: 1.5e-5 },
            Vec3::new(0.0, 0.0, -9.81),
        )
        .expect("setup")
    };
    if v.linear {
        setup.interpolation = Interpolation::Linear;
    }
    setup.force_settings.drag_model = v.drag;
    if v.pitching {
        setup.force_settings.pitching_torque =
            cylflow::physics::pitching_torque::PitchingTorqueModel::Zastawny;
    }
    if v.dispersion {
        setup.dispersion = cylflow::turbulence::Dispersion::new(
            cylflow::turbulence::DispersionModel::EddyInteraction,
        );
    }
    if v.collisions {
        setup.collisions = CollisionStage::new(
            CollisionSettings {
                weight: 200.0,
                ..Default::default()
            },
            n,
        );
    }
    let mut e = Engine::new(setup).expect("engine");
    if v.packing {
        let mesh = open_top_box();
        let walls: Vec<bool> = (0..mesh.n_faces() as u32)
            .map(|f| mesh.is_wall_face(f))
            .collect();
        e.stages.packing = Some(
            Packing::new(
                SolidsStressModel::HarrisCrighton(HarrisCrighton::default()),
                &mesh,
                Vec3::new(0.0, 0.0, -9.81),
                &walls,
                &[],
            )
            .expect("packing"),
        );
    }
    e.options.fuse_stages = fuse;
    e.options.keep_element_forces = v.keep_elements;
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

/// The state after 300 steps, the wall hits, the recycled particles, the
/// collisions, the steps that ran block by block and the largest packing
/// correction (its bits).
fn run(v: Variant, fuse: bool, threads: usize) -> (Vec<u64>, [u64; 5]) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    let mut e = engine(v, fuse);
    pool.install(|| {
        for _ in 0..300 {
            e.step(1e-4).expect("step");
        }
    });
    let c = e.report.counters;
    (
        state_bits(&e.state.cloud),
        [
            c.wall_hits,
            c.recycled,
            c.collisions,
            c.fused_steps,
            c.packing_max_correction.to_bits(),
        ],
    )
}

#[test]
fn fused_and_staged_steps_give_the_same_bits() {
    let base = Variant {
        linear: false,
        drag: DragModelName::Gidaspow,
        collisions: false,
        keep_elements: true,
        pitching: false,
        dispersion: false,
        packing: false,
    };
    let variants = [
        base,
        Variant {
            keep_elements: false,
            ..base
        },
        Variant {
            linear: true,
            drag: DragModelName::HoelzerSommerfeld,
            ..base
        },
        Variant {
            collisions: true,
            ..base
        },
        Variant {
            pitching: true,
            ..base
        },
        Variant {
            dispersion: true,
            collisions: true,
            ..base
        },
        Variant {
            collisions: true,
            packing: true,
            ..base
        },
        // Every stage over all particles at once: the staged plan's eight
        // items.
        Variant {
            dispersion: true,
            collisions: true,
            packing: true,
            ..base
        },
    ];
    for v in variants {
        let (staged, [hits, recycled, collisions, fused_steps, packing]) = run(v, false, 2);
        // The scene exercises the rare paths (wall impacts, recycling,
        // collisions when on), so that the comparison covers them, not only
        // free flight; the staged run ran no step block by block.
        assert!(hits > 100, "{v:?}: only {hits} wall hits");
        assert!(recycled > 10, "{v:?}: only {recycled} particles recycled");
        assert_eq!(
            collisions > 0,
            v.collisions,
            "{v:?}: {collisions} collisions"
        );
        assert_eq!(fused_steps, 0, "{v:?}: staged run");
        // The packing corrected something (a dilute scene: small, but not
        // nothing), so that its two parts are compared.
        assert_eq!(
            f64::from_bits(packing) > 0.0,
            v.packing,
            "{v:?}: largest packing correction {}",
            f64::from_bits(packing)
        );
        for threads in [1, 2] {
            let fused = run(v, true, threads);
            assert_eq!(fused.1[3], 300, "{v:?}: every step block by block");
            assert_eq!(
                fused.1[..3],
                [hits, recycled, collisions],
                "{v:?}: wall hits, recycled particles and collisions, fused on {threads} \
                 thread(s) vs staged"
            );
            let differ = fused.0.iter().zip(&staged).filter(|(a, b)| a != b).count();
            assert_eq!(
                differ, 0,
                "{v:?}: {differ} numbers differ, fused on {threads} thread(s) vs staged"
            );
        }
    }
}

/// `recycle { min; max; velocity; }`: a particle leaving through the top
/// comes back inside the recycle box with the box's velocity and its own
/// orientation, and the count is kept.
#[test]
fn recycled_particles_enter_the_recycle_box_at_its_velocity() {
    let mesh = open_top_box();
    let mut cloud = Cloud {
        classes: vec![ParticleClass {
            name: "stalk".into(),
            length: 0.008,
            diameter: 0.002,
            density: 150.0,
            n_elements: 4,
        }],
        ..Default::default()
    };
    let q = Quat::from_scaled_axis(Vec3::new(0.3, 0.2, 0.0));
    // Just below the open top, moving out of it.
    cloud.push(
        0,
        0,
        Vec3::new(0.05, 0.05, 0.199),
        Vec3::new(0.0, 0.0, 5.0),
        q,
        Vec3::zeros(),
    );
    let (lo, hi) = (Vec3::new(0.02, 0.02, 0.005), Vec3::new(0.08, 0.08, 0.015));
    let velocity = Vec3::new(0.0, 0.0, 1.5);
    let n = mesh.n_cells();
    let f = CellFields::uniform(
        n,
        Vec3::new(0.0, 0.0, 5.0),
        1.2 * Vec3::new(0.0, 0.0, -9.81),
        0.0,
        0.0,
        1.5e-5,
    );
    let setup = EngineSetup {
        outflow: Outflow::Recycle { lo, hi, velocity },
        ..EngineSetup::frozen(
            cloud,
            mesh,
            GasSource::Cells(f),
            GasProperties {
                rho: 1.2,
                nu: 1.5e-5,
            },
            Vec3::new(0.0, 0.0, -9.81),
        )
        .expect("setup")
    };
    let mut e = Engine::new(setup).expect("engine");
    let axis_before = e.state.cloud.axis(0);
    for _ in 0..20 {
        e.step(1e-4).expect("step");
        if e.report.counters.recycled > 0 {
            break;
        }
    }
    assert_eq!(
        e.report.counters.recycled, 1,
        "the particle left and came back once"
    );
    assert_eq!(e.state.cloud.len(), 1);
    let x = e.state.cloud.pos[0];
    assert!(
        (0..3).all(|k| x[k] >= lo[k] && x[k] <= hi[k]),
        "recycled to {x:?}, outside the box"
    );
    // The rest of the step (drag, gravity) ran after the recycling: within
    // one step of 0.1 ms at accelerations below 20 m/s2 of the box's velocity.
    assert!(
        (e.state.cloud.vel[0] - velocity).norm() < 2e-3,
        "velocity {:?}, expected about {velocity:?}",
        e.state.cloud.vel[0]
    );
    assert!(
        (e.state.cloud.axis(0) - axis_before).norm() < 1e-3,
        "orientation kept"
    );
}
