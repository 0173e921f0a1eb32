//! What `cylflow post` reads: the particle series (`particles/cylinders.pvd`
//! and its `.vtp` files, read back with vtkio) and the gas fields alpha, U,
//! p of the time directories the particle files belong to.

use crate::error::{Error, Result};
use crate::output::ParticleOutput;
use crate::state::Vec3;
use std::path::{Path, PathBuf};
use vtkio::model::{Attribute, DataSet, IOBuffer};

/// One written time: its particle file and its time directory.
#[derive(Clone, Debug)]
pub struct Snapshot {
    pub time: f64,
    pub vtp: PathBuf,
    pub dir: PathBuf,
}

/// The written times of `case` in `from..=to`, ascending, each with its
/// particle file and time directory.
pub fn snapshots(case: &Path, from: f64, to: f64) -> Result<Vec<Snapshot>> {
    let pdir = case.join(ParticleOutput::DIR);
    let pvd = pdir.join(ParticleOutput::PVD);
    let text = std::fs::read_to_string(&pvd).map_err(|e| {
        Error::input(
            &pvd,
            "file",
            format!("cannot read the particle series ({e}); expected the cylinders.pvd that `cylflow run` writes"),
        )
    })?;
    let entries = crate::output::pvd::parse_pvd(&pvd, &text)?;
    if entries.is_empty() {
        return Err(Error::input(
            &pvd,
            "Collection",
            "no written times (no DataSet entries)",
        ));
    }
    // The same half-nanosecond slack as bed-report: `--to 0.5` keeps a
    // time written as 0.5000000000000003.
    let slack = 1e-9;
    let mut out = Vec::new();
    for (time, file) in &entries {
        if *time < from - slack || *time > to + slack {
            continue;
        }
        let dir = time_directory(case, &pvd, *time, file)?;
        out.push(Snapshot {
            time: *time,
            vtp: pdir.join(file),
            dir,
        });
    }
    if out.is_empty() {
        return Err(Error::input(
            &pvd,
            "Collection",
            format!(
                "no written time in the window {from}..{to} s (the series has {} times, {}..{} s)",
                entries.len(),
                entries[0].0,
                entries[entries.len() - 1].0
            ),
        ));
    }
    Ok(out)
}

/// The time directory of a particle file: the one named like the file
/// (`cylinders_<time name>.vtp`, the writer uses OpenFOAM's time name),
/// else the numerically nearest one within OpenFOAM's 6 significant
/// digits of a time name.
fn time_directory(case: &Path, pvd: &Path, time: f64, file: &str) -> Result<PathBuf> {
    if let Some(name) = file
        .strip_prefix("cylinders_")
        .and_then(|s| s.strip_suffix(".vtp"))
        && case.join(name).is_dir()
    {
        return Ok(case.join(name));
    }
    let tol = 1e-6 * time.abs().max(1e-6);
    let found = crate::output::time_directories(case)?
        .into_iter()
        .filter_map(|(t, p)| ((t - time).abs() <= tol).then_some(((t - time).abs(), p)))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    found.map(|f| f.1).ok_or_else(|| {
        Error::input(
            pvd,
            format!("time {time} ({file})"),
            format!(
                "no time directory for it in {} (expected the gas fields of the same time)",
                case.display()
            ),
        )
    })
}

/// The particles of one particle file: centroid, unit axis, velocity and
/// length (0 for a sphere, whose axis is no direction of its body: the
/// engine leaves a sphere's orientation as injected).
#[derive(Clone, Debug, Default)]
pub struct Particles {
    pub pos: Vec<Vec3>,
    pub axis: Vec<Vec3>,
    pub vel: Vec<Vec3>,
    pub length: Vec<f64>,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
}

/// Reads a `.vtp` written by [`crate::output::vtp`]: the points and the
/// point data `axis`, `velocity` and `length`.
pub fn read_particles(path: &Path) -> Result<Particles> {
    let bad = |entry: &str, m: String| Error::input(path, entry, m);
    let vtk = vtkio::Vtk::import(path)
        .map_err(|e| bad("file", format!("not a readable VTK file: {e}")))?;
    let DataSet::PolyData { pieces, .. } = vtk.data else {
        return Err(bad(
            "VTKFile",
            "expected PolyData (a cylflow particle file)".into(),
        ));
    };
    let mut out = Particles::default();
    for piece in pieces {
        let piece = piece
            .into_loaded_piece_data(path.parent())
            .map_err(|e| bad("Piece", format!("cannot load the piece: {e}")))?;
        let n = piece.num_points();
        let pos = vectors(path, "Points", piece.points.clone(), n)?;
        let find = |name: &str| {
            piece.data.point.iter().find_map(|a| match a {
                Attribute::DataArray(d) if d.name == name => Some(d.data.clone()),
                _ => None,
            })
        };
        let missing = |name: &str| {
            bad(
                &format!("PointData.{name}"),
                "missing; expected the array cylflow writes".into(),
            )
        };
        let axis = vectors(
            path,
            "PointData.axis",
            find("axis").ok_or_else(|| missing("axis"))?,
            n,
        )?;
        let vel = vectors(
            path,
            "PointData.velocity",
            find("velocity").ok_or_else(|| missing("velocity"))?,
            n,
        )?;
        let length: Vec<f64> = find("length")
            .ok_or_else(|| missing("length"))?
            .cast_into()
            .ok_or_else(|| bad("PointData.length", "expected numbers".into()))?;
        if length.len() != n {
            return Err(bad(
                "PointData.length",
                format!(
                    "has {} values, expected one per point for {n} points",
                    length.len()
                ),
            ));
        }
        out.pos.extend(pos);
        out.axis.extend(axis);
        out.vel.extend(vel);
        out.length.extend(length);
    }
    Ok(out)
}

/// `n` 3-vectors from a VTK data array.
fn vectors(path: &Path, entry: &str, data: IOBuffer, n: usize) -> Result<Vec<Vec3>> {
    let v: Vec<f64> = data
        .cast_into()
        .ok_or_else(|| Error::input(path, entry, "expected numbers"))?;
    if v.len() != 3 * n {
        return Err(Error::input(
            path,
            entry,
            format!(
                "has {} values, expected 3 per point for {n} points",
                v.len()
            ),
        ));
    }
    Ok(v.chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect())
}

/// The gas fields of one time directory, one value per cell.
#[derive(Clone, Debug)]
pub struct Gas {
    /// Gas volume fraction.
    pub alpha: Vec<f64>,
    pub u: Vec<Vec3>,
    /// Kinematic pressure (m2/s2): the incompressible solver's p over the
    /// gas density.
    pub p: Vec<f64>,
}

/// Reads alpha, U and p of `dir` (ascii or binary, plain or gzipped,
/// `uniform` or `nonuniform`); a missing field is an error naming it.
pub fn read_gas(dir: &Path, n_cells: usize) -> Result<Gas> {
    let path = |name: &str| -> Result<PathBuf> {
        let p = dir.join(name);
        if p.exists() || dir.join(format!("{name}.gz")).exists() {
            Ok(p)
        } else {
            Err(Error::input(
                &p,
                name,
                "missing; `cylflow post` needs the gas fields alpha, U and p at every written time",
            ))
        }
    };
    let alpha = crate::foam::read_vol_field_scalar(path("alpha")?, n_cells)?;
    let u = crate::foam::read_vol_field_vector(path("U")?, n_cells)?
        .into_iter()
        .map(Vec3::from)
        .collect();
    let p = crate::foam::read_vol_field_scalar(path("p")?, n_cells)?;
    Ok(Gas { alpha, u, p })
}
