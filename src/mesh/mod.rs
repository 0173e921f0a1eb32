//! The gas mesh: OpenFOAM's `constant/polyMesh` read in ascii or binary
//! (plain or gzipped), the cell centres and volumes computed as OpenFOAM
//! computes them (`geometry`), point location ([`Mesh::locate`]), the
//! boundary patches and the wall faces the wall-collision code uses.
//!
//! Conventions: cells, faces and points are `u32` indices; face `f` has area
//! vector `S_f` pointing out of its owner cell (into its neighbour), so for a
//! boundary face `S_f` points out of the domain. Faces `0..n_internal_faces()`
//! are internal, the rest belong to the patches in order.

pub mod bins;
mod box_mesh;
mod geometry;
mod locate;
mod particles;
mod read;

pub use locate::{Grid, LOCATE_WALK_STEPS};
use locate::{HalfFace, ball_margin, inner_boxes, inner_spheres, inward_scales};
pub use particles::{element_positions_block, locate_block};

use crate::error::{Error, Result};
use crate::state::Vec3;
use std::path::{Path, PathBuf};

/// An axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    /// The empty box (min = +inf, max = -inf), the identity of [`Aabb::grow`].
    pub fn empty() -> Self {
        Aabb {
            min: Vec3::repeat(f64::INFINITY),
            max: Vec3::repeat(f64::NEG_INFINITY),
        }
    }
    pub fn grow(&mut self, p: &Vec3) {
        self.min = self.min.inf(p);
        self.max = self.max.sup(p);
    }
    /// Inside or on the box.
    #[inline(always)]
    pub fn contains(&self, p: &Vec3) -> bool {
        // Non-short-circuit `&`: six comparisons and one branch (the locate
        // stage's fast path, several times per particle and step).
        (p.x >= self.min.x)
            & (p.x <= self.max.x)
            & (p.y >= self.min.y)
            & (p.y <= self.max.y)
            & (p.z >= self.min.z)
            & (p.z <= self.max.z)
    }
    pub fn extent(&self) -> Vec3 {
        self.max - self.min
    }
    pub fn centre(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }
    /// The box grown by `d` on every side.
    pub fn inflated(&self, d: f64) -> Self {
        Aabb {
            min: self.min.add_scalar(-d),
            max: self.max.add_scalar(d),
        }
    }
}

/// The patch types the engine distinguishes (OpenFOAM's `type` word).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PatchKind {
    Wall,
    /// A generic `patch` (inlets, outlets).
    Patch,
    Empty,
    Symmetry,
    SymmetryPlane,
    Wedge,
    Cyclic,
    CyclicAmi,
    Processor,
    /// Any other type (its name is in [`Patch::type_name`]).
    Other,
}

impl PatchKind {
    pub fn from_type(t: &str) -> Self {
        match t {
            "wall" => PatchKind::Wall,
            "patch" => PatchKind::Patch,
            "empty" => PatchKind::Empty,
            "symmetry" => PatchKind::Symmetry,
            "symmetryPlane" => PatchKind::SymmetryPlane,
            "wedge" => PatchKind::Wedge,
            "cyclic" => PatchKind::Cyclic,
            "cyclicAMI" => PatchKind::CyclicAmi,
            "processor" => PatchKind::Processor,
            _ => PatchKind::Other,
        }
    }
}

/// A boundary patch: faces `start .. start + size`.
#[derive(Clone, Debug, PartialEq)]
pub struct Patch {
    pub name: String,
    pub kind: PatchKind,
    /// The `type` word as written in the boundary file.
    pub type_name: String,
    pub start: usize,
    pub size: usize,
    pub in_groups: Vec<String>,
}

impl Patch {
    pub fn faces(&self) -> std::ops::Range<usize> {
        self.start..self.start + self.size
    }
}

/// A wall boundary face as the wall-collision code sees it.
#[derive(Clone, Copy, Debug)]
pub struct WallFace<'a> {
    pub face: u32,
    /// Index into [`Mesh::patches`].
    pub patch: u32,
    /// The cell inside the domain that owns the face.
    pub owner: u32,
    /// Face centre (OpenFOAM's triangle-decomposition centre).
    pub centre: Vec3,
    /// Unit normal pointing out of the domain.
    pub normal: Vec3,
    /// Face area (m^2).
    pub area: f64,
    vertex_ids: &'a [u32],
    points: &'a [Vec3],
}

