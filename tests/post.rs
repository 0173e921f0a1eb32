//! `cylflow post` on synthetic cases with known answers, written to disk
//! with the repository's own writers (particle files through
//! `ParticleOutput`, gas fields in OpenFOAM's format, a box mesh as a
//! polyMesh): isotropic orientations give the sin(theta) PDF, a prescribed
//! radial density comes back ring by ring, the conditional gas statistics
//! of a hand-made field are exact to round-off, and bad inputs give clear
//! errors. No OpenFOAM run is needed.

mod common;

use cylflow::mesh::Mesh;
use cylflow::output::ParticleOutput;
use cylflow::post::geometry::BandSpec;
use cylflow::post::nutation::{self, N_BINS};
use cylflow::post::{Options, Report, analyse};
use cylflow::state::{Cloud, ParticleClass, Quat, Vec3};
use nalgebra::Quaternion;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;
use std::fmt::Write;
use std::path::Path;
use std::sync::OnceLock;

// ---------------------------------------------------------------- writers

/// `constant/polyMesh` of `mesh` in ascii.
fn write_poly_mesh(case: &Path, mesh: &Mesh) {
    let dir = case.join("constant/polyMesh");
    std::fs::create_dir_all(&dir).unwrap();
    let header = |class: &str, object: &str| {
        format!("FoamFile {{ version 2.0; format ascii; class {class}; object {object}; }}\n")
    };
    let mut s = header("vectorField", "points");
    writeln!(s, "{}\n(", mesh.n_points()).unwrap();
    for p in mesh.points() {
        writeln!(s, "({:?} {:?} {:?})", p.x, p.y, p.z).unwrap();
    }
    s.push_str(")\n");
    std::fs::write(dir.join("points"), s).unwrap();
    let mut s = header("faceList", "faces");
    writeln!(s, "{}\n(", mesh.n_faces()).unwrap();
    for f in 0..mesh.n_faces() as u32 {
        let v: Vec<String> = mesh.face(f).iter().map(u32::to_string).collect();
        writeln!(s, "{}({})", v.len(), v.join(" ")).unwrap();
    }
    s.push_str(")\n");
    std::fs::write(dir.join("faces"), s).unwrap();
    for (name, list) in [("owner", mesh.owner()), ("neighbour", mesh.neighbour())] {
        let mut s = header("labelList", name);
        writeln!(s, "{}\n(", list.len()).unwrap();
        for l in list {
            writeln!(s, "{l}").unwrap();
        }
        s.push_str(")\n");
        std::fs::write(dir.join(name), s).unwrap();
    }
    let mut s = header("polyBoundaryMesh", "boundary");
    writeln!(s, "{}\n(", mesh.patches().len()).unwrap();
    for p in mesh.patches() {
        writeln!(
            s,
            "{} {{ type {}; nFaces {}; startFace {}; }}",
            p.name, p.type_name, p.size, p.start
        )
        .unwrap();
    }
    s.push_str(")\n");
    std::fs::write(dir.join("boundary"), s).unwrap();
}

/// How a field's internal values are written.
enum Values {
    Uniform(Vec<f64>),
    Ascii(Vec<Vec<f64>>),
    Binary(Vec<Vec<f64>>),
}

