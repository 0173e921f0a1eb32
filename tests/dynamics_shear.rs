//! A rod in simple shear u = gamma_dot y e_x with isotropic element drag is a
//! needle (Jeffery's B = 1): its in-plane angle phi from the flow direction
//! obeys cot(phi(t)) = cot(phi_0) + gamma_dot t (Jeffery 1922).

use cylflow::dynamics::{advance, quat_from_euler};
use cylflow::physics::{
    DragModelName, ElementDrag, ForceSettings, ForceWorkspace, GasSample, compute_forces,
};
use cylflow::state::{Cloud, ParticleClass, Vec3};
use std::f64::consts::PI;

/// Viscous liquid (mu = 1 Pa s), 1 mm rod: the rotational and translational
/// relaxation times are ~1e-5 s, so with gamma_dot = 1/s the inertial lag is
/// ~1e-5 relative; the step gamma_dot dt = 5e-4 is ~50 relaxation times
/// (exercising the implicit damping) and the one-force-evaluation step makes a
/// first-order error ~ gamma_dot dt ~ 5e-4 relative. Tolerance 0.5 % (brief)
/// on cot(phi) at every sampled time up to gamma_dot t = 6. Run without and
/// with the calibrated rotational resistance: the latter acts on the rotation
/// relative to the gas rotation sampled along the chain, so in linear shear
/// it changes only the (tiny) relaxation time, not the orbit.
#[test]
fn needle_in_simple_shear() {
    for rot in [false, true] {
        needle(rot);
    }
}

fn needle(rotational_resistance: bool) {
    let gamma = 1.0;
    let mu = 1.0;
    let class = ParticleClass {
        name: "rod".into(),
        length: 1e-3,
        diameter: 2e-4,
        density: 1000.0,
        n_elements: 4,
    };
    let n = class.n_elements;
    let offsets: Vec<f64> = class.element_offsets().collect();
    let mut c = Cloud {
        classes: vec![class],
        ..Default::default()
    };
    let phi0: f64 = 80f64.to_radians();
    // Axis in the x-y plane at angle phi0 from x: Rz(phi0 - pi/2)... via z-x-z:
    // axis = (sin psi, -cos psi, 0) at theta = pi/2, so psi = phi0 + pi/2.
    let q = quat_from_euler(phi0 + PI / 2.0, PI / 2.0, 0.0);
    let a = q * Vec3::z();
    assert!((a - Vec3::new(phi0.cos(), phi0.sin(), 0.0)).norm() < 1e-12);
    c.push(0, 0, Vec3::zeros(), Vec3::zeros(), q, Vec3::zeros());
    let settings = ForceSettings {
        drag_model: DragModelName::Stokes,
        element_drag: ElementDrag::Isotropic,
        pressure_gradient: false,
        rotational_resistance,
        ..Default::default()
    };
    let mut gas = vec![GasSample::at_rest(1000.0, mu, Vec3::zeros()); n];
    let mut ws = ForceWorkspace::new();
    let dt = 5e-4 / gamma;
    let mut worst: f64 = 0.0;
    for step in 1..=12000 {
        let axis = c.axis(0);
        for (g, s) in gas.iter_mut().zip(&offsets) {
            let x = c.pos[0] + *s * axis;
            g.u = Vec3::new(gamma * x.y, 0.0, 0.0);
        }
        compute_forces(&mut c, &gas, &settings, Vec3::zeros(), &mut ws).unwrap();
        advance(&mut c, &mut ws, dt).unwrap();
        if step % 1000 == 0 {
            let a = c.axis(0);
            let t = step as f64 * dt;
            let cot = a.x / a.y;
            let expect = 1.0 / phi0.tan() + gamma * t;
            let err = cot / expect - 1.0;
            worst = worst.max(err.abs());
            println!(
                "gamma t = {:.1}: cot(phi) = {cot:.5}, Jeffery B=1 {expect:.5}, rel. err {err:.1e}",
                gamma * t
            );
            assert!(a.z.abs() < 1e-12, "left the shear plane");
        }
    }
    assert!(worst < 5e-3, "worst relative error {worst}");
}
