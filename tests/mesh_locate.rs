//! Point location: the walk and the grid fallback against a brute-force
//! search over all cells, on a skewed graded blockMesh mesh and on the shipped
//! airFoil2D mesh, for random points and for particle trajectories.

mod common;

use common::{run_foam, scratch_case};
use cylflow::mesh::Mesh;
use cylflow::state::Vec3;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use std::path::Path;

const EXAMPLES: &str = "/usr/share/doc/openfoam-examples/examples";

/// Same geometry as in mesh_openfoam.rs: planar faces, convex cells, so the
/// face-plane cells partition the domain (every point has at most one cell).
const SKEWED_BLOCK: &str = r#"FoamFile { version 2.0; format ascii; class dictionary; object blockMeshDict; }
convertToMeters 1;
vertices
(
    (0 0 0) (2 0.3 0) (2.4 1.8 0) (-0.2 1.5 0)
    (0.5 0.2 1) (2.5 0.5 1) (2.9 2.0 1) (0.3 1.7 1)
);
blocks ( hex (0 1 2 3 4 5 6 7) (10 12 8) simpleGrading (3 0.5 2) );
edges ();
boundary
(
    walls { type wall; faces ((3 7 6 2) (0 4 7 3) (2 6 5 1) (1 5 4 0) (0 3 2 1) (4 5 6 7)); }
);
"#;

fn skewed_mesh(name: &str) -> Mesh {
    let src = Path::new(EXAMPLES).join("incompressible/icoFoam/cavity/cavity");
    let case = scratch_case(&src, name);
    std::fs::write(case.join("system/blockMeshDict"), SKEWED_BLOCK).unwrap();
    run_foam("blockMesh", &case, &[]);
    Mesh::read_case(&case).unwrap()
}

fn random_point(rng: &mut Xoshiro256PlusPlus, mesh: &Mesh, grow: f64) -> Vec3 {
    // Grown by the fraction `grow` of its extent on every axis (so that thin
    // 2D meshes get points just outside their front and back too).
    let b0 = mesh.bbox();
    let e = b0.extent() * (1.0 + 2.0 * grow);
    let b = cylflow::mesh::Aabb {
        min: b0.min - b0.extent() * grow,
        max: b0.max + b0.extent() * grow,
    };
    Vec3::new(
        b.min.x + e.x * rng.random::<f64>(),
        b.min.y + e.y * rng.random::<f64>(),
        b.min.z + e.z * rng.random::<f64>(),
    )
}

/// Locates `n` random points of the (slightly grown) bounding box three ways
/// and compares with brute force; returns (inside, walk failures, multiply-owned).
fn random_points_agree(mesh: &Mesh, n: usize, seed: u64) -> (usize, usize, usize) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let pts: Vec<(Vec3, u32)> = (0..n)
        .map(|_| {
            let p = random_point(&mut rng, mesh, 0.01);
            (p, rng.random_range(0..mesh.n_cells() as u32))
        })
        .collect();
    let stats: Vec<(bool, bool, bool)> = pts
        .par_iter()
        .map(|(p, hint)| {
            let all = mesh.cells_containing(p);
            let brute = all.first().copied();
            // Fallback alone, walk + fallback from a random (usually far) hint.
            assert_eq!(mesh.locate(p, None), brute, "grid at {p:?}");
            assert_eq!(
                mesh.locate(p, Some(*hint)),
                brute,
                "walk from {hint} to {p:?}"
            );
            let walk = mesh.locate_walk(p, *hint);
            if let Some(c) = walk {
                assert!(all.contains(&c), "walk found {c} for {p:?}, cells {all:?}");
            }
            (
                brute.is_some(),
                brute.is_some() && walk.is_none(),
                all.len() > 1,
            )
        })
        .collect();
    (
        stats.iter().filter(|s| s.0).count(),
        stats.iter().filter(|s| s.1).count(),
        stats.iter().filter(|s| s.2).count(),
    )
}

