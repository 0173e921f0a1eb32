//! A contiguous block of particles with their elements: disjoint mutable
//! views of every per-particle and per-element array a particle stage
//! touches, indexed locally (particle `k` of the block is particle
//! `first + k` of the cloud, its elements start at
//! `elem_start[k] - elem_first` of the element slices).
//!
//! The stages (locate, forces, integrate, walls) each work on one block;
//! [`for_each`] splits the cloud into halves on the rayon pool down to a leaf
//! size and runs a stage, or several stages in a row, on each leaf. Running
//! all of them per leaf ([`crate::pipeline::Engine::step`] when no stage needs
//! every particle at once) streams the particle arrays through the cache
//! once per step instead of once per stage and pays one hand-off to the
//! pool per step instead of one per stage: the hand-off to a sleeping
//! worker cost 25-35 us on the 2-core test machine, more than a stage of
//! 1e3 cylinders (step_best bench).

use crate::error::{Error, Result};
use crate::state::{Cloud, Quat, Vec3};

/// Per-element drag coefficients (kg/s): the drag on the element is
/// `par (w . a) a + perp (w - (w . a) a)`, `w = u - v_elem`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ElementBeta {
    pub par: f64,
    pub perp: f64,
    /// Scalar coefficient along the relative velocity, `(F_drag . w)/|w|^2`
    /// (orientation average when w = 0): use for the scalar `Ksl`.
    pub eff: f64,
    /// The drag force itself (N), without the pressure or buoyancy part:
    /// what the gas gets back (with the opposite sign) through Ksl and Us,
    /// kept as computed so that the deposit need not subtract the pressure
    /// part from the element's total again.
    pub drag: Vec3,
}

impl ElementBeta {
    /// An element whose drag does not depend on the direction (a sphere, or
    /// a hand-made element of a test): all three coefficients `beta`, with
    /// the drag force `drag` it felt.
    pub fn isotropic(beta: f64, drag: Vec3) -> Self {
        ElementBeta {
            par: beta,
            perp: beta,
            eff: beta,
            drag,
        }
    }
}

impl ElementBeta {
    /// The drag tensor `par a a^T + perp (I - a a^T)` for axis `a`.
    pub fn tensor(&self, axis: &Vec3) -> nalgebra::Matrix3<f64> {
        let aa = axis * axis.transpose();
        self.perp * nalgebra::Matrix3::identity() + (self.par - self.perp) * aa
    }
}

/// Per-particle linearisation of the hydrodynamic force and torque in the
/// particle's own velocity (used by [`crate::dynamics`] to integrate the drag
/// implicitly): `dF/dv ~ -(trans_par a a^T + trans_perp (I - a a^T))`,
/// `dT/domega ~ -(rot_transverse (I - a a^T) + rot_axial a a^T)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Linearisation {
    pub trans_par: f64,
    pub trans_perp: f64,
    pub rot_transverse: f64,
    pub rot_axial: f64,
}

/// What the locate stage remembers of a point's last answer: a ball about
/// where the point was, inside every face plane of its cell by more than
/// the test's margins (as the cells' inner spheres), so that the point,
/// while it stays in the ball, is in that cell without a face being read
/// ([`crate::mesh::Mesh::locate_anchored`]).
///
/// A ball is a property of the cell's geometry, not of the particle: any
/// point in it is in that cell, so a slot that passes to another particle
/// may keep it. It holds only for the mesh that wrote it (a run's mesh
/// does not change; the fields are the crate's, so an anchor comes only
/// from a locate or is empty).
///
/// Why: in a cell whose side faces are not axis-aligned (the riser's O-grid
/// outside its core block) the inner box and sphere about its centre hold
/// only part of the cell,
/// and the elements outside them read their cell's faces every step, six
/// records of 56 bytes at a random place in the mesh; the ball about the
/// point's own last place holds it for as long as it moves less than its
/// distance to the nearest face, and is read in particle order. A cell
/// whose inner box is practically the whole cell (an axis-aligned
/// hexahedron: every cell of a box mesh) keeps the box test, which needs
/// no anchor: there the anchors cost the Goldschmidt bed's locate 5 ns per
/// bead of reading and writing them (`cargo bench --bench dense_bed`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anchor {
    /// Where the point was.
    pub(crate) at: Vec3,
    /// The ball's squared radius (0: none).
    pub(crate) r2: f64,
    /// The cell the ball is in (u32::MAX: none).
    pub(crate) cell: u32,
}

