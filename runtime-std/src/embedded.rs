//! The trained models, compiled in (feature `embedded-model`): the fp32
//! default and its int8 quantisation, with their SHA-256 digests from
//! `models/SHA256SUMS` (read by `build.rs`).

use std::sync::OnceLock;

use crate::error::Result;
use crate::model::{integrity, ModelPrecision};

/// ONNX bytes of the trained default LiftFeat model (`models/liftfeat.onnx`,
/// provenance in `models/MODEL.md`), with dynamic input size (about 4.5 MB).
pub const EMBEDDED_MODEL: &[u8] = include_bytes!("../models/liftfeat.onnx");

/// SHA-256 of [`EMBEDDED_MODEL`] as recorded in `models/SHA256SUMS` at build
/// time (64 lower-case hex digits).
pub const EMBEDDED_MODEL_SHA256: &str = env!("LIFTFEAT_EMBEDDED_SHA256");

/// ONNX bytes of the int8 QDQ quantisation of [`EMBEDDED_MODEL`]
/// (`models/liftfeat-int8.onnx`, `models/MODEL.md` section 7), with dynamic
/// input size (about 1.8 MB).
pub const EMBEDDED_INT8_MODEL: &[u8] = include_bytes!("../models/liftfeat-int8.onnx");

/// SHA-256 of [`EMBEDDED_INT8_MODEL`] as recorded in `models/SHA256SUMS` at
/// build time.
pub const EMBEDDED_INT8_MODEL_SHA256: &str = env!("LIFTFEAT_EMBEDDED_INT8_SHA256");

/// Where the recorded digest comes from, for error messages.
const LISTED_IN: &str = "models/SHA256SUMS (at build time)";

/// The embedded ONNX bytes of `precision`, checked against their recorded
/// digest (hashed once per process).
///
/// # Errors
/// [`crate::Error::ModelChecksum`] if the digests differ.
pub fn embedded_model(precision: ModelPrecision) -> Result<&'static [u8]> {
    match precision {
        ModelPrecision::Fp32 => {
            verify_embedded_model()?;
            Ok(EMBEDDED_MODEL)
        }
        ModelPrecision::Int8 => {
            static FOUND: OnceLock<String> = OnceLock::new();
            let found = FOUND.get_or_init(|| integrity::sha256_hex(EMBEDDED_INT8_MODEL));
            integrity::check_digest(
                found,
                EMBEDDED_INT8_MODEL_SHA256,
                "embedded int8 model",
                LISTED_IN,
            )?;
            Ok(EMBEDDED_INT8_MODEL)
        }
    }
}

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
    fn both_embedded_models_pass_their_digests() {
        assert_eq!(
            embedded_model(ModelPrecision::Fp32).unwrap(),
            EMBEDDED_MODEL
        );
        assert_eq!(
            embedded_model(ModelPrecision::Int8).unwrap(),
            EMBEDDED_INT8_MODEL
        );
        assert_ne!(EMBEDDED_MODEL_SHA256, EMBEDDED_INT8_MODEL_SHA256);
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
