//! Torque-free symmetric top through `dynamics::advance`: constant nutation,
//! precession rate |L|/I_1 and spin rate omega_3 (I_1 - I_3)/I_1 (physics.md,
//! rigid bodies), energy and angular momentum conserved.

use cylflow::dynamics::{advance, euler_angles, quat_from_euler};
use cylflow::physics::ForceWorkspace;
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