/// A volScalarField (one component) or volVectorField (three) file.
fn write_field(path: &Path, values: Values) {
    let ncomp = match &values {
        Values::Uniform(v) => v.len(),
        Values::Ascii(v) | Values::Binary(v) => v[0].len(),
    };
    let (class, elem) = if ncomp == 1 {
        ("volScalarField", "scalar")
    } else {
        ("volVectorField", "vector")
    };
    let format = if matches!(values, Values::Binary(_)) {
        "binary; arch \"LSB;label=32;scalar=64\""
    } else {
        "ascii"
    };
    let name = path.file_name().unwrap().to_str().unwrap();
    let one = |v: &[f64]| {
        if v.len() == 1 {
            format!("{:?}", v[0])
        } else {
            format!("({:?} {:?} {:?})", v[0], v[1], v[2])
        }
    };
    let mut bytes = format!(
        "FoamFile {{ version 2.0; format {format}; class {class}; object {name}; }}\n\
         dimensions [0 0 0 0 0 0 0];\ninternalField "
    )
    .into_bytes();
    match &values {
        Values::Uniform(v) => bytes.extend(format!("uniform {};\n", one(v)).bytes()),
        Values::Ascii(v) => {
            let mut s = format!("nonuniform List<{elem}> {}\n(\n", v.len());
            for x in v {
                writeln!(s, "{}", one(x)).unwrap();
            }
            s.push_str(");\n");
            bytes.extend(s.bytes());
        }
        Values::Binary(v) => {
            bytes.extend(format!("nonuniform List<{elem}> {}(", v.len()).bytes());
            for x in v.iter().flatten() {
                bytes.extend(x.to_le_bytes());
            }
            bytes.extend(b");\n");
        }
    }
    bytes.extend(b"boundaryField { \".*\" { type zeroGradient; } }\n");
    std::fs::write(path, bytes).unwrap();
}

fn cloud_class() -> Cloud {
    Cloud {
        classes: vec![ParticleClass {
            name: "stalk".into(),
            length: 0.008,
            diameter: 0.002,
            density: 150.0,
            n_elements: 1,
        }],
        ..Default::default()
    }
}

/// One written time: the particle file through `ParticleOutput` and the
/// gas fields alpha, U, p in the time directory of the same name.
fn write_time(case: &Path, name: &str, cloud: &Cloud, alpha: Values, u: Values, p: Values) {
    let t: f64 = name.parse().unwrap();
    ParticleOutput::new(case)
        .unwrap()
        .write(cloud, t, name)
        .unwrap();
    let dir = case.join(name);
    std::fs::create_dir_all(&dir).unwrap();
    write_field(&dir.join("alpha"), alpha);
    write_field(&dir.join("U"), u);
    write_field(&dir.join("p"), p);
}

