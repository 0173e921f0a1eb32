//! Particle -> gas coupling: the per-cell fields of the import block of
//! `openfoam/EXCHANGE.md` (alpha, Ksl, Us, kSu, kSp, epsSu, epsSp).
//!
//! The method is the paper's (section 2): "for each flow field grid, the volume
//! fraction is gained by counting the volume of discrete elements in this grid,
//! and the reaction force exerted by cylindrical particles is got by vector
//! adding all reaction force exerted by all discrete elements in this grid; the
//! reaction force is the source term of time-averaged N-S equations, and then
//! the source terms of k-epsilon equations are calculated."
//!
//! Stages (all writing into caller-provided slices, no allocation once the
//! reusable buffers have grown to the problem size):
//! - [`crate::mesh::bins`]: a counting sort of the elements by cell (CSR). Every per-cell
//!   reduction runs over the elements of its cell in ascending element index,
//!   so the results are bit-identical for any number of rayon threads.
//! - [`volume`]: solid volume per cell by counting, optional conservative
//!   spreading to face neighbours, gas fraction clamped at alphaMin.
//! - [`momentum`]: Ksl and Us such that the gas receives exactly minus the
//!   element drag, and [`momentum::momentum_balance`] to check it.
//! - [`sources`]: the two-way k-epsilon sources S_k = <u'.f>, S_eps = C_eps3 eps/k S_k.
//! - [`deposit`]: the whole stage in one call ([`Deposit::run`]).

pub mod deposit;
pub mod momentum;
pub mod sources;
pub mod volume;

pub use crate::mesh::bins::CellBins;
pub use deposit::{CellFields, CouplingSettings, Deposit, DepositStats, ElementData, GasCells};
pub use momentum::{MomentumBalance, momentum_balance};
pub use volume::{CellNeighbours, Spreading};

use crate::state::{Cloud, Vec3};

/// What one element deposits, packed in cell order by [`CellBins::pack`]
/// (64 bytes: one cache line).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ElementRecord {
    /// Element volume (m3).
    pub volume: f64,
    /// Implicit drag coefficient beta_e (kg/s).
    pub beta: f64,
    /// Drag on the element F_e (N).
    pub drag: Vec3,
    /// Gas velocity fluctuation it saw (m/s).
    pub fluct: Vec3,
}

/// Per-element volume (m3) of every element of `cloud`, into a reusable buffer
/// (resized, never shrunk, so that a steady run does not allocate).
pub fn element_volumes(cloud: &Cloud, out: &mut Vec<f64>) {
    out.resize(cloud.n_elements_total(), 0.0);
    for i in 0..cloud.len() {
        let v = cloud.class_of(i).element_volume();
        for e in cloud.elements(i) {
            out[e] = v;
        }
    }
}
