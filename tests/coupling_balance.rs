//! Coupling stage on random clouds in a small synthetic mesh (cell volumes
//! and face neighbours given directly, no mesh module): exact momentum
//! balance, volume fraction integrating to the solid volume, spreading
//! weights, determinism across thread counts, and input errors.

use cylflow::block::ElementBeta;
use cylflow::coupling::{
    CellFields, CellNeighbours, CouplingSettings, Deposit, ElementData, GasCells, Spreading,
    element_volumes, momentum_balance,
};
use cylflow::error::Error;
use cylflow::state::{Cloud, ParticleClass, Quat, Vec3};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// A side^3 box of cells with random volumes (0.5..1.5 x 1e-6 m3: the
/// algorithms must not assume uniform cells) and the 6-neighbour lists.
fn mesh(side: usize, rng: &mut Xoshiro256PlusPlus) -> (Vec<f64>, CellNeighbours) {
    let n = side * side * side;
    let vol = (0..n).map(|_| 1e-6 * (0.5 + rng.random::<f64>())).collect();
    let id = |i: usize, j: usize, k: usize| (i + side * (j + side * k)) as u32;
    let lists: Vec<Vec<u32>> = (0..n)
        .map(|c| {
            let (i, j, k) = (c % side, (c / side) % side, c / (side * side));
            let mut l = Vec::new();
            if i > 0 {
                l.push(id(i - 1, j, k));
            }
            if i + 1 < side {
                l.push(id(i + 1, j, k));
            }
            if j > 0 {
                l.push(id(i, j - 1, k));
            }
            if j + 1 < side {
                l.push(id(i, j + 1, k));
            }
            if k > 0 {
                l.push(id(i, j, k - 1));
            }
            if k + 1 < side {
                l.push(id(i, j, k + 1));
            }
            l
        })
        .collect();
    (vol, CellNeighbours::from_lists(&lists).unwrap())
}

/// A random cloud of two classes; elements in random cells, about 3% outside.
fn cloud(n: usize, n_cells: usize, rng: &mut Xoshiro256PlusPlus) -> Cloud {
    let mut c = Cloud {
        classes: vec![
            ParticleClass {
                name: "a".into(),
                length: 0.004,
                diameter: 0.001,
                density: 700.0,
                n_elements: 4,
            },
            ParticleClass {
                name: "b".into(),
                length: 0.006,
                diameter: 0.0008,
                density: 900.0,
                n_elements: 7,
            },
        ],
        ..Default::default()
    };
    for i in 0..n {
        c.push(
            i as u64,
            (i % 2) as u32,
            Vec3::zeros(),
            Vec3::zeros(),
            Quat::identity(),
            Vec3::zeros(),
        );
    }
    for cell in c.elem_cell.iter_mut() {
        *cell = if rng.random::<f64>() < 0.03 {
            u32::MAX
        } else {
            rng.random_range(0..n_cells as u32)
        };
    }
    c
}

fn r3(rng: &mut Xoshiro256PlusPlus, s: f64) -> Vec3 {
    Vec3::new(
        rng.random::<f64>() - 0.5,
        rng.random::<f64>() - 0.5,
        rng.random::<f64>() - 0.5,
    ) * (2.0 * s)
}

/// Everything one deposit needs, owned.
struct Case {
    cloud: Cloud,
    vol_e: Vec<f64>,
    beta: Vec<f64>,
    drag: Vec<Vec3>,
    /// Both, as the force stage keeps them.
    kept: Vec<ElementBeta>,
    fluct: Vec<Vec3>,
    v_e: Vec<Vec3>,
    cell_vol: Vec<f64>,
    nb: CellNeighbours,
    u: Vec<f64>,
    k: Vec<f64>,
    eps: Vec<f64>,
    nu: Vec<f64>,
}

