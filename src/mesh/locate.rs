//! Point location on general polyhedral meshes.
//!
//! Inside test (the face-plane test): point `p` is in cell `c` when it lies on
//! the inner side of the plane through every face's centre `C_f` normal to its
//! area vector `S_f`. With `d = (p - C_f) . S_f` (always computed in the
//! owner's orientation, so both cells of a face see the same number), the
//! owner requires `d <= 0` and the neighbour `d > 0`: a point on a shared face
//! plane belongs to the owner, and no point satisfies both cells of a face.
//! For meshes of convex cells with planar faces this partitions the domain
//! exactly, so every point of the domain has exactly one cell.
//!
//! Search: a walk from a hint cell moves across the face where the ray from
//! the current cell's centre to `p` leaves the cell (smallest ray parameter
//! among the faces `p` is outside of). When the walk hits a boundary face or
//! takes too many steps, a uniform grid of cell bounding boxes gives the
//! candidate cells, tested in increasing index order (so the answer is the
//! lowest-index cell that contains `p`, exactly what a brute-force search over
//! all cells gives).
//!
//! Fast path: a point inside its hint cell's inner box ([`inner_boxes`]: a
//! box every point of which passes the cell's face-plane test with a wide
//! margin) is in that cell without a face being read. This is exactly the
//! walk's first step for such a point, so the answers do not change; it
//! makes the common case (a particle still in last step's cell) cost six
//! comparisons. In a cell whose inner box is only part of it (side faces
//! not axis-aligned, the riser's O-grid outside its core block), the
//! locate stage remembers a ball
//! about each point's last place instead ([`Anchor`],
//! [`Mesh::locate_anchored`]). The faces of each cell are stored contiguously with their
//! centre, owner-oriented area vector and the cell across ([`HalfFace`]),
//! so the test and the walk read one record per face instead of indexing
//! three face arrays.

use super::{Aabb, Mesh};
use crate::block::Anchor;
use crate::state::Vec3;

/// The distance, as a fraction of the mesh's bounding-box diagonal, within
/// which a point that no cell contains exactly is given to a cell whose
/// faces it lies on: far above the rounding of the face-plane test (1e-16
/// relative), far below any particle or cell size.
pub const ON_FACE_TOLERANCE: f64 = 1e-10;

/// Walk steps [`Mesh::locate`] tries before the grid.
pub const LOCATE_WALK_STEPS: usize = 16;

/// One face of one cell, as that cell's inside test and walk read it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct HalfFace {
    /// Face centre C_f.
    pub(crate) centre: Vec3,
    /// Area vector S_f in the OWNER's orientation (so that both cells of a
    /// face compute the same d = (p - C_f) . S_f, see the module docs).
    pub(crate) area: Vec3,
    /// The cell on the other side (u32::MAX for a boundary face).
    pub(crate) across: u32,
    /// Whether this cell owns the face.
    pub(crate) owned: bool,
}

impl HalfFace {
    /// `d = (p - C_f) . S_f`, in the owner's orientation.
    #[inline(always)]
    fn plane(&self, p: &Vec3) -> f64 {
        (p - self.centre).dot(&self.area)
    }

    /// Is a point at `d` ([`Self::plane`]) on the outer side of this face's
    /// plane (the tie rule of the module docs)?
    #[inline(always)]
    fn outside_at(&self, d: f64) -> bool {
        if self.owned { d > 0.0 } else { d <= 0.0 }
    }

    /// Is `p` on the outer side of this face's plane (with the tie rule)?
    #[inline]
    fn outside(&self, p: &Vec3) -> bool {
        self.outside_at(self.plane(p))
    }
}

/// The margin by which a point of an inner box or sphere of the cell with
/// bounding box `b` passes its face planes: 1e-9 of the cell's diagonal plus
/// 1e-13 of the coordinates' magnitude (the rounding of `p - C_f`).
fn inside_margin(b: &Aabb) -> f64 {
    let scale = b.min.abs().max().max(b.max.abs().max());
    1e-9 * b.extent().norm() + 1e-13 * scale
}

