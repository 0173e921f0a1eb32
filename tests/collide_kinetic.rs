//! The collision stage against kinetic theory: collision frequency of hard
//! spheres, Haff's law, the cooling of rough cylinders, and bitwise identical
//! results on 1 and 2 threads.

use cylflow::contacts::{BodyShape, CollisionCells, CollisionSettings, CollisionStage};
use cylflow::state::{Cloud, ParticleClass, Quat, Vec3};
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;

fn gauss3(rng: &mut Xoshiro256PlusPlus) -> Vec3 {
    Vec3::new(
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
    )
}

/// N particles of one class, uniform in the periodic box [0, side)^3,
/// Maxwellian velocities of variance `t0` per component, random orientations.
fn cloud(class: ParticleClass, n: usize, side: f64, t0: f64, seed: u64) -> Cloud {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut c = Cloud {
        classes: vec![class],
        ..Default::default()
    };
    for i in 0..n {
        let pos = Vec3::new(rng.random(), rng.random(), rng.random()) * side;
        let vel = gauss3(&mut rng) * t0.sqrt();
        let g = gauss3(&mut rng);
        let q = Quat::from_quaternion(nalgebra::Quaternion::new(
            rng.sample(StandardNormal),
            g.x,
            g.y,
            g.z,
        ));
        c.push(i as u64, 0, pos, vel, q, Vec3::zeros());
    }
    c
}

/// Free streaming in the periodic box (keeps positions uniform).
fn drift(c: &mut Cloud, dt: f64, side: f64) {
    for (x, v) in c.pos.iter_mut().zip(&c.vel) {
        *x += v * dt;
        for k in 0..3 {
            x[k] = x[k].rem_euclid(side);
        }
    }
}

/// Translational granular temperature T = <|v - <v>|^2>/3.
fn temperature(c: &Cloud) -> f64 {
    let n = c.len() as f64;
    let mean = c.vel.iter().sum::<Vec3>() / n;
    c.vel.iter().map(|v| (v - mean).norm_squared()).sum::<f64>() / (3.0 * n)
}

/// Rotational and translational kinetic energies (about the mean velocity).
fn energies(c: &Cloud) -> (f64, f64) {
    let n = c.len() as f64;
    let mean = c.vel.iter().sum::<Vec3>() / n;
    let (mut rot, mut tr) = (0.0, 0.0);
    for i in 0..c.len() {
        let s = BodyShape::of(c.class_of(i));
        tr += 0.5 * s.mass() * (c.vel[i] - mean).norm_squared();
        let w = c.omega[i];
        rot += 0.5 * w.component_mul(&w).component_div(&s.inv_inertia_body).sum();
    }
    (rot, tr)
}

fn sphere_class(d: f64) -> ParticleClass {
    ParticleClass {
        name: "sphere".into(),
        length: 0.0,
        diameter: d,
        density: 2500.0,
        n_elements: 1,
    }
}

fn settings(e: f64, mu: f64, spacing: f64) -> CollisionSettings {
    CollisionSettings {
        restitution: e,
        friction: mu,
        cells: CollisionCells::Grid { spacing },
        ..Default::default()
    }
}

