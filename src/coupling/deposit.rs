//! The deposit stage in one call: bins, volume fraction, momentum exchange
//! and turbulence sources, written into the import view.

use super::ElementRecord;
use super::momentum::momentum_exchange;
use super::sources::k_epsilon_sources;
use super::volume::{
    CellNeighbours, Spreading, count_solid_volume, gas_fraction, spread_solid_volume,
};
use crate::error::{Error, Result};
use crate::mesh::bins::CellBins;
use crate::state::Vec3;

/// Settings of the coupling stage (from `constant/couplingProperties`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CouplingSettings {
    /// Clamp of the gas fraction (EXCHANGE.md `alphaMin`), 0 < alpha_min <= 1.
    pub alpha_min: f64,
    /// Gas density (kg/m3) to make the sources kinematic.
    pub rho_gas: f64,
    /// C_eps3 of S_eps = C_eps3 eps/k S_k (see [`super::sources`]); default 1.87.
    pub c_eps3: f64,
    /// None: the paper's plain counting; Some: spread the solid volume to
    /// face neighbours. Only the volume fraction is spread: Ksl, Us and the
    /// k-epsilon sources stay in the element's own cell, where its drag was
    /// evaluated against U_c, which is what keeps the momentum balance exact.
    pub spreading: Option<Spreading>,
}

impl Default for CouplingSettings {
    fn default() -> Self {
        CouplingSettings {
            alpha_min: 0.3,
            rho_gas: 1.2,
            c_eps3: 1.87,
            spreading: None,
        }
    }
}

impl CouplingSettings {
    pub fn validate(&self) -> Result<()> {
        if !(self.alpha_min > 0.0 && self.alpha_min <= 1.0) {
            return Err(Error::Runtime(format!(
                "coupling: alphaMin {} must be in (0, 1]",
                self.alpha_min
            )));
        }
        if !(self.rho_gas > 0.0 && self.rho_gas.is_finite()) {
            return Err(Error::Runtime(format!(
                "coupling: rhoGas {} must be positive",
                self.rho_gas
            )));
        }
        if !(self.c_eps3 >= 0.0 && self.c_eps3.is_finite()) {
            return Err(Error::Runtime(format!(
                "coupling: C_eps3 {} must be non-negative",
                self.c_eps3
            )));
        }
        if let Some(s) = &self.spreading {
            s.validate()?;
        }
        Ok(())
    }
}

/// Per-element inputs (all of length n_elements, element order of the Cloud).
#[derive(Clone, Copy, Debug)]
pub struct ElementData<'a> {
    /// Mesh cell of each element (`Cloud::elem_cell`, u32::MAX outside).
    pub cell: &'a [u32],
    /// Element volume (m3).
    pub volume: &'a [f64],
    /// The force stage's drag of each element, as it kept it
    /// (`ForceWorkspace::elem_beta`): `eff`, the implicit coefficient beta_e
    /// (kg/s) along the relative velocity, F_e = beta_e (u_seen - v_e); and
    /// `drag`, the force F_e (N), the part of the hydrodynamic force that the
    /// gas gets back through Ksl/Us. Read in place: no copy per deposit.
    pub drag: &'a [crate::block::ElementBeta],
    /// Gas velocity fluctuation the element saw (m/s), zero without dispersion.
    pub fluct: &'a [Vec3],
}

/// Per-cell gas inputs (the export block + static V).
#[derive(Clone, Copy, Debug)]
pub struct GasCells<'a> {
    /// Cell volume (m3), n.
    pub volume: &'a [f64],
    /// Gas velocity U (m/s), 3n interleaved.
    pub u: &'a [f64],
    /// k (m2/s2), n.
    pub k: &'a [f64],
    /// epsilon (m2/s3), n.
    pub epsilon: &'a [f64],
    /// Laminar kinematic viscosity nu (m2/s), n: the solver's own (the
    /// export's `nu` block), for the Kolmogorov bound of the time scale in
    /// S_eps ([`super::sources`]).
    pub nu: &'a [f64],
    /// Header flag bit 0: k and epsilon are meaningful.
    pub turbulent: bool,
}

/// The import block arrays (EXCHANGE.md), typically views into the shm segment.
#[derive(Debug)]
pub struct CellFields<'a> {
    pub alpha: &'a mut [f64],
    pub ksl: &'a mut [f64],
    /// 3n interleaved.
    pub us: &'a mut [f64],
    pub k_su: &'a mut [f64],
    pub k_sp: &'a mut [f64],
    pub eps_su: &'a mut [f64],
    pub eps_sp: &'a mut [f64],
}

impl<'a> CellFields<'a> {
    /// Split an import block laid out as EXCHANGE.md says (`alpha, Ksl, Us,
    /// kSu, kSp, epsSu, epsSp` back to back, 9 n doubles) into the seven views.
    pub fn from_import_block(block: &'a mut [f64], n_cells: usize) -> Result<Self> {
        if block.len() != 9 * n_cells {
            return Err(Error::Runtime(format!(
                "coupling: import block has {} doubles, expected 9 x {n_cells}",
                block.len()
            )));
        }
        let (alpha, r) = block.split_at_mut(n_cells);
        let (ksl, r) = r.split_at_mut(n_cells);
        let (us, r) = r.split_at_mut(3 * n_cells);
        let (k_su, r) = r.split_at_mut(n_cells);
        let (k_sp, r) = r.split_at_mut(n_cells);
        let (eps_su, eps_sp) = r.split_at_mut(n_cells);
        Ok(CellFields {
            alpha,
            ksl,
            us,
            k_su,
            k_sp,
            eps_su,
            eps_sp,
        })
    }
}

