//! Two-way k-epsilon sources from the particles:
//!
//! `S_k = <u'_i S_ui>`: the correlation of the fluctuating gas velocity with
//! the particle momentum source. With the force on the gas from element e
//! being `-F_e` and `u'_e` the fluctuation that element saw (from
//! [`crate::turbulence`]), the cell average per unit volume is
//!
//! `S_k,c = -(1/V_c) sum_{e in c} u'_e . F_e`  (W/m3).
//!
//! For F_e = beta_e (U + u'_e - v_e) this is `-(1/V) sum beta |u'|^2` plus a
//! term that averages out: particles that do not follow the eddies damp the
//! turbulence (S_k < 0), the classical result (e.g. Squires & Eaton 1990).
//!
//! `S_eps = C_eps3 (eps/k) S_k`. C_eps3 is reported between about 1.0 and 1.9;
//! Elghobashi & Abou-Arab (Phys. Fluids 26, 931, 1983) used
//! 1.2, and 1.87 is the value quoted from Squires & Eaton's DNS-based
//! calibration (1992) in reviews of turbulence modulation; we default to
//! 1.87 as the brief suggests and keep it configurable
//! ([`super::CouplingSettings::c_eps3`]).
//!
//! The factor eps/k is the inverse turbulence time scale T = k/eps, bounded
//! below by the Kolmogorov time scale as Durbin (1991, "Near-wall turbulence
//! closure modeling without damping functions", Theor. Comput. Fluid Dyn. 3)
//! bounds it: T = max(k/eps, 6 sqrt(nu/eps)). Why: with the instantaneous
//! correlation u'.F the source scales like sqrt(k) (u' ~ sqrt(2k/3)), so
//! eps/k S_k would grow like eps/sqrt(k) in the nearly laminar cells at an
//! inlet and blow epsilon up; the bound keeps S_eps finite there and is
//! inactive wherever k/eps exceeds the Kolmogorov scale (fully turbulent
//! cells).
//!
//! Split for the solver (EXCHANGE.md, kinematic: divided by rhoGas): a
//! negative source is made implicit, `kSp = S_k/(rho k) <= 0`, `kSu = 0` (it
//! can then never drive k negative); a positive one is explicit, `kSu =
//! S_k/rho`, `kSp = 0`. Likewise `epsSp = C_eps3 S_k/(rho eps T)` or `epsSu =
//! C_eps3 S_k/(rho T)`. Where the gas is laminar (flag off) or k <= 0
//! there is no turbulence to modulate and all four are zero.
//!
//! The sink rate is bounded by the drag: `kSp >= -2 Ksl/rho`. Drag alone
//! relaxes a gas velocity fluctuation at the rate Ksl/(alpha rho) (Eq. 2
//! with the particles held still), so the fluctuation energy alpha k can
//! fall at most at 2 Ksl/rho; the instantaneous correlation u'.F exceeds
//! that wherever the elements still carry the fluctuations of earlier,
//! stronger turbulence (the Lagrangian memory of [`crate::turbulence`]) or
//! the correlation of u' with the mean slip, which averages out only over
//! many elements. Unbounded, `S_k/k` reached -1e15 1/s in riser cells where
//! k had fallen to 1e-15: that one diagonal set the solver's residual
//! normalisation, the k equation then stopped at 0 iterations in 2103 of
//! 2581 steps (k frozen in the whole riser), and epsilon went negative at
//! the outlet, where its bounded boundary value made nut 1248 m2/s and the
//! momentum equation blew up (t = 2.58 s of `scripts/paper_riser`). The
//! epsilon sink keeps `S_eps = C_eps3 S_k / T` with the bounded S_k.

use rayon::prelude::*;

use super::ElementRecord;
use crate::mesh::bins::CellBins;

/// S_k (W/m3) of one cell from its elements' records (fluctuation and drag).
pub fn turbulence_source_density(records: &[ElementRecord], vol: f64) -> f64 {
    let mut s = 0.0;
    for r in records {
        s -= r.fluct.dot(&r.drag);
    }
    s / vol
}

/// The four source arrays (n each), kinematic units of EXCHANGE.md.
#[allow(clippy::too_many_arguments)]
pub fn k_epsilon_sources(
    bins: &CellBins,
    records: &[ElementRecord],
    k: &[f64],
    epsilon: &[f64],
    cell_volume: &[f64],
    turbulent: bool,
    rho_gas: f64,
    c_eps3: f64,
    nu: &[f64],
    ksl: &[f64],
    k_su: &mut [f64],
    k_sp: &mut [f64],
    eps_su: &mut [f64],
    eps_sp: &mut [f64],
) {
    k_su.par_iter_mut()
        .zip(k_sp.par_iter_mut())
        .zip(eps_su.par_iter_mut().zip(eps_sp.par_iter_mut()))
        .enumerate()
        .for_each(|(c, ((ksu, ksp), (esu, esp)))| {
            *ksu = 0.0;
            *ksp = 0.0;
            *esu = 0.0;
            *esp = 0.0;
            let recs = &records[bins.range(c)];
            if !turbulent || k[c] <= 0.0 || recs.is_empty() {
                return;
            }
            let sk = turbulence_source_density(recs, cell_volume[c]) / rho_gas;
            let eps = epsilon[c].max(0.0);
            // 1/T with T = max(k/eps, 6 sqrt(nu/eps)) (Durbin 1991).
            let inv_t = if eps > 0.0 {
                (eps / k[c]).min(eps.sqrt() / (6.0 * nu[c].sqrt()))
            } else {
                0.0
            };
            if sk < 0.0 {
                let sk = sk.max(-2.0 * ksl[c] / rho_gas * k[c]);
                *ksp = sk / k[c];
                *esp = if eps > 0.0 {
                    c_eps3 * sk * inv_t / eps
                } else {
                    0.0
                };
            } else {
                *ksu = sk;
                *esu = c_eps3 * sk * inv_t;
            }
        });
}
