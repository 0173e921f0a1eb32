//! The k-epsilon sources on cases worked out by hand:
//! S_k = -(1/V) sum_e u'_e . F_e (F_e the drag on element e; the gas gets -F_e),
//! kinematic S_k / rho; negative -> kSp = S_k/(rho k), epsSp = C3 S_k/(rho k),
//! the sink no faster than drag can damp the gas (kSp >= -2 Ksl/rho);
//! positive -> kSu = S_k/rho, epsSu = C3 eps/k S_k/rho.

use cylflow::block::ElementBeta;
use cylflow::coupling::{CellFields, CouplingSettings, Deposit, ElementData, GasCells};
use cylflow::state::Vec3;

struct Sources {
    k_su: f64,
    k_sp: f64,
    eps_su: f64,
    eps_sp: f64,
    ksl: f64,
}

/// One cell (V = 1e-6 m3, U = (1, 0, 0), k as given, eps = 0.5, rho = 1.2)
/// holding the given elements (beta, velocity, fluctuation seen).
fn one_cell(elems: &[(f64, Vec3, Vec3)], turbulent: bool, k: f64) -> Sources {
    one_cell_nu(elems, turbulent, k, 1.5e-5)
}

/// As [`one_cell`] with the gas viscosity nu (m2/s) of the cell.
fn one_cell_nu(elems: &[(f64, Vec3, Vec3)], turbulent: bool, k: f64, nu: f64) -> Sources {
    let u = [1.0, 0.0, 0.0];
    let cell = vec![0u32; elems.len()];
    let vol = vec![1e-9; elems.len()];
    let fluct: Vec<Vec3> = elems.iter().map(|e| e.2).collect();
    // The drag each element feels from the gas it saw: beta (U + u' - v).
    let drag: Vec<ElementBeta> = elems
        .iter()
        .map(|(b, v, up)| ElementBeta::isotropic(*b, (Vec3::new(u[0], u[1], u[2]) + up - v) * *b))
        .collect();
    let mut dep = Deposit::new(CouplingSettings {
        rho_gas: 1.2,
        c_eps3: 1.87,
        ..Default::default()
    })
    .unwrap();
    // The import block exactly as EXCHANGE.md lays it out (9 doubles per cell).
    let mut a = [0.0; 9];
    dep.run(
        &ElementData {
            cell: &cell,
            volume: &vol,
            drag: &drag,
            fluct: &fluct,
        },
        &GasCells {
            volume: &[1e-6],
            u: &u,
            k: &[k],
            epsilon: &[0.5],
            nu: &[nu],
            turbulent,
        },
        None,
        &mut CellFields::from_import_block(&mut a, 1).unwrap(),
    )
    .unwrap();
    Sources {
        ksl: a[1],
        k_su: a[5],
        k_sp: a[6],
        eps_su: a[7],
        eps_sp: a[8],
    }
}

/// Relative comparison; 1e-12: a handful of roundings in O(1) products.
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs()
}

#[test]
fn particle_at_rest_damps_turbulence() {
    // beta = 2e-5 kg/s, v = 0, u' = (0.3, -0.1, 0.2):
    // F = beta (U + u') = 2e-5 (1.3, -0.1, 0.2) N,
    // u'.F = 2e-5 (0.39 + 0.01 + 0.04) = 8.8e-6 W, S_k = -8.8e-6 / 1e-6 = -8.8 W/m3,
    // kinematic -8.8/1.2 = -7.3333 m2/s3 (negative: particles that do not
    // follow the eddies drain k).
    // k = 0.3 keeps the drag bound (|S_k| <= 2 Ksl/rho k = 2 * 20/1.2 * 0.3
    // = 10 m2/s3) inactive; the next test is the same cell with the bound on.
    let s = one_cell(
        &[(2e-5, Vec3::zeros(), Vec3::new(0.3, -0.1, 0.2))],
        true,
        0.3,
    );
    let sk = -8.8 / 1.2;
    assert_eq!(s.k_su, 0.0);
    assert_eq!(s.eps_su, 0.0);
    assert!(close(s.k_sp, sk / 0.3), "kSp {} vs {}", s.k_sp, sk / 0.3); // -24.44 1/s
    // 1/T = eps/k = 1.667 (the Kolmogorov bound sqrt(eps/nu)/6 = 30.4 1/s
    // is inactive): epsSp = C3 S_k/(rho k).
    assert!(close(s.eps_sp, 1.87 * sk / 0.3), "epsSp {}", s.eps_sp); // -45.71 1/s
    // The implicit forms reproduce the sources at the current k, eps:
    // kSp k = S_k/rho, epsSp eps = C3 eps/k S_k/rho.
    assert!(close(s.k_sp * 0.3, sk));
    assert!(close(s.eps_sp * 0.5, 1.87 * 0.5 / 0.3 * sk));
    assert!(close(s.ksl, 2e-5 / 1e-6));
}

