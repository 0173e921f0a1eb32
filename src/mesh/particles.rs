//! Stage 1 of the particle step: every particle's element positions from
//! its rigid-body state, then the cells of its centroid and elements.
//!
//! Per particle the axis is computed once and each element is located from
//! its own previous cell (the centroid's when it has none), falling back to
//! the centroid's cell when the element is outside the mesh: the same
//! answers as locating every element on its own, without a search for the
//! element's particle. Elements move less than a cell per step and most
//! stay in theirs, which [`Mesh::locate_anchored`] answers with the cell's
//! inner box (an axis-aligned cell) or with the ball it remembers about the
//! point's last place ([`crate::block::Anchor`], any other cell).

use super::Mesh;
use crate::block::Block;
use crate::error::Result;
use crate::physics::drag::ClassConstants;

/// Locates the particles of block `b` (their centroid cells in `b.cell`,
/// `u32::MAX` for a centroid outside the mesh) and their elements
/// (`b.elem_cell`, `b.elem_pos`). Returns the number of particles whose
/// centroid left the mesh.
/// `classes` are the class constants of the force stage
/// ([`crate::physics::ForceWorkspace::prepare`]).
pub fn locate_block(mesh: &Mesh, classes: &[ClassConstants], b: Block) -> Result<usize> {
    let mut lost = 0;
    for k in 0..b.len() {
        let hint = (b.cell[k] != u32::MAX).then_some(b.cell[k]);
        let centroid_cell = mesh
            .locate_anchored(&b.pos[k], hint, &mut b.anchor[k])
            .unwrap_or(u32::MAX);
        b.cell[k] = centroid_cell;
        lost += usize::from(centroid_cell == u32::MAX);
        let (cl, range) = ClassConstants::of_particle(classes, &b, k)?;
        let (s0, ds) = cl.element_steps;
        let x = b.pos[k];
        if cl.n_elements == 1 && s0 == 0.0 {
            // One element at the centroid (a sphere, a one-element
            // cylinder): its position is the centroid's (x + 0 a is x) and
            // so is its cell. The second locate would take the same hint
            // (the element's last cell, which this keeps the centroid's)
            // and give the same answer (a cell's anchor ball serves any
            // point in it, `Mesh::locate_anchored`): half of this stage's
            // work for a bed of beads.
            b.elem_pos[range.start] = x;
            b.elem_cell[range.start] = centroid_cell;
            continue;
        }
        let a = crate::state::axis(&b.q[k]);
        let ecs = &mut b.elem_cell[range.clone()];
        let eas = &mut b.elem_anchor[range.clone()];
        let eps = &mut b.elem_pos[range];
        for (j, ((ec, ea), ep)) in ecs
            .iter_mut()
            .zip(eas.iter_mut())
            .zip(eps.iter_mut())
            .enumerate()
        {
            // Through u32: one instruction to f64 (usize needs a dozen).
            *ep = x + (s0 + f64::from(j as u32) * ds) * a;
            let hint = if *ec != u32::MAX {
                Some(*ec)
            } else {
                (centroid_cell != u32::MAX).then_some(centroid_cell)
            };
            *ec = mesh.locate_anchored(ep, hint, ea).unwrap_or(centroid_cell);
        }
    }
    Ok(lost)
}

/// The element positions of block `b` without a mesh (an unbounded analytic
/// gas): [`locate_block`]'s positions, no cells.
pub fn element_positions_block(classes: &[ClassConstants], b: Block) -> Result<()> {
    for k in 0..b.len() {
        let (cl, range) = ClassConstants::of_particle(classes, &b, k)?;
        let a = crate::state::axis(&b.q[k]);
        let (s0, ds) = cl.element_steps;
        let x = b.pos[k];
        for (j, ep) in b.elem_pos[range].iter_mut().enumerate() {
            *ep = x + (s0 + f64::from(j as u32) * ds) * a;
        }
    }
    Ok(())
}
