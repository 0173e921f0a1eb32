//! `constant/couplingProperties` (contract, "Roles and names").
//!
//! Read through the project's OpenFOAM dictionary deserializer
//! ([`crate::foam`]), so comments, the FoamFile header and
//! `foamDictionary -set` edits are handled as everywhere else. Every entry
//! is optional; the defaults are the dictionary in
//! `openfoam/cylflowFoam/couplingDefaults.H`, which cylflowFoam compiles in
//! too: one source for both sides.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::error::{Error, Result};

/// `transport`: how the two sides talk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transport {
    /// Uncoupled run: no exchange.
    None,
    /// POSIX shared memory `/dev/shm/<channel>` (the default).
    Shm,
    /// One file per message in `CASE/<directory>`.
    File,
}

/// The entries of `constant/couplingProperties`, with the contract's defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct CouplingSettings {
    pub transport: Transport,
    /// Shared-memory object name (without the leading `/`).
    pub channel: String,
    /// File-mode directory, relative to the case.
    pub directory: PathBuf,
    /// Fluid time steps per coupling step.
    pub interval: u32,
    /// How long to wait for the peer before giving up.
    pub timeout: Duration,
    /// Clamp of the imported gas volume fraction (applied by the solver).
    pub alpha_min: f64,
    /// Gas density (kg/m3).
    pub rho_gas: f64,
    /// The solver's cell velocity (cylflowFoam's choice; checked here so
    /// that `cylflow check` catches a misspelt one).
    pub cell_velocity: CellVelocity,
}

/// `cellVelocity momentum | flux;` (the solver's coupled cell velocity).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum CellVelocity {
    /// pisoFoam's momentum correction `HbyA - alpha rAU grad p`.
    Momentum,
    /// The least-squares fit of the face fluxes over alpha.
    Flux,
}

/// The defaults file shared with cylflowFoam: a C++ raw string literal
/// whose contents are an OpenFOAM dictionary.
const DEFAULTS_H: &str = include_str!("../../openfoam/cylflowFoam/couplingDefaults.H");

/// The dictionary text of [`DEFAULTS_H`] (between `R"cylflow(` and
/// `)cylflow"`).
fn defaults_text() -> &'static str {
    let open = "R\"cylflow(";
    let start = DEFAULTS_H.find(open).map_or(0, |i| i + open.len());
    let end = DEFAULTS_H.rfind(")cylflow\"").unwrap_or(DEFAULTS_H.len());
    &DEFAULTS_H[start..end.max(start)]
}

impl Default for CouplingSettings {
    /// The values of `couplingDefaults.H`.
    fn default() -> Self {
        let file = Path::new("openfoam/cylflowFoam/couplingDefaults.H");
        // A compiled-in constant; `defaults_file_is_complete` tests that it
        // parses and names every entry.
        crate::foam::from_str::<Entries>(defaults_text(), file)
            .and_then(|d| Self::from_entries(d, None, file))
            .expect("couplingDefaults.H is a valid, complete couplingProperties")
    }
}

/// The environment variable that overrides `channel` when set and non-empty.
pub const CHANNEL_ENV: &str = "CYLFLOW_CHANNEL";

impl CouplingSettings {
    /// Reads `CASE/constant/couplingProperties` (missing entries keep their
    /// defaults) and applies the `CYLFLOW_CHANNEL` override.
    pub fn read(case_dir: &Path) -> Result<Self> {
        let file = case_dir.join("constant").join("couplingProperties");
        let text = std::fs::read_to_string(&file).map_err(|e| Error::io(&file, e))?;
        let mut s = Self::parse(&text, &file)?;
        if let Ok(ch) = std::env::var(CHANNEL_ENV)
            && !ch.is_empty()
        {
            s.channel = ch;
        }
        Ok(s)
    }

    /// Parses the dictionary text (through the project's OpenFOAM dictionary
    /// reader, [`crate::foam`]); `file` names the file in error messages.
    pub fn parse(text: &str, file: &Path) -> Result<Self> {
        let d: Entries = crate::foam::from_str(text, file)?;
        Self::from_entries(d, Some(Self::default()), file)
    }

