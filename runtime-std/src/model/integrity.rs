//! SHA-256 checksums of model files, in the `sha256sum` format.
//!
//! A model file `m.onnx` is checked against, in this order:
//! 1. a sidecar `m.onnx.sha256` next to it (one `<hex>  <name>` line, or the
//!    bare digest), which must then hold a digest;
//! 2. a `SHA256SUMS` in the same directory, if it lists `m.onnx`.
//!
//! With neither, the file loads unchecked. A digest that differs is
//! [`Error::ModelChecksum`]; a sidecar or list that cannot be read or parsed
//! is [`Error::ModelChecksumFile`].

use std::fmt::Write as _;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::error::{Error, Result};

/// Name of the checksum list looked up next to a model file.
pub const SUMS_FILE: &str = "SHA256SUMS";
/// Extension appended to a model file name for its sidecar checksum.
pub const SIDECAR_EXTENSION: &str = "sha256";
/// Hex digits of a SHA-256 digest.
const HEX_LEN: usize = 64;
/// Largest checksum file read (a list of a few thousand entries).
const MAX_SUMS_BYTES: u64 = 1 << 20;

/// The SHA-256 digest of `bytes` as 64 lower-case hex digits.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    digest
        .iter()
        .fold(String::with_capacity(HEX_LEN), |mut s, b| {
            let _ = write!(s, "{b:02x}");
            s
        })
}

/// A digest parsed from a checksum line, lower-cased.
fn parse_hex(hex: &str) -> Option<String> {
    (hex.len() == HEX_LEN && hex.bytes().all(|b| b.is_ascii_hexdigit()))
        .then(|| hex.to_ascii_lowercase())
}

/// The digest listed for `name` in `sha256sum` output (`<hex>  <name>` or
/// `<hex> *<name>` lines). `Ok(None)` if `name` is not listed.
///
/// # Errors
/// A message for a line that is not in that format.
pub fn digest_in_list(list: &str, name: &str) -> std::result::Result<Option<String>, String> {
    for (number, line) in list.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let parsed = line.split_once(' ').and_then(|(hex, rest)| {
            let file = rest.strip_prefix([' ', '*'])?;
            Some((parse_hex(hex)?, file))
        });
        let Some((hex, file)) = parsed else {
            return Err(format!(
                "line {}: expected `<64 hex digits>  <file name>`",
                number + 1
            ));
        };
        if file == name {
            return Ok(Some(hex));
        }
    }
    Ok(None)
}

/// Reads a checksum file; `Ok(None)` if it does not exist.
fn read_optional(path: &Path) -> Result<Option<String>> {
    let bad = |reason: String| Error::ModelChecksumFile {
        path: path.to_path_buf(),
        reason,
    };
    match std::fs::metadata(path) {
        Err(e) if e.kind() == ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(bad(e.to_string())),
        Ok(m) if m.len() > MAX_SUMS_BYTES => {
            return Err(bad(format!(
                "{} bytes, more than a checksum file's limit of {MAX_SUMS_BYTES}",
                m.len()
            )))
        }
        Ok(_) => {}
    }
    std::fs::read_to_string(path)
        .map(Some)
        .map_err(|e| bad(e.to_string()))
}

/// The digest recorded for the model file `path` and where it was found,
/// or `None` when no sidecar or list names it.
///
/// # Errors
/// [`Error::ModelChecksumFile`] for an unreadable or malformed checksum file.
pub fn recorded_digest(path: &Path) -> Result<Option<(String, PathBuf)>> {
    let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
        return Ok(None);
    };
    let dir = path.parent().unwrap_or(Path::new(""));
    let sidecar = dir.join(format!("{name}.{SIDECAR_EXTENSION}"));
    if let Some(text) = read_optional(&sidecar)? {
        // A sidecar is either a bare digest or one `sha256sum` line for this file.
        let first = text.split_whitespace().next().unwrap_or("");
        let hex = parse_hex(first).ok_or_else(|| Error::ModelChecksumFile {
            path: sidecar.clone(),
            reason: format!("expected a 64-hex-digit SHA-256 digest of {name}"),
        })?;
        return Ok(Some((hex, sidecar)));
    }
    let sums = dir.join(SUMS_FILE);
    let Some(text) = read_optional(&sums)? else {
        return Ok(None);
    };
    match digest_in_list(&text, name) {
        Ok(found) => Ok(found.map(|hex| (hex, sums))),
        Err(reason) => Err(Error::ModelChecksumFile { path: sums, reason }),
    }
}

/// Checks `bytes` against the expected digest `expected` of `model`.
///
/// # Errors
/// [`Error::ModelChecksum`] if the digests differ.
pub(crate) fn check(bytes: &[u8], expected: &str, model: &str, listed_in: &str) -> Result<()> {
    check_digest(&sha256_hex(bytes), expected, model, listed_in)
}

/// Compares a computed digest `found` with the recorded `expected`.
///
/// # Errors
/// [`Error::ModelChecksum`] if they differ.
pub(crate) fn check_digest(
    found: &str,
    expected: &str,
    model: &str,
    listed_in: &str,
) -> Result<()> {
    if found == expected {
        return Ok(());
    }
    Err(Error::ModelChecksum {
        model: model.to_string(),
        expected: expected.to_string(),
        found: found.to_string(),
        listed_in: listed_in.to_string(),
    })
}

/// Reads a model file and verifies it against its sidecar or `SHA256SUMS`
/// when one names it (see the module documentation).
///
/// # Errors
/// [`Error::ModelRead`] if the file cannot be read, [`Error::ModelChecksum`]
/// if its digest differs from the recorded one, [`Error::ModelChecksumFile`]
/// for a malformed checksum file.
pub fn read_verified(path: impl AsRef<Path>) -> Result<Vec<u8>> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| Error::ModelRead {
        path: path.to_path_buf(),
        source,
    })?;
    if let Some((expected, listed_in)) = recorded_digest(path)? {
        check(
            &bytes,
            &expected,
            &path.display().to_string(),
            &listed_in.display().to_string(),
        )?;
    }
    Ok(bytes)
}
