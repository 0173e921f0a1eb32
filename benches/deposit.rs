//! Throughput of the deposit stage (elements per second): binning by cell,
//! counting volume fraction, Ksl/Us and the k-epsilon sources, written into
//! import-sized slices, for 1e5 and 1e6 elements; plus the spreading variant.
//!
//! Synthetic case: a 3D box of cubic cells (about 8 elements per cell on
//! average, a dense CFD-DEM loading), elements in random cells (the worst
//! case for memory locality; real clouds sorted by position do better).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use cylflow::block::ElementBeta;
use cylflow::coupling::{
    CellFields, CellNeighbours, CouplingSettings, Deposit, ElementData, GasCells, Spreading,
};
use cylflow::state::Vec3;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

struct Case {
    cell: Vec<u32>,
    volume: Vec<f64>,
    /// The elements' drag, as the force stage keeps it.
    drag: Vec<ElementBeta>,
    fluct: Vec<Vec3>,
    cell_volume: Vec<f64>,
    u: Vec<f64>,
    k: Vec<f64>,
    eps: Vec<f64>,
    nu: Vec<f64>,
    neighbours: CellNeighbours,
}

fn case(n_elem: usize) -> Case {
    let side = ((n_elem / 8) as f64).cbrt().ceil() as usize;
    let n_cells = side * side * side;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let mut r = || rng.random::<f64>() - 0.5;
    let cell = (0..n_elem)
        .map(|e| ((e as u64 * 2_654_435_761) % n_cells as u64) as u32)
        .collect();
    let lists: Vec<Vec<u32>> = (0..n_cells)
        .map(|c| {
            let (i, j, k) = (c % side, (c / side) % side, c / (side * side));
            let mut l = Vec::new();
            let id = |i: usize, j: usize, k: usize| (i + side * (j + side * k)) as u32;
            if i > 0 {
                l.push(id(i - 1, j, k))
            }
            if i + 1 < side {
                l.push(id(i + 1, j, k))
            }
            if j > 0 {
                l.push(id(i, j - 1, k))
            }
            if j + 1 < side {
                l.push(id(i, j + 1, k))
            }
            if k > 0 {
                l.push(id(i, j, k - 1))
            }
            if k + 1 < side {
                l.push(id(i, j, k + 1))
            }
            l
        })
        .collect();
    Case {
        cell,
        volume: vec![1e-9; n_elem],
        drag: (0..n_elem)
            .map(|_| {
                let beta = 1e-5 * (1.0 + r());
                ElementBeta::isotropic(beta, Vec3::new(r(), r(), r()) * 1e-5)
            })
            .collect(),
        fluct: (0..n_elem).map(|_| Vec3::new(r(), r(), r())).collect(),
        cell_volume: vec![1e-6; n_cells],
        u: (0..3 * n_cells).map(|_| r()).collect(),
        k: vec![0.1; n_cells],
        eps: vec![1.0; n_cells],
        nu: vec![1.5e-5; n_cells],
        neighbours: CellNeighbours::from_lists(&lists).unwrap(),
    }
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("deposit");
    group.sample_size(10);
    for &n in &[100_000usize, 1_000_000] {
        let cs = case(n);
        let nc = cs.cell_volume.len();
        let mut out = vec![0.0; 9 * nc];
        group.throughput(Throughput::Elements(n as u64));
        for (label, spreading) in [
            ("counting", None),
            ("spreading", Some(Spreading::default())),
        ] {
            let mut dep = Deposit::new(CouplingSettings {
                spreading,
                ..Default::default()
            })
            .unwrap();
            group.bench_with_input(BenchmarkId::new(label, n), &n, |b, _| {
                b.iter(|| {
                    let mut f = CellFields::from_import_block(&mut out, nc).unwrap();
                    dep.run(
                        &ElementData {
                            cell: &cs.cell,
                            volume: &cs.volume,
                            drag: &cs.drag,
                            fluct: &cs.fluct,
                        },
                        &GasCells {
                            volume: &cs.cell_volume,
                            u: &cs.u,
                            k: &cs.k,
                            epsilon: &cs.eps,
                            nu: &cs.nu,
                            turbulent: true,
                        },
                        Some(&cs.neighbours),
                        &mut f,
                    )
                    .unwrap()
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
