//! The Harris-Crighton solids stress (`physics::solids_stress`), applied by
//! the implicit packing stage (`packing`), gives a poured bed the excluded
//! volume that the stochastic collisions lack: 5500 spheres of 1 mm dropped
//! from a loose lattice onto the floor of a 20 mm x 20 mm column of 4 mm
//! cells (the mesh of `tests/cases/bed_box`) come to rest as a bed several
//! cell layers deep, at close packing, carried by the stress. Without it
//! they collapse into one overlapping layer (checked here too; the Nanbu
//! pairing, off here, has no excluded volume either). The constants are the
//! defaults.
//!
//! The gas is at rest and 100 times as viscous as air (nu = 1.5e-3 m2/s), so
//! that the drag damps the bed's elastic oscillation on the stress within
//! about 0.05 s (particle relaxation time rho_p d^2 / (18 mu) = 0.03 s) and the
//! run reaches rest in 0.4 s of simulated time; at rest the drag vanishes, so
//! the gas viscosity does not enter the final state.

use cylflow::gas::{CellFields, GasProperties, GasSource};
use cylflow::mesh::Mesh;
use cylflow::packing::Packing;
use cylflow::physics::solids_stress::{HarrisCrighton, SolidsStressModel};
use cylflow::pipeline::{Engine, EngineSetup};
use cylflow::state::{Cloud, ParticleClass, Quat, Vec3};

const D: f64 = 0.001;
const RHO_P: f64 = 1000.0;
const RHO_G: f64 = 1.2;
const G: f64 = 9.81;
const CELL: f64 = 0.004;

/// The stress of the test: the default Harris-Crighton constants.
const MODEL: fn() -> HarrisCrighton = HarrisCrighton::default;
const N: usize = 5500;

/// 5500 beads on a loose lattice in the column, at rest, with or without
/// the solids stress.
fn poured(with_stress: bool) -> (Engine, ParticleClass) {
    let mesh = Mesh::box_mesh([5, 5, 20], [-0.01, -0.01, 0.0], [0.01, 0.01, 0.08]).unwrap();
    let class = ParticleClass {
        name: "bead".into(),
        length: 0.0,
        diameter: D,
        density: RHO_P,
        n_elements: 1,
    };
    let mut cloud = Cloud {
        classes: vec![class.clone()],
        ..Default::default()
    };
    // Loose simple cubic lattice, pitch 1.25 mm (solids fraction 0.27),
    // 16 x 16 per layer, from 1 mm above the floor.
    let n = N;
    let pitch = 0.00125;
    for i in 0..n {
        let (ix, iy, iz) = (i % 16, (i / 16) % 16, i / 256);
        let x = Vec3::new(
            -0.01 + pitch * (ix as f64 + 0.5),
            -0.01 + pitch * (iy as f64 + 0.5),
            0.001 + pitch * iz as f64,
        );
        cloud.push(
            i as u64,
            0,
            x,
            Vec3::zeros(),
            Quat::identity(),
            Vec3::zeros(),
        );
    }
    let nu = 1.5e-3;
    let n_cells = mesh.n_cells();
    let gas = GasSource::Cells(CellFields::uniform(
        n_cells,
        Vec3::zeros(),
        RHO_G * Vec3::new(0.0, 0.0, -G),
        0.0,
        0.0,
        nu,
    ));
    let model = MODEL;
    let walls: Vec<bool> = (0..mesh.n_faces())
        .map(|f| f >= mesh.n_internal_faces())
        .collect();
    let stress = Packing::new(
        SolidsStressModel::HarrisCrighton(model()),
        &mesh,
        Vec3::new(0.0, 0.0, -G),
        &walls,
        &[],
    )
    .unwrap();
    let mut engine = Engine::new(
        EngineSetup::frozen(
            cloud,
            mesh,
            gas,
            GasProperties { rho: RHO_G, nu },
            Vec3::new(0.0, 0.0, -G),
        )
        .unwrap(),
    )
    .unwrap();
    if with_stress {
        engine.stages.packing = Some(stress);
    }
    (engine, class)
}
/// Solids fraction per cell counted from the element cells.
fn cell_theta(engine: &Engine, class: &ParticleClass) -> Vec<f64> {
    let mut theta = vec![0.0; 500];
    for &c in &engine.state.cloud.elem_cell {
        theta[c as usize] += class.volume() / CELL.powi(3);
    }
    theta
}

/// Without the stress the stochastic-collision-free beads pass through each
/// other and collapse onto the floor: after 0.2 s the bottom cell layer
/// holds the whole bed (measured: all of it, mean theta 1.80, nearly three
/// times close packing; bound theta > 1). This is the failure the stress
/// removes.
#[test]
fn poured_bed_without_the_stress_collapses_into_one_layer() {
    let (mut engine, class) = poured(false);
    for _ in 0..1600 {
        engine.step(1.25e-4).unwrap();
    }
    let theta = cell_theta(&engine, &class);
    let bottom = theta[..25].iter().sum::<f64>() / 25.0;
    let total = theta.iter().sum::<f64>() / 25.0;
    eprintln!(
        "no stress: bottom layer theta {bottom:.3}, share {:.3}",
        bottom / total
    );
    assert!(bottom > 1.0, "bottom layer theta {bottom}");
}