/// `drift`: mean gas velocity; `noise`: element-seen deviation from the cell
/// velocity (interpolation + turbulence), 0 = elements saw U_c exactly.
fn case(seed: u64, drift: Vec3, noise: f64) -> Case {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let (cell_vol, nb) = mesh(4, &mut rng);
    let nc = cell_vol.len();
    let cloud = cloud(150, nc, &mut rng);
    let mut vol_e = Vec::new();
    element_volumes(&cloud, &mut vol_e);
    let ne = cloud.n_elements_total();
    let u: Vec<f64> = (0..nc)
        .flat_map(|_| (drift + r3(&mut rng, 1.0)).as_slice().to_vec())
        .collect();
    let mut beta = Vec::with_capacity(ne);
    let mut drag = Vec::with_capacity(ne);
    let mut fluct = Vec::with_capacity(ne);
    let mut v_e = Vec::with_capacity(ne);
    for e in 0..ne {
        let c = cloud.elem_cell[e];
        let uc = if c == u32::MAX {
            drift
        } else {
            let c = c as usize;
            Vec3::new(u[3 * c], u[3 * c + 1], u[3 * c + 2])
        };
        let b = 1e-5 * (0.1 + rng.random::<f64>());
        let v = r3(&mut rng, 2.0);
        let up = r3(&mut rng, noise);
        beta.push(b);
        v_e.push(v);
        fluct.push(up);
        drag.push((uc + up - v) * b);
    }
    let kept = beta
        .iter()
        .zip(&drag)
        .map(|(&b, &f)| ElementBeta::isotropic(b, f))
        .collect();
    Case {
        cloud,
        vol_e,
        beta,
        drag,
        kept,
        fluct,
        v_e,
        cell_vol,
        nb,
        u,
        k: vec![0.05; nc],
        eps: vec![0.8; nc],
        nu: vec![1.5e-5; nc],
    }
}

impl Case {
    /// The deposit's element input, as the engine hands it over.
    fn elements(&self) -> ElementData<'_> {
        ElementData {
            cell: &self.cloud.elem_cell,
            volume: &self.vol_e,
            drag: &self.kept,
            fluct: &self.fluct,
        }
    }
    /// The gas cells the deposit reads (turbulent).
    fn gas(&self) -> GasCells<'_> {
        GasCells {
            volume: &self.cell_vol,
            u: &self.u,
            k: &self.k,
            epsilon: &self.eps,
            nu: &self.nu,
            turbulent: true,
        }
    }
}

/// Owned import block.
struct Out(Vec<f64>, usize);
impl Out {
    fn new(n: usize) -> Self {
        Out(vec![f64::NAN; 9 * n], n)
    }
    fn fields(&mut self) -> CellFields<'_> {
        CellFields::from_import_block(&mut self.0, self.1).unwrap()
    }
    fn alpha(&self) -> &[f64] {
        &self.0[..self.1]
    }
    fn ksl(&self) -> &[f64] {
        &self.0[self.1..2 * self.1]
    }
    fn us(&self) -> &[f64] {
        &self.0[2 * self.1..5 * self.1]
    }
}

fn run(cs: &Case, settings: CouplingSettings) -> (Out, cylflow::coupling::DepositStats) {
    let mut dep = Deposit::new(settings).unwrap();
    let mut out = Out::new(cs.cell_vol.len());
    let stats = dep
        .run(&cs.elements(), &cs.gas(), Some(&cs.nb), &mut out.fields())
        .unwrap();
    (out, stats)
}

fn settings(spreading: Option<Spreading>) -> CouplingSettings {
    CouplingSettings {
        // Low enough that no cell is clamped here (checked), so the integral
        // of 1 - alpha must be the solid volume exactly.
        alpha_min: 1e-3,
        spreading,
        ..Default::default()
    }
}

#[test]
fn gas_receives_exactly_what_the_particles_lose() {
    let dt = 2e-4;
    for (seed, drift, noise) in [
        // Elements saw the cell velocity: Us is the beta-weighted mean.
        (1, Vec3::zeros(), 0.0),
        // Interpolated / fluctuating seen velocity: the difference goes into Us.
        (2, Vec3::zeros(), 0.5),
        // Strong mean drift (net momentum far from zero, |U| >> |U - v|
        // nowhere: a hard case for the cancellation in Us - U).
        (3, Vec3::new(8.0, 0.0, -3.0), 0.3),
    ] {
        let cs = case(seed, drift, noise);
        for sp in [None, Some(Spreading::default())] {
            let (out, stats) = run(&cs, settings(sp));
            let bal = momentum_balance(
                &cs.cloud.elem_cell,
                &cs.drag,
                &cs.u,
                &cs.cell_vol,
                out.ksl(),
                out.us(),
                dt,
            );
            // 1e-10 is the requirement. Expected error: each cell's
            // Ksl (Us - U) V re-derives -sum F from two divisions and a
            // subtraction, relative error ~ 1e-16 |U| / |sum F / sum beta|
            // ~ 1e-15 here; sums over ~1600 elements add ~1e-13 at most,
            // relative to the scale sum |F| (the net may nearly cancel).
            let err = bal.relative_error();
            assert!(err < 1e-10, "seed {seed}: relative momentum error {err:e}");
            if drift.norm() > 0.0 {
                // With a drift the net itself is large: also relative to it alone.
                let net_err = (bal.gas_gain - bal.particle_loss).norm() / bal.particle_loss.norm();
                assert!(net_err < 1e-10, "relative to the net: {net_err:e}");
            }
            assert_eq!(stats.untransferred, Vec3::zeros());
            assert!(
                stats.elements_outside > 0,
                "the case should have elements outside the mesh"
            );
            println!(
                "seed {seed} spreading {}: gas {:?} particles {:?} rel err {err:.2e}",
                sp.is_some(),
                bal.gas_gain,
                bal.particle_loss
            );
        }
    }
}

