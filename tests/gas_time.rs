//! Frozen gas from a time directory (`gas { type time; time 0.5; }`): the
//! particles feel the same pressure gradient as in a coupled run, where the
//! engine adds the hydrostatic part back to the solver's kinematic p
//! (`rho (grad p + g)`), and a missing `p` is an error naming the file.

mod common;

use common::{repo_root, run_foam, scratch_case};
use cylflow::gas::{GasProperties, read_time_directory};
use cylflow::mesh::Mesh;
use cylflow::state::Vec3;
use std::fmt::Write;
use std::path::Path;

fn field(class: &str, object: &str, dims: &str, values: &[String]) -> String {
    let mut s = format!(
        "FoamFile {{ version 2.0; format ascii; class {class}; object {object}; }}\n\
         dimensions {dims};\ninternalField nonuniform List<{}> {}\n(\n",
        if class == "volScalarField" {
            "scalar"
        } else {
            "vector"
        },
        values.len()
    );
    for v in values {
        writeln!(s, "{v}").unwrap();
    }
    s.push_str(");\nboundaryField { walls { type zeroGradient; } }\n");
    s
}

/// The settling box (4 x 4 x 8 cells of 1 cm) with a time directory 0.5
/// holding U = (0.1, 0, 0) and, unless `with_p` is false, the kinematic
/// p = 2 z (m2/s2).
fn case_with_time(name: &str, with_p: bool) -> (std::path::PathBuf, Mesh) {
    let dir = scratch_case(&repo_root().join("tests/cases/settling_box"), name);
    run_foam("blockMesh", &dir, &[]);
    let mesh = Mesh::read_case(&dir).unwrap();
    let t = dir.join("0.5");
    std::fs::create_dir_all(&t).unwrap();
    let c = mesh.cell_centres();
    let u: Vec<String> = c.iter().map(|_| "(0.1 0 0)".to_string()).collect();
    std::fs::write(
        t.join("U"),
        field("volVectorField", "U", "[0 1 -1 0 0]", &u),
    )
    .unwrap();
    if with_p {
        let p: Vec<String> = c.iter().map(|x| format!("{:.17e}", 2.0 * x.z)).collect();
        std::fs::write(
            t.join("p"),
            field("volScalarField", "p", "[0 2 -2 0 0]", &p),
        )
        .unwrap();
    }
    (dir, mesh)
}

/// grad p = rho (grad p_k + g) = 1.2 ((0, 0, 2) + (0, 0, -9.81)) Pa/m in
/// every cell. Tolerance 1e-12 relative to |rho g|: the least-squares
/// gradient is exact for a linear field (boundary cells included, their
/// stencil is one-sided but still spans 3-D), so only rounding of
/// centre differences of 1 cm at coordinates up to 8 cm remains.
#[test]
fn frozen_pressure_gradient_includes_the_hydrostatic_part() {
    let (dir, mesh) = case_with_time("gas_time_hydrostatic", true);
    let g = Vec3::new(0.0, 0.0, -9.81);
    let gp = GasProperties {
        rho: 1.2,
        nu: 1.5e-5,
    };
    let f = read_time_directory(&dir, "0.5", &mesh, gp, g).unwrap();
    let want = 1.2 * (Vec3::new(0.0, 0.0, 2.0) + g);
    for (c, gp) in f.grad_p.iter().enumerate() {
        assert!(
            (gp - want).norm() <= 1e-12 * 1.2 * 9.81,
            "cell {c}: grad p {gp:?}, expected {want:?}"
        );
        assert_eq!(f.u[c], Vec3::new(0.1, 0.0, 0.0));
    }
    // Laminar: no k, no epsilon files.
    assert!(f.k.iter().chain(&f.epsilon).all(|&x| x == 0.0));
}

#[test]
fn frozen_gas_without_p_is_an_error_naming_the_file() {
    let (dir, mesh) = case_with_time("gas_time_no_p", false);
    let gp = GasProperties {
        rho: 1.2,
        nu: 1.5e-5,
    };
    let e = read_time_directory(&dir, "0.5", &mesh, gp, Vec3::new(0.0, 0.0, -9.81))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&Path::new("0.5").join("p").display().to_string()),
        "{e}"
    );
}