/// Diagnostics of one deposit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepositStats {
    /// Total solid volume deposited (m3), before clamping.
    pub solid_volume: f64,
    /// Elements outside the mesh (deposit nothing).
    pub elements_outside: usize,
    /// Cells where alpha was clamped at alpha_min.
    pub clamped_cells: usize,
    /// Drag in cells with sum beta = 0, not transferable (N).
    pub untransferred: Vec3,
}

/// The deposit stage with its reusable buffers.
#[derive(Clone, Debug)]
pub struct Deposit {
    settings: CouplingSettings,
    bins: CellBins,
    records: Vec<ElementRecord>,
    solid: Vec<f64>,
    scratch: Vec<f64>,
}

impl Deposit {
    pub fn new(settings: CouplingSettings) -> Result<Self> {
        settings.validate()?;
        Ok(Deposit {
            settings,
            bins: CellBins::new(),
            records: Vec::new(),
            solid: Vec::new(),
            scratch: Vec::new(),
        })
    }

    pub fn settings(&self) -> &CouplingSettings {
        &self.settings
    }

    /// The bins of the last [`Self::run`].
    pub fn bins(&self) -> &CellBins {
        &self.bins
    }

    /// Solid volume per cell of the last run (after spreading, before clamping).
    pub fn solid_volume(&self) -> &[f64] {
        &self.solid
    }

    /// Fill every array of `out` from the elements. `neighbours` is needed
    /// only when spreading is on.
    pub fn run(
        &mut self,
        elems: &ElementData,
        gas: &GasCells,
        neighbours: Option<&CellNeighbours>,
        out: &mut CellFields,
    ) -> Result<DepositStats> {
        let n = gas.volume.len();
        check_lengths(elems, gas, out)?;
        self.bins.build(n, elems.cell)?;
        self.bins.pack(
            |e| ElementRecord {
                volume: elems.volume[e],
                beta: elems.drag[e].eff,
                drag: elems.drag[e].drag,
                fluct: elems.fluct[e],
            },
            &mut self.records,
        );
        self.solid.resize(n, 0.0);
        count_solid_volume(&self.bins, &self.records, &mut self.solid);
        if let Some(sp) = self.settings.spreading {
            let nb = neighbours.ok_or_else(|| {
                Error::Runtime(
                    "coupling: spreading is on but no cell neighbour list was given".into(),
                )
            })?;
            if nb.n_cells() != n {
                return Err(Error::Runtime(format!(
                    "coupling: neighbour list has {} cells, the mesh {}",
                    nb.n_cells(),
                    n
                )));
            }
            spread_solid_volume(nb, gas.volume, sp, &mut self.solid, &mut self.scratch);
        }
        let solid_volume = self.solid.iter().sum();
        let clamped_cells =
            gas_fraction(&self.solid, gas.volume, self.settings.alpha_min, out.alpha);
        let untransferred = momentum_exchange(
            &self.bins,
            &self.records,
            gas.u,
            gas.volume,
            out.ksl,
            out.us,
        );
        k_epsilon_sources(
            &self.bins,
            &self.records,
            gas.k,
            gas.epsilon,
            gas.volume,
            gas.turbulent,
            self.settings.rho_gas,
            self.settings.c_eps3,
            gas.nu,
            out.ksl,
            out.k_su,
            out.k_sp,
            out.eps_su,
            out.eps_sp,
        );
        Ok(DepositStats {
            solid_volume,
            elements_outside: self.bins.n_outside(),
            clamped_cells,
            untransferred,
        })
    }
}

fn check_lengths(elems: &ElementData, gas: &GasCells, out: &CellFields) -> Result<()> {
    let ne = elems.cell.len();
    let n = gas.volume.len();
    let checks: [(&str, usize, usize); 14] = [
        ("element volume", elems.volume.len(), ne),
        ("element drag", elems.drag.len(), ne),
        ("element fluctuation", elems.fluct.len(), ne),
        ("gas U", gas.u.len(), 3 * n),
        ("gas k", gas.k.len(), n),
        ("gas epsilon", gas.epsilon.len(), n),
        ("gas nu", gas.nu.len(), n),
        ("alpha", out.alpha.len(), n),
        ("Ksl", out.ksl.len(), n),
        ("Us", out.us.len(), 3 * n),
        ("kSu", out.k_su.len(), n),
        ("kSp", out.k_sp.len(), n),
        ("epsSu", out.eps_su.len(), n),
        ("epsSp", out.eps_sp.len(), n),
    ];
    for (name, got, want) in checks {
        if got != want {
            return Err(Error::Runtime(format!(
                "coupling: {name} has {got} values, expected {want}"
            )));
        }
    }
    if let Some(c) = gas.volume.iter().position(|v| !v.is_finite() || *v <= 0.0) {
        return Err(Error::Runtime(format!(
            "coupling: cell {c} has volume {}, expected > 0",
            gas.volume[c]
        )));
    }
    Ok(())
}