impl Anchor {
    /// The ball's centre: where the point was at its last locate.
    pub fn at(&self) -> Vec3 {
        self.at
    }
    /// The ball's radius (0: none).
    pub fn radius(&self) -> f64 {
        self.r2.sqrt()
    }
    /// The cell the ball is in (u32::MAX: none).
    pub fn cell(&self) -> u32 {
        self.cell
    }
}

impl Default for Anchor {
    fn default() -> Self {
        Anchor {
            at: Vec3::zeros(),
            r2: 0.0,
            cell: u32::MAX,
        }
    }
}

/// Mutable views of particles `first..first + len()` and their elements.
pub struct Block<'a> {
    /// Cloud index of the block's first particle.
    pub first: usize,
    /// Cloud index of its first element.
    pub elem_first: usize,
    pub id: &'a [u64],
    pub class: &'a [u32],
    pub elem_start: &'a [u32],
    pub pos: &'a mut [Vec3],
    pub vel: &'a mut [Vec3],
    pub q: &'a mut [Quat],
    pub omega: &'a mut [Vec3],
    pub cell: &'a mut [u32],
    pub force: &'a mut [Vec3],
    pub torque: &'a mut [Vec3],
    pub lin: &'a mut [Linearisation],
    pub elem_cell: &'a mut [u32],
    pub elem_pos: &'a mut [Vec3],
    pub elem_force: &'a mut [Vec3],
    pub elem_beta: &'a mut [ElementBeta],
    /// Per particle: the displacement of the coming drift (m), written by
    /// the integrator, grown by `dt` times every impulse's velocity change
    /// (collisions, packing, walls) and applied last
    /// ([`crate::dynamics::drift_block`]).
    pub drift: &'a mut [Vec3],
    /// Per particle and per element: the ball the locate stage remembers
    /// from its last answer ([`Anchor`]).
    pub anchor: &'a mut [Anchor],
    pub elem_anchor: &'a mut [Anchor],
}

/// The local element range `e0..e0 + n` of a particle whose first element
/// is `elem_start` in a block whose first is `elem_first` and which has
/// `len` elements; None when it is not inside the block.
#[inline(always)]
pub fn element_range(
    elem_start: u32,
    elem_first: usize,
    n: usize,
    len: usize,
) -> Option<std::ops::Range<usize>> {
    let e0 = (elem_start as usize)
        .checked_sub(elem_first)
        .filter(|&e| e + n <= len)?;
    Some(e0..e0 + n)
}

/// The error of a particle (cloud index `i`) whose elements are not where
/// the particle order puts them.
pub fn layout_error(i: usize) -> Error {
    Error::Runtime(format!(
        "particle step: elements of particle {i} are not contiguous in particle order"
    ))
}

impl<'a> Block<'a> {
    /// The whole cloud as one block, with the force workspace's per-particle
    /// linearisation, drift and locate anchors and its per-element drag
    /// coefficients and anchors. Errors when the arrays' lengths disagree
    /// (the force stage sizes the workspace with
    /// [`crate::physics::ForceWorkspace::prepare`]).
    pub fn of(parts: &'a mut BlockParts<'_>) -> Result<Self> {
        let BlockParts {
            cloud,
            lin,
            elem_beta,
            drift,
            anchor,
            elem_anchor,
        } = parts;
        let (cloud, lin, elem_beta, drift, anchor, elem_anchor) = (
            &mut **cloud,
            &mut **lin,
            &mut **elem_beta,
            &mut **drift,
            &mut **anchor,
            &mut **elem_anchor,
        );
        cloud.check_lengths()?;
        let (n, ne) = (cloud.len(), cloud.n_elements_total());
        if lin.len() != n
            || elem_beta.len() != ne
            || drift.len() != n
            || anchor.len() != n
            || elem_anchor.len() != ne
        {
            return Err(Error::Runtime(format!(
                "force workspace for {} particles ({} drifts, {} anchors) and {} elements ({} \
                 anchors), the cloud has {n} and {ne} (ForceWorkspace::prepare sizes it)",
                lin.len(),
                drift.len(),
                anchor.len(),
                elem_beta.len(),
                elem_anchor.len()
            )));
        }
        let Cloud {
            classes: _,
            id,
            class,
            pos,
            vel,
            q,
            omega,
            cell,
            elem_start,
            elem_cell,
            elem_pos,
            elem_force,
            force,
            torque,
        } = cloud;
        Ok(Block {
            first: 0,
            elem_first: 0,
            id,
            class,
            elem_start,
            pos,
            vel,
            q,
            omega,
            cell,
            force,
            torque,
            lin,
            elem_cell,
            elem_pos,
            elem_force,
            elem_beta,
            drift,
            anchor,
            elem_anchor,
        })
    }

