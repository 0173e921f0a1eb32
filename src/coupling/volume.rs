//! Gas volume fraction by counting element volumes per cell (the paper,
//! section 2), with an optional conservative spreading to face neighbours.

use rayon::prelude::*;

use super::ElementRecord;
use crate::error::{Error, Result};
use crate::mesh::bins::CellBins;

/// Face neighbours of every cell as CSR (`offsets.len() == n_cells + 1`).
///
/// The lists must be symmetric (n in N(c) iff c in N(n)), as face neighbours
/// are: the spreading's face fluxes are then antisymmetric and conserve the
/// solid volume exactly. [`CellNeighbours::from_csr`] checks it.
#[derive(Clone, Debug, Default)]
pub struct CellNeighbours {
    offsets: Vec<u32>,
    indices: Vec<u32>,
}

impl CellNeighbours {
    /// From CSR arrays (the mesh module's cell-cell addressing).
    pub fn from_csr(offsets: Vec<u32>, indices: Vec<u32>) -> Result<Self> {
        let bad = |m: String| Error::Runtime(format!("coupling: cell neighbour list: {m}"));
        if offsets.first() != Some(&0) {
            return Err(bad("offsets must start with 0".into()));
        }
        if offsets.windows(2).any(|w| w[1] < w[0]) {
            return Err(bad("offsets must not decrease".into()));
        }
        if *offsets.last().unwrap_or(&0) as usize != indices.len() {
            return Err(bad(format!(
                "last offset {} differs from the number of indices {}",
                offsets.last().unwrap_or(&0),
                indices.len()
            )));
        }
        let nb = CellNeighbours { offsets, indices };
        let n = nb.n_cells();
        for c in 0..n {
            for &m in nb.of(c) {
                if m as usize >= n || m as usize == c {
                    return Err(bad(format!(
                        "cell {c}: neighbour {m} is not another cell of the {n} cells"
                    )));
                }
                if !nb.of(m as usize).contains(&(c as u32)) {
                    return Err(bad(format!(
                        "cell {c} lists {m} but {m} does not list {c} (lists must be symmetric)"
                    )));
                }
            }
        }
        Ok(nb)
    }

    /// From one list per cell.
    pub fn from_lists(lists: &[Vec<u32>]) -> Result<Self> {
        let mut offsets = Vec::with_capacity(lists.len() + 1);
        offsets.push(0u32);
        let mut indices = Vec::new();
        for l in lists {
            indices.extend_from_slice(l);
            offsets.push(indices.len() as u32);
        }
        Self::from_csr(offsets, indices)
    }

    pub fn n_cells(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Neighbours of cell c.
    pub fn of(&self, c: usize) -> &[u32] {
        &self.indices[self.offsets[c] as usize..self.offsets[c + 1] as usize]
    }
}

/// Spreading of the deposited solid volume over each cell and its face
/// neighbours, for cells not much larger than the particles.
///
/// Each pass is one explicit, conservative diffusion step of the solid
/// fraction phi = S/V on the cell graph:
///
/// `S'_c = S_c + sum_{n in N(c)} D_cn (phi_n - phi_c)`,
/// `D_cn = strength * min(V_c, V_n) / max(|N(c)|, |N(n)|)`.
///
/// Why this form: D_cn = D_nc, so every face flux is antisymmetric and the
/// total solid volume is conserved exactly (to rounding); a uniform phi has
/// zero flux, so it is left unchanged (no spurious voidage at boundaries);
/// and sum_n D_cn <= strength V_c, so for `strength <= 1` every new value is a
/// non-negative combination of old ones (no negative solid fraction, no new
/// extrema). Being linear, a pass on the cell sums is the same as spreading
/// each element's volume individually. On a uniform hexahedral mesh (6
/// neighbours) one pass keeps `1 - strength` of a cell's solid volume and
/// gives `strength/6` to each face neighbour; `passes` passes act like a
/// Gaussian kernel of variance `passes * strength / 3` cell widths squared
/// per direction (explicit heat equation with D dt/h^2 = strength/6).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Spreading {
    /// 0 < strength <= 1; default 0.5.
    pub strength: f64,
    /// Number of passes, >= 1; default 1.
    pub passes: u32,
}

impl Default for Spreading {
    fn default() -> Self {
        Spreading {
            strength: 0.5,
            passes: 1,
        }
    }
}

impl Spreading {
    pub fn validate(&self) -> Result<()> {
        if !(self.strength > 0.0 && self.strength <= 1.0) {
            return Err(Error::Runtime(format!(
                "coupling: spreading strength {} must be in (0, 1] (stability and positivity)",
                self.strength
            )));
        }
        if self.passes == 0 {
            return Err(Error::Runtime(
                "coupling: spreading passes must be at least 1".into(),
            ));
        }
        Ok(())
    }
}

/// Solid volume per cell by counting: `solid[c] = sum of the element volumes
/// of c` (records packed by [`CellBins::pack`], fixed order).
pub fn count_solid_volume(bins: &CellBins, records: &[ElementRecord], solid: &mut [f64]) {
    solid.par_iter_mut().enumerate().for_each(|(c, s)| {
        *s = records[bins.range(c)].iter().map(|r| r.volume).sum();
    });
}

/// Apply [`Spreading`] to the per-cell solid volume `solid` in place, using
/// `scratch` (resized to the cell count once) as the second buffer.
pub fn spread_solid_volume(
    nb: &CellNeighbours,
    cell_volume: &[f64],
    spreading: Spreading,
    solid: &mut [f64],
    scratch: &mut Vec<f64>,
) {
    let n = solid.len();
    scratch.resize(n, 0.0);
    for pass in 0..spreading.passes {
        // Alternate the roles of the buffers; after an odd number of passes
        // the result is copied back into `solid`.
        let (src, dst): (&[f64], &mut [f64]) = if pass % 2 == 0 {
            (&*solid, &mut scratch[..])
        } else {
            (&scratch[..], &mut *solid)
        };
        diffusion_pass(nb, cell_volume, spreading.strength, src, dst);
    }
    if spreading.passes % 2 == 1 {
        solid.copy_from_slice(&scratch[..n]);
    }
}

fn diffusion_pass(nb: &CellNeighbours, vol: &[f64], strength: f64, src: &[f64], dst: &mut [f64]) {
    dst.par_iter_mut().enumerate().for_each(|(c, out)| {
        let nc = nb.of(c);
        let phi_c = src[c] / vol[c];
        let mut s = src[c];
        for &m in nc {
            let m = m as usize;
            let d = strength * vol[c].min(vol[m]) / nc.len().max(nb.of(m).len()) as f64;
            s += d * (src[m] / vol[m] - phi_c);
        }
        *out = s;
    });
}

/// Gas volume fraction alpha_c = max(1 - solid_c / V_c, alpha_min); returns the
/// number of clamped cells.
pub fn gas_fraction(
    solid: &[f64],
    cell_volume: &[f64],
    alpha_min: f64,
    alpha: &mut [f64],
) -> usize {
    alpha
        .par_iter_mut()
        .enumerate()
        .map(|(c, a)| {
            let raw = 1.0 - solid[c] / cell_volume[c];
            if raw < alpha_min {
                *a = alpha_min;
                1
            } else {
                *a = raw.min(1.0);
                0
            }
        })
        .sum()
}
