//! Completeness checks of JPEG and PNG files: their decoders fill the rows
//! of a truncated file with gray and report success, so the file's own
//! structure is walked to its end marker first.

use image::ImageFormat;

/// The first byte of every JPEG marker.
const JPEG_MARKER: u8 = 0xFF;
/// Start of image.
const JPEG_SOI: u8 = 0xD8;
/// End of image: the marker a complete file ends with.
const JPEG_EOI: u8 = 0xD9;
/// Start of scan: entropy-coded data follow its header.
const JPEG_SOS: u8 = 0xDA;
/// Restart markers, which carry no length and may sit inside a scan.
const JPEG_RST: std::ops::RangeInclusive<u8> = 0xD0..=0xD7;
/// The temporary marker, which carries no length.
const JPEG_TEM: u8 = 0x01;
/// The byte after a stuffed 0xFF inside entropy-coded data.
const JPEG_STUFFED: u8 = 0x00;
/// Bytes of a JPEG segment length field.
const JPEG_LENGTH_BYTES: usize = 2;

/// The PNG signature.
const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1A, b'\n'];
/// Bytes of a PNG chunk header: length, type.
const PNG_CHUNK_HEADER: usize = 8;
/// Bytes of a PNG chunk around its data: length, type, CRC.
const PNG_CHUNK_OVERHEAD: usize = 12;
/// The last chunk of a complete PNG.
const PNG_IEND: &[u8; 4] = b"IEND";

/// Checks that `bytes`, decoded as `format`, are a complete file; formats
/// other than JPEG and PNG pass (their decoders report short data).
///
/// # Errors
/// Why the file is incomplete, in words.
pub(super) fn check_complete(bytes: &[u8], format: ImageFormat) -> Result<(), String> {
    match format {
        ImageFormat::Jpeg => jpeg(bytes),
        ImageFormat::Png => png(bytes),
        _ => Ok(()),
    }
}

/// The JPEG message for data that stop before the end-of-image marker.
fn jpeg_truncated() -> String {
    "the JPEG data stop before the end-of-image marker (FF D9): the file is truncated or corrupt"
        .to_owned()
}

/// Walks the JPEG segments from the start-of-image marker to the
/// end-of-image marker, skipping each scan's entropy-coded data.
fn jpeg(b: &[u8]) -> Result<(), String> {
    if b.get(..2) != Some(&[JPEG_MARKER, JPEG_SOI]) {
        return Err("the JPEG data do not start with the start-of-image marker (FF D8)".into());
    }
    let mut pos = 2;
    loop {
        if b.get(pos) != Some(&JPEG_MARKER) {
            return match b.get(pos) {
                None => Err(jpeg_truncated()),
                Some(v) => Err(format!(
                    "the JPEG data have byte {v:#04x} at offset {pos} where a marker belongs: \
                     the file is corrupt"
                )),
            };
        }
        while b.get(pos) == Some(&JPEG_MARKER) {
            pos += 1;
        }
        let Some(&code) = b.get(pos) else {
            return Err(jpeg_truncated());
        };
        pos += 1;
        if code == JPEG_EOI {
            return Ok(());
        }
        if JPEG_RST.contains(&code) || code == JPEG_TEM || code == JPEG_SOI {
            continue;
        }
        let Some(len) = b.get(pos..pos + JPEG_LENGTH_BYTES) else {
            return Err(jpeg_truncated());
        };
        let len = usize::from(u16::from_be_bytes([len[0], len[1]]));
        if len < JPEG_LENGTH_BYTES {
            return Err(format!(
                "the JPEG segment at offset {pos} has length {len}: the file is corrupt"
            ));
        }
        pos += len;
        if pos > b.len() {
            return Err(jpeg_truncated());
        }
        if code == JPEG_SOS {
            pos = entropy_end(b, pos).ok_or_else(jpeg_truncated)?;
        }
    }
}

