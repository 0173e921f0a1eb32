//! Particle-wall impacts on the mesh's wall faces (or on planes, for tests),
//! resolved with the same impulse law as particle-particle impacts
//! ([`crate::contacts::impulse`]): the wall is a body of infinite mass.
//!
//! Contact geometry: the true flat-ended cylinder (or the sphere of a class
//! with `length == 0`). Against a wall of outward normal n the first point
//! to touch is the cylinder's support point along n: the rim point
//! `x + (L/2) sign(a.n) a + R (n - (a.n) a)/|n - (a.n) a|`; when the axis is
//! normal to the wall (cap flat on it) the cap centre, when parallel (side
//! flat on it) the middle of the contact line (the resultant of a uniform
//! line or face contact).
//!
//! Detection without tunnelling (swept test): over the coming drift of
//! length dt the centroid moves with v and the body turns about its world
//! angular velocity w; the gap between the wall plane and the support
//! point, `gap(t) = offset - n.(x + v t + r(t))`, is evaluated at
//! [`SWEEP_SAMPLES`] sub-times (once, exact, for a non-rotating body whose
//! gap is linear) and the first sign change, located by linear
//! interpolation, is the impact, if the contact point then approaches the
//! wall (`n.(v + w x r) > 0`) and lies inside the face polygon; a particle
//! already overlapping and approaching is hit now. The impulse uses the
//! arm and inertia of the impact configuration. The impulse is applied
//! before the drift, so the pipeline must call [`WallSet::run`] (or
//! [`WallSet::chunk`] for each block of particles) after the velocity
//! update and before the position update of the step (kick, collide,
//! drift), with the dt of that drift. Whatever the speed, a
//! particle whose centroid is inside does not cross a wall during the drift. Up to [`MAX_HITS_PER_STEP`]
//! sequential impacts per particle and step handle corners.
//!
//! Spatial index: a uniform grid over the walls' bounding box; each face is
//! listed in the cells its bounding box overlaps, each particle checks the
//! faces listed in the cells of its swept bounding box (centroid path grown
//! by the bounding radius plus the rotation sweep).

use crate::contacts::BodyShape;
use crate::contacts::impulse::{ContactBody, ImpactLaw, collision_matrix, resolve};
use crate::error::{Error, Result};
use crate::state::{Cloud, Vec3};
use rayon::prelude::*;
use serde::Deserialize;

/// Sequential impacts of one particle per step (corners need 2 or 3).
pub const MAX_HITS_PER_STEP: usize = 4;
/// Sub-times of the swept test of a rotating particle.
pub const SWEEP_SAMPLES: usize = 8;

/// A wall face: polygon vertices (world coordinates, in order around the
/// face), its centre and the unit normal pointing OUT of the domain.
#[derive(Clone, Debug, PartialEq)]
pub struct WallPolygon {
    pub vertices: Vec<Vec3>,
    pub centre: Vec3,
    pub normal_out: Vec3,
}

/// Wall contact properties (`constant/collisionProperties`, `walls` entry).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
pub struct WallSettings {
    /// Stronge's energetic coefficient of restitution, in [0, 1].
    #[serde(default = "default_restitution")]
    pub restitution: f64,
    /// Coulomb friction coefficient, >= 0.
    #[serde(default = "default_friction")]
    pub friction: f64,
}

fn default_restitution() -> f64 {
    0.9
}
fn default_friction() -> f64 {
    0.3
}

impl Default for WallSettings {
    fn default() -> Self {
        WallSettings {
            restitution: default_restitution(),
            friction: default_friction(),
        }
    }
}

impl WallSettings {
    /// Check the ranges; `file` names the dictionary in the error.
    pub fn validate(&self, file: &std::path::Path) -> Result<()> {
        if !(0.0..=1.0).contains(&self.restitution) {
            return Err(Error::input(
                file,
                "walls.restitution",
                format!("{} is not in [0, 1]", self.restitution),
            ));
        }
        if !(self.friction >= 0.0 && self.friction.is_finite()) {
            return Err(Error::input(
                file,
                "walls.friction",
                format!("{} is not a finite number >= 0", self.friction),
            ));
        }
        Ok(())
    }
}

/// The displacement of one particle's drift and the time of the drift at
/// which its orientation is the current one (0: the start, `dt`: the end).
struct Drift {
    d: Vec3,
    t_ref: f64,
}

/// Counters of one call of [`WallSet::run`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallStats {
    /// Impacts applied.
    pub hits: u64,
    /// Impacts found with the particle already overlapping the wall.
    pub overlaps: u64,
    /// Impacts that ended sticking.
    pub sticking: u64,
    /// Drifts stopped because their path still crossed a wall after
    /// [`MAX_HITS_PER_STEP`] impacts (a deep corner, or a contact the
    /// sampled rotation missed): the particle stays where it is for the
    /// step and its velocity into the wall is reflected with the walls'
    /// restitution (`v_n -> -e v_n`), so that its centroid never leaves the
    /// domain and, as at any impact, no energy is gained (none lost at
    /// e = 1). Reported at the end of a run.
    pub stopped: u64,
    /// The momentum the walls gave the particles (kg m/s): over a run, the
    /// time average of what the walls and plates carry.
    pub impulse: Vec3,
}