#[test]
fn skewed_mesh_random_points_match_brute_force() {
    let mesh = skewed_mesh("locate_skewed_random");
    let n = 100_000;
    let (inside, walk_fail, multi) = random_points_agree(&mesh, n, 1);
    println!(
        "skewed: {inside} of {n} points inside, {walk_fail} walks fell back, {multi} in several cells"
    );
    // Planar faces and convex cells: no point may be in two cells; and the
    // domain is convex, so a walk between inside points never fails.
    assert_eq!(multi, 0);
    assert_eq!(walk_fail, 0);
    // The inside fraction estimates domain volume / sampled box volume; with
    // 1e5 samples its standard deviation is sqrt(0.25/1e5) = 0.0016, so 0.01
    // is over 6 sigma.
    let frac = inside as f64 / n as f64;
    let total: f64 = mesh.cell_volumes().iter().sum();
    let b = mesh.bbox().extent() * 1.02;
    let expected = total / (b.x * b.y * b.z);
    assert!(
        (frac - expected).abs() < 0.01,
        "inside fraction {frac} vs volume ratio {expected}"
    );
}

#[test]
fn skewed_mesh_trajectories_lose_nothing() {
    let mesh = skewed_mesh("locate_skewed_traj");
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    // 1000 particles x 100 steps of 0.3 of the local cell size: every step
    // is located from the previous cell and compared with brute force.
    let starts: Vec<(Vec3, u64)> = (0..1000)
        .map(|i| {
            loop {
                let p = random_point(&mut rng, &mesh, 0.0);
                if mesh.locate_brute(&p).is_some() {
                    break (p, i);
                }
            }
        })
        .collect();
    let crossings: Vec<usize> = starts
        .par_iter()
        .map(|&(mut p, seed)| {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut cell = mesh.locate(&p, None).expect("start inside");
            let mut dir = Vec3::new(1.0, 0.3, -0.2).normalize();
            let mut crossed = 0;
            for _ in 0..100 {
                let h = mesh.cell_volumes()[cell as usize].cbrt();
                let q = p + 0.3 * h * dir;
                let brute = mesh.locate_brute(&q);
                let found = mesh.locate(&q, Some(cell));
                assert_eq!(found, brute, "step to {q:?} from cell {cell}");
                // The domain is convex, so the walk alone never needs the grid
                // for an inside point.
                if brute.is_some() {
                    assert_eq!(mesh.locate_walk(&q, cell), brute);
                }
                match found {
                    Some(c) => {
                        crossed += usize::from(c != cell);
                        cell = c;
                        p = q;
                    }
                    // Left the domain: stay and turn to a random direction.
                    None => {
                        dir = Vec3::new(
                            rng.random::<f64>() - 0.5,
                            rng.random::<f64>() - 0.5,
                            rng.random::<f64>() - 0.5,
                        )
                        .normalize();
                    }
                }
                assert!(mesh.contains(cell, &p));
            }
            crossed
        })
        .collect();
    let total: usize = crossings.iter().sum();
    println!("trajectories: {total} face crossings in 100000 steps");
    // Steps of 0.3 h cross a face roughly every third step.
    assert!(
        total > 10_000,
        "too few crossings ({total}) to test the walk"
    );
}

#[test]
fn airfoil_mesh_random_points_match_brute_force() {
    let dir = Path::new(EXAMPLES).join("incompressible/simpleFoam/airFoil2D/constant/polyMesh");
    let mesh = Mesh::read_poly_mesh(dir).unwrap();
    // 5000 points: the brute-force reference scans all 10720 cells per point.
    let n = 5_000;
    let (inside, walk_fail, multi) = random_points_agree(&mesh, n, 3);
    println!(
        "airFoil2D: {inside} of {n} points inside, {walk_fail} walks fell back, {multi} in several cells"
    );
    assert!(inside > n / 2);
    assert_eq!(multi, 0);
}

