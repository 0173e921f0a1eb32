//! The gas an element sees (`gasInterpolation cell | linear`), read from the
//! cell fields by the force stage through `CellGas`, in a linear velocity
//! field on a box mesh, where both options have an exact answer:
//! - `cell`: the value at the element's cell centre, bit for bit;
//! - `linear`: the cell value plus the least-squares cell gradient times the
//!   offset from the centre, which is exact for a linear field (every
//!   neighbour difference is G d exactly, so the normal equations return G):
//!   the field at the element to rounding (1e-12 relative to |u| allows a
//!   few hundred ulp of the 3x3 solve and the products).
//!
//! And through the whole step: the Stokes force on a resting sphere is
//! 3 pi mu d times the gas velocity the option gives.

use cylflow::gas::{CellFields, CellGas, GasProperties, GasSource, Interpolation};
use cylflow::mesh::Mesh;
use cylflow::physics::{DragModelName, ForceSettings, GasAt};
use cylflow::pipeline::{Engine, EngineSetup};
use cylflow::state::{Cloud, ParticleClass, Quat, Vec3};
use rand::{RngExt, SeedableRng};

const H: f64 = 0.08;

/// A linear field with all nine gradient components non-zero.
fn u_exact(x: &Vec3) -> Vec3 {
    Vec3::new(
        0.3 + 5.0 * x.y - 2.0 * x.z + 1.0 * x.x,
        -0.1 + 3.0 * x.x + 0.5 * x.y - 4.0 * x.z,
        1.0 - 2.0 * x.x + 6.0 * x.y + 0.7 * x.z,
    )
}

fn mesh_and_fields() -> (Mesh, CellFields) {
    let mesh = Mesh::box_mesh([8, 8, 8], [0.0; 3], [H; 3]).unwrap();
    let mut f = CellFields::uniform(
        mesh.n_cells(),
        Vec3::zeros(),
        Vec3::zeros(),
        0.0,
        0.0,
        1.5e-5,
    );
    for (u, c) in f.u.iter_mut().zip(mesh.cell_centres()) {
        *u = u_exact(c);
    }
    f.update_gradients(&mesh);
    (mesh, f)
}

#[test]
fn cell_gas_gives_the_cell_value_or_the_linear_field() {
    let (mesh, f) = mesh_and_fields();
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
    let pos: Vec<Vec3> = (0..500)
        .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()) * H)
        .collect();
    let cells: Vec<u32> = pos.iter().map(|x| mesh.locate(x, None).unwrap()).collect();
    let fluct: Vec<Vec3> = (0..pos.len())
        .map(|k| Vec3::new(0.01 * k as f64, -0.02, 0.03))
        .collect();
    let view = |centres, fluct| CellGas {
        fields: &f,
        rho: 1.2,
        centres,
        fluct,
        n: pos.len(),
    };
    let (cell, linear) = (view(None, None), view(Some(mesh.cell_centres()), None));
    let turbulent = view(Some(mesh.cell_centres()), Some(&fluct[..]));
    let mut worst_cell_error: f64 = 0.0;
    for e in 0..pos.len() {
        let c = cells[e] as usize;
        let exact = u_exact(&pos[e]);
        let g = cell.at(e, cells[e], &pos[e]);
        assert_eq!(g.u, f.u[c], "cell value at element {e}");
        assert_eq!((g.alpha, g.rho, g.mu), (1.0, 1.2, 1.2 * 1.5e-5));
        worst_cell_error = worst_cell_error.max((g.u - exact).norm());
        let l = linear.at(e, cells[e], &pos[e]).u;
        assert!(
            (l - exact).norm() < 1e-12 * exact.norm(),
            "linear at {e}: {l} vs {exact}"
        );
        let t = turbulent.at(e, cells[e], &pos[e]).u;
        assert!(
            (t - (exact + fluct[e])).norm() < 1e-12 * exact.norm(),
            "fluctuation at {e}"
        );
    }
    // The staircase the linear option removes: up to |G| h/2 (h = 1 cm).
    assert!(worst_cell_error > 0.01, "{worst_cell_error}");
}

#[test]
fn the_force_stage_uses_the_chosen_interpolation() {
    let (mesh, f) = mesh_and_fields();
    let d = 1e-4;
    let x = Vec3::new(0.0331, 0.0467, 0.0219);
    for interpolation in [Interpolation::Cell, Interpolation::Linear] {
        let mut cloud = Cloud {
            classes: vec![ParticleClass {
                name: "sphere".into(),
                length: 0.0,
                diameter: d,
                density: 1000.0,
                n_elements: 1,
            }],
            ..Default::default()
        };
        cloud.push(0, 0, x, Vec3::zeros(), Quat::identity(), Vec3::zeros());
        let props = GasProperties {
            rho: 1.2,
            nu: 1.5e-5,
        };
        let setup = EngineSetup {
            interpolation,
            force_settings: ForceSettings {
                drag_model: DragModelName::Stokes,
                pressure_gradient: false,
                buoyancy: false,
                ..Default::default()
            },
            ..EngineSetup::frozen(
                cloud,
                mesh.clone(),
                GasSource::Cells(f.clone()),
                props,
                Vec3::zeros(),
            )
            .unwrap()
        };
        let mut e = Engine::new(setup).unwrap();
        e.step(1e-5).unwrap();
        let c = mesh.locate(&x, None).unwrap() as usize;
        let seen = match interpolation {
            Interpolation::Cell => f.u[c],
            Interpolation::Linear => u_exact(&x),
        };
        // Stokes drag of the resting sphere: 3 pi mu d u (Stokes 1851).
        let expected = 3.0 * std::f64::consts::PI * props.rho * props.nu * d * seen;
        let got = e.state.cloud.elem_force[0];
        assert!(
            (got - expected).norm() < 1e-12 * expected.norm(),
            "{interpolation:?}: {got} vs {expected}"
        );
    }
}