/// Per cell, an axis-aligned box whose every point passes the face-plane
/// inside test of the cell with a margin far above the test's round-off:
/// the cell's bounding box shrunk by three margins when it qualifies (a
/// hexahedron with axis-aligned faces: the whole cell but a sliver), else
/// the cube inscribed in the sphere about the cell centre that touches the
/// nearest face plane, else (a cell whose centre fails its own planes) the
/// empty box. The margin is 1e-9 of the cell's diagonal plus 1e-13 of the
/// coordinates' magnitude (the rounding of `p - C_f`); a box qualifies when
/// all its corners lie at least one margin inside every face plane, which by
/// linearity holds for every point of the box.
pub(crate) fn inner_boxes(
    offsets: &[u32],
    half_faces: &[HalfFace],
    centres: &[Vec3],
    bbox: &[Aabb],
) -> Vec<Aabb> {
    (0..centres.len())
        .map(|c| {
            let hf = &half_faces[offsets[c] as usize..offsets[c + 1] as usize];
            let b = &bbox[c];
            let margin = inside_margin(b);
            // Signed distance outward from the face plane (negative inside).
            let out = |h: &HalfFace, x: &Vec3| {
                let n = h.area.norm();
                let d = (x - h.centre).dot(&h.area) / n;
                if h.owned { d } else { -d }
            };
            let fits = |bx: &Aabb| {
                bx.min.iter().zip(bx.max.iter()).all(|(lo, hi)| lo <= hi)
                    && (0..8).all(|k| {
                        let corner = Vec3::new(
                            if k & 1 == 0 { bx.min.x } else { bx.max.x },
                            if k & 2 == 0 { bx.min.y } else { bx.max.y },
                            if k & 4 == 0 { bx.min.z } else { bx.max.z },
                        );
                        hf.iter().all(|h| out(h, &corner) <= -margin)
                    })
            };
            let shrunk = b.inflated(-ball_margin(b));
            if fits(&shrunk) {
                return shrunk;
            }
            let r = -hf
                .iter()
                .map(|h| out(h, &centres[c]))
                .fold(f64::NEG_INFINITY, f64::max);
            let half = (r - ball_margin(b)) / 3f64.sqrt();
            let cube = Aabb {
                min: centres[c].add_scalar(-half),
                max: centres[c].add_scalar(half),
            };
            if half > 0.0 && fits(&cube) {
                cube
            } else {
                Aabb::empty()
            }
        })
        .collect()
}

/// Per cell, the square of a radius about the cell centre within which every
/// point passes the face-plane inside test with three margins (those of
/// [`inner_boxes`]) to spare: the distance from the centre to the nearest
/// face plane less the margins, 0 for a cell whose centre is not that far
/// inside. By the triangle inequality a point nearer the centre than that
/// is inside every face plane. The second fast path after the inner box:
/// for a cell whose faces are not axis-aligned (the riser's O-grid), the
/// box is the cube inscribed in this sphere, 37 % of its volume.
pub(crate) fn inner_spheres(
    offsets: &[u32],
    half_faces: &[HalfFace],
    inward: &[f64],
    centres: &[Vec3],
    ball_margins: &[f64],
) -> Vec<f64> {
    (0..centres.len())
        .map(|c| {
            let range = offsets[c] as usize..offsets[c + 1] as usize;
            let nearest = half_faces[range.clone()]
                .iter()
                .zip(&inward[range])
                .map(|(h, s)| (centres[c] - h.centre).dot(&h.area) * s)
                .fold(f64::INFINITY, f64::min);
            clear_ball_r2(nearest, ball_margins[c])
        })
        .collect()
}

/// Per half-face, the factor that turns `d = (p - C_f) . S_f` into the
/// distance of `p` inside the face's plane (positive inside the cell):
/// `-1 / |S_f|` for the owner, `1 / |S_f|` for the neighbour.
pub(crate) fn inward_scales(half_faces: &[HalfFace]) -> Vec<f64> {
    half_faces
        .iter()
        .map(|h| {
            let s = 1.0 / h.area.norm();
            if h.owned { -s } else { s }
        })
        .collect()
}

/// The three margins (those of [`inner_boxes`]) that a ball inside a cell
/// with bounding box `b` keeps from its face planes.
pub(crate) fn ball_margin(b: &Aabb) -> f64 {
    3.0 * inside_margin(b)
}

/// The square of the radius about a point whose nearest face plane is
/// `nearest` inside, within which every point passes the cell's face-plane
/// inside test with `margin` to spare (0 when the point is not that far
/// inside). By the triangle inequality a point nearer than that to the
/// first is inside every face plane.
fn clear_ball_r2(nearest: f64, margin: f64) -> f64 {
    let r = nearest - margin;
    if r > 0.0 { r * r } else { 0.0 }
}

