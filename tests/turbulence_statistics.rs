//! Seen-velocity statistics in frozen homogeneous turbulence (uniform k, eps;
//! the particle's relative speed and response time given): mean square
//! fluctuation 2k/3 per component and the integral time scale of each model
//! against the model's own target, within 5%.
//!
//! Sample sizes (P particles x M steps x 3 components = N samples, dt the
//! step, T the integral time scale):
//! - variance: relative standard error ~ sqrt(2 * 2T/dt / N) (N dt / 2T
//!   effectively independent samples); with N = 6e6 and T/dt = 10 this is
//!   2.6e-3, so 5% is ~19 standard errors;
//! - integral scale: the estimate is dt * sum_{j<=K} R(j); Bartlett's
//!   variance of each R(j) is ~ sum_k R(k)^2 / N (~ T/dt / N for the OU
//!   process, ~ 2m/3 / N for the triangle of length m steps); bounding the
//!   sum of K correlated errors by K times one gives a relative standard
//!   error <= (K dt / T) sqrt(sum_k R^2 / N): 8 * 1.3e-3 = 1.0% for the
//!   Langevin case (K dt = 8 T, truncation bias e^-8 = 3e-4), 4 * 1.5e-3 =
//!   0.6% for the eddy interaction model (K dt = 4 T = 2 eddy lives,
//!   beyond which R = 0 exactly). 5% is at least 5 of these conservative
//!   standard errors; the estimates below print their actual deviation.

use cylflow::state::Vec3;
use cylflow::turbulence::{
    Dispersion, EddyInteraction, Langevin, SeenGas, TurbulentDispersion, stream,
};

const K_TURB: f64 = 0.15;
const EPS: f64 = 1.0;

struct Stats {
    mean_square: [f64; 3],
    integral_time: f64,
}

/// Run `model` for `m` steps on `p` particles; accumulate the autocorrelation
/// up to lag `lags` with a ring buffer per particle (no full series stored).
/// One measurement: p particles, m steps of dt, autocorrelation to `lags`,
/// relative speed and response time of the particles, run seed.
struct Run {
    p: usize,
    m: usize,
    dt: f64,
    lags: usize,
    rel: f64,
    tau_p: f64,
    seed: u64,
}

fn measure(model: &mut dyn TurbulentDispersion, run: Run) -> Stats {
    let Run {
        p,
        m,
        dt,
        lags,
        rel,
        tau_p,
        seed,
    } = run;
    let ids: Vec<u64> = (0..p as u64).map(|i| 10 * i + 3).collect();
    let k = vec![K_TURB; p];
    let eps = vec![EPS; p];
    let relv = vec![rel; p];
    let tau = vec![tau_p; p];
    let gas = SeenGas {
        ids: &ids,
        k: &k,
        epsilon: &eps,
        rel_speed: &relv,
        tau_p: &tau,
    };
    let depth = lags + 1;
    let mut ring = vec![Vec3::zeros(); p * depth];
    let mut acc = vec![0.0; depth];
    let mut cnt = vec![0usize; depth];
    let mut sq = [0.0; 3];
    for t in 0..m {
        model.advance(&gas, dt, t as u64, seed).unwrap();
        let u = model.fluctuations();
        for i in 0..p {
            let x = u[i];
            ring[i * depth + t % depth] = x;
            for d in 0..3 {
                sq[d] += x[d] * x[d];
            }
            for j in 0..depth.min(t + 1) {
                acc[j] += x.dot(&ring[i * depth + (t - j) % depth]);
                cnt[j] += 1;
            }
        }
    }
    let n = (p * m) as f64;
    let mean_square = [sq[0] / n, sq[1] / n, sq[2] / n];
    let r0 = acc[0] / cnt[0] as f64;
    let r: Vec<f64> = (0..depth).map(|j| acc[j] / cnt[j] as f64 / r0).collect();
    // Trapezoid rule over the lags.
    let integral_time = dt * (r.iter().sum::<f64>() - 0.5 * (r[0] + r[lags]));
    Stats {
        mean_square,
        integral_time,
    }
}

