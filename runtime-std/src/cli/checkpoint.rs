//! Recognises a PyTorch checkpoint given to `--model` (a zip archive or a
//! pickle, not ONNX) and says how to export it.

use std::path::Path;

use super::CliError;

/// First bytes of a zip archive (`torch.save`'s default format).
const ZIP_SIGNATURE: &[u8] = b"PK\x03\x04";
/// First byte of a pickle of protocol 2 or later (older `torch.save` files).
const PICKLE_PROTO: u8 = 0x80;
/// The pickle protocols whose PROTO opcode starts such a file.
const PICKLE_PROTOCOLS: std::ops::RangeInclusive<u8> = 2..=5;

/// Whether `bytes` start like a PyTorch checkpoint (zip or pickle).
pub(super) fn looks_like_checkpoint(bytes: &[u8]) -> bool {
    bytes.starts_with(ZIP_SIGNATURE)
        || matches!(bytes, [PICKLE_PROTO, p, ..] if PICKLE_PROTOCOLS.contains(p))
}

/// Refuses a checkpoint with the command that exports it to ONNX.
///
/// # Errors
/// [`CliError::Usage`] when `bytes` look like a PyTorch checkpoint.
pub(super) fn refuse_checkpoint(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    if !looks_like_checkpoint(bytes) {
        return Ok(());
    }
    Err(CliError::Usage(format!(
        "{} looks like a PyTorch checkpoint (zip or pickle), not an ONNX model; export it \
         with: python -m tools.liftfeat.export --checkpoint {} --height 480 --width 640 \
         --out model.onnx",
        path.display(),
        path.display()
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
}