/// Uniform grid over the domain's bounding box; each bucket lists (in
/// increasing order) the cells whose slightly inflated bounding box overlaps it.
#[derive(Clone, Debug)]
pub struct Grid {
    origin: Vec3,
    inv_h: Vec3,
    dims: [usize; 3],
    start: Vec<u32>,
    cells: Vec<u32>,
    /// Bounding-box inflation (absolute), 1e-9 of the domain diagonal: far
    /// above the round-off of the face-plane test near a box side, far below
    /// any cell size.
    pub(crate) eps: f64,
}

impl Grid {
    pub(crate) fn new(cell_bbox: &[Aabb], bbox: &Aabb) -> Grid {
        let n = cell_bbox.len().max(1);
        let ext = bbox.extent().map(|x| if x.is_finite() { x } else { 0.0 });
        let eps = 1e-9 * ext.norm().max(f64::MIN_POSITIVE);
        // Buckets about one mean cell extent per axis (works for 2D meshes
        // one cell thick too), at most ~2 buckets per cell.
        let mut mean = Vec3::zeros();
        for b in cell_bbox {
            mean += b.extent();
        }
        mean /= n as f64;
        let mut d = [1.0f64; 3];
        for i in 0..3 {
            if mean[i] > 0.0 && ext[i] > 0.0 {
                d[i] = (ext[i] / mean[i]).ceil().max(1.0);
            }
        }
        let total = d[0] * d[1] * d[2];
        let cap = 2.0 * n as f64 + 8.0;
        if total > cap {
            let s = (cap / total).cbrt();
            for x in &mut d {
                *x = (*x * s).floor().max(1.0);
            }
        }
        let dims = [d[0] as usize, d[1] as usize, d[2] as usize];
        let mut inv_h = Vec3::zeros();
        for i in 0..3 {
            inv_h[i] = if ext[i] > 0.0 {
                dims[i] as f64 / ext[i]
            } else {
                0.0
            };
        }
        let mut g = Grid {
            origin: bbox.min.map(|x| if x.is_finite() { x } else { 0.0 }),
            inv_h,
            dims,
            start: Vec::new(),
            cells: Vec::new(),
            eps,
        };
        let nb = dims[0] * dims[1] * dims[2];
        let mut count = vec![0u32; nb + 1];
        for b in cell_bbox {
            g.for_buckets(&b.inflated(eps), |k| count[k + 1] += 1);
        }
        for k in 0..nb {
            count[k + 1] += count[k];
        }
        let mut fill = count.clone();
        let mut cells = vec![0u32; count[nb] as usize];
        for (c, b) in cell_bbox.iter().enumerate() {
            g.for_buckets(&b.inflated(eps), |k| {
                cells[fill[k] as usize] = c as u32;
                fill[k] += 1;
            });
        }
        g.start = count;
        g.cells = cells;
        g
    }

    fn index(&self, x: f64, i: usize) -> usize {
        let t = ((x - self.origin[i]) * self.inv_h[i]).floor();
        if t <= 0.0 {
            0
        } else {
            (t as usize).min(self.dims[i] - 1)
        }
    }

    fn for_buckets(&self, b: &Aabb, mut f: impl FnMut(usize)) {
        let lo: [usize; 3] = std::array::from_fn(|i| self.index(b.min[i], i));
        let hi: [usize; 3] = std::array::from_fn(|i| self.index(b.max[i], i));
        for k in lo[2]..=hi[2] {
            for j in lo[1]..=hi[1] {
                for i in lo[0]..=hi[0] {
                    f(i + self.dims[0] * (j + self.dims[1] * k));
                }
            }
        }
    }

    /// Candidate cells for point `p` (increasing order).
    pub fn candidates(&self, p: &Vec3) -> &[u32] {
        let k = self.index(p[0], 0)
            + self.dims[0] * (self.index(p[1], 1) + self.dims[1] * self.index(p[2], 2));
        &self.cells[self.start[k] as usize..self.start[k + 1] as usize]
    }

    /// Buckets per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }
}

impl Mesh {
    /// The face-plane inside test (see the module docs for the tie rule).
    pub fn contains(&self, c: u32, p: &Vec3) -> bool {
        self.cell_half_faces(c).iter().all(|h| !h.outside(p))
    }

