//! Reads the digests of the embedded models from `models/SHA256SUMS` into
//! the compile-time constants `LIFTFEAT_EMBEDDED_SHA256` (fp32) and
//! `LIFTFEAT_EMBEDDED_INT8_SHA256` (int8; see `src/embedded.rs`).

use std::fs;
use std::process::ExitCode;

/// The checksum list, in `sha256sum` format.
const SUMS: &str = "models/SHA256SUMS";
/// The files compiled in with feature `embedded-model`, and the variable
/// each digest goes to.
const EMBEDDED: [(&str, &str); 2] = [
    ("liftfeat.onnx", "LIFTFEAT_EMBEDDED_SHA256"),
    ("liftfeat-int8.onnx", "LIFTFEAT_EMBEDDED_INT8_SHA256"),
];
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
    for (file, variable) in EMBEDDED {
        match digest_of(&text, file) {
            Some(hex) => println!("cargo:rustc-env={variable}={hex}"),
            None => {
                eprintln!("{SUMS} has no SHA-256 line for {file}");
                return ExitCode::FAILURE;
            }
        }
    }
    ExitCode::SUCCESS
}

/// The lower-case digest of `file` in `sums`: lines `<hex>  <name>` (text
/// mode) or `<hex> *<name>` (binary mode).
fn digest_of(sums: &str, file: &str) -> Option<String> {
    sums.lines().find_map(|line| {
        let (hex, name) = line.split_once(' ')?;
        let name = name.trim_start_matches([' ', '*']);
        (name == file && hex.len() == HEX_LEN && hex.bytes().all(|b| b.is_ascii_hexdigit()))
            .then(|| hex.to_ascii_lowercase())
    })
}