fn check(name: &str, s: &Stats, target_t: f64) {
    let target_ms = 2.0 * K_TURB / 3.0;
    for (d, ms) in s.mean_square.iter().enumerate() {
        let dev = ms / target_ms - 1.0;
        println!(
            "{name}: <u'_{d}^2> = {ms:.5} (target {target_ms:.5}, {:+.2}%)",
            100.0 * dev
        );
        assert!(dev.abs() < 0.05);
    }
    let dev = s.integral_time / target_t - 1.0;
    println!(
        "{name}: integral time {:.5e} s (target {target_t:.5e}, {:+.2}%)",
        s.integral_time,
        100.0 * dev
    );
    assert!(dev.abs() < 0.05);
}

#[test]
fn langevin_variance_and_lagrangian_time() {
    let mut m = Langevin::default();
    let t_l = m.integral_time_scale(K_TURB, EPS, 0.0, 0.0);
    // T_L = C_T k/eps with C_T = 2/9 (C0 = 6).
    assert!((t_l - 2.0 / 9.0 * K_TURB / EPS).abs() < 1e-15);
    let dt = t_l / 10.0;
    let s = measure(
        &mut m,
        Run {
            p: 500,
            m: 4000,
            dt,
            lags: 80,
            rel: 0.0,
            tau_p: 0.0,
            seed: 1,
        },
    );
    // The discrete OU autocorrelation is exactly a^j; its trapezoid integral
    // is dt (1/(1-a) - 1/2) = T_L (1 + 8e-4) at dt = T_L/10: negligible.
    check("Langevin", &s, t_l);
}

#[test]
fn langevin_with_crossing_trajectories() {
    let mut m = Langevin::new(2.0 / 9.0, Some(1.0)).unwrap();
    // Drift at |u - v| = sigma: Csanady's factor 1/sqrt(2).
    let sigma = (2.0 * K_TURB / 3.0).sqrt();
    let t = m.integral_time_scale(K_TURB, EPS, sigma, 0.01);
    assert!((t - 2.0 / 9.0 * K_TURB / EPS / 2f64.sqrt()).abs() < 1e-15);
    let s = measure(
        &mut m,
        Run {
            p: 500,
            m: 4000,
            dt: t / 10.0,
            lags: 80,
            rel: sigma,
            tau_p: 0.01,
            seed: 2,
        },
    );
    check("Langevin+crossing", &s, t);
}

#[test]
fn eddy_interaction_variance_and_time_scale() {
    let mut m = EddyInteraction::default();
    // Particle trapped in the eddy (rel = 0): t_int = l_e / sqrt(2k/3) with
    // l_e = C_mu^(3/4) k^(3/2)/eps; the seen velocity's autocorrelation is
    // the triangle of base t_int, integral t_int/2.
    let l_e = 0.09f64.powf(0.75) * K_TURB.powf(1.5) / EPS;
    let t_e = l_e / (2.0 * K_TURB / 3.0).sqrt();
    let target = m.integral_time_scale(K_TURB, EPS, 0.0, 0.0);
    assert!((target - 0.5 * t_e).abs() < 1e-15);
    let dt = t_e / 20.0;
    let s = measure(
        &mut m,
        Run {
            p: 500,
            m: 4000,
            dt,
            lags: 40,
            rel: 0.0,
            tau_p: 0.0,
            seed: 3,
        },
    );
    check("EddyInteraction", &s, target);
}