impl WallStats {
    /// The counters of both.
    pub fn sum(self, b: WallStats) -> WallStats {
        WallStats {
            hits: self.hits + b.hits,
            overlaps: self.overlaps + b.overlaps,
            sticking: self.sticking + b.sticking,
            stopped: self.stopped + b.stopped,
            impulse: self.impulse + b.impulse,
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Face {
    normal: Vec3,
    offset: f64,
    centre: Vec3,
    vert_start: u32,
    vert_end: u32,
    /// In-plane tolerance of the containment test (m).
    tol: f64,
}

/// The particles of one [`WallSet::chunk`] call: velocities, body angular
/// velocities (both changed by impacts), positions, orientations and
/// classes, and the displacements of the coming drift.
///
/// With `drift` (the particle step, [`crate::pipeline`]: kick, impulses,
/// walls, drift) the sweep follows the displacement the particle will make,
/// `x -> x + drift`, whatever force produced it; the orientations are those
/// at the end of the step (the integrator has turned the bodies already),
/// so the sweep turns them back over the drift; an impulse changes the
/// velocity and the drift alike (by `dt` times the velocity change). Without
/// it (`None`) the drift is `v dt` from the current orientation, and the
/// caller moves the particles.
pub struct WallChunk<'a> {
    pub v: &'a mut [Vec3],
    pub w: &'a mut [Vec3],
    pub x: &'a [Vec3],
    pub q: &'a [crate::state::Quat],
    pub class: &'a [u32],
    pub drift: Option<&'a mut [Vec3]>,
    /// The mesh cell of each centroid (`u32::MAX` if unknown), for the
    /// per-cell face lists of [`WallSet::index_mesh_cells`].
    pub cell: Option<&'a [u32]>,
}

/// Particles per parallel task of [`WallSet::run`]: most leave at the
/// broad phase (tens of ns), and tasks of 2048 (~60 us) keep the cost of
/// waking the other thread below the work (with 512, 2 threads were no
/// faster than 1 at 1e4 cylinders; step_best bench).
const WALL_TASK: usize = 2048;

/// Wall faces and infinite planes with their spatial index.
#[derive(Clone, Debug, Default)]
pub struct WallSet {
    faces: Vec<Face>,
    verts: Vec<Vec3>,
    planes: Vec<(Vec3, f64)>,
    lo: Vec3,
    cell: f64,
    /// `1 / cell` and `dims - 1` as floats, for [`Self::cell_index`].
    inv_cell: f64,
    max_index: Vec3,
    dims: [usize; 3],
    cell_start: Vec<u32>,
    cell_faces: Vec<u32>,
    /// Per index cell, the Chebyshev distance (in cells, capped at 255) to
    /// the nearest cell that lists a face: the broad phase that lets a
    /// particle far from every wall skip the sweep.
    clearance: Vec<u8>,
    shapes: Vec<BodyShape>,
    /// Per class: the bounding radius of its shape (a square root each).
    reach: Vec<f64>,
    /// Per mesh cell (when [`Self::index_mesh_cells`] ran): the faces within
    /// `cell_margin` of the cell's bounding box, `cell_list_start[c] ..
    /// cell_list_start[c + 1]` into `cell_list`.
    cell_list_start: Vec<u32>,
    cell_list: Vec<Group>,
    group_faces: Vec<u32>,
    cell_margin: f64,
}

/// The wall faces of one plane near a mesh cell (see
/// [`WallSet::index_mesh_cells`]): `group_faces[start..end]`.
#[derive(Clone, Copy, Debug)]
struct Group {
    normal: Vec3,
    offset: f64,
    start: u32,
    end: u32,
}

/// The faces a plane test is about: one face, the faces of a group, or
/// none (an infinite plane).
#[derive(Clone, Copy)]
enum Faces<'a> {
    Plane,
    One(&'a Face),
    Many(&'a [u32]),
}

/// A candidate impact found by the sweep.
#[derive(Clone, Copy, Debug)]
struct Hit {
    t: f64,
    normal_out: Vec3,
    /// Arm at the configuration of the impact.
    arm: Vec3,
    /// Rotation from now to the impact configuration (None: none).
    rot: Option<nalgebra::Rotation3<f64>>,
    overlap: bool,
}

impl WallSet {
    /// Walls from mesh faces. Fails on a face with fewer than 3 vertices or a
    /// non-unit/non-finite normal.
    pub fn from_faces(faces: impl IntoIterator<Item = WallPolygon>) -> Result<Self> {
        let mut set = WallSet::default();
        for (k, f) in faces.into_iter().enumerate() {
            let nn = f.normal_out.norm();
            if f.vertices.len() < 3 || !(nn.is_finite() && (nn - 1.0).abs() < 1e-6) {
                return Err(Error::Runtime(format!(
                    "walls: wall face {k}: needs >= 3 vertices and a unit outward normal, \
                     got {} vertices and |n| = {nn}",
                    f.vertices.len()
                )));
            }
            let n = f.normal_out / nn;
            let size = f
                .vertices
                .iter()
                .map(|v| (v - f.centre).norm())
                .fold(0.0, f64::max);
            let start = set.verts.len() as u32;
            set.verts.extend(f.vertices.iter().copied());
            set.faces.push(Face {
                normal: n,
                offset: n.dot(&f.centre),
                centre: f.centre,
                vert_start: start,
                vert_end: set.verts.len() as u32,
                tol: 1e-9 * size,
            });
        }
        set.build_index();
        Ok(set)
    }

    /// Infinite planes through `point` with outward unit normal (the domain
    /// is where `n . (x - point) < 0`).
    pub fn from_planes(planes: impl IntoIterator<Item = (Vec3, Vec3)>) -> Self {
        let mut set = WallSet::default();
        for (p, n) in planes {
            let n = n.normalize();
            set.planes.push((n, n.dot(&p)));
        }
        set
    }

    /// Number of polygon faces and of planes.
    pub fn len(&self) -> usize {
        self.faces.len() + self.planes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn build_index(&mut self) {
        if self.faces.is_empty() {
            return;
        }
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        let mut mean_size = 0.0;
        for f in &self.faces {
            let vs = &self.verts[f.vert_start as usize..f.vert_end as usize];
            let (flo, fhi) = bbox(vs);
            lo = lo.inf(&flo);
            hi = hi.sup(&fhi);
            mean_size += (fhi - flo).max();
        }
        mean_size /= self.faces.len() as f64;
        let ext = hi - lo;
        // Half the mean face size: the broad phase tells "far from every
        // face" by whole index cells, and with cells of a full face size a
        // particle 2 mm from a wall of 10 mm faces always went to the sweep
        // (the two outer layers of the step_best lattice at 1e5-1e6
        // cylinders: walls 8.9 -> 4.0 ns per element-step). A face then lies
        // in about four cells instead of one.
        let cell = (0.5 * mean_size)
            .max(ext.max() / 256.0)
            .max(f64::MIN_POSITIVE);
        let dims = [0, 1, 2].map(|k| ((ext[k] / cell).floor() as usize + 1).min(1024));
        self.lo = lo;
        self.cell = cell;
        self.inv_cell = 1.0 / cell;
        self.max_index = Vec3::from_fn(|k, _| (dims[k] - 1) as f64);
        self.dims = dims;
        let n_cells = dims[0] * dims[1] * dims[2];
        let mut counts = vec![0u32; n_cells + 1];
        for pass in 0..2 {
            if pass == 1 {
                for c in 0..n_cells {
                    counts[c + 1] += counts[c];
                }
                self.cell_start = counts.clone();
                self.cell_faces = vec![0; counts[n_cells] as usize];
            }
            for (fi, f) in self.faces.iter().enumerate() {
                let vs = &self.verts[f.vert_start as usize..f.vert_end as usize];
                let (flo, fhi) = bbox(vs);
                let (a, b) = self.cell_range(&flo, &fhi);
                for i in a[0]..=b[0] {
                    for j in a[1]..=b[1] {
                        for k in a[2]..=b[2] {
                            let c = (i * dims[1] + j) * dims[2] + k;
                            if pass == 0 {
                                counts[c + 1] += 1;
                            } else {
                                let at = &mut counts[c];
                                self.cell_faces[*at as usize] = fi as u32;
                                *at += 1;
                            }
                        }
                    }
                }
            }
        }
        self.clearance = self.chebyshev_clearance();
    }

    /// Lists, for every cell of `mesh`, the faces within `margin` of the
    /// cell's bounding box (by bounding boxes: a superset), so that a
    /// particle whose swept body stays within `margin` of its centroid,
    /// which is in that cell, checks only that list: one lookup for a
    /// particle in a cell away from the walls, a few faces near them,
    /// instead of the index cells its sweep overlaps (on the 1 x 15 x 45
    /// Goldschmidt box, where every bead is within 7.5 mm of two walls, the
    /// wall stage went from 132 to 55 ns per bead and step, and to 14 with
    /// the far-plane test of [`Self::chunk`]).
    pub fn index_mesh_cells(&mut self, mesh: &crate::mesh::Mesh, margin: f64) {
        self.cell_list_start.clear();
        self.cell_list.clear();
        self.group_faces.clear();
        self.cell_margin = margin;
        // The distinct planes of the faces: coplanar faces (a box wall made
        // of many faces) share one gap test, and only a hit asks which face
        // holds it.
        let size = (0..3)
            .map(|k| self.dims[k] as f64 * self.cell)
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        let key = |f: &Face| {
            let q = |x: f64| (x * 1e9).round() as i64;
            (
                q(f.normal.x),
                q(f.normal.y),
                q(f.normal.z),
                q(f.offset / size),
            )
        };
        let mut plane_of = std::collections::HashMap::new();
        let plane_id: Vec<u32> = self
            .faces
            .iter()
            .map(|f| {
                let n = plane_of.len() as u32;
                *plane_of.entry(key(f)).or_insert(n)
            })
            .collect();
        let points = mesh.points();
        self.cell_list_start.push(0);
        let mut near: Vec<(u32, u32)> = Vec::new();
        for c in 0..mesh.n_cells() as u32 {
            let (mut lo, mut hi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
            for &f in mesh.cell_faces(c) {
                for &p in mesh.face(f) {
                    lo = lo.inf(&points[p as usize]);
                    hi = hi.sup(&points[p as usize]);
                }
            }
            let (lo, hi) = (lo - Vec3::repeat(margin), hi + Vec3::repeat(margin));
            near.clear();
            self.for_faces_near(&lo, &hi, |fi, f| {
                let vs = &self.verts[f.vert_start as usize..f.vert_end as usize];
                let (flo, fhi) = bbox(vs);
                if (0..3).all(|k| flo[k] <= hi[k] && fhi[k] >= lo[k]) {
                    near.push((plane_id[fi as usize], fi));
                }
            });
            near.sort_unstable();
            near.dedup();
            let mut k = 0;
            while k < near.len() {
                let plane = near[k].0;
                let start = self.group_faces.len() as u32;
                while k < near.len() && near[k].0 == plane {
                    self.group_faces.push(near[k].1);
                    k += 1;
                }
                let f0 = &self.faces[self.group_faces[start as usize] as usize];
                self.cell_list.push(Group {
                    normal: f0.normal,
                    offset: f0.offset,
                    start,
                    end: self.group_faces.len() as u32,
                });
            }
            self.cell_list_start.push(self.cell_list.len() as u32);
        }
    }

    /// The per-cell face groups of the particle in `cell` with a sweep of
    /// `reach` from its centroid, if they cover the sweep.
    #[inline]
    fn cell_faces(&self, cell: u32, reach: f64) -> Option<&[Group]> {
        let c = cell as usize;
        if c + 1 >= self.cell_list_start.len() || !(reach <= self.cell_margin) {
            return None;
        }
        Some(
            &self.cell_list[self.cell_list_start[c] as usize..self.cell_list_start[c + 1] as usize],
        )
    }

    /// Calls `visit(n, offset, faces)` for every plane of `list`, or without
    /// a list for every face listed in the index cells that overlap the box
    /// `lo..hi`.
    fn for_planes_near(
        &self,
        lo: &Vec3,
        hi: &Vec3,
        list: Option<&[Group]>,
        mut visit: impl FnMut(&Vec3, f64, Faces),
    ) {
        match list {
            Some(groups) => {
                for g in groups {
                    visit(
                        &g.normal,
                        g.offset,
                        Faces::Many(&self.group_faces[g.start as usize..g.end as usize]),
                    );
                }
            }
            None => self.for_faces_near(lo, hi, |_, f| visit(&f.normal, f.offset, Faces::One(f))),
        }
    }

    /// Is `p` (projected on the faces' plane) in one of `faces`?
    #[inline]
    fn in_faces(&self, faces: Faces, p: &Vec3) -> bool {
        match faces {
            Faces::Plane => true,
            Faces::One(f) => self.contains(f, &(p - f.normal * (f.normal.dot(p) - f.offset))),
            Faces::Many(list) => list.iter().any(|&fi| {
                let f = &self.faces[fi as usize];
                self.contains(f, &(p - f.normal * (f.normal.dot(p) - f.offset)))
            }),
        }
    }

    /// Multi-source breadth-first search over the 26-neighbourhood from the
    /// non-empty index cells: the exact Chebyshev (max-norm) index distance
    /// of every cell to the nearest non-empty one, capped at 255.
    fn chebyshev_clearance(&self) -> Vec<u8> {
        let [nx, ny, nz] = self.dims;
        let n = nx * ny * nz;
        let mut dist = vec![u8::MAX; n];
        let mut front: Vec<usize> = (0..n)
            .filter(|&c| self.cell_start[c + 1] > self.cell_start[c])
            .collect();
        for &c in &front {
            dist[c] = 0;
        }
        let mut next = Vec::new();
        let mut d = 0u8;
        while !front.is_empty() && d < u8::MAX - 1 {
            d += 1;
            next.clear();
            for &c in &front {
                let (i, j, k) = (c / (ny * nz), (c / nz) % ny, c % nz);
                for i2 in i.saturating_sub(1)..=(i + 1).min(nx - 1) {
                    for j2 in j.saturating_sub(1)..=(j + 1).min(ny - 1) {
                        for k2 in k.saturating_sub(1)..=(k + 1).min(nz - 1) {
                            let c2 = (i2 * ny + j2) * nz + k2;
                            if dist[c2] == u8::MAX {
                                dist[c2] = d;
                                next.push(c2);
                            }
                        }
                    }
                }
            }
            std::mem::swap(&mut front, &mut next);
        }
        dist
    }

    /// Broad phase: does the sweep of [`Self::earliest_hit`] find no listed
    /// face for the particle at `x` (velocity `v`, world angular speed
    /// `spin`, bounding radius `radius`) over the drift `dt`? It computes
    /// the same index-cell range as the sweep (the centroid path grown by
    /// `radius (1 + spin dt)`, padded) and answers true when no cell of that
    /// range lists a face: at once when the whole range is within the empty
    /// Chebyshev neighbourhood of `x`'s cell (its index distance to the
    /// range's far corner below the cell's clearance), else cell by cell.
    /// Then the sweep would consider no face, so skipping it (and the
    /// rotation matrices it needs) changes nothing.
    #[inline]
    fn far_from_faces(&self, radius: f64, x: &Vec3, v: &Vec3, spin: f64, dt: f64) -> bool {
        if self.faces.is_empty() {
            return true;
        }
        // Padded by 1e-12 relative over the sweep's own reach: `spin` comes
        // from the body-frame angular velocity, the sweep's from the world
        // one (equal but for rounding), so this box holds the sweep's box.
        let reach = radius * (1.0 + spin * dt) * (1.0 + 1e-12) + 2e-12;
        let c = self.cell_index(x);
        let at = |i: usize, j: usize, k: usize| (i * self.dims[1] + j) * self.dims[2] + k;
        let clear = self.clearance[at(c[0], c[1], c[2])] as f64;
        // Far from every listed cell: the range lies within floor(r/h) + 1
        // index steps of x's cell (r bounds its extent from x on each axis),
        // one more step for the rounding of the index computation.
        // (A truncating cast is the floor here; NaN fails the first test.)
        let steps = (reach + v.abs().max() * dt) * (1.0 + 1e-12) * self.inv_cell;
        if steps < 1e9 && clear as i64 > steps as i64 + 2 {
            return true;
        }
        let end = x + v * dt;
        let lo = x.inf(&end) - Vec3::repeat(reach);
        let hi = x.sup(&end) + Vec3::repeat(reach);
        let (a, b) = self.cell_range(&lo, &hi);
        let m = (0..3)
            .map(|k| c[k].saturating_sub(a[k]).max(b[k].saturating_sub(c[k])))
            .max()
            .unwrap_or(0);
        if m < clear as usize {
            return true;
        }
        // Near a listed cell: look at every cell of the range (as the sweep would).
        (a[0]..=b[0])
            .all(|i| (a[1]..=b[1]).all(|j| (a[2]..=b[2]).all(|k| self.clearance[at(i, j, k)] > 0)))
    }

    /// Clamped cell index range of a box.
    fn cell_range(&self, lo: &Vec3, hi: &Vec3) -> ([usize; 3], [usize; 3]) {
        (self.cell_index(lo), self.cell_index(hi))
    }

    /// Index cell of a point, clamped to the grid: floor and clamp to
    /// 0..dims-1 per axis. A truncating cast is the floor of a positive
    /// number, and NaN goes to 0 as with f64::clamp (the baseline x86-64
    /// target has no rounding instruction: f64::floor is a library call,
    /// which made this the main cost of the broad phase).
    #[inline(always)]
    fn cell_index(&self, p: &Vec3) -> [usize; 3] {
        // Clamped in floating point first, so that the cast only truncates
        // (the mapped array of saturating casts cost ~130 instructions per
        // particle in callgrind, the broad phase's largest part). The same
        // function places the faces, so index and query agree.
        let c = (p - self.lo) * self.inv_cell;
        let one = |x: f64, hi: f64| {
            if x > 0.0 {
                x.min(hi) as i64 as usize
            } else {
                0
            }
        };
        [
            one(c.x, self.max_index.x),
            one(c.y, self.max_index.y),
            one(c.z, self.max_index.z),
        ]
    }

    /// Apply the wall impacts of the coming drift of length `dt` (see the
    /// module doc for where to call it).
    pub fn run(&mut self, settings: &WallSettings, cloud: &mut Cloud, dt: f64) -> WallStats {
        if self.is_empty() || cloud.is_empty() {
            return WallStats::default();
        }
        self.prepare(&cloud.classes);
        let this = &*self;
        let Cloud {
            vel,
            omega,
            pos,
            q,
            class,
            ..
        } = cloud;
        (
            vel.par_chunks_mut(WALL_TASK),
            omega.par_chunks_mut(WALL_TASK),
            pos.par_chunks(WALL_TASK),
            q.par_chunks(WALL_TASK),
            class.par_chunks(WALL_TASK),
        )
            .into_par_iter()
            .map(|(v, w, x, q, class)| {
                this.chunk(
                    settings,
                    dt,
                    WallChunk {
                        v,
                        w,
                        x,
                        q,
                        class,
                        drift: None,
                        cell: None,
                    },
                )
            })
            .reduce(WallStats::default, WallStats::sum)
    }

    /// The per-class contact shapes for [`Self::chunk`] (done by
    /// [`Self::run`]; callers of `chunk` call it once per step).
    pub fn prepare(&mut self, classes: &[crate::state::ParticleClass]) {
        self.shapes.clear();
        self.shapes.extend(classes.iter().map(BodyShape::of));
        self.reach.clear();
        self.reach
            .extend(self.shapes.iter().map(|s| s.bounding_radius()));
    }

    /// The wall impacts of one chunk of particles, sequentially (after
    /// [`Self::prepare`] for their classes).
    pub fn chunk(&self, settings: &WallSettings, dt: f64, chunk: WallChunk) -> WallStats {
        let law = ImpactLaw {
            restitution: settings.restitution,
            friction: settings.friction,
        };
        let WallChunk {
            v,
            w,
            x,
            q,
            class,
            mut drift,
            cell,
        } = chunk;
        let mut stats = WallStats::default();
        for k in 0..v.len() {
            let shape = &self.shapes[class[k] as usize];
            let bound = self.reach[class[k] as usize];
            let d = match &drift {
                Some(d) => d[k],
                None => v[k] * dt,
            };
            let sweep = sweep_reach(bound, &w[k], &d, dt);
            let list = match (cell, self.planes.is_empty()) {
                (Some(cells), true) => self.cell_faces(cells[k], sweep),
                _ => None,
            };
            match list {
                Some([]) => continue,
                // Every plane of the list farther from the centroid than the
                // whole sweep reaches (bounding radius grown by the rotation,
                // plus the drift): the sweep's own far test
                // (`earliest_hit`: gap > reach + approach * dt) rejects each
                // of them before anything else, so skipping it changes
                // nothing. In a thin box every bead has a wall plane in its
                // cell's list, but few are within a sweep of it (Goldschmidt
                // bed, dense_bed bench on one thread: walls and drift 55 ->
                // 14 ns per bead-step).
                Some(groups) if beyond_sweep(groups, &x[k], sweep) => continue,
                Some(_) => {}
                None => {
                    if self.planes.is_empty()
                        && self.far_from_faces(bound, &x[k], &(d / dt), w[k].norm(), dt)
                    {
                        continue;
                    }
                }
            }
            let mut path = Drift {
                d,
                t_ref: if drift.is_some() { dt } else { 0.0 },
            };
            stats = stats.sum(self.particle(
                shape, &x[k], &q[k], &mut v[k], &mut w[k], &mut path, dt, &law, list,
            ));
            if let Some(d) = drift.as_deref_mut() {
                d[k] = path.d;
            }
        }
        stats
    }

    /// The impacts of one particle over its drift `path` (changed by each
    /// impulse), then the guarantee: if its centroid would still cross a
    /// wall, the drift is stopped (see [`WallStats::stopped`]).
    #[allow(clippy::too_many_arguments)]
    fn particle(
        &self,
        shape: &BodyShape,
        x: &Vec3,
        q: &crate::state::Quat,
        v: &mut Vec3,
        w_body: &mut Vec3,
        path: &mut Drift,
        dt: f64,
        law: &ImpactLaw,
        list: Option<&[Group]>,
    ) -> WallStats {
        let mut stats = WallStats::default();
        // A sphere's sweep needs neither its axis nor its world angular
        // velocity (its support point and normal approach do not depend on
        // them): the rotation matrix only when it hits.
        let sphere = shape.cyl_half_len == 0.0;
        let mut rot = if sphere {
            None
        } else {
            Some(q.to_rotation_matrix().into_inner())
        };
        // The centroid's crossing of the final drift, from the sweep that
        // found no more impacts (else checked on its own below).
        let mut crossing = None;
        let mut swept_final = false;
        for _ in 0..MAX_HITS_PER_STEP {
            let (axis, w) = match &rot {
                Some(r) => (r.column(2).into_owned(), r * *w_body),
                None => (Vec3::z(), Vec3::zeros()),
            };
            // The sweep's velocity: the mean velocity of the drift.
            let u = path.d / dt;
            let Some(hit) =
                self.earliest_hit(shape, x, &axis, &u, &w, dt, path.t_ref, list, &mut crossing)
            else {
                swept_final = true;
                break;
            };
            let r = *rot.get_or_insert_with(|| q.to_rotation_matrix().into_inner());
            let w = r * *w_body;
            // Impact configuration: orientation rotated by hit.rot.
            let rot_hit = match &hit.rot {
                Some(h) => h.matrix() * r,
                None => r,
            };
            let body = ContactBody {
                inv_mass: shape.inv_mass,
                inv_inertia: ContactBody::world_inv_inertia(&rot_hit, &shape.inv_inertia_body),
                arm: hit.arm,
            };
            let k = collision_matrix(&body, &ContactBody::fixed());
            // The contact approaches with the drift's velocity: the impulse
            // reverses that approach, so the new drift leaves the wall.
            let uc = u + w.cross(&hit.arm);
            let imp = resolve(&k, &uc, &(-hit.normal_out), law);
            if imp.normal_impulse <= 0.0 {
                // The drift is unchanged: the crossing found with this hit
                // stands.
                swept_final = true;
                break;
            }
            let dv = imp.impulse * shape.inv_mass;
            *v += dv;
            path.d += dv * dt;
            // Body-frame jump I_b^-1 R^T (r x J) at the impact orientation.
            *w_body += (rot_hit.transpose() * hit.arm.cross(&imp.impulse))
                .component_mul(&shape.inv_inertia_body);
            stats.hits += 1;
            stats.impulse += imp.impulse;
            stats.overlaps += hit.overlap as u64;
            stats.sticking += imp.stuck as u64;
        }
        let crossing = if swept_final {
            crossing.map(|(_, n)| n)
        } else {
            // MAX_HITS_PER_STEP impacts and still going: the body must not
            // touch a wall over what is left of its drift, not only keep
            // its centroid inside.
            let (axis, w) = match &rot {
                Some(r) => (r.column(2).into_owned(), r * *w_body),
                None => (Vec3::z(), Vec3::zeros()),
            };
            let u = path.d / dt;
            let mut c = None;
            match self.earliest_hit(shape, x, &axis, &u, &w, dt, path.t_ref, list, &mut c) {
                Some(hit) => Some(hit.normal_out),
                None => c.map(|(_, n)| n),
            }
        };
        if let Some(n) = crossing {
            // Whatever remains (more impacts than MAX_HITS_PER_STEP, or a
            // contact between the sweep's samples): no drift this step and
            // the velocity into that wall reflected as a frictionless impact
            // of the walls' restitution would, so the centroid stays inside.
            // (Removing that velocity instead, as before, took energy out of
            // elastic scenes: 1.1 % of a box of tumbling L/d 20 rods' in 400
            // steps, `cylflow stress`.)
            path.d = Vec3::zeros();
            let vn = v.dot(&n);
            if vn > 0.0 {
                let dv = -(1.0 + law.restitution) * vn * n;
                *v += dv;
                stats.impulse += dv / shape.inv_mass;
            }
            stats.stopped += 1;
        }
        stats
    }

    /// Calls `visit` once for every face listed in the index cells that
    /// overlap the box `lo..hi`.
    fn for_faces_near(&self, lo: &Vec3, hi: &Vec3, mut visit: impl FnMut(u32, &Face)) {
        if self.faces.is_empty() {
            return;
        }
        let glo = self.lo;
        let ghi = self.lo
            + Vec3::new(
                self.dims[0] as f64,
                self.dims[1] as f64,
                self.dims[2] as f64,
            ) * self.cell;
        if (0..3).any(|k| hi[k] < glo[k] || lo[k] > ghi[k]) {
            return;
        }
        let (a, b) = self.cell_range(lo, hi);
        let mut seen = [0u32; 32];
        let mut n_seen = 0;
        for i in a[0]..=b[0] {
            for j in a[1]..=b[1] {
                for k in a[2]..=b[2] {
                    let c = (i * self.dims[1] + j) * self.dims[2] + k;
                    let range = self.cell_start[c] as usize..self.cell_start[c + 1] as usize;
                    for &fi in &self.cell_faces[range] {
                        // A face listed in several of these cells is
                        // visited once while the list of seen faces has
                        // room (a repeat gives the same answer again).
                        if seen[..n_seen].contains(&fi) {
                            continue;
                        }
                        if n_seen < seen.len() {
                            seen[n_seen] = fi;
                            n_seen += 1;
                        }
                        visit(fi, &self.faces[fi as usize]);
                    }
                }
            }
        }
    }

    /// Earliest impact over the drift, among the nearby faces and planes:
    /// the centroid moves with `v` over `dt`, the body turns about `w`, and
    /// `axis` is its axis at time `t_ref` of the drift.
    #[allow(clippy::too_many_arguments)]
    fn earliest_hit(
        &self,
        shape: &BodyShape,
        x: &Vec3,
        axis: &Vec3,
        v: &Vec3,
        w: &Vec3,
        dt: f64,
        t_ref: f64,
        list: Option<&[Group]>,
        crossing: &mut Option<(f64, Vec3)>,
    ) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        *crossing = None;
        // Orientations over the drift: rotation about the current world
        // angular velocity (as a quaternion drift would do), sampled at
        // SWEEP_SAMPLES sub-times; the centroid moves linearly. A sphere's
        // support point does not depend on its orientation: one sample.
        // (A sphere skips the square roots: on its own they had been the
        // sweep's critical path.)
        let sphere = shape.cyl_half_len == 0.0;
        let spin = if sphere { 0.0 } else { w.norm() * dt };
        let reach = if sphere {
            shape.radius
        } else {
            shape.bounding_radius()
        };
        let samples = if spin * reach > 0.0 { SWEEP_SAMPLES } else { 1 };
        let axis_at = |t: f64| {
            if t == t_ref || spin == 0.0 {
                *axis
            } else {
                nalgebra::Rotation3::new(w * (t - t_ref)) * axis
            }
        };
        // The axis at the sample times, computed once per particle when a
        // plane first needs them (not once per face and sample: the same
        // rotations, so the same numbers).
        let mut sampled: Option<[Vec3; SWEEP_SAMPLES + 1]> = None;
        let mut consider = |n: &Vec3, offset: f64, faces: Faces| {
            // The centroid must be inside (a crossed centroid is not a contact).
            if n.dot(x) >= offset {
                return;
            }
            // Far from this plane: the body cannot reach it within the drift
            // (cheap tests before the swept support-point search). `gap` is
            // the centroid's distance left at the approach speed; the body
            // reaches at most its bounding sphere beyond it, and a cylinder
            // at most its support point's bound as it turns: that point is
            // `h |a.n| + R sqrt(1 - (a.n)^2)` along n (`support_arm`), and
            // the sweep's times t are within dt of `t_ref` (both in [0, dt]),
            // over which the axis turns by at most `spin`, so |a.n| stays
            // within `spin` of its value at `t_ref` (`axis`). With each term
            // at its largest over that range the gap at every sample time is
            // still positive, and the sweep looks between samples only after
            // a sample's gap is not: it would find nothing. The centroid,
            // never nearer the plane than the body, cannot cross it either
            // (no `crossing` to record). The support bound is
            // the tighter for a long body beside a wall (`foam_case`'s stalks
            // on one thread: walls 21 -> 12 ns per element-step over 0.2 s,
            // 42 -> 20 over 0.5 s, the same impacts and particle files); its
            // tolerance covers the rounding of the sweep's gaps, whose terms
            // are of the size of the coordinates.
            let gap = offset - n.dot(x) - n.dot(v).max(0.0) * dt;
            if gap > reach {
                return;
            }
            if !sphere {
                let an = axis.dot(n).abs();
                let (c_hi, c_lo) = ((an + spin).min(1.0), (an - spin).max(0.0));
                let support =
                    shape.cyl_half_len * c_hi + shape.radius * (1.0 - c_lo * c_lo).max(0.0).sqrt();
                if gap - support > 1e-9 * reach + 1e-12 + 1e-14 * offset.abs() {
                    return;
                }
            }
            // The centroid's own crossing of this plane over the drift (for
            // the guarantee of `particle`; a body that does not touch the
            // plane first cannot get its centroid through it, but a contact
            // outside every face can).
            let (g0, g1) = (n.dot(x) - offset, n.dot(&(x + v * dt)) - offset);
            if g1 >= 0.0 {
                let tc = g0 / (g0 - g1);
                if crossing.is_none_or(|(tb, _)| tc < tb)
                    && self.in_faces(faces, &(x + v * (tc * dt)))
                {
                    *crossing = Some((tc, *n));
                }
            }
            let axes = sampled.get_or_insert_with(|| {
                std::array::from_fn(|k| {
                    if k <= samples {
                        axis_at(dt * k as f64 / samples as f64)
                    } else {
                        *axis
                    }
                })
            });
            let gap_with = |t: f64, a: &Vec3| {
                let arm = support_arm(shape, a, n);
                (offset - n.dot(&(x + v * t + arm)), arm)
            };
            let gap_at = |t: f64| gap_with(t, &axis_at(t));
            // Contact point approaching the wall at sub-time t with arm r?
            let approaching = |arm: &Vec3| n.dot(&(v + w.cross(arm))) > 0.0;
            // First time at which the support point is at or beyond the
            // plane while approaching it: the sign change of the gap inside
            // a sub-interval (linear interpolation, exact without rotation),
            // or a sample time at which the body overlaps the plane.
            let (gap0, arm0) = gap_with(0.0, &axes[0]);
            let mut found = None;
            if gap0 <= 0.0 && approaching(&arm0) {
                found = Some((0.0, arm0, true));
            } else {
                let mut prev = (0.0, gap0);
                for (k, axis_k) in axes.iter().enumerate().take(samples + 1).skip(1) {
                    let tk = dt * k as f64 / samples as f64;
                    let (gk, arm_k) = gap_with(tk, axis_k);
                    if gk <= 0.0 {
                        if prev.1 > 0.0 {
                            let t = prev.0 + (tk - prev.0) * prev.1 / (prev.1 - gk);
                            let arm = gap_at(t).1;
                            if approaching(&arm) {
                                found = Some((t, arm, false));
                                break;
                            }
                        }
                        if approaching(&arm_k) {
                            found = Some((tk, arm_k, true));
                            break;
                        }
                    }
                    prev = (tk, gk);
                }
            }
            let Some((t, arm, overlap)) = found else {
                return;
            };
            if best.as_ref().is_some_and(|b| b.t <= t) {
                return;
            }
            // The contact point must lie on the face, or the particle must
            // be right above the face (its centroid projects into it): at a
            // concave corner (floor meeting a side wall) a body touching
            // both has its floor contact point beyond the floor polygon, and
            // rejecting it let particles fall through.
            if !self.in_faces(faces, &(x + v * t + arm)) && !self.in_faces(faces, &(x + v * t)) {
                return;
            }
            best = Some(Hit {
                t,
                normal_out: *n,
                arm,
                rot: if t == t_ref || spin == 0.0 {
                    None
                } else {
                    Some(nalgebra::Rotation3::new(w * (t - t_ref)))
                },
                overlap,
            });
        };
        for (n, off) in &self.planes {
            consider(n, *off, Faces::Plane);
        }
        if !self.faces.is_empty() {
            let reach = reach * (1.0 + spin) + 1e-12;
            let end = x + v * dt;
            let lo = x.inf(&end) - Vec3::repeat(reach);
            let hi = x.sup(&end) + Vec3::repeat(reach);
            self.for_planes_near(&lo, &hi, list, |n, o, f| consider(n, o, f));
        }
        best
    }

    /// Is point `p` (in the face plane) inside the face polygon? Triangle
    /// fan about the face centre (OpenFOAM faces are star-shaped about it).
    fn contains(&self, f: &Face, p: &Vec3) -> bool {
        let vs = &self.verts[f.vert_start as usize..f.vert_end as usize];
        let n = &f.normal;
        let c = &f.centre;
        let inside_edge = |a: &Vec3, b: &Vec3, sgn: f64| {
            let e = b - a;
            let len = e.norm();
            len == 0.0 || sgn * e.cross(&(p - a)).dot(n) / len >= -f.tol
        };
        for k in 0..vs.len() {
            let a = &vs[k];
            let b = &vs[(k + 1) % vs.len()];
            let orient = (a - c).cross(&(b - c)).dot(n);
            if orient == 0.0 {
                continue;
            }
            let sgn = orient.signum();
            if inside_edge(c, a, sgn) && inside_edge(a, b, sgn) && inside_edge(b, c, sgn) {
                return true;
            }
        }
        false
    }
}

/// How far from its centroid the sweep of a body of bounding radius `bound`
/// (body angular velocity `w`) over the drift `d` of length `dt` can reach:
/// the reach of `earliest_hit` (bounding radius grown by the rotation, plus
/// the drift), bounded with the sum of the components for the norms
/// (larger: safe), which costs no square root (two of them had been the wall
/// loop's critical path: a bead far from every listed face costs nothing
/// else). The per-cell list of [`WallSet::chunk`] must cover it.
#[inline]
fn sweep_reach(bound: f64, w: &Vec3, d: &Vec3, dt: f64) -> f64 {
    let l1 = |a: &Vec3| a.x.abs() + a.y.abs() + a.z.abs();
    bound * (1.0 + l1(w) * dt) * (1.0 + 1e-12) + 2e-12 + l1(d)
}

/// Is every plane of `groups` farther from the centroid `x` than `sweep`
/// (the reach of the body's sweep over its drift, see [`WallSet::chunk`])?
#[inline]
fn beyond_sweep(groups: &[Group], x: &Vec3, sweep: f64) -> bool {
    groups.iter().all(|g| g.offset - g.normal.dot(x) > sweep)
}

/// Arm from the centroid to the support point of the body along `n`.
pub fn support_arm(shape: &BodyShape, axis: &Vec3, n: &Vec3) -> Vec3 {
    const FLAT: f64 = 1e-9;
    if shape.cyl_half_len == 0.0 {
        return n * shape.radius;
    }
    let an = axis.dot(n);
    let radial = n - axis * an;
    let rn = radial.norm();
    let axial = if an.abs() > FLAT {
        axis * (shape.cyl_half_len * an.signum())
    } else {
        Vec3::zeros()
    };
    let side = if rn > FLAT {
        radial * (shape.radius / rn)
    } else {
        Vec3::zeros()
    };
    axial + side
}

fn bbox(vs: &[Vec3]) -> (Vec3, Vec3) {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for v in vs {
        lo = lo.inf(v);
        hi = hi.sup(v);
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::{ParticleClass, Quat};
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// The broad phase is exact in one direction: whenever it lets a
    /// particle skip, the full sweep finds no impact. Checked on the
    /// polygon faces of a box mesh for random states up to 20 m/s and
    /// 3000 rad/s with dt = 1 ms (sweeps of up to ~2 cm, two cells), many of
    /// them near walls; both outcomes must occur and the hits must be there.
    #[test]
    fn broad_phase_skips_only_particles_the_sweep_would_not_hit() {
        let mesh = crate::mesh::Mesh::box_mesh([10, 10, 20], [0.0; 3], [0.1, 0.1, 0.2]).unwrap();
        let set = WallSet::from_faces(mesh.wall_faces().map(|f| WallPolygon {
            vertices: f.vertices().collect(),
            centre: f.centre,
            normal_out: f.normal,
        }))
        .unwrap();
        let shape = BodyShape::of(&ParticleClass {
            name: "c".into(),
            length: 0.006,
            diameter: 0.002,
            density: 800.0,
            n_elements: 4,
        });
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let mut u = |a: f64, b: f64| a + (b - a) * rng.random::<f64>();
        let dt = 1e-3;
        let (mut skipped, mut swept, mut hits) = (0, 0, 0);
        for _ in 0..20_000 {
            let x = Vec3::new(u(0.002, 0.098), u(0.002, 0.098), u(0.002, 0.198));
            let v = Vec3::new(u(-20.0, 20.0), u(-20.0, 20.0), u(-20.0, 20.0));
            let w = Vec3::new(u(-3e3, 3e3), u(-3e3, 3e3), u(-3e3, 3e3));
            let q = Quat::from_scaled_axis(Vec3::new(u(-3.0, 3.0), u(-3.0, 3.0), u(-3.0, 3.0)));
            let axis = q * Vec3::z();
            let hit = set.earliest_hit(&shape, &x, &axis, &v, &w, dt, 0.0, None, &mut None);
            if set.far_from_faces(shape.bounding_radius(), &x, &v, w.norm(), dt) {
                skipped += 1;
                assert!(hit.is_none(), "skipped a particle at {x:?} that hits");
            } else {
                swept += 1;
                hits += usize::from(hit.is_some());
            }
        }
        assert!(
            skipped > 1000 && swept > 1000 && hits > 100,
            "{skipped} {swept} {hits}"
        );
    }

    /// The far-plane skip of `chunk` skips only particles whose full sweep
    /// finds nothing: beads and cylinders in a thin box (every one of them
    /// has a wall plane in its cell's list, as in the Goldschmidt bed), up
    /// to 3 m/s and 300 rad/s; for each skipped one, the sweep leaves its
    /// velocity, spin and drift as they were (bit for bit) and counts
    /// nothing. Both outcomes must occur, and impacts among the others.
    #[test]
    fn the_far_plane_skip_skips_only_particles_the_sweep_would_not_hit() {
        let mesh = crate::mesh::Mesh::box_mesh([1, 6, 12], [0.0; 3], [0.015, 0.06, 0.12]).unwrap();
        let classes = [
            ParticleClass {
                name: "bead".into(),
                length: 0.0,
                diameter: 0.0025,
                density: 2500.0,
                n_elements: 1,
            },
            ParticleClass {
                name: "rod".into(),
                length: 0.006,
                diameter: 0.002,
                density: 800.0,
                n_elements: 3,
            },
        ];
        let mut set = WallSet::from_faces(mesh.wall_faces().map(|f| WallPolygon {
            vertices: f.vertices().collect(),
            centre: f.centre,
            normal_out: f.normal,
        }))
        .unwrap();
        set.index_mesh_cells(&mesh, 2.0 * BodyShape::of(&classes[1]).bounding_radius());
        set.prepare(&classes);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let mut u = |a: f64, b: f64| a + (b - a) * rng.random::<f64>();
        let (n, dt) = (4000, 2e-4);
        let x: Vec<Vec3> = (0..n)
            .map(|_| Vec3::new(u(0.001, 0.014), u(0.001, 0.059), u(0.001, 0.119)))
            .collect();
        let v0: Vec<Vec3> = (0..n)
            .map(|_| Vec3::new(u(-3.0, 3.0), u(-3.0, 3.0), u(-3.0, 3.0)))
            .collect();
        let w0: Vec<Vec3> = (0..n)
            .map(|_| Vec3::new(u(-300.0, 300.0), u(-300.0, 300.0), u(-300.0, 300.0)))
            .collect();
        let q: Vec<Quat> = (0..n)
            .map(|_| Quat::from_scaled_axis(Vec3::new(u(-3.0, 3.0), u(-3.0, 3.0), u(-3.0, 3.0))))
            .collect();
        let class: Vec<u32> = (0..n).map(|i| (i % 2) as u32).collect();
        let cell: Vec<u32> = x.iter().map(|p| mesh.locate(p, None).unwrap()).collect();
        let law = ImpactLaw {
            restitution: 0.9,
            friction: 0.3,
        };
        let (mut skipped, mut swept, mut hits) = (0, 0, 0);
        for k in 0..n {
            let (c, shape) = (class[k] as usize, &set.shapes[class[k] as usize]);
            let d = v0[k] * dt;
            let sweep = sweep_reach(set.reach[c], &w0[k], &d, dt);
            let list = set
                .cell_faces(cell[k], sweep)
                .expect("a list covers the sweep");
            assert!(
                !list.is_empty(),
                "every cell of a 1-cell-thick box lists a wall"
            );
            let (mut v, mut w) = (v0[k], w0[k]);
            let mut path = Drift { d, t_ref: dt };
            let stats = set.particle(
                shape,
                &x[k],
                &q[k],
                &mut v,
                &mut w,
                &mut path,
                dt,
                &law,
                Some(list),
            );
            if beyond_sweep(list, &x[k], sweep) {
                skipped += 1;
                assert_eq!(stats, WallStats::default(), "particle {k}");
                assert_eq!((v, w, path.d), (v0[k], w0[k], d), "particle {k}");
            } else {
                swept += 1;
                hits += stats.hits;
            }
        }
        assert!(
            skipped > 500 && swept > 500 && hits > 50,
            "{skipped} skipped, {swept} swept, {hits} impacts"
        );
    }
}
