//! Turbulent dispersion: the gas velocity fluctuation u' each particle sees,
//! from the k-epsilon fields through Lagrangian time scales (the paper,
//! section 2: "the two-way coupling correlation ... was established according
//! to the correlation between Lagrangian time scales and k-epsilon model").
//!
//! Models, chosen by name (`turbulentDispersion <name>;`):
//! - `none` ([`none::NoDispersion`]): u' = 0.
//! - `EddyInteraction` ([`eddy_interaction::EddyInteraction`]): Gosman &
//!   Ioannides (1983), piecewise-constant eddies.
//! - `Langevin` ([`langevin::Langevin`]): continuous random walk, an exact
//!   Ornstein-Uhlenbeck update.
//!
//! One fluctuation per PARTICLE, shared by all its elements. Why: the eddy
//! length l_e = C_mu^(3/4) k^(3/2)/eps is normally much larger than a
//! cylinder (mm particles, cm eddies), so the elements of one cylinder sit in
//! the same eddy; independent per-element draws would instead add spurious
//! torque noise and shrink the variance of the net force by 1/n_elements.
//! The pipeline adds u' to every element's gas sample
//! ([`element_fluctuations`] expands it), and the same per-element u' goes to
//! [`crate::coupling`] for S_k.
//!
//! Random numbers: each (seed, particle id, step) has its own SplitMix64
//! stream ([`stream`]), so the result depends neither on the thread count nor
//! on the particle order. The state is indexed like the cloud's particles and
//! keyed by id: a slot whose id changed (a particle added, removed or
//! reordered) restarts from the model's stationary distribution.
//! All state derives serde for checkpoints.

pub mod eddy_interaction;
pub mod langevin;
pub mod none;

pub use eddy_interaction::EddyInteraction;
pub use langevin::Langevin;
pub use none::NoDispersion;

use rand_xoshiro::SplitMix64;
use rand_xoshiro::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::state::{Cloud, Vec3};

/// Per-particle gas state seen by the particles (all of length n_particles).
#[derive(Clone, Copy, Debug)]
pub struct SeenGas<'a> {
    /// Stable particle ids (`Cloud::id`).
    pub ids: &'a [u64],
    /// Turbulent kinetic energy at the particle (m2/s2).
    pub k: &'a [f64],
    /// Dissipation rate at the particle (m2/s3).
    pub epsilon: &'a [f64],
    /// |u_gas - v_particle| (m/s), for the crossing-trajectory effect.
    pub rel_speed: &'a [f64],
    /// Particle response time tau_p (s).
    pub tau_p: &'a [f64],
}

impl SeenGas<'_> {
    fn check(&self, dt: f64) -> Result<()> {
        let n = self.ids.len();
        for (name, len) in [
            ("k", self.k.len()),
            ("epsilon", self.epsilon.len()),
            ("rel_speed", self.rel_speed.len()),
            ("tau_p", self.tau_p.len()),
        ] {
            if len != n {
                return Err(Error::Runtime(format!(
                    "turbulence: {name} has {len} values for {n} particles"
                )));
            }
        }
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(Error::Runtime(format!(
                "turbulence: time step {dt} must be positive"
            )));
        }
        Ok(())
    }
}

/// A dispersion model: advances the per-particle fluctuations by one step.
pub trait TurbulentDispersion {
    /// Advance u' of every particle over `dt` (step number `step`, run seed `seed`).
    fn advance(&mut self, gas: &SeenGas, dt: f64, step: u64, seed: u64) -> Result<()>;
    /// The current u' per particle (m/s), indexed like `SeenGas::ids`.
    fn fluctuations(&self) -> &[Vec3];
    /// The model's own integral time scale of the seen velocity (s) for
    /// given local conditions (what the statistics tests check against).
    fn integral_time_scale(&self, k: f64, epsilon: f64, rel_speed: f64, tau_p: f64) -> f64;
}

/// The model selected by `turbulentDispersion`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Dispersion {
    None(NoDispersion),
    EddyInteraction(EddyInteraction),
    Langevin(Langevin),
}