/// The inner boxes (the constant-time "same cell" test of Mesh::locate):
/// every point of a cell's inner box passes that cell's face-plane test and
/// brute force finds that cell, on the skewed mesh (non-axis-aligned faces:
/// the inscribed-cube boxes) and the axis-aligned box mesh (the shrunk
/// bounding boxes, which must cover all of each cell but a sliver of 1e-9 of
/// its size: the volume ratio is 1 - O(1e-8)).
#[test]
fn inner_boxes_are_inside_their_cells() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let skewed = skewed_mesh("locate_inner_boxes");
    let boxes = Mesh::box_mesh([5, 4, 3], [-1.0, 0.0, 2.0], [1.0, 0.5, 2.3]).unwrap();
    for (mesh, min_ratio) in [(&skewed, 0.0), (&boxes, 1.0 - 1e-6)] {
        let mut non_empty = 0;
        for c in 0..mesh.n_cells() as u32 {
            let b = mesh.cell_inner_box(c);
            let e = b.extent();
            if !(e.x >= 0.0 && e.y >= 0.0 && e.z >= 0.0) {
                continue;
            }
            non_empty += 1;
            let vol = e.x * e.y * e.z;
            assert!(
                vol >= min_ratio * mesh.cell_volumes()[c as usize],
                "cell {c}: inner box volume {vol}"
            );
            for k in 0..200 {
                // The corners and random points.
                let t = if k < 8 {
                    Vec3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64)
                } else {
                    Vec3::new(rng.random(), rng.random(), rng.random())
                };
                let p = b.min + e.component_mul(&t);
                assert!(mesh.contains(c, &p), "cell {c}: {p:?} of its inner box");
                assert_eq!(mesh.locate_brute(&p), Some(c));
            }
        }
        // Every cell of these convex meshes has a non-empty inner box.
        assert_eq!(non_empty, mesh.n_cells());
    }
}

