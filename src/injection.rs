//! Initial placement of the cylinders: random without overlaps inside a box
//! (and inside the mesh when there is one), or read from a table.
//!
//! Overlap test: two cylinders are taken to overlap when their axis segments
//! come closer than the sum of their radii (the capsule test). It rejects a
//! few end-to-end placements that would not touch, never accepts a real
//! overlap, and is what keeps the initial state free of interpenetration.
//! A table is the user's own placement: there only certain overlaps are
//! refused ([`bodies_overlap`]), so that end-on rods that touch are fine.

use crate::config::{CloudProperties, InjectionDict, InjectionKind, Orientation};
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::rng::{Purpose, stream};
use crate::state::{Cloud, Quat, Vec3};
use rand::RngExt;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::Path;

/// Closest distance between segments p1-q1 and p2-q2 (Ericson, Real-Time
/// Collision Detection, 5.1.9, with its parallel-segment branch).
pub fn segment_distance(p1: Vec3, q1: Vec3, p2: Vec3, q2: Vec3) -> f64 {
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.dot(&d1);
    let e = d2.dot(&d2);
    let f = d2.dot(&r);
    let eps = 1e-300;
    let (s, t);
    if a <= eps && e <= eps {
        return r.norm();
    }
    if a <= eps {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = d1.dot(&r);
        if e <= eps {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let mut s0 = if denom > 1e-14 * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0 // parallel: any s, pick an end
            };
            let mut t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t0 = 0.0;
                s0 = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t0 = 1.0;
                s0 = ((b - c) / a).clamp(0.0, 1.0);
            }
            s = s0;
            t = t0;
        }
    }
    ((p1 + d1 * s) - (p2 + d2 * t)).norm()
}

fn orientation(kind: Orientation, u: f64, v: f64) -> Quat {
    match kind {
        Orientation::Vertical => Quat::identity(),
        Orientation::Horizontal => {
            let phi = 2.0 * PI * u;
            Quat::from_axis_angle(&Vec3::z_axis(), phi)
                * Quat::from_axis_angle(&Vec3::x_axis(), 0.5 * PI)
        }
        Orientation::Random => {
            // Isotropic axis: cos(theta) uniform on [-1, 1], azimuth uniform.
            let cos_t: f64 = 2.0 * u - 1.0;
            let axis = {
                let phi = 2.0 * PI * v;
                let s = (1.0 - cos_t * cos_t).max(0.0).sqrt();
                Vec3::new(s * phi.cos(), s * phi.sin(), cos_t)
            };
            Quat::rotation_between(&Vec3::z(), &axis)
                .unwrap_or_else(|| Quat::from_axis_angle(&Vec3::x_axis(), PI))
        }
    }
}

/// Builds the initial cloud from the case settings.
pub fn inject(case: &Path, props: &CloudProperties, mesh: Option<&Mesh>) -> Result<Cloud> {
    let classes = props.particle_classes();
    let mut cloud = Cloud {
        classes: classes.iter().map(|(c, _)| c.clone()).collect(),
        ..Default::default()
    };
    let inj = &props.injection;
    match inj.kind {
        InjectionKind::File => {
            let lines = read_table(case, inj, &mut cloud)?;
            check_table(case, inj, mesh, &classes, &cloud, &lines)?;
        }
        InjectionKind::Random => random_box(case, props, inj, mesh, &classes, &mut cloud)?,
    }
    Ok(cloud)
}

/// Points of a particle's body that must all lie in the mesh: for a
/// cylinder both end-cap centres and the centre, offset by the radius across
/// the axis; for a sphere the centre and the six poles along the axes (a
/// bead resting on a floor has its lowest pole on the wall: still inside).
fn body_probes(x: Vec3, axis: Vec3, class: &crate::state::ParticleClass) -> [Vec3; 7] {
    let r = 0.5 * class.diameter;
    if class.is_sphere() {
        let (ex, ey, ez) = (r * Vec3::x(), r * Vec3::y(), r * Vec3::z());
        return [x, x + ex, x - ex, x + ey, x - ey, x + ez, x - ez];
    }
    let half = 0.5 * class.length * axis;
    let (p1, q1) = (x - half, x + half);
    let perp = axis
        .cross(&Vec3::x())
        .try_normalize(1e-9)
        .unwrap_or_else(|| axis.cross(&Vec3::y()).normalize());
    [
        p1,
        q1,
        x,
        p1 + r * perp,
        q1 - r * perp,
        x + r * perp,
        x - r * perp,
    ]
}