impl<'a> WallFace<'a> {
    /// Polygon vertices in world coordinates, in the face's order (which
    /// circulates counter-clockwise seen from outside the domain).
    pub fn vertices(&self) -> impl ExactSizeIterator<Item = Vec3> + 'a {
        let pts = self.points;
        self.vertex_ids.iter().map(move |&i| pts[i as usize])
    }
    /// Point labels of the polygon.
    pub fn vertex_ids(&self) -> &'a [u32] {
        self.vertex_ids
    }
}

/// An unstructured polyhedral mesh with OpenFOAM's geometry.
#[derive(Clone, Debug)]
pub struct Mesh {
    points: Vec<Vec3>,
    face_offsets: Vec<u32>,
    face_labels: Vec<u32>,
    owner: Vec<u32>,
    neighbour: Vec<u32>,
    patches: Vec<Patch>,
    /// Patch index of each boundary face (index f - n_internal).
    boundary_patch: Vec<u32>,
    n_cells: usize,
    face_centres: Vec<Vec3>,
    face_areas: Vec<Vec3>,
    cell_centres: Vec<Vec3>,
    cell_volumes: Vec<f64>,
    cell_face_offsets: Vec<u32>,
    cell_faces: Vec<u32>,
    cell_bbox: Vec<Aabb>,
    bbox: Aabb,
    grid: Grid,
    /// Steps after which a walk gives up and the grid is used.
    max_walk: usize,
    /// The faces of every cell as the inside test and the walk read them,
    /// contiguous per cell (indexed like `cell_faces`): one cache-friendly
    /// record instead of three scattered face arrays.
    half_faces: Vec<HalfFace>,
    /// Per cell, a box certainly inside the cell (see [`locate`]): the
    /// constant-time "still in the same cell" test.
    inner: Vec<Aabb>,
    /// Per cell, the squared radius of a sphere about the centre certainly
    /// inside the cell: the second such test.
    inner_r2: Vec<f64>,
    /// Per half-face, the factor from `(p - C_f) . S_f` to the distance
    /// inside its plane (indexed like `half_faces`).
    inward: Vec<f64>,
    /// Per cell, the margin a ball inside it keeps from its face planes.
    ball_margin: Vec<f64>,
    /// Per cell, whether its inner box holds 90 % of its volume or more
    /// (an axis-aligned hexahedron): then the box, not an anchor, answers
    /// "still in the same cell" ([`Mesh::locate_anchored`]).
    boxed: Vec<bool>,
}

/// Names of the files for messages while checking a mesh.
struct Sources {
    faces: PathBuf,
    owner: PathBuf,
    neighbour: PathBuf,
    boundary: PathBuf,
}

impl Mesh {
    /// Reads `case/constant/polyMesh`.
    pub fn read_case(case: impl AsRef<Path>) -> Result<Mesh> {
        Self::read_poly_mesh(case.as_ref().join("constant").join("polyMesh"))
    }

    /// Reads a polyMesh folder (files `points faces owner neighbour boundary`,
    /// each possibly `.gz`).
    pub fn read_poly_mesh(dir: impl AsRef<Path>) -> Result<Mesh> {
        let raw = read::read_poly_mesh(dir.as_ref())?;
        let src = Sources {
            faces: raw.files.faces,
            owner: raw.files.owner,
            neighbour: raw.files.neighbour,
            boundary: raw.files.boundary,
        };
        Self::build(
            raw.points,
            raw.face_offsets,
            raw.face_labels,
            raw.owner,
            raw.neighbour,
            raw.patches,
            &src,
        )
    }