#[test]
fn poured_bed_rests_on_the_solids_stress_below_close_packing() {
    let (mut engine, class) = poured(true);
    let model = MODEL();
    let n = N;
    // The DEM sub-step of the coupled bed runs (5e-4 s / 4).
    let dt = 1.25e-4;
    let (steps, window) = (3200, 800);
    let layers = 20;
    let per_layer = 25;
    let (mut floor_sum, mut speed_sum) = (0.0, 0.0);
    for k in 0..steps {
        engine.step(dt).unwrap();
        if k >= steps - window {
            let ss = engine.stages.packing.as_ref().unwrap();
            // Stress the floor exerts: tau of each bottom cell times its floor face.
            floor_sum += ss.stress[..per_layer].iter().sum::<f64>() * CELL * CELL;
            speed_sum += engine.state.cloud.vel.iter().map(|v| v.norm()).sum::<f64>() / n as f64;
        }
    }
    let floor = floor_sum / window as f64;
    let v_mean = speed_sum / window as f64;
    let ss = engine.stages.packing.as_ref().unwrap();
    let layer_theta: Vec<f64> = (0..layers)
        .map(|k| {
            ss.theta[k * per_layer..(k + 1) * per_layer]
                .iter()
                .sum::<f64>()
                / per_layer as f64
        })
        .collect();
    let max_theta = ss.theta.iter().cloned().fold(0.0, f64::max);
    let weight = n as f64 * class.volume() * (RHO_P - RHO_G) * G;
    eprintln!(
        "settled bed after {:.2} s: theta per layer {:.3?}\n  max cell theta {max_theta:.4}, \
         mean speed over the last {:.2} s {v_mean:.2e} m/s\n  floor stress force {floor:.4e} N, \
         buoyant weight {weight:.4e} N, ratio {:.4}\n  stage times:\n{}",
        steps as f64 * dt,
        &layer_theta[..6],
        window as f64 * dt,
        floor / weight,
        engine.report.times.report()
    );
    // Settled: the fall speed (0.4 m/s) is gone. What remains is the
    // agitation of the stress near close packing, where a bead is 0.008 of
    // a cell's volume: the packing's shares across faces (`packing`) keep
    // the counted fraction continuous (with a whole bead counted at once
    // the bed was kicked to a mean speed of 0.08 m/s), and the per-cell
    // momentum balance of the corrections adds a little (0.017 m/s
    // without it, 0.033 with it; without it, the corrections of a bubbling
    // bed added up to a spurious 7 % of its weight). Bound 0.05 m/s, an
    // eighth of the fall speed.
    assert!(v_mean < 0.05, "bed not settled: mean speed {v_mean} m/s");
    // Below close packing everywhere: beyond theta_cp the stress rises on its
    // eps (1 - theta) floor. Allowed: theta_cp + 0.01, about one bead more
    // per cell (0.008); measured 0.620 (theta_cp 0.62).
    assert!(max_theta < model.theta_cp + 0.01, "max theta {max_theta}");
    // Several layers, not one: the 2.9e-6 m3 of solids need at least 2.9 cell
    // layers at theta <= 0.62; the bottom three hold more than 90 % of it,
    // each above 0.45 (a bed, not a collapsed layer and a dilute cloud).
    let solid = n as f64 * class.volume();
    let layer_volume = per_layer as f64 * CELL.powi(3);
    let held: f64 = layer_theta.iter().sum::<f64>() * layer_volume;
    assert!(
        (held / solid - 1.0).abs() < 1e-9,
        "solid volume counted {held} of {solid}"
    );
    let bottom3 = layer_theta[..3].iter().sum::<f64>() * layer_volume;
    assert!(
        bottom3 > 0.9 * solid,
        "bottom three layers hold {}",
        bottom3 / solid
    );
    assert!(
        layer_theta[..3]
            .iter()
            .all(|&t| t > 0.45 && t < model.theta_cp)
    );
    // The stress carries the bed: at rest the buoyant weight is carried by the
    // floor, through the stress of the bottom cells (the packing has no flux
    // through walls, so the floor takes the bottom cells' stress T A) or
    // through the wall impacts of beads touching it: measured 88-93 %
    // through the stress. Bound: at least 75 %, and not more than the weight (5 %
    // for the agitation).
    assert!(
        floor > 0.75 * weight && floor < 1.05 * weight,
        "floor stress {floor} N, weight {weight} N"
    );
}