/// A uniformly random rotation (Shoemake's method): its axis `q e_z` is
/// isotropic.
fn random_rotation(rng: &mut Xoshiro256PlusPlus) -> Quat {
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    Quat::from_quaternion(Quaternion::new(
        b * (2.0 * PI * u3).cos(),
        a * (2.0 * PI * u2).sin(),
        a * (2.0 * PI * u2).cos(),
        b * (2.0 * PI * u3).sin(),
    ))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

// ------------------------------------- the riser of known distributions

/// Riser radius and height, rings, bands and cylinders per written time.
const R: f64 = 0.05;
const H: f64 = 0.6;
const RINGS: usize = 5;
const BANDS: usize = 3;
const PER_TIME: usize = 125_000;
const TIMES: [&str; 2] = ["0.1", "0.2"];
/// The cylinders' outward radial speed (m/s).
const VR: f64 = 0.2;

/// The probability of ring `i` (of equal area) under the density
/// `1 + r^2/R^2`: with `u = r^2/R^2` the area element is proportional to
/// `du`, so ring `i` (u in i/N..(i+1)/N) holds `(1 + (2i+1)/(2N)) / N` of
/// the mean density 1.5.
fn ring_probability(i: usize) -> f64 {
    let n = RINGS as f64;
    (1.0 + (2.0 * i as f64 + 1.0) / (2.0 * n)) / (1.5 * n)
}

/// The ring of a cell centre, computed here independently of post.
fn ring_of(x: f64, y: f64, axis: [f64; 2], radius: f64, rings: usize) -> Option<usize> {
    let u = ((x - axis[0]).powi(2) + (y - axis[1]).powi(2)) / (radius * radius);
    (u <= 1.0).then(|| ((u * rings as f64) as usize).min(rings - 1))
}

/// The gas of written time `k` on the riser mesh: alpha uniform, U_z a
/// parabola in r plus the time, p linear in z and r (binary).
fn riser_gas(c: &Vec3, k: usize) -> (f64, f64, f64) {
    let r2 = c.x * c.x + c.y * c.y;
    let alpha = [0.98, 0.96][k];
    let uz = 5.0 * (1.0 - r2 / (R * R)) + k as f64;
    let p = 10.0 - 2.0 * c.z + (k as f64 + 1.0) * r2.sqrt();
    (alpha, uz, p)
}

/// The case, built once for the orientation and the radial tests: 8 x 8 x
/// 3 cells over the square around the riser, 125,000 cylinders at each of
/// two times with isotropic axes, density 1 + r^2/R^2 in r (drawn by
/// inverting its distribution `F(u) = (u + u^2/2) / 1.5`), uniform in z
/// and angle, moving outward at VR and up or down at random.
fn riser() -> &'static (tempfile::TempDir, Report) {
    static CASE: OnceLock<(tempfile::TempDir, Report)> = OnceLock::new();
    CASE.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let mesh = Mesh::box_mesh([8, 8, 3], [-R, -R, 0.0], [R, R, H]).unwrap();
        write_poly_mesh(dir.path(), &mesh);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(14);
        for (k, name) in TIMES.iter().enumerate() {
            let mut cloud = cloud_class();
            for i in 0..PER_TIME {
                let f: f64 = rng.random();
                let u = -1.0 + (1.0 + 3.0 * f).sqrt();
                let (r, phi) = (R * u.sqrt(), 2.0 * PI * rng.random::<f64>());
                let er = Vec3::new(phi.cos(), phi.sin(), 0.0);
                let pos = r * er + Vec3::new(0.0, 0.0, H * rng.random::<f64>());
                let up = if rng.random::<bool>() { 1.0 } else { -1.0 };
                let vel = VR * er + Vec3::new(0.0, 0.0, up);
                let q = random_rotation(&mut rng);
                cloud.push(i as u64, 0, pos, vel, q, Vec3::zeros());
            }
            let gas: Vec<(f64, f64, f64)> = mesh
                .cell_centres()
                .iter()
                .map(|c| riser_gas(c, k))
                .collect();
            write_time(
                dir.path(),
                name,
                &cloud,
                Values::Uniform(vec![gas[0].0]),
                Values::Ascii(gas.iter().map(|g| vec![0.0, 0.0, g.1]).collect()),
                Values::Binary(gas.iter().map(|g| vec![g.2]).collect()),
            );
        }
        let o = Options {
            bands: BandSpec::Equal(BANDS),
            rings: RINGS,
            ..Default::default()
        };
        let report = cylflow::post::run(dir.path(), &o, &dir.path().join("post")).unwrap();
        (dir, report)
    })
}

/// The binomial standard error of a bin probability `p` estimated from `n`
/// samples, relative to `p`: `sqrt((1 - p) / (n p))`.
fn relative_se(p: f64, n: f64) -> f64 {
    ((1.0 - p) / (n * p)).sqrt()
}

/// Isotropic axes give the sin(theta) PDF. Tolerance per 10-degree bin:
/// 2 % where 2 % is at least 4 binomial standard errors, else 4 standard
/// errors (a fixed seed makes the test deterministic; a 4 s.e. bound would
/// fail for about 6e-5 of seeds per bin). With all 250,000 cylinders, 2 %
/// holds from 50 degrees on (bin probability p >= 0.138, where
/// `(1-p)/(N p) <= 0.005^2`); below, 4 s.e. is 6.4 % for the 0-10 degree
/// bin (p = 0.0152), 3.7 % for 10-20, 2.8 % for 20-30, 2.4 % for 30-40 and
/// 2.1 % for 40-50. The rising and the falling cylinders of each band
/// (about 41,700 each) get 4 s.e. in every bin (15.8 % at 0-10, 4.3 % at
/// 80-90).
#[test]
fn isotropic_orientations_give_the_sin_theta_pdf() {
    let (_, r) = riser();
    let all = r.layout.bands.len() - 1;
    let n = r.nutation.count(all, 2) as f64;
    assert_eq!(n as usize, PER_TIME * TIMES.len());
    for (k, got) in r.nutation.pdf(all, 2).into_iter().enumerate() {
        let want = nutation::isotropic_pdf(k);
        let p = want * nutation::BIN_DEG;
        let tol = 0.02f64.max(4.0 * relative_se(p, n));
        if k >= 5 {
            assert_eq!(tol, 0.02, "bin {k}: 2 % is at least 4 s.e. from 50 deg on");
        }
        assert!(
            rel(got, want) <= tol,
            "all cylinders, bin {k}: pdf {got} vs sin(theta) {want}, tolerance {tol}"
        );
    }
    for b in 0..all {
        for d in 0..2 {
            let n = r.nutation.count(b, d) as f64;
            for (k, got) in r.nutation.pdf(b, d).into_iter().enumerate() {
                let want = nutation::isotropic_pdf(k);
                let tol = 4.0 * relative_se(want * nutation::BIN_DEG, n);
                assert!(
                    rel(got, want) <= tol,
                    "band {b} {}, bin {k}: pdf {got} vs {want}, tolerance {tol}",
                    nutation::DIRECTIONS[d]
                );
            }
        }
    }
    // The figures of finding 1 are the isotropic ones: 13.4 % within 30
    // degrees, mean 57.3 degrees (both 4 s.e. of 125,000 rising ones).
    let f = &r.findings;
    let p30 = nutation::isotropic_fraction_below(30.0);
    assert!(rel(f.rising_near_z, p30) <= 4.0 * relative_se(p30, f.rising as f64));
    // The folded angle's s.d. is sqrt(pi - 3) rad = 21.6 degrees.
    let se = (PI - 3.0).sqrt().to_degrees() / (f.rising as f64).sqrt();
    assert!((f.rising_mean_deg - nutation::ISOTROPIC_MEAN_DEG).abs() <= 4.0 * se);
    assert_eq!(r.findings.verdicts()[0], Some(false));
}

