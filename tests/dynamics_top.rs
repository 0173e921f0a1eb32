//! Torque-free symmetric top through `dynamics::advance`: constant nutation,
//! precession rate |L|/I_1 and spin rate omega_3 (I_1 - I_3)/I_1 (Euler's
//! equations of a symmetric top), energy and angular momentum conserved.

use cylflow::dynamics::{advance, euler_angles, quat_from_euler};
use cylflow::physics::{ForceSettings, ForceWorkspace, GasSample, compute_forces};
use cylflow::state::{Cloud, ParticleClass, Vec3};
use std::f64::consts::PI;

fn unwrap(prev: f64, now: f64) -> f64 {
    let mut d = now - prev;
    while d > PI {
        d -= 2.0 * PI
    }
    while d < -PI {
        d += 2.0 * PI
    }
    d
}

/// Tolerances: rates within 1e-4 relative (brief); energy and |L| drift
/// below 1e-8 per period (brief). The free flow is solved exactly, so the
/// expected errors are rounding (~1e-13 over 2000 steps).
#[test]
fn torque_free_symmetric_top() {
    for &(l, d, theta0) in &[(6e-3, 2e-3, 0.5), (1e-3, 4e-3, 1.2), (3e-3, 3e-3, 2.5)] {
        let class = ParticleClass {
            name: "top".into(),
            length: l,
            diameter: d,
            density: 1000.0,
            n_elements: 4,
        };
        let (i1, i3) = (class.inertia_transverse(), class.inertia_axial());
        let mut c = Cloud {
            classes: vec![class],
            ..Default::default()
        };
        // Angular momentum along world z, axis at nutation theta0 from it.
        let q0 = quat_from_euler(0.3, theta0, 0.0);
        let l_mag = 1e-9;
        let l_b = q0.inverse_transform_vector(&Vec3::new(0.0, 0.0, l_mag));
        let omega_b = Vec3::new(l_b.x / i1, l_b.y / i1, l_b.z / i3);
        c.push(0, 0, Vec3::zeros(), Vec3::zeros(), q0, omega_b);
        let mut ws = ForceWorkspace::new();
        ws.prepare(&c); // zero linearisation: no damping
        let energy = |c: &Cloud| {
            0.5 * (i1 * (c.omega[0].x.powi(2) + c.omega[0].y.powi(2)) + i3 * c.omega[0].z.powi(2))
        };
        let ang_mom =
            |c: &Cloud| c.q[0] * Vec3::new(i1 * c.omega[0].x, i1 * c.omega[0].y, i3 * c.omega[0].z);
        let (e0, lw0) = (energy(&c), ang_mom(&c));
        let precession = l_mag / i1;
        let spin = omega_b.z * (i1 - i3) / i1;
        let period = 2.0 * PI / precession;
        let steps_per_period = 1000;
        let dt = period / steps_per_period as f64;
        let periods = 3;
        let mut ang = euler_angles(&c.q[0]);
        let (mut psi, mut phi) = (0.0, 0.0);
        for _ in 0..periods * steps_per_period {
            advance(&mut c, &mut ws, dt).unwrap();
            let a = euler_angles(&c.q[0]);
            assert!(
                (a.theta - theta0).abs() < 1e-10 * theta0,
                "nutation {} vs {theta0}",
                a.theta
            );
            psi += unwrap(ang.psi, a.psi);
            phi += unwrap(ang.phi, a.phi);
            ang = a;
        }
        let t = periods as f64 * period;
        let e_psi = psi / t / precession - 1.0;
        let e_phi = phi / t / spin - 1.0;
        let drift_e = (energy(&c) / e0 - 1.0).abs() / periods as f64;
        let drift_l = (ang_mom(&c) - lw0).norm() / l_mag / periods as f64;
        println!(
            "L/d = {}: precession err {e_psi:.1e}, spin err {e_phi:.1e}, energy drift {drift_e:.1e}/period, L drift {drift_l:.1e}/period",
            l / d
        );
        assert!(e_psi.abs() < 1e-4 && e_phi.abs() < 1e-4);
        assert!(drift_e < 1e-8 && drift_l < 1e-8);
        assert!((c.q[0].norm() - 1.0).abs() < 1e-14);
    }
}