    /// The same views, borrowed for one stage of a leaf that runs several.
    pub fn reborrow(&mut self) -> Block<'_> {
        Block {
            first: self.first,
            elem_first: self.elem_first,
            id: self.id,
            class: self.class,
            elem_start: self.elem_start,
            pos: self.pos,
            vel: self.vel,
            q: self.q,
            omega: self.omega,
            cell: self.cell,
            force: self.force,
            torque: self.torque,
            lin: self.lin,
            elem_cell: self.elem_cell,
            elem_pos: self.elem_pos,
            elem_force: self.elem_force,
            elem_beta: self.elem_beta,
            drift: self.drift,
            anchor: self.anchor,
            elem_anchor: self.elem_anchor,
        }
    }

    /// Particles in the block.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// The local element range of particle `k` (of `n` elements), checked
    /// against the block's element slices.
    #[inline(always)]
    pub fn elements(&self, k: usize, n: usize) -> Result<std::ops::Range<usize>> {
        element_range(self.elem_start[k], self.elem_first, n, self.elem_cell.len())
            .ok_or_else(|| layout_error(self.first + k))
    }

    /// Particles `0..mid` and `mid..` as two blocks.
    pub fn split_at(self, mid: usize) -> Result<(Block<'a>, Block<'a>)> {
        let e_mid = if mid == self.len() {
            self.elem_cell.len()
        } else {
            (self.elem_start[mid] as usize)
                .checked_sub(self.elem_first)
                .filter(|&e| e <= self.elem_cell.len())
                .ok_or_else(|| layout_error(self.first + mid))?
        };
        let (id0, id1) = self.id.split_at(mid);
        let (cl0, cl1) = self.class.split_at(mid);
        let (es0, es1) = self.elem_start.split_at(mid);
        let (x0, x1) = self.pos.split_at_mut(mid);
        let (v0, v1) = self.vel.split_at_mut(mid);
        let (q0, q1) = self.q.split_at_mut(mid);
        let (w0, w1) = self.omega.split_at_mut(mid);
        let (c0, c1) = self.cell.split_at_mut(mid);
        let (f0, f1) = self.force.split_at_mut(mid);
        let (t0, t1) = self.torque.split_at_mut(mid);
        let (l0, l1) = self.lin.split_at_mut(mid);
        let (ec0, ec1) = self.elem_cell.split_at_mut(e_mid);
        let (ep0, ep1) = self.elem_pos.split_at_mut(e_mid);
        let (ef0, ef1) = self.elem_force.split_at_mut(e_mid);
        let (eb0, eb1) = self.elem_beta.split_at_mut(e_mid);
        let (d0, d1) = self.drift.split_at_mut(mid);
        let (a0, a1) = self.anchor.split_at_mut(mid);
        let (ea0, ea1) = self.elem_anchor.split_at_mut(e_mid);
        Ok((
            Block {
                first: self.first,
                elem_first: self.elem_first,
                id: id0,
                class: cl0,
                elem_start: es0,
                pos: x0,
                vel: v0,
                q: q0,
                omega: w0,
                cell: c0,
                force: f0,
                torque: t0,
                lin: l0,
                elem_cell: ec0,
                elem_pos: ep0,
                elem_force: ef0,
                elem_beta: eb0,
                drift: d0,
                anchor: a0,
                elem_anchor: ea0,
            },
            Block {
                first: self.first + mid,
                elem_first: self.elem_first + e_mid,
                id: id1,
                class: cl1,
                elem_start: es1,
                pos: x1,
                vel: v1,
                q: q1,
                omega: w1,
                cell: c1,
                force: f1,
                torque: t1,
                lin: l1,
                elem_cell: ec1,
                elem_pos: ep1,
                elem_force: ef1,
                elem_beta: eb1,
                drift: d1,
                anchor: a1,
                elem_anchor: ea1,
            },
        ))
    }

    /// Particles `range` of this block (local indices) as a block.
    pub fn range(self, range: std::ops::Range<usize>) -> Result<Block<'a>> {
        let (_, rest) = self.split_at(range.start)?;
        let (mid, _) = rest.split_at(range.end - range.start)?;
        Ok(mid)
    }
}

