//! The ParaView collection `CASE/particles/cylinders.pvd` and the per-time
//! particle files beside it.

use std::path::{Path, PathBuf};

use super::vtp::write_vtp;
use super::write_atomic;
use crate::error::{Error, Result};
use crate::state::Cloud;

/// Writer of `CASE/particles/cylinders_<time>.vtp` + `cylinders.pvd`.
#[derive(Clone, Debug)]
pub struct ParticleOutput {
    dir: PathBuf,
    /// (time, file name relative to `dir`), ascending in time.
    entries: Vec<(f64, String)>,
}

impl ParticleOutput {
    pub const DIR: &'static str = "particles";
    pub const PVD: &'static str = "cylinders.pvd";

    /// Open the output of `case`: creates `CASE/particles`, and reads an
    /// existing `cylinders.pvd` (a restarted run continues its collection).
    pub fn new(case: &Path) -> Result<Self> {
        let dir = case.join(Self::DIR);
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        let pvd = dir.join(Self::PVD);
        let entries = if pvd.exists() {
            let text = std::fs::read_to_string(&pvd).map_err(|e| Error::io(&pvd, e))?;
            parse_pvd(&pvd, &text)?
        } else {
            Vec::new()
        };
        Ok(ParticleOutput { dir, entries })
    }

    pub fn pvd_path(&self) -> PathBuf {
        self.dir.join(Self::PVD)
    }

    /// The collection's entries (time, file).
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Write the cloud at `time` (`time_name` is the OpenFOAM time directory
    /// name of that time, so the files line up with the gas output), then
    /// rewrite the pvd. Entries at or after `time` from an earlier run (a
    /// restart from an earlier time) are dropped from the collection.
    pub fn write(&mut self, cloud: &Cloud, time: f64, time_name: &str) -> Result<PathBuf> {
        check_time(time, time_name)?;
        let name = format!("cylinders_{time_name}.vtp");
        let path = self.dir.join(&name);
        write_vtp(&path, cloud, &format!("cylflow particles t = {time_name}"))?;
        self.entries.retain(|(t, _)| *t < time);
        self.entries.push((time, name));
        write_atomic(&self.pvd_path(), pvd_text(&self.entries).as_bytes())?;
        Ok(path)
    }
}

/// Whether [`ParticleOutput::write`] can write a time: a finite time, and
/// a name usable in a file name and in the collection's XML (the
/// background writer checks it before the hand-off, so that a bad name is
/// the error of the write time it belongs to).
pub fn check_time(time: f64, time_name: &str) -> Result<()> {
    if !time.is_finite() {
        return Err(Error::Runtime(format!("output: time {time} is not finite")));
    }
    if time_name.is_empty() || time_name.contains(['/', '"', '<', '>', '&']) {
        return Err(Error::Runtime(format!(
            "output: time name '{time_name}' is not usable in a file name"
        )));
    }
    Ok(())
}

fn pvd_text(entries: &[(f64, String)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, f) in entries {
        // `{:?}` of f64 is the shortest string that reads back to the same value.
        s.push_str(&format!(
            "    <DataSet timestep=\"{t:?}\" group=\"\" part=\"0\" file=\"{f}\"/>\n"
        ));
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    s
}

/// Read back a collection written by [`pvd_text`].
pub(crate) fn parse_pvd(path: &Path, text: &str) -> Result<Vec<(f64, String)>> {
    if !text.contains("type=\"Collection\"") {
        return Err(Error::input(
            path,
            "VTKFile",
            "not a VTK Collection (.pvd) file",
        ));
    }
    let attr = |line: &str, key: &str| -> Option<String> {
        let start = line.find(&format!("{key}=\""))? + key.len() + 2;
        let end = line[start..].find('"')? + start;
        Some(line[start..end].to_string())
    };
    let mut out = Vec::new();
    for (no, line) in text.lines().enumerate() {
        if !line.trim_start().starts_with("<DataSet") {
            continue;
        }
        let entry = format!("line {}", no + 1);
        let t = attr(line, "timestep")
            .and_then(|s| s.parse::<f64>().ok())
            .ok_or_else(|| Error::input(path, &entry, "DataSet without a numeric timestep"))?;
        let f = attr(line, "file")
            .ok_or_else(|| Error::input(path, &entry, "DataSet without a file attribute"))?;
        out.push((t, f));
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(out)
}
