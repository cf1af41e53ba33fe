//! The trained default model, compiled in (feature `embedded-model`), and
//! its SHA-256 digest from `models/SHA256SUMS` (read by `build.rs`).

use std::sync::OnceLock;

use crate::error::Result;
use crate::model::integrity;

/// ONNX bytes of the trained default LiftFeat model (`models/liftfeat.onnx`,
/// provenance in `models/MODEL.md`), with dynamic input size (about 4.5 MB).
pub const EMBEDDED_MODEL: &[u8] = include_bytes!("../models/liftfeat.onnx");

/// SHA-256 of [`EMBEDDED_MODEL`] as recorded in `models/SHA256SUMS` at build
/// time (64 lower-case hex digits).
pub const EMBEDDED_MODEL_SHA256: &str = env!("LIFTFEAT_EMBEDDED_SHA256");

/// Where the recorded digest comes from, for error messages.
const LISTED_IN: &str = "models/SHA256SUMS (at build time)";

/// Checks [`EMBEDDED_MODEL`] against [`EMBEDDED_MODEL_SHA256`]; the bytes
/// are hashed once per process. [`crate::Model::embedded`] calls it; call it
/// before passing [`EMBEDDED_MODEL`] to [`crate::Model::from_bytes`] yourself.
///
/// # Errors
/// [`crate::Error::ModelChecksum`] if the digests differ.
pub fn verify_embedded_model() -> Result<()> {
    static FOUND: OnceLock<String> = OnceLock::new();
    let found = FOUND.get_or_init(|| integrity::sha256_hex(EMBEDDED_MODEL));
    integrity::check_digest(found, EMBEDDED_MODEL_SHA256, "embedded model", LISTED_IN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_model_matches_its_recorded_digest() {
        assert_eq!(EMBEDDED_MODEL_SHA256.len(), 64);
        assert!(verify_embedded_model().is_ok());
        assert_eq!(integrity::sha256_hex(EMBEDDED_MODEL), EMBEDDED_MODEL_SHA256);
    }

    #[test]
    fn other_bytes_fail_the_embedded_digest() {
        let found = integrity::sha256_hex(b"not the model");
        let err =
            integrity::check_digest(&found, EMBEDDED_MODEL_SHA256, "embedded model", LISTED_IN)
                .unwrap_err();
        assert!(err.to_string().contains(EMBEDDED_MODEL_SHA256), "{err}");
    }
}