#[test]
fn the_drag_bounds_the_sink_rate() {
    // The cell above at k = 0.06: u'.F gives S_k/rho = -7.333 m2/s3, more
    // than drag can take out of the gas's fluctuations, 2 Ksl/rho k =
    // 2 * 20/1.2 * 0.06 = 2.0 m2/s3 (the element's u' = (0.3, -0.1, 0.2)
    // carries more energy, 0.07 m2/s2, than the gas's k, and most of u'.F is
    // its correlation with the mean slip U - v, which averages out only over
    // many elements). So kSp = -2 Ksl/rho = -33.33 1/s, and epsSp =
    // C3 (eps/k) (kSp k)/eps = C3 kSp = -62.33 1/s.
    let e = [(2e-5, Vec3::zeros(), Vec3::new(0.3, -0.1, 0.2))];
    let s = one_cell(&e, true, 0.06);
    let rate = -2.0 * 20.0 / 1.2;
    assert!(close(s.k_sp, rate), "kSp {} vs {rate}", s.k_sp);
    assert!(close(s.eps_sp, 1.87 * rate), "epsSp {}", s.eps_sp);
    assert_eq!([s.k_su, s.eps_su], [0.0; 2]);
    // Where k has nearly vanished the sink stays the drag's rate: unbounded,
    // S_k/k was -7.3e15 1/s here, a diagonal that set the k solver's
    // residual normalisation for the whole mesh (k then froze everywhere).
    let s = one_cell(&e, true, 1e-15);
    assert!(close(s.k_sp, rate), "kSp {} at k = 1e-15", s.k_sp);
    // 1/T = min(eps/k, sqrt(eps/nu)/6) = 30.43 1/s (Kolmogorov), so
    // epsSp = C3 kSp k (1/T)/eps: of order 1e-15, not 1e0.
    let inv_t = 0.5f64.sqrt() / (6.0 * 1.5e-5f64.sqrt());
    assert!(
        close(s.eps_sp, 1.87 * rate * 1e-15 * inv_t / 0.5),
        "epsSp {}",
        s.eps_sp
    );
}

#[test]
fn particle_overtaking_along_its_fluctuation_feeds_turbulence() {
    // v = (2, 0, 0) faster than the gas, u' = (0.3, 0, 0): F = beta (1.3 - 2) e_x
    // = -1.4e-5 e_x N, u'.F = -4.2e-6 W, S_k = +4.2 W/m3, kinematic 3.5 m2/s3.
    let s = one_cell(
        &[(2e-5, Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.3, 0.0, 0.0))],
        true,
        0.06,
    );
    let sk = 4.2 / 1.2;
    assert_eq!(s.k_sp, 0.0);
    assert_eq!(s.eps_sp, 0.0);
    assert!(close(s.k_su, sk), "kSu {}", s.k_su);
    assert!(
        close(s.eps_su, 1.87 * 0.5 / 0.06 * sk),
        "epsSu {}",
        s.eps_su
    ); // 54.5 m2/s4
}

#[test]
fn sources_add_over_the_elements_of_a_cell() {
    // Two elements whose works cancel: first as above (-8.8e-6 W), second
    // u' = (0.3, 0, 0), v = (x, 0, 0) with beta = 1e-5 and u'.F = +8.8e-6 W:
    // 0.3 * 1e-5 (1.3 - x) = -8.8e-6 -> x = 1.3 + 8.8/3 = 4.2333..
    let x = 1.3 + 8.8 / 3.0;
    let s = one_cell(
        &[
            (2e-5, Vec3::zeros(), Vec3::new(0.3, -0.1, 0.2)),
            (1e-5, Vec3::new(x, 0.0, 0.0), Vec3::new(0.3, 0.0, 0.0)),
        ],
        true,
        0.06,
    );
    // The net is zero up to rounding of O(1e-5) terms: |S_k| < 1e-10 * 8.8.
    assert!(
        s.k_su.abs() < 1e-9 && s.k_sp.abs() < 1e-9 / 0.06,
        "{} {}",
        s.k_su,
        s.k_sp
    );
}

#[test]
fn no_sources_without_turbulence() {
    let e = [(2e-5, Vec3::zeros(), Vec3::new(0.3, -0.1, 0.2))];
    for s in [one_cell(&e, false, 0.06), one_cell(&e, true, 0.0)] {
        assert_eq!([s.k_su, s.k_sp, s.eps_su, s.eps_sp], [0.0; 4]);
        // The momentum exchange is unaffected.
        assert!(close(s.ksl, 20.0));
    }
}

/// Where k/eps falls below the Kolmogorov time scale the source uses
/// T = 6 sqrt(nu/eps) (Durbin 1991) with the cell's own viscosity, the one
/// the solver exports: a gas 10x as viscous as air has a sqrt(10) longer
/// Kolmogorov time and a sqrt(10) smaller epsilon source.
#[test]
fn kolmogorov_bound_uses_the_cells_viscosity() {
    // The overtaking element above: S_k / rho = 3.5 m2/s3. k = 1e-3, eps = 0.5:
    // k/eps = 2e-3 s; 6 sqrt(1.5e-5/0.5) = 3.29e-2 s and 6 sqrt(1.5e-4/0.5)
    // = 0.104 s both exceed it, so T is the bound in both gases.
    let e = [(2e-5, Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.3, 0.0, 0.0))];
    let sk = 4.2 / 1.2;
    for nu in [1.5e-5, 1.5e-4] {
        let s = one_cell_nu(&e, true, 1e-3, nu);
        let t = 6.0 * (nu / 0.5_f64).sqrt();
        assert!(close(s.k_su, sk), "kSu {}", s.k_su);
        assert!(
            close(s.eps_su, 1.87 * sk / t),
            "nu {nu}: epsSu {} vs {}",
            s.eps_su,
            1.87 * sk / t
        );
    }
}