/// Whether particles `i` and `j`, whose axis segments come closer than
/// the sum of their radii, really overlap. The capsule test alone is exact
/// for spheres but too strict for flat-ended cylinders (end-on neighbours
/// touch at their caps, where capsules would overlap), so for cylinders an
/// overlap is reported when it is certain: the closest points of the axes
/// lie inside both segments (then the line between them, perpendicular to
/// both axes and shorter than r_i + r_j, runs through both bodies), or one
/// centre lies inside the other body (duplicated lines).
fn bodies_overlap(cloud: &Cloud, i: usize, j: usize) -> bool {
    let (ci, cj) = (cloud.class_of(i), cloud.class_of(j));
    if ci.is_sphere() && cj.is_sphere() {
        return true;
    }
    let (ai, aj) = (cloud.axis(i), cloud.axis(j));
    let (hi, hj) = (0.5 * ci.length * ai, 0.5 * cj.length * aj);
    let (s, t) = crate::contacts::geometry::closest_params_segments(
        &(cloud.pos[i] - hi),
        &(2.0 * hi),
        &(cloud.pos[j] - hj),
        &(2.0 * hj),
    );
    let interior = |u: f64, len: f64| len == 0.0 || (u > 0.0 && u < 1.0);
    if interior(s, ci.length) && interior(t, cj.length) {
        return true;
    }
    let inside = |x: Vec3, c: Vec3, a: Vec3, class: &crate::state::ParticleClass| {
        let rel = x - c;
        let axial = rel.dot(&a);
        let radial = (rel - axial * a).norm();
        axial.abs() < 0.5 * class.length * (1.0 - 1e-6)
            && radial < 0.5 * class.diameter * (1.0 - 1e-6)
    };
    inside(cloud.pos[i], cloud.pos[j], aj, cj) || inside(cloud.pos[j], cloud.pos[i], ai, ci)
}

/// A hash grid of particle indices by position: bins of side `h` from
/// `origin`, so that every particle within `h` of a point lies in the 27
/// bins around it.
struct Bins {
    origin: Vec3,
    h: f64,
    map: HashMap<(i64, i64, i64), Vec<usize>>,
}

impl Bins {
    fn new(origin: Vec3, h: f64) -> Self {
        Bins {
            origin,
            h,
            map: HashMap::new(),
        }
    }
    fn key(&self, x: &Vec3) -> (i64, i64, i64) {
        let r = (x - self.origin) / self.h;
        (r.x.floor() as i64, r.y.floor() as i64, r.z.floor() as i64)
    }
    fn insert(&mut self, x: &Vec3, i: usize) {
        self.map.entry(self.key(x)).or_default().push(i);
    }
    /// The particles in the 27 bins around `x`.
    fn near(&self, x: &Vec3) -> impl Iterator<Item = usize> + '_ {
        let k = self.key(x);
        (0..27).flat_map(move |n| {
            let (dx, dy, dz) = (n % 3 - 1, n / 3 % 3 - 1, n / 9 - 1);
            // A position beyond i64::MAX bins (a table line at 1e300 m)
            // has a saturated key: its neighbour past the end is no bin.
            let key =
                k.0.checked_add(dx)
                    .zip(k.1.checked_add(dy))
                    .zip(k.2.checked_add(dz))
                    .map(|((a, b), c)| (a, b, c));
            key.and_then(|key| self.map.get(&key))
                .into_iter()
                .flatten()
                .copied()
        })
    }
}

/// A point as the dictionaries write it: `(x y z)`.
fn point_text(p: &Vec3) -> String {
    format!("({} {} {})", p.x, p.y, p.z)
}

/// Random sequential addition of non-overlapping spheres jams at a solid
/// fraction of 0.384 (Talbot, Schaaf & Tarjus 1991, Mol. Phys. 72: the 3-D
/// jamming limit of random sequential adsorption); elongated bodies jam
/// lower. Beyond this fraction of the box a random placement cannot finish,
/// so it is refused at once instead of retried for minutes.
const RANDOM_PLACEMENT_LIMIT: f64 = 0.3;

/// Placement attempts in a row that may fail before the box is declared
/// full (near jamming the acceptance rate falls to about 1 in 10^3).
const MAX_FAILURES_IN_A_ROW: usize = 100_000;