#[test]
fn eddy_interaction_limited_by_crossing_time() {
    let mut m = EddyInteraction::default();
    let (tau_p, rel) = (0.01, 5.0);
    let l_e = 0.09f64.powf(0.75) * K_TURB.powf(1.5) / EPS;
    let t_c = -tau_p * (1.0 - l_e / (tau_p * rel)).ln();
    let target = m.integral_time_scale(K_TURB, EPS, rel, tau_p);
    assert!(
        (target - 0.5 * t_c).abs() < 1e-15,
        "crossing time must win here"
    );
    let s = measure(
        &mut m,
        Run {
            p: 500,
            m: 4000,
            dt: 2.0 * target / 20.0,
            lags: 40,
            rel,
            tau_p,
            seed: 4,
        },
    );
    check("EddyInteraction crossing", &s, target);
}

#[test]
fn results_depend_on_seed_id_step_only() {
    // Same particles, reversed order and a different thread count: each
    // particle's fluctuation history is identical (streams are keyed by id).
    let ids: Vec<u64> = (0..64).map(|i| i * 7 + 1).collect();
    let rev: Vec<u64> = ids.iter().rev().copied().collect();
    let n = ids.len();
    let k = vec![K_TURB; n];
    let e = vec![EPS; n];
    let z = vec![0.0; n];
    for make in [
        || Dispersion::Langevin(Langevin::default()),
        || Dispersion::EddyInteraction(EddyInteraction::default()),
    ] {
        let run = |ids: &[u64], threads: usize| {
            let mut m = make();
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let g = SeenGas {
                        ids,
                        k: &k,
                        epsilon: &e,
                        rel_speed: &z,
                        tau_p: &z,
                    };
                    for s in 0..50 {
                        m.advance(&g, 1e-3, s, 99).unwrap();
                    }
                });
            m.fluctuations().to_vec()
        };
        let a = run(&ids, 1);
        let b = run(&rev, 2);
        for i in 0..n {
            assert_eq!(a[i], b[n - 1 - i]);
        }
        // A different seed changes the draws.
        assert_ne!(
            stream(99, 1, 0).clone_and_first(),
            stream(100, 1, 0).clone_and_first()
        );
    }
}

trait First {
    fn clone_and_first(&self) -> u64;
}
impl First for rand_xoshiro::SplitMix64 {
    fn clone_and_first(&self) -> u64 {
        use rand::Rng;
        self.clone().next_u64()
    }
}

#[test]
fn model_names_and_errors() {
    let f = std::path::Path::new("constant/cloudProperties");
    let read = |text: &str| cylflow::foam::from_str::<cylflow::config::TurbulenceDict>(text, f);
    for name in ["none", "EddyInteraction", "Langevin"] {
        let d = read(&format!("model {name};")).unwrap();
        assert_eq!(Dispersion::new(d.model).name(), name);
    }
    let msg = read("model langevin;").unwrap_err().to_string();
    assert!(
        msg.contains("cloudProperties")
            && msg.contains("model")
            && msg.contains("expected one of: none, EddyInteraction, Langevin"),
        "{msg}"
    );
    // Mismatched lengths and a bad step are errors, not panics.
    let mut m = Langevin::default();
    let g = SeenGas {
        ids: &[1, 2],
        k: &[0.1],
        epsilon: &[1.0, 1.0],
        rel_speed: &[0.0, 0.0],
        tau_p: &[0.0, 0.0],
    };
    assert!(m.advance(&g, 1e-3, 0, 0).is_err());
    let g = SeenGas {
        ids: &[1],
        k: &[0.1],
        epsilon: &[1.0],
        rel_speed: &[0.0],
        tau_p: &[0.0],
    };
    assert!(m.advance(&g, 0.0, 0, 0).is_err());
    // Laminar (k = 0): no fluctuation.
    let g = SeenGas {
        ids: &[1],
        k: &[0.0],
        epsilon: &[0.0],
        rel_speed: &[0.0],
        tau_p: &[0.0],
    };
    m.advance(&g, 1e-3, 0, 0).unwrap();
    assert_eq!(m.fluctuations()[0], Vec3::zeros());
}