/// The arrays a pass over blocks works on: the cloud, and the force
/// workspace's per-particle linearisation, element drag coefficients,
/// drifts and locate anchors ([`crate::physics::ForceWorkspace::split`]).
pub struct BlockParts<'a> {
    pub cloud: &'a mut Cloud,
    pub lin: &'a mut [Linearisation],
    pub elem_beta: &'a mut [ElementBeta],
    pub drift: &'a mut [Vec3],
    pub anchor: &'a mut [Anchor],
    pub elem_anchor: &'a mut [Anchor],
}

impl BlockParts<'_> {
    /// The whole cloud as one block ([`Block::of`] checks the lengths).
    pub fn all(&mut self) -> Result<Block<'_>> {
        Block::of(self)
    }
}

/// Runs `leaf` on blocks of at most `leaf_size` particles, splitting `block`
/// in halves with `rayon::join` (safe disjoint slices, no allocation), and
/// combines the leaves' results with `combine`, in particle order. The
/// split depends only on the block and `leaf_size`, so a floating-point
/// reduction is the same on any number of threads for a fixed leaf size
/// (the wall and packing impulses; the particles' own numbers do not
/// depend on it at all).
pub fn for_each<R, L, C>(block: Block, leaf_size: usize, leaf: &L, combine: &C) -> Result<R>
where
    R: Send,
    L: Fn(Block) -> Result<R> + Sync,
    C: Fn(R, R) -> R + Sync,
{
    let n = block.len();
    if n <= leaf_size.max(1) {
        return leaf(block);
    }
    let (a, b) = block.split_at(n / 2)?;
    let (ra, rb) = rayon::join(
        || for_each(a, leaf_size, leaf, combine),
        || for_each(b, leaf_size, leaf, combine),
    );
    Ok(combine(ra?, rb?))
}

/// How long [`keep_warm`] keeps the other workers looking for work.
const KEEP_WARM: std::time::Duration = std::time::Duration::from_micros(50);

/// Keeps the pool's other workers awake for [`KEEP_WARM`] after a step, so
/// that the next step's blocks are taken at once: a rayon worker that finds
/// no work for a few microseconds goes to sleep, and waking it took 25-35
/// us on the 2-core test machine, a third of a step of 1e3 cylinders on 2
/// threads. Each worker that takes one of these jobs polls the pool
/// (`rayon::yield_now`, which runs any pending job, the next step's blocks
/// included) and ends at the first job it ran or after `KEEP_WARM`, so at
/// most 50 us of spinning per worker and step; none on one thread.
/// (Each job is one small heap allocation by `rayon::spawn`, the only one
/// of a step: ~50 ns, against the microseconds of a wake-up.)
///
/// Measured again on the one scheduler (`crate::pipeline`'s plan of
/// passes; best and median of the benches' blocks, 2 threads, the same
/// binaries with and without it run in turn): the dense bed (`cargo bench
/// --bench dense_bed`, 24,750 beads, four parallel passes per step) best
/// 5.06 against 4.38 M particle-steps/s, median 3.79 against 3.63 (5 runs
/// each); the resting scene of 1e3 cylinders (`step_best`) within noise
/// (17.9 against 17.4 M element-steps/s, 3 runs each). So it stays.
///
/// A job that the poll of another runs (the next step's, when steps are
/// shorter than `KEEP_WARM`) returns at once: the worker is awake already.
/// Without that, each polling job ran the next step's inside its own frame,
/// one level deeper per step, and a run of short steps (one particle, a few
/// microseconds each) overflowed the worker's stack: 34,000 nested frames
/// after as many steps in `cylflow stress`.
pub fn keep_warm() {
    thread_local! {
        static POLLING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    }
    for _ in 1..rayon::current_num_threads() {
        rayon::spawn(|| {
            if POLLING.get() {
                return;
            }
            POLLING.set(true);
            let start = std::time::Instant::now();
            while start.elapsed() < KEEP_WARM {
                match rayon::yield_now() {
                    Some(rayon::Yield::Idle) => std::hint::spin_loop(),
                    _ => break,
                }
            }
            POLLING.set(false);
        });
    }
}