/// The density 1 + r^2/R^2 comes back ring by ring within 2 % over the
/// whole riser: the innermost ring is the least likely (p = 0.147), and
/// with 250,000 cylinders its relative s.e. is sqrt((1-p)/(N p)) = 0.48 %,
/// so 2 % is 4.1 s.e. Each band (a third of the cylinders) gets 4 s.e.
/// The radial velocity VR of every cylinder and the ring means of the
/// hand-made gas come back to round-off.
#[test]
fn prescribed_radial_distribution_comes_back() {
    let (_, r) = riser();
    let all = r.layout.bands.len() - 1;
    let ring_volume = PI * R * R / RINGS as f64 * H;
    let total = (PER_TIME * TIMES.len()) as f64;
    for w in &r.radial {
        let p = ring_probability(w.ring);
        let want = p * RINGS as f64;
        let n_band = if w.band == all {
            total
        } else {
            total / BANDS as f64
        };
        let tol = if w.band == all {
            assert!(0.02 >= 4.0 * relative_se(p, n_band));
            0.02
        } else {
            4.0 * relative_se(p, n_band)
        };
        assert!(
            rel(w.number_over_mean, want) <= tol,
            "band {} ring {}: n/mean {} vs {want} (tolerance {tol})",
            w.band,
            w.ring,
            w.number_over_mean
        );
        if w.band == all {
            let density = PER_TIME as f64 * p / ring_volume;
            assert!(rel(w.number_density, density) <= 0.02);
        }
        assert!((w.vr_mean - VR).abs() <= 1e-12, "v_r {}", w.vr_mean);
        assert!(rel(w.radial_flux, VR * w.number_density) <= 1e-12);
    }
    // The gas: the ring means of the hand-made fields, computed here from
    // the cell centres (rings without a cell centre are NaN).
    let mesh = Mesh::box_mesh([8, 8, 3], [-R, -R, 0.0], [R, R, H]).unwrap();
    for w in &r.radial {
        let band = &r.layout.bands[w.band];
        let cells: Vec<&Vec3> = mesh
            .cell_centres()
            .iter()
            .filter(|c| band.contains(c.z))
            .filter(|c| ring_of(c.x, c.y, [0.0, 0.0], R, RINGS) == Some(w.ring))
            .collect();
        assert_eq!(w.cells, cells.len());
        if cells.is_empty() {
            assert!(w.alpha_mean.is_nan() && w.uz_mean.is_nan() && w.p_mean.is_nan());
            continue;
        }
        let mean = |k: usize, q: fn((f64, f64, f64)) -> f64| {
            cells.iter().map(|c| q(riser_gas(c, k))).sum::<f64>() / cells.len() as f64
        };
        let uz = [mean(0, |g| g.1), mean(1, |g| g.1)];
        let p = [mean(0, |g| g.2), mean(1, |g| g.2)];
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
        assert!(close(w.alpha_mean, 0.97), "alpha {}", w.alpha_mean);
        assert!(close(w.alpha_time_std, 0.01) && close(w.alpha_cell_std, 0.01));
        assert!(close(w.uz_mean, 0.5 * (uz[0] + uz[1])), "U_z {}", w.uz_mean);
        assert!(close(w.uz_time_std, 0.5 * (uz[1] - uz[0]).abs()));
        assert!(close(w.p_mean, 0.5 * (p[0] + p[1])), "p {}", w.p_mean);
        assert!(close(w.p_time_std, 0.5 * (p[1] - p[0]).abs()));
    }
    // Findings 2 and 3: outward everywhere, denser at the wall.
    let f = &r.findings;
    assert_eq!(f.rings_outward, RINGS);
    assert!((f.vr_mean - VR).abs() <= 1e-12);
    assert_eq!(r.findings.verdicts()[1..3], [Some(true), Some(true)]);
}