    /// The faces of cell `c` in the order of [`Mesh::cell_faces`].
    fn cell_half_faces(&self, c: u32) -> &[HalfFace] {
        let c = c as usize;
        &self.half_faces[self.cell_face_offsets[c] as usize..self.cell_face_offsets[c + 1] as usize]
    }

    /// The cell containing `p`: a walk from `hint` (the cell the point was in
    /// before, or any nearby cell), then the grid when the walk fails or no
    /// hint is given. None when no cell contains `p` (outside the domain).
    ///
    /// A point inside the hint cell's inner box or inner sphere (module
    /// docs, [`inner_spheres`]) is answered without looking at a face: the
    /// walk would stop at its first step there too, so the answer is the
    /// same.
    ///
    /// The walk is given [`LOCATE_WALK_STEPS`] steps: a grid query costs
    /// about as much as one or two walk steps (benches/locate.rs), so a hint
    /// many cells away is better answered by the grid.
    #[inline(always)]
    pub fn locate(&self, p: &Vec3, hint: Option<u32>) -> Option<u32> {
        // The inner-box answer inline (most elements stay in their cell),
        // the rest out of line.
        if let Some(h) = hint
            && let Some(b) = self.inner.get(h as usize)
            && (b.contains(p)
                || (p - self.cell_centres[h as usize]).norm_squared() < self.inner_r2[h as usize])
        {
            return Some(h);
        }
        self.locate_slow(p, hint)
    }

    /// [`Mesh::locate`] for a point whose last answer left `anchor`: the
    /// hint cell when the point is still in the anchor's ball in it, else
    /// the locate, and a new ball about the point in the cell found.
    ///
    /// The same answer as [`Mesh::locate`]: a point in the ball passes the
    /// hint cell's face-plane test with margins far above its round-off, so
    /// the walk from the hint would stop at its first step there too. The
    /// ball counts only when its cell is the hint: the walk's first step is
    /// the hint's test, so a ball of another cell (a point whose hint
    /// changed) could answer differently on a mesh whose cells overlap. A
    /// ball left by another point in the same cell is as good as the
    /// point's own: it is the cell's. `anchor` must come from a locate on
    /// this mesh (or be empty).
    #[inline(always)]
    pub fn locate_anchored(&self, p: &Vec3, hint: Option<u32>, anchor: &mut Anchor) -> Option<u32> {
        if let Some(h) = hint
            && let Some(&boxed) = self.boxed.get(h as usize)
            && if boxed {
                self.inner[h as usize].contains(p)
            } else {
                anchor.cell == h && (p - anchor.at).norm_squared() < anchor.r2
            }
        {
            return Some(h);
        }
        self.locate_and_anchor(p, hint, anchor)
    }

    /// Outside the ball (or the box): in a cell with anchors, the hint
    /// cell's faces once, for the inside test and the nearest plane
    /// together (a point still in its cell, the common case, is answered
    /// there, as the walk's first step would); else the locate, and the
    /// ball in the cell it finds if that cell has anchors. A cell with a
    /// box never reads or writes one.
    #[inline(never)]
    fn locate_and_anchor(&self, p: &Vec3, hint: Option<u32>, anchor: &mut Anchor) -> Option<u32> {
        // Out of range counts as boxed: the locate checks the hint itself.
        let boxed = |c: u32| self.boxed.get(c as usize).copied().unwrap_or(true);
        if let Some(h) = hint.filter(|&h| !boxed(h)) {
            let (inside, nearest) = self.inside_and_nearest(h, p);
            if inside {
                *anchor = self.anchor_at(h, p, nearest);
                return Some(h);
            }
        }
        let c = self.locate_slow(p, hint);
        if let Some(c) = c.filter(|&c| !boxed(c)) {
            *anchor = self.anchor_at(c, p, self.inside_and_nearest(c, p).1);
        }
        c
    }

    /// The face-plane inside test of cell `c` for `p` (the tie rule of
    /// [`HalfFace::outside`]) and the distance of `p` inside its nearest
    /// face plane.
    #[inline(always)]
    fn inside_and_nearest(&self, c: u32, p: &Vec3) -> (bool, f64) {
        let range = self.cell_face_offsets[c as usize] as usize
            ..self.cell_face_offsets[c as usize + 1] as usize;
        let mut inside = true;
        let mut nearest = f64::INFINITY;
        for (h, s) in self.half_faces[range.clone()]
            .iter()
            .zip(&self.inward[range])
        {
            let d = h.plane(p);
            inside &= !h.outside_at(d);
            nearest = nearest.min(d * s);
        }
        (inside, nearest)
    }