fn random_box(
    case: &Path,
    props: &CloudProperties,
    inj: &InjectionDict,
    mesh: Option<&Mesh>,
    classes: &[(crate::state::ParticleClass, usize)],
    cloud: &mut Cloud,
) -> Result<()> {
    let path = CloudProperties::path(case);
    let lo = Vec3::from(inj.min.unwrap_or_default());
    let hi = Vec3::from(inj.max.unwrap_or_default());
    let noun = cloud.noun();
    let box_volume = (hi - lo).iter().map(|e| e.max(0.0)).product::<f64>();
    let solid: f64 = classes.iter().map(|(c, n)| *n as f64 * c.volume()).sum();
    if solid > RANDOM_PLACEMENT_LIMIT * box_volume {
        return Err(Error::input(
            path,
            "injection",
            format!(
                "the {noun} ({solid:.3e} m3) would fill {:.0} % of the box {}..{} \
                 ({box_volume:.3e} m3); random placement without overlap jams near 38 %: \
                 expected at most {:.0} % (a larger box or fewer {noun}), or a table of \
                 positions (`injection {{ type file; file ...; }}`)",
                100.0 * solid / box_volume,
                point_text(&lo),
                point_text(&hi),
                100.0 * RANDOM_PLACEMENT_LIMIT
            ),
        ));
    }
    let vel = Vec3::from(inj.velocity.unwrap_or_default());
    let max_len = classes
        .iter()
        .map(|(c, _)| c.length.max(c.diameter))
        .fold(0.0, f64::max);
    // Hash grid of spacing >= the largest cylinder: overlaps are found among
    // the 27 neighbouring bins.
    let mut bins = Bins::new(lo, max_len * 1.01);
    let total: usize = classes.iter().map(|(_, n)| n).sum();
    let mut rng = stream(props.seed, Purpose::Injection, 0, 0);
    let max_attempts = 200 * total.max(1) + 10_000;
    let mut attempts = 0usize;
    // Rejections by reason, for the message when placement gives up.
    let (mut overlapping, mut outside, mut in_a_row) = (0usize, 0usize, 0usize);
    for (ci, (class, n)) in classes.iter().enumerate() {
        let mut placed = 0;
        while placed < *n {
            attempts += 1;
            // A box that misses the mesh shows itself within the first
            // thousand candidates (fewer than 0.1 % of it inside).
            let misses_mesh = cloud.is_empty() && overlapping == 0 && outside >= 1000;
            if attempts > max_attempts || in_a_row >= MAX_FAILURES_IN_A_ROW || misses_mesh {
                let hint = if outside > 0 && cloud.is_empty() && overlapping == 0 {
                    "the box lies outside the mesh (no candidate position was inside it): \
                     expected `min` and `max` inside constant/polyMesh"
                        .to_string()
                } else {
                    format!("expected a larger box or fewer {noun}")
                };
                return Err(Error::input(
                    path,
                    "injection",
                    format!(
                        "could place only {} of {total} {noun} without overlap in the box \
                         {}..{} after {attempts} attempts ({overlapping} overlapped \
                         another particle, {outside} were not wholly inside the mesh); {hint}",
                        cloud.len(),
                        point_text(&lo),
                        point_text(&hi)
                    ),
                ));
            }
            let x = Vec3::new(
                lo.x + (hi.x - lo.x) * rng.random::<f64>(),
                lo.y + (hi.y - lo.y) * rng.random::<f64>(),
                lo.z + (hi.z - lo.z) * rng.random::<f64>(),
            );
            let q = orientation(inj.orientation, rng.random(), rng.random());
            let a = q * Vec3::z();
            let half = 0.5 * class.length * a;
            let (p1, q1) = (x - half, x + half);
            let ok = bins.near(&x).all(|j| {
                let cj = cloud.class_of(j);
                let hj = 0.5 * cj.length * cloud.axis(j);
                let dmin = 0.5 * (class.diameter + cj.diameter);
                segment_distance(p1, q1, cloud.pos[j] - hj, cloud.pos[j] + hj) >= dmin
            });
            if !ok {
                overlapping += 1;
                in_a_row += 1;
                continue;
            }
            if let Some(m) = mesh
                && body_probes(x, a, class)
                    .iter()
                    .any(|p| m.locate(p, None).is_none())
            {
                outside += 1;
                in_a_row += 1;
                continue;
            }
            let id = cloud.len() as u64;
            let i = cloud.push(id, ci as u32, x, vel, q, Vec3::zeros());
            bins.insert(&x, i);
            placed += 1;
            in_a_row = 0;
        }
    }
    Ok(())
}

