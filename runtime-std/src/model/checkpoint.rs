//! Recognises a PyTorch checkpoint (a zip archive or a pickle) where an
//! ONNX model is expected, and says how to export it.

use crate::error::{Error, Result};

/// First bytes of a zip archive (`torch.save`'s default format).
const ZIP_SIGNATURE: &[u8] = b"PK\x03\x04";
/// First byte of a pickle of protocol 2 or later (older `torch.save` files).
const PICKLE_PROTO: u8 = 0x80;
/// The pickle protocols whose PROTO opcode starts such a file.
const PICKLE_PROTOCOLS: std::ops::RangeInclusive<u8> = 2..=5;

/// Whether `bytes` start like a PyTorch checkpoint (zip or pickle).
pub fn looks_like_checkpoint(bytes: &[u8]) -> bool {
    bytes.starts_with(ZIP_SIGNATURE)
        || matches!(bytes, [PICKLE_PROTO, p, ..] if PICKLE_PROTOCOLS.contains(p))
}

/// Refuses a checkpoint, naming it `what` (a path, or "the model"),
/// with the command that exports it to ONNX.
///
/// # Errors
/// [`Error::ModelInvalid`] when `bytes` look like a PyTorch checkpoint.
pub fn refuse_checkpoint(what: &str, bytes: &[u8]) -> Result<()> {
    if !looks_like_checkpoint(bytes) {
        return Ok(());
    }
    let file = if what.contains(char::is_whitespace) {
        "LiftFeat.pth"
    } else {
        what
    };
    Err(Error::ModelInvalid(format!(
        "{what} looks like a PyTorch checkpoint (zip or pickle), not an ONNX model; export it \
         with: python -m tools.liftfeat.export --checkpoint {file} --dynamic --out model.onnx"
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zip_and_pickle_files_are_checkpoints_and_onnx_is_not() {
        assert!(looks_like_checkpoint(b"PK\x03\x04rest"));
        assert!(looks_like_checkpoint(&[0x80, 0x02, b'}']));
        assert!(!looks_like_checkpoint(&[0x80, 0x09]));
        // An ONNX file starts with a protobuf field tag (ir_version: 0x08).
        assert!(!looks_like_checkpoint(&[0x08, 0x07, 0x12]));
        assert!(!looks_like_checkpoint(b""));
    }

    #[test]
    fn a_checkpoint_is_refused_with_the_export_command() {
        let err = refuse_checkpoint("a.pth", b"PK\x03\x04rest").unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains("a.pth looks like a PyTorch checkpoint"),
            "{text}"
        );
        assert!(
            text.contains("python -m tools.liftfeat.export --checkpoint a.pth"),
            "{text}"
        );
        assert!(refuse_checkpoint("a.onnx", &[0x08, 0x07]).is_ok());
    }
}