/// The offset of the marker that ends the entropy-coded data starting at
/// `pos` (stuffed bytes and restart markers belong to the data), or `None`
/// when the data run to the end of `b`.
fn entropy_end(b: &[u8], mut pos: usize) -> Option<usize> {
    while pos + 1 < b.len() {
        if b[pos] == JPEG_MARKER {
            let next = b[pos + 1];
            if next != JPEG_STUFFED && !JPEG_RST.contains(&next) {
                return Some(pos);
            }
            pos += 2;
        } else {
            pos += 1;
        }
    }
    None
}

/// Walks the PNG chunks up to `IEND`, each of which must fit in `b`.
fn png(b: &[u8]) -> Result<(), String> {
    let truncated =
        || "the PNG data stop before the IEND chunk: the file is truncated or corrupt".to_owned();
    if b.get(..PNG_SIGNATURE.len()) != Some(&PNG_SIGNATURE) {
        return Err("the PNG data do not start with the PNG signature".into());
    }
    let mut pos = PNG_SIGNATURE.len();
    loop {
        let Some(header) = b.get(pos..pos + PNG_CHUNK_HEADER) else {
            return Err(truncated());
        };
        let len = u32::from_be_bytes([header[0], header[1], header[2], header[3]]);
        let end = usize::try_from(len)
            .ok()
            .and_then(|l| l.checked_add(PNG_CHUNK_OVERHEAD))
            .and_then(|l| l.checked_add(pos))
            .filter(|&e| e <= b.len())
            .ok_or_else(truncated)?;
        if &header[4..PNG_CHUNK_HEADER] == PNG_IEND {
            return Ok(());
        }
        pos = end;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A structurally complete JPEG: SOI, one APP0 segment, a scan with a
    /// stuffed byte and a restart marker, EOI.
    const JPEG: &[u8] = &[
        0xFF, 0xD8, // SOI
        0xFF, 0xE0, 0x00, 0x04, 0xAA, 0xBB, // APP0, 2 data bytes
        0xFF, 0xDA, 0x00, 0x03, 0x01, // SOS header
        0x12, 0xFF, 0x00, 0x34, 0xFF, 0xD0, 0x56, // entropy data
        0xFF, 0xD9, // EOI
    ];

    #[test]
    fn a_complete_jpeg_passes_and_every_prefix_fails() {
        assert_eq!(jpeg(JPEG), Ok(()));
        for n in 0..JPEG.len() {
            assert!(jpeg(&JPEG[..n]).is_err(), "prefix of {n} bytes passed");
        }
    }

    #[test]
    fn bytes_after_the_end_of_image_are_ignored() {
        let mut v = JPEG.to_vec();
        v.extend_from_slice(&[0, 1, 2]);
        assert_eq!(jpeg(&v), Ok(()));
    }

    #[test]
    fn a_jpeg_with_a_bad_segment_length_is_corrupt() {
        let mut v = JPEG.to_vec();
        v[5] = 0x01;
        assert!(jpeg(&v).unwrap_err().contains("corrupt"));
    }

    /// Signature, one empty `IHDR`-like chunk, `IEND`.
    fn png_bytes() -> Vec<u8> {
        let mut v = PNG_SIGNATURE.to_vec();
        v.extend_from_slice(&[0, 0, 0, 1, b'a', b'b', b'c', b'd', 7, 0, 0, 0, 0]);
        v.extend_from_slice(&[0, 0, 0, 0, b'I', b'E', b'N', b'D', 0xAE, 0x42, 0x60, 0x82]);
        v
    }

    #[test]
    fn a_complete_png_passes_and_every_prefix_fails() {
        let v = png_bytes();
        assert_eq!(png(&v), Ok(()));
        for n in 0..v.len() {
            assert!(png(&v[..n]).is_err(), "prefix of {n} bytes passed");
        }
    }

    #[test]
    fn other_formats_are_left_to_their_decoders() {
        assert_eq!(check_complete(b"P5\n1 1\n255\n", ImageFormat::Pnm), Ok(()));
    }
}
