//! Terminal settling of single cylinders through the full force stage and
//! integrator, against the correlations solved independently here.

use cylflow::dynamics::{advance, quat_from_euler};
use cylflow::physics::{
    DragModelName, ElementDrag, ForceSettings, ForceWorkspace, GasSample, compute_forces,
};
use cylflow::state::{Cloud, ParticleClass, Quat, Vec3};
use std::f64::consts::PI;

const RHO_G: f64 = 1.2;
const MU: f64 = 1.8e-5;
const G: f64 = 9.81;

fn cloud_with(length: f64, diameter: f64, density: f64, n: usize, q: Quat) -> Cloud {
    let mut c = Cloud {
        classes: vec![ParticleClass {
            name: "c".into(),
            length,
            diameter,
            density,
            n_elements: n,
        }],
        ..Default::default()
    };
    c.push(0, 0, Vec3::zeros(), Vec3::zeros(), q, Vec3::zeros());
    c
}

/// Settle from rest in quiescent hydrostatic gas for `t_end` with step `dt`;
/// returns the history of the vertical velocity.
fn settle(
    cloud: &mut Cloud,
    settings: &ForceSettings,
    gas: GasSample,
    dt: f64,
    steps: usize,
) -> Vec<f64> {
    let gravity = Vec3::new(0.0, 0.0, -G);
    let samples = vec![gas; cloud.n_elements_total()];
    let mut ws = ForceWorkspace::new();
    let mut hist = Vec::with_capacity(steps);
    for _ in 0..steps {
        compute_forces(cloud, &samples, settings, gravity, &mut ws).unwrap();
        advance(cloud, &mut ws, dt).unwrap();
        hist.push(cloud.vel[0].z);
    }
    hist
}

/// Solve m_eff g = F(U) for U by bisection (F increasing in U), to 1e-13 relative.
/// Terminal velocity of a sphere of diameter `d` and buoyant weight
/// `weight` under the Schiller-Naumann drag 3 pi mu d u (1 + 0.15 Re^0.687).
fn schiller_naumann_terminal(d: f64, weight: f64) -> f64 {
    solve(weight, |u| {
        let re = RHO_G * d * u / MU;
        3.0 * PI * MU * d * u * (1.0 + 0.15 * re.powf(0.687))
    })
}

