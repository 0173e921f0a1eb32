//! Collision throughput: the impulse law alone (collisions per second per
//! core), and the collision stage on a cooling-like gas of cylinders and of
//! spheres (time per particle step, collisions per second).
//!
//! Run: `cargo bench --bench collide`. Figures are printed by criterion;
//! the stage benches also print the collisions per call so that the stage's
//! collisions per second follow from the time per call.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use cylflow::contacts::impulse::{ContactBody, ImpactLaw, collision_matrix, resolve};
use cylflow::contacts::{CollisionCells, CollisionSettings, CollisionStage};
use cylflow::state::{Cloud, ParticleClass, Quat, Vec3};
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::hint::black_box;

fn gauss3(rng: &mut Xoshiro256PlusPlus) -> Vec3 {
    Vec3::new(
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
    )
}

fn random_quat(rng: &mut Xoshiro256PlusPlus) -> Quat {
    let g = gauss3(rng);
    Quat::from_quaternion(nalgebra::Quaternion::new(
        rng.sample(StandardNormal),
        g.x,
        g.y,
        g.z,
    ))
}

fn cloud(class: ParticleClass, n: usize, side: f64, seed: u64) -> Cloud {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut c = Cloud {
        classes: vec![class],
        ..Default::default()
    };
    for i in 0..n {
        let pos = Vec3::new(rng.random(), rng.random(), rng.random()) * side;
        let q = random_quat(&mut rng);
        let w = gauss3(&mut rng) * 300.0;
        c.push(i as u64, 0, pos, gauss3(&mut rng), q, w);
    }
    c
}

fn bench_impulse(c: &mut Criterion) {
    // Cylinder-like contacts (L/d = 4): arms up to the half-length.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let class = ParticleClass {
        name: "rod".into(),
        length: 4e-3,
        diameter: 1e-3,
        density: 800.0,
        n_elements: 4,
    };
    let inv_i = Vec3::new(
        1.0 / class.inertia_transverse(),
        1.0 / class.inertia_transverse(),
        1.0 / class.inertia_axial(),
    );
    let cases: Vec<_> = (0..1024)
        .map(|_| {
            let r1 = random_quat(&mut rng).to_rotation_matrix().into_inner();
            let r2 = random_quat(&mut rng).to_rotation_matrix().into_inner();
            let b1 = ContactBody {
                inv_mass: 1.0 / class.mass(),
                inv_inertia: ContactBody::world_inv_inertia(&r1, &inv_i),
                arm: gauss3(&mut rng) * 1e-3,
            };
            let b2 = ContactBody {
                arm: gauss3(&mut rng) * 1e-3,
                inv_inertia: ContactBody::world_inv_inertia(&r2, &inv_i),
                ..b1
            };
            let n = gauss3(&mut rng).normalize();
            let mut u = gauss3(&mut rng);
            if u.dot(&n) > 0.0 {
                u = -u;
            }
            (collision_matrix(&b1, &b2), u, n)
        })
        .collect();
    let law = ImpactLaw {
        restitution: 0.8,
        friction: 0.3,
    };
    let mut g = c.benchmark_group("impulse");
    g.throughput(Throughput::Elements(cases.len() as u64));
    g.bench_function("resolve_cylinder_contacts_1024", |b| {
        b.iter(|| {
            let mut acc = Vec3::zeros();
            for (k, u, n) in &cases {
                acc += resolve(k, u, n, &law).impulse;
            }
            black_box(acc)
        })
    });
    g.finish();
}

fn bench_stage(c: &mut Criterion) {
    let n = 20_000;
    let side = 0.1;
    let mut g = c.benchmark_group("stage");
    g.throughput(Throughput::Elements(n as u64));
    for (name, class) in [
        (
            "cylinders_20k",
            ParticleClass {
                name: "rod".into(),
                length: 4e-3,
                diameter: 1e-3,
                density: 800.0,
                n_elements: 4,
            },
        ),
        (
            "spheres_20k",
            ParticleClass {
                name: "ball".into(),
                length: 0.0,
                diameter: 2e-3,
                density: 2500.0,
                n_elements: 1,
            },
        ),
    ] {
        let mut cl = cloud(class, n, side, 2);
        let mut stage = CollisionStage::new(
            CollisionSettings {
                restitution: 1.0,
                friction: 0.3,
                cells: CollisionCells::Grid {
                    spacing: side / 10.0,
                },
                ..Default::default()
            },
            0,
        );
        // dt giving ~0.1 collisions per particle per step.
        let dt = 2e-3;
        let s = stage.run(&mut cl, &[], dt, 0, 1).unwrap();
        println!(
            "{name}: {} collisions per call ({:.3} per particle), {} sub-steps max",
            s.collisions,
            2.0 * s.collisions as f64 / n as f64,
            s.max_substeps
        );
        let mut step = 1;
        g.bench_function(name, |b| {
            b.iter(|| {
                step += 1;
                black_box(stage.run(&mut cl, &[], dt, step, 1).unwrap())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_impulse, bench_stage);
criterion_main!(benches);