#[test]
fn us_is_the_beta_weighted_solids_velocity_when_elements_saw_the_cell_velocity() {
    let cs = case(4, Vec3::new(1.0, 2.0, 0.5), 0.0);
    let (out, _) = run(&cs, settings(None));
    let nc = cs.cell_vol.len();
    let mut sb = vec![0.0; nc];
    let mut sbv = vec![Vec3::zeros(); nc];
    for e in 0..cs.beta.len() {
        let c = cs.cloud.elem_cell[e];
        if c != u32::MAX {
            sb[c as usize] += cs.beta[e];
            sbv[c as usize] += cs.v_e[e] * cs.beta[e];
        }
    }
    for c in 0..nc {
        // Ksl = sum beta / V: same sum in the same (ascending element) order,
        // so bit-identical up to the one division.
        assert!((out.ksl()[c] - sb[c] / cs.cell_vol[c]).abs() <= 1e-15 * out.ksl()[c]);
        if sb[c] > 0.0 {
            let want = sbv[c] / sb[c];
            let got = Vec3::new(out.us()[3 * c], out.us()[3 * c + 1], out.us()[3 * c + 2]);
            // Us = U - sum F / sum beta equals sum beta v / sum beta in exact
            // arithmetic; rounding of the O(|U| + |v|) ~ 5 m/s terms: 1e-13 m/s.
            assert!((got - want).norm() < 1e-13, "cell {c}: {got:?} vs {want:?}");
        }
    }
}

#[test]
fn volume_fraction_integrates_to_the_solid_volume() {
    let cs = case(5, Vec3::zeros(), 0.1);
    let inside: f64 = cs
        .vol_e
        .iter()
        .zip(&cs.cloud.elem_cell)
        .filter(|(_, c)| **c != u32::MAX)
        .map(|(v, _)| v)
        .sum();
    for sp in [
        None,
        Some(Spreading::default()),
        Some(Spreading {
            strength: 1.0,
            passes: 3,
        }),
    ] {
        let (out, stats) = run(&cs, settings(sp));
        assert_eq!(stats.clamped_cells, 0);
        let integral: f64 = out
            .alpha()
            .iter()
            .zip(&cs.cell_vol)
            .map(|(a, v)| (1.0 - a) * v)
            .sum();
        // Counting is exact up to the summation order; the spreading fluxes
        // are antisymmetric, so they conserve to rounding; forming 1 - alpha
        // from alpha ~ 0.9 loses ~1e-16 per cell relative to V, i.e. 1e-15
        // of the solid volume per cell: 1e-12 for 64 cells is generous.
        let rel = (integral - inside).abs() / inside;
        assert!(
            rel < 1e-12,
            "spreading {sp:?}: integral {integral:e} vs solid {inside:e} ({rel:e})"
        );
        assert!((stats.solid_volume - inside).abs() / inside < 1e-12);
        assert!(out.alpha().iter().all(|a| *a > 0.0 && *a <= 1.0));
    }
}