/// The files are written; the CSVs have a header and one row per band,
/// direction and bin (nutation) or band and ring (radial).
#[test]
fn the_riser_files_are_written() {
    let (dir, r) = riser();
    let out = dir.path().join("post");
    for f in cylflow::post::FILES {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let lines = |f: &str| {
        std::fs::read_to_string(out.join(f))
            .unwrap()
            .lines()
            .count()
    };
    let nb = r.layout.bands.len();
    assert_eq!(lines("nutation.csv"), 1 + nb * 3 * N_BINS);
    assert_eq!(lines("radial.csv"), 1 + nb * RINGS);
    assert_eq!(lines("conditional.csv"), 1 + nb);
    let summary = std::fs::read_to_string(out.join("summary.txt")).unwrap();
    for k in 1..=5 {
        assert!(
            summary.contains(&format!("\n{k}. ")),
            "finding {k}:\n{summary}"
        );
    }
    assert!(summary.contains("kinematic"));
}

// ------------------------------------------- the conditional statistics

/// Cells of the conditional case: 4 x 4 x 4 over the unit cube, two bands
/// of two cell layers (height slices) each.
const BOX_N: [usize; 3] = [4, 4, 4];
/// The cells holding cylinders at each of the two written times (cell 5
/// holds two; 0, 3 and 63 are corner cells, outside the radius).
const OCCUPIED: [&[usize]; 2] = [&[0, 5, 5, 10, 21, 31, 26, 40, 59], &[3, 6, 17, 21, 50, 63]];

/// The hand-made gas of time `k` in cell `c`: slower and at a lower
/// pressure where a cylinder is, p falling with height much faster.
fn box_gas(c: usize, centre: &Vec3, k: usize, occupied: bool) -> (f64, f64, f64) {
    let hit = if occupied { 1.0 } else { 0.0 };
    let alpha = 0.99 - 0.05 * hit - 0.001 * c as f64;
    let uz = 1.0 + 0.001 * c as f64 + 2.0 * centre.z + k as f64 - 0.5 * hit;
    let p = 20.0 - 10.0 * centre.z + 0.1 * centre.x - 0.3 * hit + 0.2 * k as f64;
    (alpha, uz, p)
}

/// The conditional case on disk: cylinders near the centres of the cells
/// of OCCUPIED, the fields in ascii (the riser case covers `uniform` and
/// binary).
fn box_case() -> (tempfile::TempDir, Mesh) {
    let dir = tempfile::tempdir().unwrap();
    let mesh = Mesh::box_mesh(BOX_N, [0.0; 3], [1.0; 3]).unwrap();
    write_poly_mesh(dir.path(), &mesh);
    let centres = mesh.cell_centres();
    for (k, cells) in OCCUPIED.iter().enumerate() {
        let mut cloud = cloud_class();
        for (i, &c) in cells.iter().enumerate() {
            let pos = centres[c] + Vec3::new(0.01 * i as f64, 0.0, 0.0);
            let vel = Vec3::new(0.0, 0.0, 1.0);
            cloud.push(i as u64, 0, pos, vel, Quat::identity(), Vec3::zeros());
        }
        let gas: Vec<(f64, f64, f64)> = (0..mesh.n_cells())
            .map(|c| box_gas(c, &centres[c], k, cells.contains(&c)))
            .collect();
        write_time(
            dir.path(),
            ["1", "2"][k],
            &cloud,
            Values::Ascii(gas.iter().map(|g| vec![g.0]).collect()),
            Values::Ascii(gas.iter().map(|g| vec![0.1, 0.0, g.1]).collect()),
            Values::Ascii(gas.iter().map(|g| vec![g.2]).collect()),
        );
    }
    (dir, mesh)
}

fn box_options() -> Options {
    Options {
        bands: BandSpec::Equal(2),
        rings: 2,
        ..Default::default()
    }
}

/// (U_z, p, alpha) sums and the cell count, `[occupied, empty]`.
type Sums = [[f64; 4]; 2];

fn mean(s: &[f64; 4], q: usize) -> f64 {
    s[q] / s[3]
}

/// Occupied minus empty of U_z and p group by group (a group: cells of
/// one time and layer, or layer and ring), weighted by the occupied cells
/// (equal volumes), over groups holding both.
fn matched(groups: &[Sums]) -> [f64; 2] {
    let (mut w, mut d) = (0.0, [0.0; 2]);
    for [occ, emp] in groups {
        if occ[3] > 0.0 && emp[3] > 0.0 {
            w += occ[3];
            for (q, dq) in d.iter_mut().enumerate() {
                *dq += occ[3] * (mean(occ, q) - mean(emp, q));
            }
        }
    }
    d.map(|x| x / w)
}

/// The group of cell `c` at time `k`: per time and layer, `rings` groups
/// (1: the whole layer).
fn group(k: usize, c: usize, ring: usize, rings: usize) -> usize {
    let layer = c / (BOX_N[0] * BOX_N[1]);
    (k * BOX_N[2] + layer) * rings + ring
}

/// The gas in cells with cylinders against cells without, per band and
/// over the whole box, to round-off: the cells are equal, so the volume
/// means are plain means over the cell-times, computed here from the
/// hand-made field. "The same height" is the same cell layer at the same
/// time; the rings are those of the cell centres (axis (0.5, 0.5), radius
/// 0.5: the corner cells are outside).
#[test]
fn conditional_statistics_of_a_hand_made_field() {
    let (dir, mesh) = box_case();
    let r = analyse(dir.path(), &box_options()).unwrap();
    let centres = mesh.cell_centres();
    let per_layer = BOX_N[0] * BOX_N[1];
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
    assert_eq!(r.layout.n_slices, BOX_N[2]);
    for (b, row) in r.conditional.iter().enumerate() {
        let in_band = |c: usize| b == 2 || c / (2 * per_layer) == b;
        // [occupied, empty] in the band, per time and layer, and per time,
        // layer and ring.
        let mut band: Sums = [[0.0; 4]; 2];
        let mut layer: Vec<Sums> = vec![[[0.0; 4]; 2]; 2 * BOX_N[2]];
        let mut layer_ring: Vec<Sums> = vec![[[0.0; 4]; 2]; 4 * BOX_N[2]];
        for (k, cells) in OCCUPIED.iter().enumerate() {
            for c in (0..mesh.n_cells()).filter(|&c| in_band(c)) {
                let occ = cells.contains(&c);
                let g = box_gas(c, &centres[c], k, occ);
                let i = if occ { 0 } else { 1 };
                let add = |s: &mut [f64; 4]| {
                    s[0] += g.1;
                    s[1] += g.2;
                    s[2] += g.0;
                    s[3] += 1.0;
                };
                add(&mut band[i]);
                add(&mut layer[group(k, c, 0, 1)][i]);
                if let Some(ring) = ring_of(centres[c].x, centres[c].y, [0.5, 0.5], 0.5, 2) {
                    add(&mut layer_ring[group(k, c, ring, 2)][i]);
                }
            }
        }
        assert!(close(row.uz_occupied, mean(&band[0], 0)), "band {b}");
        assert!(close(row.uz_empty, mean(&band[1], 0)), "band {b}");
        assert!(close(row.p_occupied, mean(&band[0], 1)), "band {b}");
        assert!(close(row.p_empty, mean(&band[1], 1)), "band {b}");
        assert!(close(row.alpha_occupied, mean(&band[0], 2)), "band {b}");
        assert!(close(row.alpha_empty, mean(&band[1], 2)), "band {b}");
        assert!(close(row.occupied_cells, band[0][3] / 2.0));
        assert!(close(row.empty_cells, band[1][3] / 2.0));
        let [du, dp] = matched(&layer);
        assert!(close(row.uz_diff_same_height, du), "band {b}");
        assert!(close(row.p_diff_same_height, dp), "band {b}");
        let [du, dp] = matched(&layer_ring);
        assert!(close(row.uz_diff_same_height_ring, du), "band {b}");
        assert!(close(row.p_diff_same_height_ring, dp), "band {b}");
    }
    // At the same height and ring little more than the hand-made drop is
    // left (0.001 c varies U_z by up to 0.016 within a layer, 0.1 x varies
    // p by up to 0.05).
    let all = &r.conditional[2];
    assert!(
        (all.uz_diff_same_height_ring + 0.5).abs() < 0.016,
        "{all:?}"
    );
    assert!((all.p_diff_same_height_ring + 0.3).abs() < 0.05);
    assert_eq!(r.outside_mesh, 0);
    assert_eq!(r.findings.verdicts()[4], Some(true));
}

// ------------------------------------------------------------ bad inputs

fn error_of(case: &Path, o: &Options) -> String {
    match analyse(case, o) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_inputs_give_clear_errors() {
    let (dir, _) = box_case();
    let case = dir.path();
    let o = box_options();
    let window = Options {
        from: 5.0,
        to: 6.0,
        ..box_options()
    };
    let e = error_of(case, &window);
    assert!(
        e.contains("cylinders.pvd") && e.contains("no written time in the window 5..6"),
        "{e}"
    );
    let reversed = Options {
        from: 2.0,
        to: 1.0,
        ..box_options()
    };
    assert!(error_of(case, &reversed).contains("empty time window"));
    let outside = Options {
        bands: BandSpec::Explicit(vec![(0.0, 2.0)]),
        ..box_options()
    };
    let e = error_of(case, &outside);
    assert!(
        e.contains("--band 0:2") && e.contains("inside the mesh's height 0..1"),
        "{e}"
    );
    let no_rings = Options {
        rings: 0,
        ..box_options()
    };
    assert!(error_of(case, &no_rings).contains("--rings"));

    std::fs::remove_file(case.join("2/p")).unwrap();
    let e = error_of(case, &o);
    assert!(e.contains("2/p") && e.contains("missing"), "{e}");
    std::fs::remove_dir_all(case.join("2")).unwrap();
    let e = error_of(case, &o);
    assert!(
        e.contains("time 2") && e.contains("no time directory"),
        "{e}"
    );
    std::fs::remove_dir_all(case.join("particles")).unwrap();
    let e = error_of(case, &o);
    assert!(e.contains("particles/cylinders.pvd"), "{e}");
}

/// The command line: a good run writes the files and prints the summary;
/// a bad band is a one-line error and a non-zero exit, not a panic.
#[test]
fn command_line_runs_and_fails_cleanly() {
    let (dir, _) = box_case();
    let out = dir.path().join("out");
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_cylflow"))
            .arg("post")
            .arg(dir.path())
            .args(extra)
            .output()
            .unwrap()
    };
    let ok = run(&[
        "--from",
        "0",
        "--to",
        "2",
        "--bands",
        "2",
        "--rings",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&ok.stdout);
    assert!(
        ok.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    assert!(text.contains("5. gas velocity and pressure"), "{text}");
    for f in cylflow::post::FILES {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let bad = run(&["--band", "0.5:3"]);
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success());
    assert!(
        err.starts_with("cylflow: error: post: --band 0.5:3"),
        "{err}"
    );
    assert!(!common::shows_a_panic(&err), "{err}");
}