/// A spinning sphere in still gas: its angular velocity decays as
/// `exp(-C t / I)`, `C = pi mu d^3` (the Stokes rotlet, 8 pi mu R^3) and `I = m d^2 / 10`, about its axis of spin:
/// each step multiplies the world spin by `e^-x`, `x = C dt / I`, at any
/// step (a sphere's rotation is a linear equation with constant
/// coefficients in any frame, and its step is that equation's exponential,
/// `dynamics::rotation::sphere_step_lanes`). A sphere's stored orientation
/// stays the injected one (nothing it feels depends on it); the rods next
/// to it in the same groups of lanes still turn.
///
/// Checked step by step, so that every step is held to its own factor:
/// within 1e-12 of `e^-x` times the spin before it, plus 16 ulp of that
/// spin. At x = 1e-3 and x = 1 the first term is the test (the rounding of
/// the force through Gidaspow's dilute branch at w = 0, of `phi1` and of
/// the frame rotations is a few ulp). At x = 50 a step leaves e^-50 =
/// 2e-22 of the spin, far below the rounding of the kick that cancels the
/// rest, so there the test is the stability bound of the exponential step:
/// what remains is the rounding of the torque, of its turn into the body
/// frame and of the kick, a few ulp of the spin before it (measured up to
/// 4.3), never more than 16.
#[test]
fn spinning_sphere_decays_at_the_stokes_rate() {
    let (d, density, mu) = (2.5e-3, 2526.0, 1.8e-5);
    let bead = ParticleClass {
        name: "bead".into(),
        length: 0.0,
        diameter: d,
        density,
        n_elements: 1,
    };
    let rod = ParticleClass {
        name: "rod".into(),
        length: 6e-3,
        diameter: 2e-3,
        density,
        n_elements: 3,
    };
    let i_sphere = bead.mass() * d * d / 10.0;
    let c_rot = PI * mu * d.powi(3);
    let gravity = Vec3::zeros();
    // Steps in x = dt C / I, and as many as keep the spin far above the
    // smallest normal number (1e-77 of it after 5 steps at x = 50).
    for (x, steps) in [(1e-3, 60), (1.0, 60), (50.0, 5)] {
        let dt = x * i_sphere / c_rot;
        let factor = (-x).exp();
        let mut c = Cloud {
            classes: vec![bead.clone(), rod.clone()],
            ..Default::default()
        };
        // Spheres alone in groups of four, and mixed with rods in a group.
        for (id, class) in [0, 0, 0, 0, 0, 1, 0, 1, 1, 0].into_iter().enumerate() {
            let k = id as f64;
            let q = quat_from_euler(0.4 * k, 0.3 + 0.2 * k, 0.1 * k);
            let omega_b = Vec3::new(300.0 - 20.0 * k, 40.0 * k, -150.0);
            c.push(id as u64, class, Vec3::zeros(), Vec3::zeros(), q, omega_b);
        }
        let start = c.clone();
        let gas = vec![GasSample::at_rest(1.2, mu, gravity); c.n_elements_total()];
        let settings = ForceSettings::default();
        let mut ws = ForceWorkspace::new();
        for step in 0..steps {
            let before = c.clone();
            compute_forces(&mut c, &gas, &settings, gravity, &mut ws).unwrap();
            advance(&mut c, &mut ws, dt).unwrap();
            cylflow::dynamics::drift(&mut c, &ws).unwrap();
            for i in (0..c.len()).filter(|&i| c.class[i] == 0) {
                let (w0, w) = (before.q[i] * before.omega[i], c.q[i] * c.omega[i]);
                let err = (w - factor * w0).norm();
                let tol = 1e-12 * factor * w0.norm() + 16.0 * f64::EPSILON * w0.norm();
                assert!(
                    err <= tol,
                    "x = {x}, step {step}, sphere {i}: omega {w:?} against {:?}, error \
                     {err:.2e} > {tol:.2e}",
                    factor * w0
                );
            }
        }
        for i in 0..c.len() {
            if c.class[i] == 0 {
                assert_eq!(c.q[i], start.q[i], "sphere {i}: its orientation stays");
            } else {
                assert_ne!(c.q[i], start.q[i], "rod {i} turns");
            }
        }
    }
}