#[test]
fn spreading_weights_and_uniform_fields() {
    // Uniform 5^3 mesh: one element in the centre cell.
    let side = 5;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    let (_, nb) = mesh(side, &mut rng);
    let n = side * side * side;
    let v = vec![1e-6; n];
    let centre = 2 + side * (2 + side * 2);
    let run1 = |cells: &[u32], vol_e: &[f64], cell_vol: &[f64], sp: Spreading| {
        let mut dep = Deposit::new(CouplingSettings {
            alpha_min: 1e-6,
            spreading: Some(sp),
            ..Default::default()
        })
        .unwrap();
        let ne = cells.len();
        let no_drag = vec![ElementBeta::default(); ne];
        let z3 = vec![Vec3::zeros(); ne];
        let u = vec![0.0; 3 * cell_vol.len()];
        let kk = vec![0.0; cell_vol.len()];
        let mut out = Out::new(cell_vol.len());
        dep.run(
            &ElementData {
                cell: cells,
                volume: vol_e,
                drag: &no_drag,
                fluct: &z3,
            },
            &GasCells {
                volume: cell_vol,
                u: &u,
                k: &kk,
                epsilon: &kk,
                nu: &kk,
                turbulent: false,
            },
            Some(&nb),
            &mut out.fields(),
        )
        .unwrap();
        dep.solid_volume().to_vec()
    };
    let sp = Spreading {
        strength: 0.6,
        passes: 1,
    };
    let s = run1(&[centre as u32], &[1e-7], &v, sp);
    // Documented weights on a uniform mesh: keep 1 - strength, give
    // strength/6 to each of the 6 face neighbours (exact up to rounding).
    assert!((s[centre] - 0.4e-7).abs() < 1e-22);
    for &m in nb.of(centre) {
        assert!((s[m as usize] - 0.1e-7).abs() < 1e-22);
    }
    let others: f64 = (0..n)
        .filter(|c| *c != centre && !nb.of(centre).contains(&(*c as u32)))
        .map(|c| s[c].abs())
        .sum();
    assert_eq!(others, 0.0);

    // A uniform solid fraction on cells of unequal volume (and at the
    // boundary, with fewer neighbours) is left unchanged: one element per
    // cell of volume phi V_c.
    let cell_vol: Vec<f64> = (0..n).map(|_| 1e-6 * (0.5 + rng.random::<f64>())).collect();
    let cells: Vec<u32> = (0..n as u32).collect();
    let vol_e: Vec<f64> = cell_vol.iter().map(|v| 0.2 * v).collect();
    let s = run1(
        &cells,
        &vol_e,
        &cell_vol,
        Spreading {
            strength: 1.0,
            passes: 4,
        },
    );
    for c in 0..n {
        // 1e-15 relative: each pass adds fluxes D (phi_n - phi_c) with phi
        // equal up to one rounding.
        assert!(
            (s[c] / cell_vol[c] - 0.2).abs() < 1e-15,
            "cell {c}: {}",
            s[c] / cell_vol[c]
        );
    }
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let cs = case(6, Vec3::new(0.0, 0.0, 3.0), 0.4);
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run(&cs, settings(Some(Spreading::default()))).0.0)
    };
    let a = on(1);
    let b = on(3);
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
}

#[test]
fn bad_inputs_are_errors() {
    let cs = case(7, Vec3::zeros(), 0.0);
    let nc = cs.cell_vol.len();
    let mut dep = Deposit::new(settings(None)).unwrap();
    let mut out = Out::new(nc);
    let mut cells = cs.cloud.elem_cell.clone();
    cells[3] = nc as u32 + 5;
    let e = dep
        .run(
            &ElementData {
                cell: &cells,
                ..cs.elements()
            },
            &cs.gas(),
            None,
            &mut out.fields(),
        )
        .unwrap_err();
    assert!(e.to_string().contains("element 3 is in cell"), "{e}");
    let e = dep
        .run(
            &ElementData {
                volume: &cs.vol_e[1..],
                ..cs.elements()
            },
            &cs.gas(),
            None,
            &mut out.fields(),
        )
        .unwrap_err();
    assert!(e.to_string().contains("element volume"), "{e}");
    let e = CellNeighbours::from_lists(&[vec![1], vec![]]).unwrap_err();
    assert!(e.to_string().contains("symmetric"), "{e}");
    let e = Deposit::new(CouplingSettings {
        alpha_min: 0.0,
        ..Default::default()
    })
    .unwrap_err();
    assert!(matches!(e, Error::Runtime(_)) && e.to_string().contains("alphaMin"));
    // Spreading without a neighbour list.
    let mut dep = Deposit::new(settings(Some(Spreading::default()))).unwrap();
    let e = dep
        .run(&cs.elements(), &cs.gas(), None, &mut out.fields())
        .unwrap_err();
    assert!(e.to_string().contains("neighbour"), "{e}");
}