/// The locate stage's anchors ([`cylflow::block::Anchor`]): a point that
/// stays in the ball remembered from its last answer gets its cell without
/// a face being read, so the answers must be exactly those of the locate
/// and of brute force, step by step, on the skewed mesh, whose cells' side
/// faces are not axis-aligned (their inner boxes are small, so they use
/// anchors, as the riser's O-grid cells outside its core block do).
/// - Trajectories of small steps (0.02 of the cell size; the riser's
///   elements move about 0.04 of theirs per sub-step): 200 of 200 steps
///   each travel about 4 cells, so some 800 face crossings are expected
///   and at least 500 make sure the path that reads the faces is taken;
///   a step stays in the ball while the point has moved less than its
///   distance to the nearest face at the ball's centre, so with steps of
///   0.02 cells most steps should be answered by it: at least half (71 %
///   with this seed).
/// - Points at the ball's surface (1 - 1e-12 of its radius, the sphere
///   test's margin): still the ball's cell.
/// - An anchor of another cell is not taken for this point's: the point
///   at the centre of cell 0, anchored there, asked with a neighbour of 0
///   as its hint, is in cell 0 (were the ball taken, the hint would be the
///   answer).
/// - Positions that are not finite, hints out of range and no hint: the
///   locate's answers.
/// - On the engine's box mesh the cells' boxes answer and no anchor is
///   written.
#[test]
fn anchored_locates_give_the_locate_answers() {
    use cylflow::block::Anchor;
    let mesh = skewed_mesh("locate_anchored");
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(21);
    let (mut steps, mut hits, mut crossed) = (0usize, 0usize, 0usize);
    for _ in 0..200 {
        let mut p = loop {
            let p = random_point(&mut rng, &mesh, 0.0);
            if mesh.locate_brute(&p).is_some() {
                break p;
            }
        };
        let mut cell = mesh.locate(&p, None).expect("start inside");
        let mut anchor = Anchor::default();
        let dir = Vec3::new(rng.random(), rng.random(), rng.random())
            .add_scalar(-0.5)
            .normalize();
        for _ in 0..200 {
            let h = mesh.cell_volumes()[cell as usize].cbrt();
            let q = p + 0.02 * h * dir;
            let before = anchor;
            let found = mesh.locate_anchored(&q, Some(cell), &mut anchor);
            assert_eq!(found, mesh.locate(&q, Some(cell)), "{q:?} from cell {cell}");
            assert_eq!(found, mesh.locate_brute(&q), "{q:?} from cell {cell}");
            let Some(c) = found else { break };
            steps += 1;
            if anchor == before {
                // Answered by the ball: its cell, the hint.
                assert_eq!((c, anchor.cell()), (cell, cell));
                hits += 1;
            } else {
                // A new ball about the point, in the cell found.
                assert_eq!((anchor.cell(), anchor.at()), (c, q));
            }
            crossed += usize::from(c != cell);
            cell = c;
            p = q;
        }
    }
    println!("anchored: {hits} of {steps} steps in the ball, {crossed} face crossings");
    assert!(
        crossed >= 500,
        "too few crossings ({crossed}) to test the misses"
    );
    assert!(2 * hits > steps, "{hits} of {steps} steps in the ball");
    // The ball's surface, in every direction.
    for c in (0..mesh.n_cells() as u32).step_by(7) {
        let centre = mesh.cell_centres()[c as usize];
        let mut anchor = Anchor::default();
        assert_eq!(mesh.locate_anchored(&centre, Some(c), &mut anchor), Some(c));
        let r = anchor.radius();
        assert!(r > 0.0, "cell {c}: no ball about its centre");
        for _ in 0..20 {
            let d = Vec3::new(rng.random(), rng.random(), rng.random()).add_scalar(-0.5);
            let q = centre + d.normalize() * (r * (1.0 - 1e-12));
            let before = anchor;
            assert_eq!(mesh.locate_anchored(&q, Some(c), &mut anchor), Some(c));
            assert_eq!(anchor, before, "cell {c}: {q:?} is in the ball");
            assert_eq!(mesh.locate_brute(&q), Some(c));
        }
    }
    // Another cell's anchor is not taken.
    let a = mesh.cell_centres()[0];
    let neighbour = (1..mesh.n_cells() as u32)
        .find(|&c| {
            mesh.cell_faces(0).iter().any(|&f| {
                let (o, n) = (
                    mesh.owner()[f as usize],
                    mesh.neighbour().get(f as usize).copied(),
                );
                (o == 0 && n == Some(c)) || (o == c && n == Some(0))
            })
        })
        .expect("cell 0 has a neighbour");
    let mut anchor = Anchor::default();
    assert_eq!(mesh.locate_anchored(&a, Some(0), &mut anchor), Some(0));
    assert_eq!(anchor.cell(), 0);
    assert_eq!(
        mesh.locate_anchored(&a, Some(neighbour), &mut anchor),
        Some(0)
    );
    // Not finite, out of range, no hint.
    let inside = mesh.cell_centres()[5];
    for (p, hint) in [
        (Vec3::new(f64::NAN, 0.5, 0.5), Some(0)),
        (Vec3::new(f64::INFINITY, 0.5, 0.5), Some(0)),
        (inside, Some(mesh.n_cells() as u32)),
        (inside, Some(u32::MAX)),
        (inside, None),
    ] {
        let mut anchor = Anchor::default();
        assert_eq!(
            mesh.locate_anchored(&p, hint, &mut anchor),
            mesh.locate(&p, hint),
            "{p:?} from {hint:?}"
        );
    }
    // On a box mesh the cells' boxes answer and the anchor stays empty.
    let boxes = Mesh::box_mesh([5, 4, 3], [-1.0, 0.0, 2.0], [1.0, 0.5, 2.3]).unwrap();
    let mut anchor = Anchor::default();
    let mut cell = None;
    for k in 0..400 {
        let q = Vec3::new(-0.99 + 0.00495 * k as f64, 0.26, 2.11);
        let found = boxes.locate_anchored(&q, cell, &mut anchor);
        assert_eq!(found, boxes.locate_brute(&q), "{q:?}");
        cell = found;
    }
    assert_eq!(anchor, Anchor::default());
}

