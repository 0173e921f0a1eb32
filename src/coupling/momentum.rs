//! The momentum exchange fields Ksl and Us of `openfoam/EXCHANGE.md`, defined
//! so that the gas receives exactly minus the drag on the elements.
//!
//! Eq. 2 of the paper: the force on the gas is f_sg = K_sg (v_s - v_g). Each
//! element e in cell c feels the drag `F_e = beta_e (u_seen_e - v_e)` (N,
//! beta_e >= 0 in kg/s its implicit coefficient), so the gas of the cell must
//! receive `-sum_e F_e`. We set
//!
//! `Ksl_c = sum_e beta_e / V_c`,   `Us_c = U_c - sum_e F_e / sum_e beta_e`,
//!
//! so that `Ksl_c (Us_c - U_c) V_c = -sum_e F_e` by construction, whatever gas
//! velocity the elements saw. When every element saw the cell velocity
//! (u_seen = U_c) this is the beta-weighted mean solids velocity
//! `Us_c = sum beta_e v_e / sum beta_e` (the v_s of Eq. 2). When the elements
//! saw an interpolated velocity or a turbulent fluctuation u', the difference
//! `-sum beta_e (u_seen_e - U_c) / sum beta_e` goes into Us, which keeps the
//! per-step momentum balance exact instead of silently dropping the
//! fluctuating part of the drag (Us is then a "drag-equivalent" solids
//! velocity, not the plain mean).
//!
//! The balance holds with the exported U_c; the solver treats `-Ksl U`
//! implicitly at the new time level, which is the usual semi-implicit
//! coupling: it changes the transfer by O(Ksl dt / rho) of the velocity change
//! within the step, not its consistency with the particles' drag.
//!
//! A cell whose elements all have beta_e = 0 but a non-zero drag cannot carry
//! it through Ksl/Us (Ksl = 0): such force is returned as `untransferred` by
//! [`momentum_exchange`] (physics should give beta_e > 0 whenever F_e != 0).

use rayon::prelude::*;

use super::ElementRecord;
use crate::mesh::bins::{CellBins, NO_CELL};
use crate::state::Vec3;

/// Fill `ksl` (n) and `us` (3n, interleaved) from the element drag (records
/// packed by [`CellBins::pack`]); returns the
/// drag (N) that could not be represented (cells with sum beta = 0).
pub fn momentum_exchange(
    bins: &CellBins,
    records: &[ElementRecord],
    gas_u: &[f64],
    cell_volume: &[f64],
    ksl: &mut [f64],
    us: &mut [f64],
) -> Vec3 {
    ksl.par_iter_mut()
        .zip(us.par_chunks_mut(3))
        .enumerate()
        .map(|(c, (k, u))| {
            let mut sum_beta = 0.0;
            let mut sum_f = Vec3::zeros();
            for r in &records[bins.range(c)] {
                sum_beta += r.beta;
                sum_f += r.drag;
            }
            if sum_beta > 0.0 {
                *k = sum_beta / cell_volume[c];
                for d in 0..3 {
                    u[d] = gas_u[3 * c + d] - sum_f[d] / sum_beta;
                }
                Vec3::zeros()
            } else {
                *k = 0.0;
                u.fill(0.0);
                sum_f
            }
        })
        // Vec3 addition in rayon's reduction tree: the order may vary with
        // the thread count, but this is a diagnostic only, not an output field.
        .reduce(Vec3::zeros, |a, b| a + b)
}

/// Momentum (N s) the gas receives and the particles lose over one coupling
/// step of length `dt`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MomentumBalance {
    /// `dt * sum_c Ksl_c (Us_c - U_c) V_c`: what the gas solver adds.
    pub gas_gain: Vec3,
    /// `-dt * sum_e F_e` over the elements located in the mesh.
    pub particle_loss: Vec3,
    /// `dt * sum_e |F_e|`: the scale for a relative comparison (the net may
    /// cancel in a random cloud).
    pub scale: f64,
}

impl MomentumBalance {
    /// |gas_gain - particle_loss| relative to max(|particle_loss|, scale).
    pub fn relative_error(&self) -> f64 {
        let s = self.particle_loss.norm().max(self.scale);
        if s == 0.0 {
            return (self.gas_gain - self.particle_loss).norm();
        }
        (self.gas_gain - self.particle_loss).norm() / s
    }
}

/// Both sides of the momentum balance of one coupling step, computed
/// independently: the gas side from the exported fields as the solver will
/// use them, the particle side from the element drag. Sequential sums in
/// index order (deterministic).
pub fn momentum_balance(
    elem_cell: &[u32],
    elem_drag: &[Vec3],
    gas_u: &[f64],
    cell_volume: &[f64],
    ksl: &[f64],
    us: &[f64],
    dt: f64,
) -> MomentumBalance {
    let mut gas = Vec3::zeros();
    for (c, (&k, v)) in ksl.iter().zip(cell_volume).enumerate() {
        let du = Vec3::new(
            us[3 * c] - gas_u[3 * c],
            us[3 * c + 1] - gas_u[3 * c + 1],
            us[3 * c + 2] - gas_u[3 * c + 2],
        );
        gas += du * (k * v);
    }
    let mut part = Vec3::zeros();
    let mut scale = 0.0;
    for (&c, f) in elem_cell.iter().zip(elem_drag) {
        if c != NO_CELL {
            part -= f;
            scale += f.norm();
        }
    }
    MomentumBalance {
        gas_gain: gas * dt,
        particle_loss: part * dt,
        scale: scale * dt,
    }
}