/// Least-squares line y = a + b x; returns (a, b, rms residual).
fn fit(x: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let b = sxy / sxx;
    let a = my - b * mx;
    let rms = (x
        .iter()
        .zip(y)
        .map(|(u, v)| (v - a - b * u).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    (a, b, rms)
}

/// Hard-sphere collision frequency per particle n sigma <g>, <g> = 4 sqrt(T/pi)
/// (kinetic theory of hard spheres), with n = (N - 1)/V the density of the other particles:
/// for uniform positions the expected number of partners in a particle's
/// collision cell is (N - 1) V_cell / V. Checked at a small step and at a
/// step 40 times the collision time (automatic sub-cycling).
#[test]
fn sphere_collision_frequency_matches_kinetic_theory() {
    let (d, t0, n): (f64, f64, usize) = (1e-3, 1.0, 20_000);
    let side: f64 = 0.2; // 400 grid cells of 0.025 m: 50 particles per cell
    let sigma = PI * d * d;
    let density = (n - 1) as f64 / side.powi(3);
    let nu = density * sigma * 4.0 * (t0 / PI).sqrt();
    for &(nu_dt, steps) in &[(0.05, 200), (40.0, 3)] {
        let mut c = cloud(sphere_class(d), n, side, t0, 1);
        // Elastic and smooth: the Maxwellian is an equilibrium.
        let mut stage = CollisionStage::new(settings(1.0, 0.0, side / 20.0), 0);
        let dt = nu_dt / nu;
        let (mut events, mut expected, mut max_sub) = (0u64, 0.0, 0);
        for step in 0..steps {
            let t = temperature(&c);
            let s = stage.run(&mut c, &[], dt, step, 99).unwrap();
            events += 2 * s.collisions; // two particles per collision
            expected += n as f64 * density * sigma * 4.0 * (t / PI).sqrt() * dt;
            max_sub = max_sub.max(s.max_substeps);
            drift(&mut c, dt, side);
        }
        let ratio = events as f64 / expected;
        println!(
            "nu dt = {nu_dt}: {events} collision events, expected {expected:.0}, ratio {ratio:.4}, \
             max sub-steps per cell {max_sub}"
        );
        // Statistics: ~2e5 events (Poisson, 0.2% relative), the sample's
        // <g> differs from the Maxwellian's by ~0.3% (N = 2e4) and the cell
        // occupancy term by ~0.1%: the 3% band is > 5 combined standard errors.
        assert!((ratio - 1.0).abs() < 0.03, "ratio {ratio}");
        if nu_dt > 1.0 {
            assert!(max_sub > 1, "a large step must be sub-cycled");
        }
    }
}

/// Haff's law for smooth inelastic spheres: T = T0/(1 + t/tau)^2 with
/// 1/tau = (4/sqrt(pi)) (1 - e^2) phi g0 sqrt(T0)/d and g0 = 1 (the
/// stochastic method is at the Boltzmann level: no excluded volume).
#[test]
fn homogeneous_cooling_of_spheres_follows_haff() {
    let (d, t0, n, e): (f64, f64, usize, f64) = (1e-3, 1.0, 20_000, 0.8);
    let side: f64 = 0.2;
    let phi = n as f64 * PI * d.powi(3) / 6.0 / side.powi(3);
    // Boltzmann rate with n = (N - 1)/V (see the frequency test).
    let phi_eff = phi * (n - 1) as f64 / n as f64;
    let tau = 1.0 / ((4.0 / PI.sqrt()) * (1.0 - e * e) * phi_eff * t0.sqrt() / d);
    let mut c = cloud(sphere_class(d), n, side, t0, 2);
    let mut stage = CollisionStage::new(settings(e, 0.0, side / 20.0), 0);
    let nu0 = (n - 1) as f64 / side.powi(3) * PI * d * d * 4.0 * (t0 / PI).sqrt();
    let (mut t, mut ts, mut ys) = (0.0, vec![0.0], vec![1.0 / t0.sqrt()]);
    let mut step = 0;
    while t < 3.0 * tau {
        // Keep about 0.02 collisions per particle per step as T falls.
        let temp = temperature(&c);
        let dt = 0.02 / (nu0 * (temp / t0).sqrt());
        stage.run(&mut c, &[], dt, step, 5).unwrap();
        drift(&mut c, dt, side);
        t += dt;
        step += 1;
        ts.push(t);
        ys.push(1.0 / temperature(&c).sqrt());
    }
    let (a, b, rms) = fit(&ts, &ys);
    let tau_fit = a / b;
    let rel = rms / (ys.iter().sum::<f64>() / ys.len() as f64);
    println!(
        "Haff: tau fit {tau_fit:.6e}, theory {tau:.6e} (ratio {:.4}), T_end/T0 {:.4}, \
         1/sqrt(T) fit rms residual {rel:.2e} relative, {step} steps",
        tau_fit / tau,
        1.0 / (ys.last().unwrap().powi(2) * t0)
    );
    // 5% band: the sample temperature is noisy at ~sqrt(2/(3N)) = 0.6% per
    // point, the fit over ~1000 points is far better; the Sonine
    // correction of Haff's rate at e = 0.8 is ~0.3%.
    assert!((tau_fit / tau - 1.0).abs() < 0.05, "tau {tau_fit} vs {tau}");
    // Linear in time: the residual is at the level of the sampling noise of
    // 1/sqrt(T) (0.3%), below 1%.
    assert!(rel < 0.01, "residual {rel}");
}

fn cylinder_class() -> ParticleClass {
    ParticleClass {
        name: "rod".into(),
        length: 4e-3,
        diameter: 1e-3,
        density: 800.0,
        n_elements: 4,
    }
}

/// Rough inelastic cylinders: a transient while rotation builds up from zero,
/// then the ratio of rotational to translational energy settles to a
/// constant and T falls as t^-2 (1/sqrt(T) linear in time).
///
/// mu = 0.8: with weak friction (mu = 0.3 at e = 0.8) we observed the ratio
/// to run away late in the run: a spin whose surface speed exceeds the
/// translational speeds only slides, losing a fraction ~ mu v/(w R) of its
/// energy per collision while translation loses a fixed fraction (1 - e^2),
/// so the sliding branch has an unstable fixed point. Strong friction keeps
/// the cooling state in the sticking regime.
#[test]
fn cooling_cylinders_reach_constant_energy_ratio_and_t_minus_2() {
    let (t0, n, e, mu): (f64, usize, f64, f64) = (1.0, 4000, 0.8, 0.8);
    let side: f64 = 0.1; // 8^3 cells of 12.5 mm: ~8 cylinders per cell
    let class = cylinder_class();
    let shape = BodyShape::of(&class);
    let sigma = cylflow::contacts::mean_cross_section(
        shape.half_len,
        shape.radius,
        shape.half_len,
        shape.radius,
    );
    let nu0 = (n - 1) as f64 / side.powi(3) * sigma * 4.0 * (t0 / PI).sqrt();
    let mut c = cloud(class, n, side, t0, 3);
    let mut stage = CollisionStage::new(settings(e, mu, side / 8.0), 0);
    let (mut t, mut step) = (0.0, 0u64);
    let (mut ts, mut temps, mut ratios) = (vec![], vec![], vec![]);
    // Collisions per particle accumulate as nu0 tau ln(1 + t/tau): run 80
    // collisions per particle (T falls by ~1e3).
    let mut coll_per_particle = 0.0;
    while coll_per_particle < 80.0 {
        let temp = temperature(&c);
        let dt = 0.05 / (nu0 * (temp / t0).sqrt());
        let s = stage.run(&mut c, &[], dt, step, 17).unwrap();
        coll_per_particle += 2.0 * s.collisions as f64 / n as f64;
        drift(&mut c, dt, side);
        t += dt;
        step += 1;
        let (rot, tr) = energies(&c);
        ts.push(t);
        temps.push(temperature(&c));
        ratios.push(rot / tr);
    }
    let len = ts.len();
    let marks: Vec<String> = (1..=10)
        .map(|k| format!("{:.3}", ratios[k * len / 10 - 1]))
        .collect();
    println!("E_rot/E_tr at tenths of the run: {}", marks.join(" "));
    let window_mean = |a: usize, b: usize| ratios[a..b].iter().sum::<f64>() / (b - a) as f64;
    let r_early = window_mean(0, len / 20);
    let r_mid = window_mean(len / 2, 3 * len / 4);
    let r_late = window_mean(3 * len / 4, len);
    // Late half: T ~ (t + t0)^-2  <=>  1/sqrt(T) linear.
    let late = len / 2;
    let ys: Vec<f64> = temps[late..].iter().map(|x| 1.0 / x.sqrt()).collect();
    let (a, b, rms) = fit(&ts[late..], &ys);
    let rel = rms / (ys.iter().sum::<f64>() / ys.len() as f64);
    // Local exponent over the late half, with the fitted time origin.
    let shift = a / b;
    let lx: Vec<f64> = ts[late..].iter().map(|x| (x + shift).ln()).collect();
    let ly: Vec<f64> = temps[late..].iter().map(|x| x.ln()).collect();
    let (_, slope, _) = fit(&lx, &ly);
    println!(
        "cylinders: {step} steps, T_end/T0 {:.3e}, E_rot/E_tr early {r_early:.4}, \
         mid {r_mid:.4}, late {r_late:.4}; late 1/sqrt(T) fit residual {rel:.2e}, \
         log-log slope {slope:.4}",
        temps[len - 1] / t0
    );
    // Settled: the two late windows agree within 5% (the ratio's sampling
    // noise for N = 4000 is ~2% per point, the window means far less).
    assert!((r_late / r_mid - 1.0).abs() < 0.05, "{r_mid} vs {r_late}");
    // A real transient: rotation starts at zero.
    assert!(r_early < 0.5 * r_late, "early {r_early}, late {r_late}");
    // t^-2: 1/sqrt(T) linear within 1% (sampling noise ~0.6% per point
    // for N = 4000) and the log-log slope within 0.1 of -2.
    assert!(rel < 0.01, "residual {rel}");
    assert!((slope + 2.0).abs() < 0.1, "slope {slope}");
}

/// The same run on 1 and 2 threads gives bitwise identical particle states
/// (Mesh mode with a cell map given by the test, and Grid mode).
#[test]
fn one_and_two_threads_give_identical_results() {
    let side = 0.1;
    let m = 6usize;
    let run = |threads: usize, grid: bool| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut c = cloud(cylinder_class(), 3000, side, 1.0, 9);
            let cells = if grid {
                CollisionCells::Grid {
                    spacing: side / m as f64,
                }
            } else {
                CollisionCells::Mesh
            };
            let mut stage = CollisionStage::new(
                CollisionSettings {
                    cells,
                    ..settings(0.7, 0.4, 1.0)
                },
                m * m * m,
            );
            let volumes = vec![(side / m as f64).powi(3); m * m * m];
            let mut total = 0;
            for step in 0..20 {
                for i in 0..c.len() {
                    let ix = c.pos[i].map(|x| ((x / side * m as f64) as usize).min(m - 1));
                    c.cell[i] = ((ix.x * m + ix.y) * m + ix.z) as u32;
                }
                let s = stage.run(&mut c, &volumes, 2e-3, step, 4242).unwrap();
                total += s.collisions;
                drift(&mut c, 2e-3, side);
            }
            (c, total)
        })
    };
    for grid in [false, true] {
        let (c1, n1) = run(1, grid);
        let (c2, n2) = run(2, grid);
        println!("grid {grid}: {n1} collisions on 1 thread, {n2} on 2");
        assert!(n1 > 1000, "the run must collide");
        assert_eq!(n1, n2);
        let bits = |c: &Cloud| {
            c.vel
                .iter()
                .chain(&c.omega)
                .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                .collect::<Vec<u64>>()
        };
        assert!(
            bits(&c1) == bits(&c2),
            "states differ between 1 and 2 threads"
        );
    }
}