/// The inner spheres (the second "same cell" test of Mesh::locate): every
/// point within a cell's inner radius of its centre passes the cell's
/// face-plane test and brute force finds that cell, on the skewed mesh,
/// whose every cell has one; and there the sphere holds more of the cell
/// than the inscribed-cube inner box (the reason for the test: a cube in a
/// sphere is 37 % of its volume).
#[test]
fn inner_spheres_are_inside_their_cells() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(12);
    let mesh = skewed_mesh("locate_inner_spheres");
    let (mut sphere_volume, mut box_volume) = (0.0, 0.0);
    for c in 0..mesh.n_cells() as u32 {
        let r = mesh.cell_inner_radius(c);
        assert!(r > 0.0, "cell {c}: no inner sphere");
        sphere_volume += 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let e = mesh.cell_inner_box(c).extent();
        box_volume += e.x * e.y * e.z;
        let centre = mesh.cell_centres()[c as usize];
        for k in 0..200 {
            // Directions on the sphere, at its surface (to rounding) for
            // half of them and inside for the rest.
            let d = Vec3::new(rng.random(), rng.random(), rng.random()).add_scalar(-0.5);
            let scale = if k % 2 == 0 {
                1.0 - 1e-12
            } else {
                rng.random()
            };
            let p = centre + d.normalize() * (r * scale);
            assert!(mesh.contains(c, &p), "cell {c}: {p:?} of its inner sphere");
            assert_eq!(mesh.locate_brute(&p), Some(c));
            assert_eq!(mesh.locate(&p, Some(c)), Some(c));
        }
    }
    assert!(
        sphere_volume > 2.0 * box_volume,
        "inner spheres {sphere_volume:.3e} m3 vs inner boxes {box_volume:.3e} m3"
    );
}

/// A lattice aligned with the mesh (common: beads at multiples of the cell
/// size) puts points exactly on faces, edges and vertices. Every such point
/// of the closed domain is located, with and without a hint, in a cell whose
/// bounding box holds it: on a blockMesh of 5 mm cells (the mesh the bug was
/// reported on, where (0.01, 0.01, 0.017) was "outside the domain") and on
/// the engine's own box mesh.
#[test]
fn points_on_faces_edges_and_vertices_are_located() {
    let src = Path::new(EXAMPLES).join("incompressible/icoFoam/cavity/cavity");
    let case = scratch_case(&src, "locate_on_faces");
    std::fs::write(
        case.join("system/blockMeshDict"),
        r#"FoamFile { version 2.0; format ascii; class dictionary; object blockMeshDict; }
convertToMeters 1;
vertices
(
    (-0.02 -0.02 0) (0.02 -0.02 0) (0.02 0.02 0) (-0.02 0.02 0)
    (-0.02 -0.02 0.1) (0.02 -0.02 0.1) (0.02 0.02 0.1) (-0.02 0.02 0.1)
);
blocks ( hex (0 1 2 3 4 5 6 7) (8 8 20) simpleGrading (1 1 1) );
edges ();
boundary ( walls { type wall; faces ((3 7 6 2) (0 4 7 3) (2 6 5 1) (1 5 4 0) (0 3 2 1) (4 5 6 7)); } );
"#,
    )
    .unwrap();
    run_foam("blockMesh", &case, &[]);
    let block = Mesh::read_case(&case).unwrap();
    let boxed = Mesh::box_mesh([8, 8, 20], [-0.02, -0.02, 0.0], [0.02, 0.02, 0.1]).unwrap();
    for mesh in [&block, &boxed] {
        // Half-cell pitch: every face centre, edge midpoint and vertex.
        let mut points: Vec<Vec3> = Vec::new();
        for i in 0..=16 {
            for j in 0..=16 {
                for k in 0..=40 {
                    let f = |n: i32, lo: f64| lo + 0.0025 * n as f64;
                    points.push(Vec3::new(f(i, -0.02), f(j, -0.02), f(k, 0.0)));
                }
            }
        }
        points.push(Vec3::new(0.01, 0.01, 0.017));
        let mut hint = None;
        for p in &points {
            let c = mesh
                .locate(p, None)
                .unwrap_or_else(|| panic!("{p:?} of the closed domain not located"));
            let b = mesh.cell_bbox(c).inflated(1e-12);
            assert!(b.contains(p), "{p:?} given to cell {c} {b:?}");
            // From the last point's cell (a walk first, then the grid).
            assert!(mesh.locate(p, hint).is_some(), "{p:?} from hint {hint:?}");
            hint = Some(c);
        }
    }
}
