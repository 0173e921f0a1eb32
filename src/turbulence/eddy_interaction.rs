//! `turbulentDispersion EddyInteraction;`: the eddy interaction model of
//! Gosman & Ioannides (AIAA paper 81-0323, 1981; J. Energy 7, 482, 1983).
//!
//! A particle stays in one eddy for the interaction time t_int and sees a
//! constant u' = zeta sqrt(2k/3) (zeta standard normal per component, drawn
//! at the eddy's birth). Eddy length `l_e = C_mu^(3/4) k^(3/2) / eps`,
//! lifetime `t_e = l_e / sqrt(2k/3)`, crossing time
//! `t_c = -tau_p ln(1 - l_e / (tau_p |u - v|))` (defined only when
//! `l_e < tau_p |u - v|`, else the particle is trapped and t_c = infinity),
//! `t_int = min(t_e, t_c)`.
//!
//! Time stepping: the eddy timer is decremented by dt and the remainder
//! carried over (`timer += t_int` at a new eddy), so the mean eddy duration
//! is t_int exactly even when t_int/dt is not an integer. A new particle
//! starts in an eddy with a uniformly random remaining life in (0, t_int]:
//! the random phase makes the seen velocity statistically stationary from
//! the first step.
//!
//! Integral time scale (the model's own target): with a fixed duration and a
//! random phase the autocorrelation is the triangle 1 - |t|/t_int, whose
//! integral is t_int / 2.

use rand::RngExt;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{SeenGas, Slots, TurbulentDispersion, stream};
use crate::error::{Error, Result};
use crate::state::Vec3;

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EddyInteraction {
    /// k-epsilon C_mu (default 0.09, Launder & Spalding 1974).
    pub c_mu: f64,
    slots: Slots,
    u: Vec<Vec3>,
    /// Remaining life of the current eddy (s).
    timer: Vec<f64>,
}

impl Default for EddyInteraction {
    fn default() -> Self {
        EddyInteraction {
            c_mu: 0.09,
            slots: Slots::default(),
            u: Vec::new(),
            timer: Vec::new(),
        }
    }
}

impl EddyInteraction {
    /// `c_mu` > 0 (the gas model's C_mu).
    pub fn new(c_mu: f64) -> Result<Self> {
        if !(c_mu > 0.0 && c_mu.is_finite()) {
            return Err(Error::Runtime(format!(
                "EddyInteraction: C_mu {c_mu} must be positive"
            )));
        }
        Ok(EddyInteraction {
            c_mu,
            ..Default::default()
        })
    }
}

/// t_int = min(eddy lifetime, crossing time).
fn interaction_time(c_mu: f64, k: f64, eps: f64, rel: f64, tau_p: f64) -> f64 {
    let sigma = (2.0 * k / 3.0).sqrt();
    let l_e = c_mu.powf(0.75) * k.powf(1.5) / eps;
    let t_e = l_e / sigma;
    let reach = tau_p * rel;
    if reach > l_e {
        let t_c = -tau_p * (1.0 - l_e / reach).ln();
        t_e.min(t_c)
    } else {
        t_e
    }
}

impl TurbulentDispersion for EddyInteraction {
    fn advance(&mut self, gas: &SeenGas, dt: f64, step: u64, seed: u64) -> Result<()> {
        gas.check(dt)?;
        self.slots.sync(gas.ids);
        let n = gas.ids.len();
        self.u.resize(n, Vec3::zeros());
        self.timer.resize(n, 0.0);
        let c_mu = self.c_mu;
        self.u
            .par_iter_mut()
            .zip(self.timer.par_iter_mut())
            .zip(self.slots.known.par_iter_mut())
            .enumerate()
            .for_each(|(i, ((u, timer), known))| {
                let (k, eps) = (gas.k[i], gas.epsilon[i]);
                if !(k > 0.0 && eps > 0.0) {
                    *u = Vec3::zeros();
                    *known = false;
                    return;
                }
                let new_eddy = if *known {
                    *timer -= dt;
                    *timer <= 0.0
                } else {
                    true
                };
                if !new_eddy {
                    return;
                }
                let sigma = (2.0 * k / 3.0).sqrt();
                let t_int = interaction_time(c_mu, k, eps, gas.rel_speed[i], gas.tau_p[i]);
                let mut rng = stream(seed, gas.ids[i], step);
                *u = Vec3::new(
                    StandardNormal.sample(&mut rng),
                    StandardNormal.sample(&mut rng),
                    StandardNormal.sample(&mut rng),
                ) * sigma;
                if *known {
                    // Carry the overshoot (several eddies may fit in one step).
                    *timer = t_int - (-*timer).rem_euclid(t_int);
                } else {
                    // Random phase: uniform in (0, t_int].
                    let r: f64 = rng.random();
                    *timer = t_int * (1.0 - r);
                    *known = true;
                }
            });
        Ok(())
    }

    fn fluctuations(&self) -> &[Vec3] {
        &self.u
    }

    /// t_int / 2 (triangular autocorrelation, see the module doc).
    fn integral_time_scale(&self, k: f64, epsilon: f64, rel_speed: f64, tau_p: f64) -> f64 {
        0.5 * interaction_time(self.c_mu, k, epsilon, rel_speed, tau_p)
    }
}
