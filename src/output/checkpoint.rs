//! Binary checkpoints `CASE/<time>/cylflow.state`: the [`Cloud`] plus any
//! serialisable engine state of the caller (turbulence model state, step
//! counter, ...), with bincode 1.3.
//!
//! Layout (little-endian): 32-byte header
//! `magic "CYLFCKPT" | version u32 | reserved u32 (0) | payload length u64 |
//! XXH3-64 checksum of the payload u64`, then the payload
//! `bincode((cloud, extra))`. A foreign file (magic), another format
//! (version: an older build's or a newer one's), a truncated file (length)
//! or a damaged one (checksum) each gives its own [`Error::Input`] naming
//! the file.

use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::write_atomic;
use crate::error::{Error, Result};
use crate::state::Cloud;

pub const MAGIC: [u8; 8] = *b"CYLFCKPT";
/// 2: the checksum is XXH3-64 (xxhash-rust) instead of version 1's
/// byte-wise FNV-1a, which took about 7 ms of each checkpoint of the
/// Goldschmidt bed's 24,750 beads (`cargo bench --bench output`: 21.2 ->
/// 13.7 ms, best of 10). A version-1 file is refused by its version.
pub const VERSION: u32 = 2;
pub const HEADER_BYTES: usize = 32;
pub const FILE_NAME: &str = "cylflow.state";

/// `CASE/<time_name>/cylflow.state`.
pub fn path(case: &Path, time_name: &str) -> PathBuf {
    case.join(time_name).join(FILE_NAME)
}

/// The payload's checksum, a check against damaged files (not against
/// tampering).
fn checksum(bytes: &[u8]) -> u64 {
    xxhash_rust::xxh3::xxh3_64(bytes)
}

/// Encode a checkpoint in memory (header + payload).
pub fn encode<T: Serialize>(cloud: &Cloud, extra: &T) -> Result<Vec<u8>> {
    let payload = bincode::serialize(&(cloud, extra))
        .map_err(|e| Error::Runtime(format!("checkpoint: serialisation failed: {e}")))?;
    let mut out = Vec::with_capacity(HEADER_BYTES + payload.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&checksum(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    Ok(out)
}

/// Decode a checkpoint; `file` only names the source in errors.
pub fn decode<T: DeserializeOwned>(file: &Path, bytes: &[u8]) -> Result<(Cloud, T)> {
    let err = |entry: &str, m: String| Error::input(file, entry, m);
    if bytes.len() < HEADER_BYTES {
        return Err(err(
            "header",
            format!(
                "truncated: {} bytes, a cylflow checkpoint has a {HEADER_BYTES}-byte header",
                bytes.len()
            ),
        ));
    }
    if bytes[..8] != MAGIC {
        return Err(err(
            "magic",
            "not a cylflow checkpoint (magic \"CYLFCKPT\" missing)".into(),
        ));
    }
    let u32_at =
        |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let u64_at = |o: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[o..o + 8]);
        u64::from_le_bytes(b)
    };
    let version = u32_at(8);
    if version != VERSION {
        return Err(err(
            "version",
            format!("format version {version}, this build reads version {VERSION}"),
        ));
    }
    let len = u64_at(16);
    let sum = u64_at(24);
    let have = (bytes.len() - HEADER_BYTES) as u64;
    if have != len {
        return Err(err(
            "payload",
            format!(
                "{} file: the header announces {len} payload bytes, found {have}",
                if have < len { "truncated" } else { "oversized" }
            ),
        ));
    }
    let payload = &bytes[HEADER_BYTES..];
    if checksum(payload) != sum {
        return Err(err(
            "checksum",
            "payload checksum mismatch (damaged file)".into(),
        ));
    }
    bincode::deserialize(payload).map_err(|e| err("payload", format!("cannot decode: {e}")))
}

/// Write `cloud` + `extra` to `CASE/<time_name>/cylflow.state` (creating the
/// time directory if the solver has not yet), atomically; returns the path.
pub fn write<T: Serialize>(
    case: &Path,
    time_name: &str,
    cloud: &Cloud,
    extra: &T,
) -> Result<PathBuf> {
    let p = path(case, time_name);
    if let Some(dir) = p.parent() {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    write_file(&p, cloud, extra)?;
    Ok(p)
}

/// Write a checkpoint to an explicit file path, atomically.
pub fn write_file<T: Serialize>(file: &Path, cloud: &Cloud, extra: &T) -> Result<()> {
    write_atomic(file, &encode(cloud, extra)?)
}

/// Read a checkpoint file.
pub fn read<T: DeserializeOwned>(file: &Path) -> Result<(Cloud, T)> {
    let bytes = std::fs::read(file).map_err(|e| Error::io(file, e))?;
    decode(file, &bytes)
}
