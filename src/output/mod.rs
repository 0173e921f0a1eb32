//! Output: ParaView particle files and binary checkpoints.
//!
//! - [`vtp`]: one VTK XML PolyData file per write time,
//!   `CASE/particles/cylinders_<time>.vtp`, one point per cylinder with its
//!   id, class, position, axis, quaternion, Euler angles, velocities and size.
//! - [`pvd`]: the collection `CASE/particles/cylinders.pvd`, rewritten
//!   atomically at every write, so ParaView opens the whole series.
//! - [`checkpoint`]: `CASE/<time>/cylflow.state`, bincode with a header,
//!   beside OpenFOAM's time directory so that a restart from any written time
//!   is natural.
//! - [`writer`]: a run writes both in the background, from a copy of the
//!   particles, while it goes on.
//!
//! ParaView: `scripts/paraview_cylinders.py` turns the points into oriented
//! cylinders (Glyph filter); see that script for the manual steps.
//!
//! All files are written to a temporary name in the same directory, flushed
//! and renamed, so a reader never sees a half-written file.

pub mod checkpoint;
pub mod plot;
pub mod pvd;
pub mod vtp;
pub mod writer;

pub use pvd::ParticleOutput;
pub use writer::Writer;

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};

/// The time directories of a case (sub-directories named by a number, as
/// OpenFOAM writes them), in time order: what `startFrom latestTime`, a
/// restart, and the post-processors look for.
pub fn time_directories(case: &Path) -> Result<Vec<(f64, std::path::PathBuf)>> {
    let mut out: Vec<(f64, std::path::PathBuf)> = std::fs::read_dir(case)
        .map_err(|e| Error::io(case, e))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .filter_map(|p| Some((p.file_name()?.to_str()?.parse::<f64>().ok()?, p)))
        .collect();
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(out)
}

/// Write `bytes` to `path` through `path.tmp` + fsync + rename.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    {
        let mut f = std::fs::File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
        f.write_all(bytes).map_err(|e| Error::io(&tmp, e))?;
        f.sync_all().map_err(|e| Error::io(&tmp, e))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}