    /// Builds a mesh from its topology (for meshes made in code). The same
    /// checks as for files apply; errors name "(in-memory mesh)".
    pub fn from_parts(
        points: Vec<[f64; 3]>,
        faces: &[Vec<u32>],
        owner: &[u32],
        neighbour: &[u32],
        patches: Vec<Patch>,
    ) -> Result<Mesh> {
        let mut offsets = vec![0i64];
        let mut labels = Vec::new();
        for f in faces {
            labels.extend(f.iter().map(|&x| x as i64));
            offsets.push(labels.len() as i64);
        }
        let n = PathBuf::from("(in-memory mesh)");
        let src = Sources {
            faces: n.clone(),
            owner: n.clone(),
            neighbour: n.clone(),
            boundary: n,
        };
        Self::build(
            points,
            offsets,
            labels,
            owner.iter().map(|&x| x as i64).collect(),
            neighbour.iter().map(|&x| x as i64).collect(),
            patches,
            &src,
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn build(
        points: Vec<[f64; 3]>,
        face_offsets: Vec<i64>,
        face_labels: Vec<i64>,
        owner: Vec<i64>,
        neighbour: Vec<i64>,
        patches: Vec<Patch>,
        src: &Sources,
    ) -> Result<Mesh> {
        let n_points = points.len();
        if n_points >= u32::MAX as usize || face_labels.len() >= u32::MAX as usize {
            return Err(Error::input(
                &src.faces,
                "faces",
                "mesh too large for 32-bit labels",
            ));
        }
        // Faces: offsets increasing from 0 to the label count, >= 3 vertices,
        // every vertex a valid point.
        if face_offsets.first() != Some(&0)
            || face_offsets.last().copied() != Some(face_labels.len() as i64)
        {
            return Err(Error::input(
                &src.faces,
                "faces",
                format!(
                    "face offsets must run from 0 to the number of vertex labels {} (found {:?} .. {:?})",
                    face_labels.len(),
                    face_offsets.first(),
                    face_offsets.last()
                ),
            ));
        }
        let n_faces = face_offsets.len() - 1;
        for f in 0..n_faces {
            let (a, b) = (face_offsets[f], face_offsets[f + 1]);
            // Offsets beyond the label count (a corrupt faceCompactList
            // whose last offset is right) would index past the labels.
            if b > face_labels.len() as i64 {
                return Err(Error::input(
                    &src.faces,
                    format!("faces[{f}]"),
                    format!(
                        "face offset {b} beyond the {} vertex labels (expected offsets increasing from 0 to the label count)",
                        face_labels.len()
                    ),
                ));
            }
            // In i128: a corrupt offset near i64::MIN after a positive one
            // would overflow the difference in i64.
            let count = b as i128 - a as i128;
            if count < 3 {
                return Err(Error::input(
                    &src.faces,
                    format!("faces[{f}]"),
                    format!("a face needs at least 3 vertices, found {count}"),
                ));
            }
            for &v in &face_labels[a as usize..b as usize] {
                if v < 0 || v as usize >= n_points {
                    return Err(Error::input(
                        &src.faces,
                        format!("faces[{f}]"),
                        format!("vertex index {v} out of range (the mesh has {n_points} points)"),
                    ));
                }
            }
        }
        if owner.len() != n_faces {
            return Err(Error::input(
                &src.owner,
                "owner",
                format!("has {} entries, faces has {n_faces} faces", owner.len()),
            ));
        }
        if neighbour.len() > n_faces {
            return Err(Error::input(
                &src.neighbour,
                "neighbour",
                format!(
                    "has {} entries, more than the {n_faces} faces",
                    neighbour.len()
                ),
            ));
        }
        let n_internal = neighbour.len();
        let max_owner = owner.iter().copied().max().unwrap_or(-1);
        if let Some((f, &o)) = owner
            .iter()
            .enumerate()
            .find(|&(_, &o)| o < 0 || o >= u32::MAX as i64)
        {
            return Err(Error::input(
                &src.owner,
                format!("owner[{f}]"),
                format!("invalid cell label {o}"),
            ));
        }
        // A closed cell has at least 4 faces and a face at most 2 cells, so
        // n_faces faces close at most n_faces / 2 cells: a larger label is a
        // corrupt entry, not a mesh (and would size the cell arrays by it).
        let most_cells = (n_faces / 2) as i64;
        if max_owner >= most_cells {
            let f = owner.iter().position(|&o| o == max_owner).unwrap_or(0);
            return Err(Error::input(
                &src.owner,
                format!("owner[{f}]"),
                format!(
                    "cell label {max_owner} means at least {} cells, but {n_faces} faces close \
                     at most {most_cells} (a cell has 4 faces or more, a face at most 2 cells); \
                     expected cell labels below {most_cells}",
                    max_owner + 1
                ),
            ));
        }
        let n_cells = (max_owner + 1) as usize;
        for (f, &nb) in neighbour.iter().enumerate() {
            if nb < 0 || nb as usize >= n_cells {
                return Err(Error::input(
                    &src.neighbour,
                    format!("neighbour[{f}]"),
                    format!("cell label {nb} out of range (owner has cells 0..{n_cells})"),
                ));
            }
            if nb == owner[f] {
                return Err(Error::input(
                    &src.neighbour,
                    format!("neighbour[{f}]"),
                    format!("face {f} has the same owner and neighbour cell {nb}"),
                ));
            }
        }
        // Patches cover the boundary faces contiguously, in order.
        let mut next = n_internal;
        for p in &patches {
            if p.start != next {
                return Err(Error::input(
                    &src.boundary,
                    format!("boundary.{}.startFace", p.name),
                    format!(
                        "is {}, expected {next} (patches must follow the {n_internal} internal faces contiguously)",
                        p.start
                    ),
                ));
            }
            next += p.size;
        }
        if next != n_faces {
            return Err(Error::input(
                &src.boundary,
                "boundary",
                format!("patches end at face {next}, the mesh has {n_faces} faces"),
            ));
        }
        let mut boundary_patch = vec![0u32; n_faces - n_internal];
        for (i, p) in patches.iter().enumerate() {
            for f in p.faces() {
                boundary_patch[f - n_internal] = i as u32;
            }
        }

        let points: Vec<Vec3> = points.iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect();
        let face_offsets: Vec<u32> = face_offsets.iter().map(|&x| x as u32).collect();
        let face_labels: Vec<u32> = face_labels.iter().map(|&x| x as u32).collect();
        let owner: Vec<u32> = owner.iter().map(|&x| x as u32).collect();
        let neighbour: Vec<u32> = neighbour.iter().map(|&x| x as u32).collect();

        // Cell -> faces (faces in increasing order for every cell).
        let mut count = vec![0u32; n_cells + 1];
        for &o in &owner {
            count[o as usize + 1] += 1;
        }
        for &nb in &neighbour {
            count[nb as usize + 1] += 1;
        }
        if let Some(c) = (0..n_cells).find(|&c| count[c + 1] == 0) {
            return Err(Error::input(
                &src.owner,
                "owner",
                format!("cell {c} has no faces (cell labels must be 0..{n_cells} without gaps)"),
            ));
        }
        for c in 0..n_cells {
            count[c + 1] += count[c];
        }
        let cell_face_offsets = count.clone();
        let mut fill = count;
        let mut cell_faces = vec![0u32; cell_face_offsets[n_cells] as usize];
        for f in 0..n_faces {
            let o = owner[f] as usize;
            cell_faces[fill[o] as usize] = f as u32;
            fill[o] += 1;
            if f < n_internal {
                let nb = neighbour[f] as usize;
                cell_faces[fill[nb] as usize] = f as u32;
                fill[nb] += 1;
            }
        }

        let (face_centres, face_areas) =
            geometry::face_centres_areas(&points, &face_offsets, &face_labels);
        let (cell_centres, cell_volumes) =
            geometry::cell_centres_volumes(n_cells, &owner, &neighbour, &face_centres, &face_areas);
        // Every cell closed: its outward area vectors sum to zero, up to
        // 1e-6 of their magnitudes (checkMesh's closedness threshold). A
        // face that lost a vertex or a missing face leaves two cells open,
        // which the inside test would then take for unbounded.
        let mut open = vec![Vec3::zeros(); n_cells];
        let mut total = vec![0.0_f64; n_cells];
        for f in 0..n_faces {
            let (o, a) = (owner[f] as usize, face_areas[f]);
            open[o] += a;
            total[o] += a.norm();
            if f < n_internal {
                let nb = neighbour[f] as usize;
                open[nb] -= a;
                total[nb] += a.norm();
            }
        }
        if let Some(c) = (0..n_cells).find(|&c| !(open[c].norm() <= 1e-6 * total[c])) {
            return Err(Error::input(
                &src.faces,
                "faces",
                format!(
                    "cell {c} is not closed: its faces' area vectors sum to {:.3e} of their \
                     total (at most 1e-6 expected); a face with a wrong vertex list, or a \
                     missing face (check faces, owner and neighbour, e.g. with checkMesh)",
                    open[c].norm() / total[c]
                ),
            ));
        }

        let mut cell_bbox = vec![Aabb::empty(); n_cells];
        let mut bbox = Aabb::empty();
        for c in 0..n_cells {
            let fs = &cell_faces[cell_face_offsets[c] as usize..cell_face_offsets[c + 1] as usize];
            for &f in fs {
                let f = f as usize;
                for &v in &face_labels[face_offsets[f] as usize..face_offsets[f + 1] as usize] {
                    cell_bbox[c].grow(&points[v as usize]);
                }
            }
            bbox.grow(&cell_bbox[c].min);
            bbox.grow(&cell_bbox[c].max);
        }
        let grid = Grid::new(&cell_bbox, &bbox);
        let max_walk = 64 + 4 * (n_cells as f64).sqrt() as usize;
        let half_faces: Vec<HalfFace> = (0..n_cells)
            .flat_map(|c| {
                cell_faces[cell_face_offsets[c] as usize..cell_face_offsets[c + 1] as usize]
                    .iter()
                    .map(move |&f| (c, f as usize))
            })
            .map(|(c, f)| {
                let owned = owner[f] as usize == c;
                HalfFace {
                    centre: face_centres[f],
                    area: face_areas[f],
                    across: match neighbour.get(f) {
                        Some(&nb) if owned => nb,
                        Some(_) => owner[f],
                        None => u32::MAX,
                    },
                    owned,
                }
            })
            .collect();
        let inner = inner_boxes(&cell_face_offsets, &half_faces, &cell_centres, &cell_bbox);
        let inward = inward_scales(&half_faces);
        let ball_margin: Vec<f64> = cell_bbox.iter().map(ball_margin).collect();
        let boxed = inner
            .iter()
            .zip(&cell_volumes)
            .map(|(b, &v)| {
                let e = b.extent();
                e.min() >= 0.0 && e.x * e.y * e.z >= 0.9 * v
            })
            .collect();
        let inner_r2 = inner_spheres(
            &cell_face_offsets,
            &half_faces,
            &inward,
            &cell_centres,
            &ball_margin,
        );
        Ok(Mesh {
            points,
            face_offsets,
            face_labels,
            owner,
            neighbour,
            patches,
            boundary_patch,
            n_cells,
            face_centres,
            face_areas,
            cell_centres,
            cell_volumes,
            cell_face_offsets,
            cell_faces,
            cell_bbox,
            bbox,
            grid,
            max_walk,
            half_faces,
            inner,
            inner_r2,
            inward,
            ball_margin,
            boxed,
        })
    }

    pub fn n_cells(&self) -> usize {
        self.n_cells
    }
    pub fn n_faces(&self) -> usize {
        self.owner.len()
    }
    pub fn n_internal_faces(&self) -> usize {
        self.neighbour.len()
    }
    pub fn n_points(&self) -> usize {
        self.points.len()
    }
    pub fn points(&self) -> &[Vec3] {
        &self.points
    }
    /// Point labels of face `f`.
    pub fn face(&self, f: u32) -> &[u32] {
        let f = f as usize;
        &self.face_labels[self.face_offsets[f] as usize..self.face_offsets[f + 1] as usize]
    }
    pub fn owner(&self) -> &[u32] {
        &self.owner
    }
    /// Neighbour cell of each internal face.
    pub fn neighbour(&self) -> &[u32] {
        &self.neighbour
    }
    pub fn face_centres(&self) -> &[Vec3] {
        &self.face_centres
    }
    /// Face area vectors (|S_f| = area, direction out of the owner).
    pub fn face_areas(&self) -> &[Vec3] {
        &self.face_areas
    }
    pub fn cell_centres(&self) -> &[Vec3] {
        &self.cell_centres
    }
    pub fn cell_volumes(&self) -> &[f64] {
        &self.cell_volumes
    }
    /// Faces of cell `c` (increasing face index).
    pub fn cell_faces(&self, c: u32) -> &[u32] {
        let c = c as usize;
        &self.cell_faces[self.cell_face_offsets[c] as usize..self.cell_face_offsets[c + 1] as usize]
    }
    /// Cells sharing a face with `c`.
    pub fn cell_neighbours(&self, c: u32) -> impl Iterator<Item = u32> + '_ {
        self.cell_faces(c)
            .iter()
            .filter_map(move |&f| self.across(f, c))
    }
    /// The cell on the other side of face `f` from cell `c` (None for a boundary face).
    pub fn across(&self, f: u32, c: u32) -> Option<u32> {
        let nb = *self.neighbour.get(f as usize)?;
        Some(if self.owner[f as usize] == c {
            nb
        } else {
            self.owner[f as usize]
        })
    }
    /// A box inside cell `c` in which every point passes the cell's inside
    /// test (possibly empty; see [`Mesh::locate`] for its use).
    pub fn cell_inner_box(&self, c: u32) -> &Aabb {
        &self.inner[c as usize]
    }
    /// The radius of the sphere about the cell centre certainly inside cell
    /// `c` (0 when there is none), the second "same cell" test of
    /// [`Mesh::locate`].
    pub fn cell_inner_radius(&self, c: u32) -> f64 {
        self.inner_r2[c as usize].sqrt()
    }
    pub fn cell_bbox(&self, c: u32) -> &Aabb {
        &self.cell_bbox[c as usize]
    }
    /// Bounding box of all points of all cells.
    pub fn bbox(&self) -> &Aabb {
        &self.bbox
    }
    pub fn patches(&self) -> &[Patch] {
        &self.patches
    }
    pub fn patch_by_name(&self, name: &str) -> Option<(usize, &Patch)> {
        self.patches
            .iter()
            .enumerate()
            .find(|(_, p)| p.name == name)
    }
    /// Patch index of face `f` (None for an internal face).
    pub fn patch_of_face(&self, f: u32) -> Option<usize> {
        let i = (f as usize).checked_sub(self.n_internal_faces())?;
        self.boundary_patch.get(i).map(|&p| p as usize)
    }
    /// Whether face `f` is a face of a `wall` patch.
    pub fn is_wall_face(&self, f: u32) -> bool {
        self.patch_of_face(f)
            .is_some_and(|p| self.patches[p].kind == PatchKind::Wall)
    }

    fn wall_face(&self, f: u32) -> WallFace<'_> {
        let s = self.face_areas[f as usize];
        let area = s.norm();
        WallFace {
            face: f,
            patch: self.patch_of_face(f).unwrap_or(0) as u32,
            owner: self.owner[f as usize],
            centre: self.face_centres[f as usize],
            normal: if area > 0.0 { s / area } else { s },
            area,
            vertex_ids: self.face(f),
            points: &self.points,
        }
    }

    /// All faces of `wall` patches.
    pub fn wall_faces(&self) -> impl Iterator<Item = WallFace<'_>> + '_ {
        self.patches
            .iter()
            .filter(|p| p.kind == PatchKind::Wall)
            .flat_map(|p| p.faces())
            .map(move |f| self.wall_face(f as u32))
    }

    /// The wall faces of cell `c` (a cell touches a wall only through its own faces).
    pub fn cell_wall_faces(&self, c: u32) -> impl Iterator<Item = WallFace<'_>> + '_ {
        self.cell_faces(c)
            .iter()
            .filter(move |&&f| self.is_wall_face(f))
            .map(move |&f| self.wall_face(f))
    }
}