    /// The settings of the entries `d` over `base` (every entry required
    /// without a base: the defaults file itself).
    fn from_entries(d: Entries, base: Option<Self>, file: &Path) -> Result<Self> {
        let mut s = match base {
            Some(b) => b,
            None => {
                let present = [
                    ("transport", d.transport.is_some()),
                    ("channel", d.channel.is_some()),
                    ("directory", d.directory.is_some()),
                    ("interval", d.interval.is_some()),
                    ("timeout", d.timeout.is_some()),
                    ("alphaMin", d.alpha_min.is_some()),
                    ("rhoGas", d.rho_gas.is_some()),
                    ("cellVelocity", d.cell_velocity.is_some()),
                ];
                if let Some((key, _)) = present.iter().find(|(_, p)| !p) {
                    return Err(Error::input(file, *key, "missing entry"));
                }
                // Placeholders, each overwritten by its entry below.
                CouplingSettings {
                    transport: Transport::None,
                    channel: String::new(),
                    directory: PathBuf::new(),
                    interval: 0,
                    timeout: Duration::ZERO,
                    alpha_min: 0.0,
                    rho_gas: 0.0,
                    cell_velocity: CellVelocity::Momentum,
                }
            }
        };
        let bad = |key: &str, what: &str, found: &dyn std::fmt::Display| {
            Error::input(file, key, format!("{what}, found '{found}'"))
        };
        if let Some(t) = d.transport {
            s.transport = match t.as_str() {
                "none" => Transport::None,
                "shm" => Transport::Shm,
                "file" => Transport::File,
                _ => return Err(bad("transport", "expected one of none, shm, file", &t)),
            };
        }
        if let Some(c) = d.channel {
            if c.is_empty() || c.contains('/') {
                return Err(bad("channel", "expected a non-empty name without '/'", &c));
            }
            s.channel = c;
        }
        if let Some(dir) = d.directory {
            if dir.as_os_str().is_empty() || dir.is_absolute() {
                return Err(bad(
                    "directory",
                    "expected a non-empty directory relative to the case",
                    &dir.display(),
                ));
            }
            s.directory = dir;
        }
        if let Some(i) = d.interval {
            if i < 1 {
                return Err(bad("interval", "expected an integer >= 1", &i));
            }
            s.interval = i;
        }
        if let Some(t) = d.timeout {
            if !(t.is_finite() && t > 0.0 && t < 1e9) {
                return Err(bad("timeout", "expected a positive number of seconds", &t));
            }
            s.timeout = Duration::from_secs_f64(t);
        }
        if let Some(a) = d.alpha_min {
            if !(a > 0.0 && a <= 1.0) {
                return Err(bad("alphaMin", "expected a number in (0, 1]", &a));
            }
            s.alpha_min = a;
        }
        if let Some(r) = d.rho_gas {
            if !(r.is_finite() && r > 0.0) {
                return Err(bad("rhoGas", "expected a positive density in kg/m3", &r));
            }
            s.rho_gas = r;
        }
        if let Some(v) = d.cell_velocity {
            s.cell_velocity = v;
        }
        Ok(s)
    }

    /// The file-mode directory for `case_dir`.
    pub fn file_dir(&self, case_dir: &Path) -> PathBuf {
        case_dir.join(&self.directory)
    }

    /// The timeout as text for messages ("60 s", "0.5 s").
    pub fn timeout_text(&self) -> String {
        format!("{} s", self.timeout.as_secs_f64())
    }
}

/// The entries of `couplingProperties` as written (all optional: the
/// contract's defaults apply); an unknown entry is an error naming it.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields, rename_all = "camelCase")]
struct Entries {
    transport: Option<String>,
    channel: Option<String>,
    directory: Option<PathBuf>,
    interval: Option<u32>,
    timeout: Option<f64>,
    alpha_min: Option<f64>,
    rho_gas: Option<f64>,
    cell_velocity: Option<CellVelocity>,
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = r#"
FoamFile
{
    version     2.0;
    format      ascii;
    class       dictionary;
    object      couplingProperties;
}
/* a block
   comment */
transport     file;        // none | shm | file
channel       run42;
directory     "coupling dir";
interval      5;
timeout       2.5;
alphaMin      0.4;
rhoGas        1.0;
"#;

    #[test]
    fn reads_the_contract_entries() {
        let s = CouplingSettings::parse(EXAMPLE, Path::new("cp")).expect("parses");
        assert_eq!(s.transport, Transport::File);
        assert_eq!(s.channel, "run42");
        assert_eq!(s.directory, PathBuf::from("coupling dir"));
        assert_eq!(s.interval, 5);
        assert_eq!(s.timeout, Duration::from_millis(2500));
        assert_eq!(s.alpha_min, 0.4);
        assert_eq!(s.rho_gas, 1.0);
        assert_eq!(s.timeout_text(), "2.5 s");
    }

    /// The shared defaults file parses, names every entry (the `None` base
    /// requires each), and holds the contract's documented values.
    #[test]
    fn defaults_file_is_complete() {
        let s = CouplingSettings::default();
        assert_eq!(s.transport, Transport::Shm);
        assert_eq!(s.channel, "cylflow");
        assert_eq!(s.directory, PathBuf::from("coupling"));
        assert_eq!(s.interval, 1);
        assert_eq!(s.timeout, Duration::from_secs(60));
        assert_eq!((s.alpha_min, s.rho_gas), (0.3, 1.2));
        assert_eq!(s.cell_velocity, CellVelocity::Momentum);
    }

    #[test]
    fn misspelt_cell_velocity_and_absolute_directory_are_errors() {
        let e = CouplingSettings::parse("cellVelocity flx;", Path::new("cp"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("cellVelocity") && e.contains("flx"), "{e}");
        let e = CouplingSettings::parse("directory \"/tmp/x\";", Path::new("cp"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("directory") && e.contains("relative"), "{e}");
    }

    #[test]
    fn missing_entries_keep_the_defaults() {
        let s = CouplingSettings::parse("transport shm;", Path::new("cp")).expect("parses");
        assert_eq!(s, CouplingSettings::default());
    }

    #[test]
    fn bad_values_name_file_entry_and_expectation() {
        let e = CouplingSettings::parse("interval 0;", Path::new("cp/couplingProperties"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "cp/couplingProperties: interval: expected an integer >= 1, found '0'"
        );
        let e = CouplingSettings::parse("transport tcp;", Path::new("cp"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("transport: expected one of none, shm, file"),
            "{e}"
        );
        let e = CouplingSettings::parse("timeout 60", Path::new("cp"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("timeout") && e.contains("';'"), "{e}");
    }
}