/// `turbulence { model none | EddyInteraction | Langevin; }`: the
/// dispersion model by its dictionary name.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize)]
pub enum DispersionModel {
    #[default]
    #[serde(rename = "none")]
    None,
    EddyInteraction,
    Langevin,
}

impl Dispersion {
    /// The model chosen in the dictionary, default coefficients.
    pub fn new(model: DispersionModel) -> Self {
        match model {
            DispersionModel::None => Dispersion::None(NoDispersion::default()),
            DispersionModel::EddyInteraction => {
                Dispersion::EddyInteraction(EddyInteraction::default())
            }
            DispersionModel::Langevin => Dispersion::Langevin(Langevin::default()),
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Dispersion::None(_) => "none",
            Dispersion::EddyInteraction(_) => "EddyInteraction",
            Dispersion::Langevin(_) => "Langevin",
        }
    }

    fn inner(&self) -> &dyn TurbulentDispersion {
        match self {
            Dispersion::None(m) => m,
            Dispersion::EddyInteraction(m) => m,
            Dispersion::Langevin(m) => m,
        }
    }
}

impl TurbulentDispersion for Dispersion {
    fn advance(&mut self, gas: &SeenGas, dt: f64, step: u64, seed: u64) -> Result<()> {
        match self {
            Dispersion::None(m) => m.advance(gas, dt, step, seed),
            Dispersion::EddyInteraction(m) => m.advance(gas, dt, step, seed),
            Dispersion::Langevin(m) => m.advance(gas, dt, step, seed),
        }
    }
    fn fluctuations(&self) -> &[Vec3] {
        self.inner().fluctuations()
    }
    fn integral_time_scale(&self, k: f64, epsilon: f64, rel_speed: f64, tau_p: f64) -> f64 {
        self.inner()
            .integral_time_scale(k, epsilon, rel_speed, tau_p)
    }
}

/// The random stream of particle `id` at `step` for run seed `seed`: a
/// SplitMix64 generator (Steele, Lea & Flood 2014; it passes BigCrush)
/// started at [`crate::rng::stream_seed`] with the turbulence purpose,
/// itself a full avalanche of (seed, id, step). A particle draws three
/// normals a step from it; a xoshiro256++ stream ([`crate::rng::stream`])
/// first runs four SplitMix64 rounds to fill its 256-bit state, which in a
/// perf profile of the riser cost 1.7 % of the particle step, about as
/// much as the draws.
pub fn stream(seed: u64, id: u64, step: u64) -> SplitMix64 {
    SplitMix64::seed_from_u64(crate::rng::stream_seed(
        seed,
        crate::rng::Purpose::Turbulence,
        id,
        step,
    ))
}

/// Copy each particle's u' to its elements (`out.len() == n_elements_total`).
pub fn element_fluctuations(cloud: &Cloud, per_particle: &[Vec3], out: &mut [Vec3]) -> Result<()> {
    if per_particle.len() != cloud.len() || out.len() != cloud.n_elements_total() {
        return Err(Error::Runtime(format!(
            "turbulence: {} fluctuations / {} element slots for {} particles / {} elements",
            per_particle.len(),
            out.len(),
            cloud.len(),
            cloud.n_elements_total()
        )));
    }
    for (i, u) in per_particle.iter().enumerate() {
        for e in cloud.elements(i) {
            out[e] = *u;
        }
    }
    Ok(())
}

/// Per-particle state slots keyed by id (shared bookkeeping of the models).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
struct Slots {
    id: Vec<u64>,
    known: Vec<bool>,
}

impl Slots {
    /// Resize to `ids` and mark slots whose id changed as unknown.
    fn sync(&mut self, ids: &[u64]) {
        self.id.resize(ids.len(), 0);
        self.known.resize(ids.len(), false);
        for ((slot, known), &id) in self.id.iter_mut().zip(&mut self.known).zip(ids) {
            if *slot != id {
                *slot = id;
                *known = false;
            }
        }
    }
}