fn solve(weight: f64, drag: impl Fn(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    while drag(hi) < weight {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if drag(mid) < weight {
            lo = mid
        } else {
            hi = mid
        }
    }
    0.5 * (lo + hi)
}

/// Hoelzer-Sommerfeld (2008) C_D, written out here independently of the crate.
fn hs_cd(re: f64, phi: f64, perp: f64, par: f64) -> f64 {
    8.0 / (re * par.sqrt())
        + 16.0 / (re * phi.sqrt())
        + 3.0 / (re.sqrt() * phi.powf(0.75))
        + 0.42 * 10f64.powf(0.4 * (-phi.log10()).powf(0.2)) / perp
}

/// Broadside and end-on settling with Hoelzer-Sommerfeld drag at Re ~ 10^3.
/// Tolerance 1 % (the brief's); the actual error is the unconverged transient,
/// e^-40 after 40 relaxation times, so anything above ~1e-9 would be a bug.
#[test]
fn hoelzer_sommerfeld_broadside_and_end_on() {
    let (l, d, rho_p) = (6e-3, 2e-3, 800.0);
    let vol = PI / 4.0 * d * d * l;
    let d_v = (6.0 * vol / PI).cbrt();
    let a_eq = PI * d_v * d_v / 4.0;
    let surf = PI * d * l + PI * d * d / 2.0;
    let phi = PI * d_v * d_v / surf;
    let weight = (rho_p - RHO_G) * vol * G;
    let settings = ForceSettings {
        drag_model: DragModelName::HoelzerSommerfeld,
        ..Default::default()
    };
    // (orientation, crosswise, lengthwise sphericity)
    let cases = [
        (
            "end-on",
            quat_from_euler(0.0, 0.0, 0.0),
            a_eq / (PI * d * d / 4.0),
            a_eq / (surf / 2.0 - l * d),
        ),
        (
            "broadside",
            quat_from_euler(0.3, PI / 2.0, 0.0),
            a_eq / (l * d),
            a_eq / (surf / 2.0 - 2.0 / PI * (l * d + PI * d * d / 4.0)),
        ),
    ];
    for (name, q, perp, par) in cases {
        let u_t = solve(weight, |u| {
            let re = RHO_G * d_v * u / MU;
            0.5 * hs_cd(re, phi, perp, par) * RHO_G * u * u * a_eq
        });
        let tau = u_t / G; // relaxation-time scale m U / (m g)
        let mut c = cloud_with(l, d, rho_p, 4, q);
        let hist = settle(
            &mut c,
            &settings,
            GasSample::at_rest(RHO_G, MU, Vec3::new(0.0, 0.0, -G)),
            tau / 20.0,
            800,
        );
        let v = -hist.last().unwrap();
        let err = v / u_t - 1.0;
        println!(
            "{name}: terminal {v:.6} m/s, correlation {u_t:.6} m/s, rel. error {err:.2e}, Re = {:.0}",
            RHO_G * d_v * u_t / MU
        );
        assert!(err.abs() < 0.01, "{name}: {err}");
        // No sideways drift: the symmetric chain has no lift in these orientations.
        assert!(c.vel[0].xy().norm() < 1e-9 * u_t);
    }
}

/// A one-element particle with isotropic Gidaspow drag in dilute gas
/// (alpha = 1, Wen-Yu = Schiller-Naumann on d_v) settles at the
/// Schiller-Naumann terminal velocity of its volume-equivalent sphere.
/// Tolerance 1 % (brief); the expected error is the e^-40 transient.
#[test]
fn one_element_sphere_schiller_naumann() {
    // Re ~ 300, inside Schiller-Naumann's range (< 1000).
    let (l, d, rho_p) = (1e-3, 1e-3, 1500.0);
    let vol = PI / 4.0 * d * d * l;
    let d_v = (6.0 * vol / PI).cbrt();
    let weight = (rho_p - RHO_G) * vol * G;
    let u_t = schiller_naumann_terminal(d_v, weight);
    let settings = ForceSettings {
        drag_model: DragModelName::Gidaspow,
        element_drag: ElementDrag::Isotropic,
        ..Default::default()
    };
    let mut c = cloud_with(l, d, rho_p, 1, quat_from_euler(0.2, 0.7, 0.1));
    let err = settled_error(&mut c, &settings, u_t);
    println!(
        "Schiller-Naumann sphere: rel. error {err:.2e}, Re = {:.0}",
        RHO_G * d_v * u_t / MU
    );
    assert!(err.abs() < 0.01);
}

/// Relative error of the settling speed after 800 steps of u_t / (20 g) in
/// gas at rest (40 relaxation times: transient e^-40) against `u_t`.
fn settled_error(c: &mut Cloud, settings: &ForceSettings, u_t: f64) -> f64 {
    let hist = settle(
        c,
        settings,
        GasSample::at_rest(RHO_G, MU, Vec3::new(0.0, 0.0, -G)),
        u_t / G / 20.0,
        800,
    );
    -hist.last().unwrap() / u_t - 1.0
}

/// A true sphere class (`length == 0`, one element, volume pi d^3/6) with
/// Gidaspow drag in dilute gas settles at the Schiller-Naumann terminal
/// velocity of the sphere of diameter d, with no anisotropic split (the
/// default `Anisotropic` element drag is isotropic for a sphere), and does
/// not drift sideways. Tolerance 1 % (transient e^-40).
#[test]
fn true_sphere_schiller_naumann() {
    let (d, rho_p) = (1e-3, 1500.0);
    let vol = PI * d * d * d / 6.0;
    let weight = (rho_p - RHO_G) * vol * G;
    let u_t = schiller_naumann_terminal(d, weight);
    let settings = ForceSettings {
        drag_model: DragModelName::Gidaspow,
        ..Default::default()
    };
    let mut c = cloud_with(0.0, d, rho_p, 1, quat_from_euler(0.2, 0.7, 0.1));
    assert!(c.classes[0].is_sphere());
    assert!((c.classes[0].mass() / (rho_p * vol) - 1.0).abs() < 1e-14);
    let err = settled_error(&mut c, &settings, u_t);
    println!("true sphere: terminal {u_t:.5} m/s, rel. error {err:.2e}");
    assert!(err.abs() < 0.01, "{err}");
    assert!(c.vel[0].xy().norm() < 1e-9 * u_t);
}

/// Gidaspow in a dense suspension (alpha_g = 0.6, Ergun branch, on the
/// surface-volume diameter Phi d_v: Ergun 1952, Kunii & Levenspiel eq. 3.5)
/// and Di Felice at alpha = 0.9 (on d_v), isotropic elements: hindered
/// terminal velocities against K/alpha_s V u = weight and the Di Felice force
/// solved here. Note the
/// pressure-gradient force here is the hydrostatic -V rho_g g only (a single
/// particle in a fixed suspension). Tolerance 1 % (transient e^-40).
#[test]
fn hindered_settling_gidaspow_ergun_and_di_felice() {
    let (l, d, rho_p) = (4e-3, 2e-3, 1200.0);
    let vol = PI / 4.0 * d * d * l;
    let d_v = (6.0 * vol / PI).cbrt();
    let weight = (rho_p - RHO_G) * vol * G;
    // Sphericity: surface of the volume-equivalent sphere over the cylinder's.
    let phi = PI * d_v * d_v / (PI * d * l + 0.5 * PI * d * d);
    let d_sv = phi * d_v;
    let alpha: f64 = 0.6;
    let u_erg = solve(weight, |u| {
        let a_s = 1.0 - alpha;
        (150.0 * a_s * MU / (alpha * d_sv * d_sv) + 1.75 * RHO_G * u / d_sv) * vol * u
    });
    let alpha_df: f64 = 0.9;
    let u_df = solve(weight, |u| {
        let re = RHO_G * alpha_df * d_v * u / MU;
        let cd = (0.63 + 4.8 / re.sqrt()).powi(2);
        let chi = 3.7 - 0.65 * (-(1.5 - re.log10()).powi(2) / 2.0).exp();
        0.125 * cd * RHO_G * PI * d_v * d_v * alpha_df.powf(2.0 - chi) * u * u
    });
    for (model, a, u_t) in [
        (DragModelName::Gidaspow, alpha, u_erg),
        (DragModelName::DiFelice, alpha_df, u_df),
    ] {
        let settings = ForceSettings {
            drag_model: model,
            element_drag: ElementDrag::Isotropic,
            ..Default::default()
        };
        let mut gas = GasSample::at_rest(RHO_G, MU, Vec3::new(0.0, 0.0, -G));
        gas.alpha = a;
        let mut c = cloud_with(l, d, rho_p, 3, quat_from_euler(0.0, 1.0, 0.0));
        let hist = settle(&mut c, &settings, gas, u_t / G / 20.0, 800);
        let err = -hist.last().unwrap() / u_t - 1.0;
        println!("{model:?} alpha = {a}: terminal {u_t:.5} m/s, rel. error {err:.2e}");
        assert!(err.abs() < 0.01, "{model:?}: {err}");
    }
}

/// Stokes settling broadside and end-on: U = weight / F-coefficient of Tirado &
/// Garcia de la Torre, written out here. Tolerance 1 % (transient e^-40).
#[test]
fn stokes_broadside_and_end_on() {
    let (l, d, rho_p, mu) = (100e-6, 20e-6, 2500.0, 1e-3);
    let p: f64 = l / d;
    let vol = PI / 4.0 * d * d * l;
    let weight = (rho_p - 1000.0) * vol * G;
    let k_par = 2.0 * PI * mu * l / (p.ln() - 0.207 + 0.980 / p - 0.133 / (p * p));
    let k_perp = 4.0 * PI * mu * l / (p.ln() + 0.839 + 0.185 / p + 0.233 / (p * p));
    let settings = ForceSettings {
        drag_model: DragModelName::Stokes,
        ..Default::default()
    };
    for (q, k) in [
        (quat_from_euler(0.0, 0.0, 0.0), k_par),
        (quat_from_euler(1.0, PI / 2.0, 0.0), k_perp),
    ] {
        let u_t = weight / k;
        let mut c = cloud_with(l, d, rho_p, 4, q);
        let tau = c.classes[0].mass() / k;
        let hist = settle(
            &mut c,
            &settings,
            GasSample::at_rest(1000.0, mu, Vec3::new(0.0, 0.0, -G)),
            tau / 20.0,
            800,
        );
        let err = -hist.last().unwrap() / u_t - 1.0;
        println!("Stokes: rel. error {err:.2e}");
        assert!(err.abs() < 0.01);
    }
}

/// Stiff drag: dt = 100 relaxation times (m / beta at the terminal state) in
/// the Newton regime (Re ~ 1000, beta ~ |u_r|, where a secant-coefficient
/// scheme would 2-cycle). Started from rest, the first step goes to the
/// terminal velocity of the drag coefficient at zero slip (the low-Re value,
/// here about 40 u_t; a bound, no blow-up); from there the linearised update
/// is a Newton-like iteration on the force balance whose error must decrease
/// every step, to within 1e-6 after 20 steps (halving while far, log2(40) ~ 6
/// steps, then a factor ~50 per step, not quite quadratic because the
/// linearisation uses the orientation-averaged d ln beta / d ln |u_r|).
#[test]
fn stiff_drag_dt_100_relaxation_times() {
    let (l, d, rho_p) = (6e-3, 2e-3, 800.0);
    let vol = PI / 4.0 * d * d * l;
    let mut c = cloud_with(l, d, rho_p, 4, quat_from_euler(0.0, PI / 2.0, 0.0));
    let settings = ForceSettings {
        drag_model: DragModelName::HoelzerSommerfeld,
        ..Default::default()
    };
    let gas = GasSample::at_rest(RHO_G, MU, Vec3::new(0.0, 0.0, -G));
    // Reference: the converged terminal velocity with a fine step.
    let fine = settle(&mut c.clone(), &settings, gas, 0.02, 2000);
    let u_t = -fine.last().unwrap();
    let beta = (rho_p - RHO_G) * vol * G / u_t;
    let tau_p = c.classes[0].mass() / beta;
    // Bound: terminal velocity with the zero-slip (Re -> 0) coefficient.
    let mut ws = ForceWorkspace::new();
    compute_forces(
        &mut c.clone(),
        &[gas; 4],
        &settings,
        Vec3::new(0.0, 0.0, -G),
        &mut ws,
    )
    .unwrap();
    let b0: f64 = ws.elem_beta.iter().map(|b| b.perp).sum();
    let bound = (rho_p - RHO_G) * vol * G / b0;
    let hist = settle(&mut c, &settings, gas, 100.0 * tau_p, 20);
    let rel: Vec<f64> = hist.iter().map(|v| -v / u_t).collect();
    println!(
        "stiff: tau_p = {tau_p:.3e} s, bound {:.1} u_t, v/u_t per step {rel:?}",
        bound / u_t
    );
    assert!(
        rel.iter()
            .all(|r| r.is_finite() && *r > 0.0 && *r <= bound / u_t * (1.0 + 1e-9))
    );
    assert!(
        rel.windows(2)
            .all(|w| (w[1] - 1.0).abs() <= (w[0] - 1.0).abs() + 1e-12)
    );
    assert!((rel[19] - 1.0).abs() < 1e-6);
}