/// Reads the table into `cloud`; returns each particle's line number.
fn read_table(case: &Path, inj: &InjectionDict, cloud: &mut Cloud) -> Result<Vec<usize>> {
    let mut lines = Vec::new();
    let rel = inj.file.clone().unwrap_or_default();
    let path = case.join(&rel);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    let names: Vec<String> = cloud.classes.iter().map(|c| c.name.clone()).collect();
    for (lineno, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let entry = format!("line {}", lineno + 1);
        let cols: Vec<&str> = line.split_whitespace().collect();
        if cols.len() != 7 && cols.len() != 10 {
            return Err(Error::input(
                &path,
                entry,
                format!(
                    "expected `class x y z ax ay az [vx vy vz]` (7 or 10 columns), found {}",
                    cols.len()
                ),
            ));
        }
        let Some(ci) = names.iter().position(|n| n == cols[0]) else {
            return Err(Error::input(
                &path,
                entry,
                format!("unknown class `{}`; expected one of {names:?}", cols[0]),
            ));
        };
        let mut v = [0.0; 9];
        for (k, c) in cols[1..].iter().enumerate() {
            v[k] = c
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    Error::input(
                        &path,
                        format!("line {} column {}", lineno + 1, k + 2),
                        format!("expected a number, found `{c}`"),
                    )
                })?;
        }
        let axis = Vec3::new(v[3], v[4], v[5]);
        let Some(axis) = axis.try_normalize(1e-12) else {
            return Err(Error::input(
                &path,
                entry,
                "axis vector (ax ay az) has zero length",
            ));
        };
        let q = Quat::rotation_between(&Vec3::z(), &axis)
            .unwrap_or_else(|| Quat::from_axis_angle(&Vec3::x_axis(), PI));
        let id = cloud.len() as u64;
        cloud.push(
            id,
            ci as u32,
            Vec3::new(v[0], v[1], v[2]),
            Vec3::new(v[6], v[7], v[8]),
            q,
            Vec3::zeros(),
        );
        lines.push(lineno + 1);
    }
    Ok(lines)
}

/// What a table must agree with: each class's `number` (or `totalMass`)
/// is its count of lines, every body lies inside the mesh, and no two
/// bodies overlap (by more than 1e-6 of their diameters: a lattice of
/// touching beads is fine). Each error names the table and its line.
fn check_table(
    case: &Path,
    inj: &InjectionDict,
    mesh: Option<&Mesh>,
    classes: &[(crate::state::ParticleClass, usize)],
    cloud: &Cloud,
    lines: &[usize],
) -> Result<()> {
    let path = case.join(inj.file.clone().unwrap_or_default());
    for (ci, (class, n)) in classes.iter().enumerate() {
        let found = cloud.class.iter().filter(|&&k| k as usize == ci).count();
        if found != *n {
            return Err(Error::input(
                CloudProperties::path(case),
                format!("classes.{}", class.name),
                format!(
                    "{n} particles of class `{}` (its number or totalMass), but the table {} \
                     has {found}; expected the class's count to be its lines in the table",
                    class.name,
                    path.display()
                ),
            ));
        }
    }
    if let Some(m) = mesh {
        for (i, line) in lines.iter().enumerate() {
            let class = cloud.class_of(i);
            let x = cloud.pos[i];
            let inside = m.locate(&x, None).is_some();
            if !inside
                || body_probes(x, cloud.axis(i), class)
                    .iter()
                    .any(|p| m.locate(p, None).is_none())
            {
                return Err(Error::input(
                    &path,
                    format!("line {line}"),
                    format!(
                        "the {} at {} {}; expected every particle wholly inside \
                         constant/polyMesh",
                        if class.is_sphere() {
                            "sphere"
                        } else {
                            "cylinder"
                        },
                        point_text(&x),
                        if inside {
                            "pokes through the boundary"
                        } else {
                            "is outside the mesh"
                        }
                    ),
                ));
            }
        }
    }
    // Overlaps, among the 27 neighbouring bins of a hash grid of spacing
    // >= the largest body.
    let mut bins = Bins::new(
        Vec3::zeros(),
        classes
            .iter()
            .map(|(c, _)| c.length + c.diameter)
            .fold(0.0, f64::max)
            * 1.01,
    );
    for i in 0..cloud.len() {
        let ci = cloud.class_of(i);
        let hi = 0.5 * ci.length * cloud.axis(i);
        for j in bins.near(&cloud.pos[i]) {
            let cj = cloud.class_of(j);
            let hj = 0.5 * cj.length * cloud.axis(j);
            let dmin = 0.5 * (ci.diameter + cj.diameter);
            let d = segment_distance(
                cloud.pos[i] - hi,
                cloud.pos[i] + hi,
                cloud.pos[j] - hj,
                cloud.pos[j] + hj,
            );
            if d < dmin * (1.0 - 1e-6) && bodies_overlap(cloud, i, j) {
                return Err(Error::input(
                    &path,
                    format!("line {}", lines[i]),
                    format!(
                        "the particle at {} overlaps the one of line {} (axes {d:.3e} m apart, \
                         radii {dmin:.3e} m); expected bodies that at most touch",
                        point_text(&cloud.pos[i]),
                        lines[j]
                    ),
                ));
            }
        }
        bins.insert(&cloud.pos[i], i);
    }
    Ok(())
}
