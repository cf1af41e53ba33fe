//! Reads the digest of the embedded model from `models/SHA256SUMS` into the
//! compile-time constant `LIFTFEAT_EMBEDDED_SHA256` (see `src/embedded.rs`).

use std::fs;
use std::process::ExitCode;

/// The checksum list, in `sha256sum` format.
const SUMS: &str = "models/SHA256SUMS";
/// The file compiled in with feature `embedded-model`.
const EMBEDDED: &str = "liftfeat.onnx";
/// Hex digits of a SHA-256 digest.
const HEX_LEN: usize = 64;

fn main() -> ExitCode {
    println!("cargo:rerun-if-changed={SUMS}");
    println!("cargo:rerun-if-changed=build.rs");
    let text = match fs::read_to_string(SUMS) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("cannot read {SUMS}: {e}");
            return ExitCode::FAILURE;
        }
    };
    // `<hex>  <name>` (text mode) or `<hex> *<name>` (binary mode).
    let digest = text.lines().find_map(|line| {
        let (hex, name) = line.split_once(' ')?;
        let name = name.trim_start_matches([' ', '*']);
        (name == EMBEDDED && hex.len() == HEX_LEN && hex.bytes().all(|b| b.is_ascii_hexdigit()))
            .then(|| hex.to_ascii_lowercase())
    });
    match digest {
        Some(hex) => {
            println!("cargo:rustc-env=LIFTFEAT_EMBEDDED_SHA256={hex}");
            ExitCode::SUCCESS
        }
        None => {
            eprintln!("{SUMS} has no SHA-256 line for {EMBEDDED}");
            ExitCode::FAILURE
        }
    }
}
