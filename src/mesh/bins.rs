//! Elements sorted by cell (compressed sparse rows), built by a counting sort
//! into reusable buffers: the per-cell sums of the deposit read them.

use crate::error::{Error, Result};
use rayon::prelude::*;

/// Elements per task of [`CellBins::pack`]: a gather of a few ns each, so
/// that a task outweighs its scheduling.
const PACK_CHUNK: usize = 4096;

/// Marker of an element that is outside the mesh (see `Cloud::elem_cell`).
pub const NO_CELL: u32 = u32::MAX;

/// The elements of each cell, in ascending element index (a stable counting
/// sort), so that every per-cell sum has a fixed order.
#[derive(Clone, Debug, Default)]
pub struct CellBins {
    /// `offsets[c] .. offsets[c + 1]` indexes `elements` for cell c.
    offsets: Vec<u32>,
    elements: Vec<u32>,
    cursor: Vec<u32>,
    n_outside: usize,
}

impl CellBins {
    pub fn new() -> Self {
        Self::default()
    }

    /// Sort the elements by their cell. `elem_cell[e] == u32::MAX` marks an
    /// element outside the mesh (it is counted in [`Self::n_outside`] and
    /// deposits nothing); any other index must be below `n_cells`.
    pub fn build(&mut self, n_cells: usize, elem_cell: &[u32]) -> Result<()> {
        if elem_cell.len() >= u32::MAX as usize || n_cells >= u32::MAX as usize {
            return Err(Error::Runtime(format!(
                "coupling: {} elements / {} cells exceed the u32 index range",
                elem_cell.len(),
                n_cells
            )));
        }
        self.offsets.clear();
        self.offsets.resize(n_cells + 1, 0);
        let mut n_outside = 0;
        for (e, &c) in elem_cell.iter().enumerate() {
            if c == NO_CELL {
                n_outside += 1;
            } else if (c as usize) < n_cells {
                self.offsets[c as usize + 1] += 1;
            } else {
                return Err(Error::Runtime(format!(
                    "coupling: element {e} is in cell {c}, but the mesh has {n_cells} cells"
                )));
            }
        }
        for c in 0..n_cells {
            self.offsets[c + 1] += self.offsets[c];
        }
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.offsets[..n_cells]);
        self.elements.resize(elem_cell.len() - n_outside, 0);
        for (e, &c) in elem_cell.iter().enumerate() {
            if c != NO_CELL {
                let cur = &mut self.cursor[c as usize];
                self.elements[*cur as usize] = e as u32;
                *cur += 1;
            }
        }
        self.n_outside = n_outside;
        Ok(())
    }

    pub fn n_cells(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Elements (indices into the element arrays) of cell `c`, ascending.
    pub fn cell(&self, c: usize) -> &[u32] {
        &self.elements[self.offsets[c] as usize..self.offsets[c + 1] as usize]
    }

    /// Positions `offsets[c] .. offsets[c + 1]` of cell c in cell order (the
    /// index range of its records in [`Self::pack`]'s output).
    pub fn range(&self, c: usize) -> std::ops::Range<usize> {
        self.offsets[c] as usize..self.offsets[c + 1] as usize
    }

    /// Gather per-element data into cell order: `out[range(c)]` holds
    /// `record(e)` for the elements of c, ascending e, so the per-cell
    /// reductions afterwards read contiguous memory (the stage is memory
    /// bound for 1e6 elements). A gather in cell order, in parallel: each
    /// place is written once, from its own element, so the result is the
    /// same on any thread count (the serial scatter it replaces was a third
    /// of the riser's deposit and did not scale). `out` is resized, never
    /// shrunk.
    pub fn pack<T: Copy + Default + Send>(
        &self,
        record: impl Fn(usize) -> T + Sync,
        out: &mut Vec<T>,
    ) {
        out.resize(self.elements.len(), T::default());
        out.par_iter_mut()
            .zip(self.elements.par_iter())
            .with_min_len(PACK_CHUNK)
            .for_each(|(o, &e)| *o = record(e as usize));
    }

    /// Elements located in the mesh.
    pub fn n_inside(&self) -> usize {
        self.elements.len()
    }

    /// Elements with `elem_cell == u32::MAX`.
    pub fn n_outside(&self) -> usize {
        self.n_outside
    }
}
