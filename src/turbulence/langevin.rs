//! `turbulentDispersion Langevin;`: continuous random walk of the seen gas
//! velocity, an Ornstein-Uhlenbeck process per component.
//!
//! Model (Langevin equation for the fluid velocity, Pope, Turbulent Flows,
//! 2000, section 12.3; Thomson 1987): `du' = -u'/T_L dt + sqrt(C0 eps) dW`,
//! stationary variance `sigma^2 = C0 eps T_L / 2`. Requiring sigma^2 = 2k/3
//! (isotropy) gives `T_L = 4/(3 C0) k/eps`. With the Kolmogorov constant of
//! the Lagrangian structure function C0 ~ 6 (Sawford 1991; Pope 2002) this is
//! C_T = 4/18 = 0.222, inside the range 0.15..0.3 used for it in the literature; our default
//! `c_t = 2/9`.
//!
//! Update, exact for the OU process over any dt (no time-step restriction):
//! `u'_{n+1} = u'_n a + sigma sqrt(1 - a^2) zeta`, `a = exp(-dt/T_L)`, zeta
//! standard normal per component. New particles start from the stationary
//! distribution `u' = sigma zeta`.
//!
//! Optional crossing-trajectory correction (Csanady, J. Atmos. Sci. 20, 201,
//! 1963): a particle drifting at |u - v| through the eddies decorrelates
//! faster, `T = T_L / sqrt(1 + (beta |u - v| / sigma)^2)`, beta ~ 1; we use
//! the longitudinal form for all three components (a simplification: the
//! transverse time scale is shorter, Csanady's factor 4 beta^2).
//!
//! Limitation: in inhomogeneous turbulence (k varying along the path) this
//! simple OU form does not satisfy Thomson's well-mixed condition (no drift
//! correction term); particles then drift slightly towards low k.

use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{SeenGas, Slots, TurbulentDispersion, stream};
use crate::error::{Error, Result};
use crate::state::Vec3;

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Langevin {
    /// T_L = c_t k / eps; default 2/9 (C0 = 6).
    pub c_t: f64,
    /// Csanady's beta for the crossing-trajectory correction; None = off (default).
    pub crossing_beta: Option<f64>,
    slots: Slots,
    u: Vec<Vec3>,
}

impl Default for Langevin {
    fn default() -> Self {
        Langevin {
            c_t: 2.0 / 9.0,
            crossing_beta: None,
            slots: Slots::default(),
            u: Vec::new(),
        }
    }
}

impl Langevin {
    /// `c_t` > 0 (T_L = c_t k/eps), `crossing_beta` >= 0 or None.
    pub fn new(c_t: f64, crossing_beta: Option<f64>) -> Result<Self> {
        if !(c_t > 0.0 && c_t.is_finite()) {
            return Err(Error::Runtime(format!(
                "Langevin: C_T {c_t} must be positive"
            )));
        }
        if let Some(b) = crossing_beta
            && !(b >= 0.0 && b.is_finite())
        {
            return Err(Error::Runtime(format!(
                "Langevin: crossing beta {b} must be >= 0"
            )));
        }
        Ok(Langevin {
            c_t,
            crossing_beta,
            ..Default::default()
        })
    }
}

/// The coefficients that set the time scale (copied into the parallel loop).
#[derive(Clone, Copy)]
struct TimeScale {
    c_t: f64,
    crossing_beta: Option<f64>,
}

impl TimeScale {
    /// Lagrangian time scale including the optional crossing correction.
    fn of(&self, k: f64, eps: f64, rel: f64) -> f64 {
        let t_l = self.c_t * k / eps;
        match self.crossing_beta {
            Some(b) => {
                let sigma = (2.0 * k / 3.0).sqrt();
                t_l / (1.0 + (b * rel / sigma).powi(2)).sqrt()
            }
            None => t_l,
        }
    }
}

fn normal3(rng: &mut rand_xoshiro::SplitMix64) -> Vec3 {
    Vec3::new(
        StandardNormal.sample(rng),
        StandardNormal.sample(rng),
        StandardNormal.sample(rng),
    )
}

impl TurbulentDispersion for Langevin {
    fn advance(&mut self, gas: &SeenGas, dt: f64, step: u64, seed: u64) -> Result<()> {
        gas.check(dt)?;
        self.slots.sync(gas.ids);
        self.u.resize(gas.ids.len(), Vec3::zeros());
        let scale = TimeScale {
            c_t: self.c_t,
            crossing_beta: self.crossing_beta,
        };
        self.u
            .par_iter_mut()
            .zip(self.slots.known.par_iter_mut())
            .enumerate()
            .for_each(|(i, (u, known))| {
                let (k, eps) = (gas.k[i], gas.epsilon[i]);
                if !(k > 0.0 && eps > 0.0) {
                    // No turbulence here: nothing to see, and the memory is lost.
                    *u = Vec3::zeros();
                    *known = false;
                    return;
                }
                let sigma = (2.0 * k / 3.0).sqrt();
                let mut rng = stream(seed, gas.ids[i], step);
                let zeta = normal3(&mut rng);
                if *known {
                    let t = scale.of(k, eps, gas.rel_speed[i]);
                    // a = exp(-dt/T) = 1 + m and 1 - a^2 = -m (2 + m) from
                    // one m = expm1(-dt/T): accurate for dt << T (no
                    // cancellation in 1 - a^2), and one libm call instead
                    // of exp and expm1.
                    let m = (-dt / t).exp_m1();
                    let a = 1.0 + m;
                    let b = sigma * (-m * (2.0 + m)).sqrt();
                    *u = *u * a + zeta * b;
                } else {
                    *u = zeta * sigma;
                    *known = true;
                }
            });
        Ok(())
    }

    fn fluctuations(&self) -> &[Vec3] {
        &self.u
    }

    /// T_L (with the crossing correction when on): the integral of the OU
    /// autocorrelation exp(-t/T_L).
    fn integral_time_scale(&self, k: f64, epsilon: f64, rel_speed: f64, _tau_p: f64) -> f64 {
        TimeScale {
            c_t: self.c_t,
            crossing_beta: self.crossing_beta,
        }
        .of(k, epsilon, rel_speed)
    }
}
