//! `constant/couplingProperties` (contract, "Roles and names").
//!
//! Read through the project's OpenFOAM dictionary deserializer
//! ([`crate::foam`]), so comments, the FoamFile header and
//! `foamDictionary -set` edits are handled as everywhere else.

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
    /// File-mode directory, relative to the case unless absolute.
    pub directory: PathBuf,
    /// Fluid time steps per coupling step.
    pub interval: u32,
    /// How long to wait for the peer before giving up.
    pub timeout: Duration,
    /// Clamp of the imported gas volume fraction (applied by the solver).
    pub alpha_min: f64,
    /// Gas density (kg/m3).
    pub rho_gas: f64,
}

impl Default for CouplingSettings {
    /// The values of the contract's example dictionary.
    fn default() -> Self {
        CouplingSettings {
            transport: Transport::Shm,
            channel: "cylflow".into(),
            directory: PathBuf::from("coupling"),
            interval: 1,
            timeout: Duration::from_secs(60),
            alpha_min: 0.3,
            rho_gas: 1.2,
        }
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
        let mut s = CouplingSettings::default();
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
            if dir.as_os_str().is_empty() {
                return Err(bad("directory", "expected a non-empty directory", &""));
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
    /// The solver's own choice of cell velocity (`momentum` or `flux`,
    /// checked by cylflowFoam); nothing for the engine to do.
    #[allow(dead_code)]
    cell_velocity: Option<String>,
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