    /// The anchor of `p` in cell `c`, `nearest` inside its nearest plane.
    fn anchor_at(&self, c: u32, p: &Vec3, nearest: f64) -> Anchor {
        Anchor {
            at: *p,
            r2: clear_ball_r2(nearest, self.ball_margin[c as usize]),
            cell: c,
        }
    }

    #[inline(never)]
    fn locate_slow(&self, p: &Vec3, hint: Option<u32>) -> Option<u32> {
        if let Some(h) = hint.filter(|&h| (h as usize) < self.n_cells)
            && let Some(c) = self.walk(p, h, LOCATE_WALK_STEPS)
        {
            return Some(c);
        }
        self.locate_indexed(p)
    }

    /// The walk alone, up to 64 + 4 sqrt(n_cells) steps: None when it
    /// reaches a boundary face or exceeds its step limit.
    pub fn locate_walk(&self, p: &Vec3, start: u32) -> Option<u32> {
        self.walk(p, start, self.max_walk)
    }

    fn walk(&self, p: &Vec3, start: u32, steps: usize) -> Option<u32> {
        let mut c = start;
        for _ in 0..steps {
            let cc = self.cell_centres[c as usize];
            let dir = p - cc;
            let mut exit: Option<(f64, u32)> = None;
            for h in self.cell_half_faces(c) {
                if !h.outside(p) {
                    continue;
                }
                let s = if h.owned { h.area } else { -h.area };
                let den = dir.dot(&s);
                let lambda = if den > 0.0 {
                    (h.centre - cc).dot(&s) / den
                } else {
                    f64::INFINITY
                };
                if exit.is_none_or(|(l, _)| lambda < l) {
                    exit = Some((lambda, h.across));
                }
            }
            let Some((_, next)) = exit else {
                return Some(c);
            };
            if next == u32::MAX {
                return None;
            }
            c = next;
        }
        None
    }

    /// The grid search alone: the lowest-index cell containing `p`, or,
    /// when no cell passes the exact test, the lowest-index cell that `p`
    /// lies in within [`ON_FACE_TOLERANCE`] of the domain size.
    pub fn locate_indexed(&self, p: &Vec3) -> Option<u32> {
        if !self.bbox.inflated(self.grid.eps).contains(p) {
            return None;
        }
        let candidates = self.grid.candidates(p);
        let near = |c: u32| {
            self.cell_bbox[c as usize]
                .inflated(self.grid.eps)
                .contains(p)
        };
        candidates
            .iter()
            .copied()
            .find(|&c| near(c) && self.contains(c, p))
            .or_else(|| {
                // A point on an edge or vertex where several cells meet: the
                // coplanar faces of different cells have different centres,
                // so their d = (p - C_f) . S_f round differently and the
                // exact test can leave such a point in no cell at all (a
                // lattice aligned with the mesh puts every particle there).
                let tol = ON_FACE_TOLERANCE * self.bbox.extent().norm();
                candidates
                    .iter()
                    .copied()
                    .find(|&c| near(c) && self.contains_within(c, p, tol))
            })
    }

    /// The inside test with every face plane moved out by `tol` (m).
    fn contains_within(&self, c: u32, p: &Vec3, tol: f64) -> bool {
        self.cell_half_faces(c).iter().all(|h| {
            let d = (p - h.centre).dot(&h.area);
            let outward = if h.owned { d } else { -d };
            outward <= tol * h.area.norm()
        })
    }

    /// Brute force over all cells (the reference the tests compare with).
    pub fn locate_brute(&self, p: &Vec3) -> Option<u32> {
        (0..self.n_cells as u32).find(|&c| self.contains(c, p))
    }

    /// All cells containing `p` (more than one only where the face-plane
    /// cells overlap: non-planar faces or non-convex cells).
    pub fn cells_containing(&self, p: &Vec3) -> Vec<u32> {
        (0..self.n_cells as u32)
            .filter(|&c| self.contains(c, p))
            .collect()
    }

    pub fn grid(&self) -> &Grid {
        &self.grid
    }
}
