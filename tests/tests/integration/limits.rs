//! Bounded memory and explicit capacities: oversized images are refused
//! from their header, and a top-k cut is reported.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use liftfeat::{Error, ExtractConfig, Extractor, Image, DEFAULT_MAX_PIXELS};
use liftfeat_tests::{Fixture, FixtureBackend};

/// Side of the oversized images (8K x 8K: 64 M pixels, 4x the default limit).
const HUGE: u32 = 8192;
/// The PNG file signature.
const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];
/// CRC-32 (IEEE) polynomial, reflected.
const CRC_POLY: u32 = 0xEDB8_8320;
/// Keypoints kept in the truncation test.
const SMALL_K: usize = 10;

fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ CRC_POLY
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// A PNG signature and IHDR chunk declaring an 8-bit RGB image, then
/// nothing: a header only, a few dozen bytes.
fn png_header(width: u32, height: u32) -> Vec<u8> {
    let mut chunk = b"IHDR".to_vec();
    chunk.extend(width.to_be_bytes());
    chunk.extend(height.to_be_bytes());
    chunk.extend([8, 2, 0, 0, 0]); // bit depth, colour type RGB, compression, filter, interlace
    let mut png = PNG_SIGNATURE.to_vec();
    png.extend(13u32.to_be_bytes());
    png.extend(&chunk);
    png.extend(crc32(&chunk).to_be_bytes());
    // An empty IDAT chunk: the decoder reads the header up to the first one.
    png.extend(0u32.to_be_bytes());
    png.extend(b"IDAT");
    png.extend(crc32(b"IDAT").to_be_bytes());
    png
}

fn assert_too_large(err: &Error) {
    assert!(
        matches!(err, Error::ImageTooLarge { width, height, limit }
            if *width == HUGE as usize && *height == HUGE as usize && *limit == DEFAULT_MAX_PIXELS),
        "{err}"
    );
    assert!(err.to_string().contains("8192x8192"), "{err}");
}

#[test]
fn an_8k_png_header_is_refused_under_the_default_limit() {
    let png = png_header(HUGE, HUGE);
    assert!(png.len() < 64, "header only");
    assert_too_large(&Image::decode(&png, DEFAULT_MAX_PIXELS).unwrap_err());
}

#[test]
fn an_8k_pgm_header_is_refused_under_the_default_limit() {
    let pgm = format!("P5\n{HUGE} {HUGE}\n255\n").into_bytes();
    assert_too_large(&Image::decode(&pgm, DEFAULT_MAX_PIXELS).unwrap_err());
}

#[test]
fn the_png_header_is_well_formed() {
    // The refusal above must come from the declared size, not a bad header.
    let png = png_header(HUGE, HUGE);
    let reader = image::ImageReader::new(std::io::Cursor::new(&png))
        .with_guessed_format()
        .unwrap();
    assert_eq!(reader.into_dimensions().unwrap(), (HUGE, HUGE));
}

#[test]
fn top_k_reports_how_many_keypoints_it_dropped() {
    let f = Fixture::seeded();
    let img = Image::open(f.image_path("left"), DEFAULT_MAX_PIXELS).unwrap();
    let mut all =
        Extractor::new(FixtureBackend::new(&f, "left"), ExtractConfig::reference()).unwrap();
    let every = all.extract(&img).unwrap();
    assert!(every.len() > SMALL_K);
    assert_eq!(every.detected(), every.len());
    assert!(!every.truncated());

    let cfg = ExtractConfig::reference().with_top_k(Some(SMALL_K));
    let mut top = Extractor::new(FixtureBackend::new(&f, "left"), cfg).unwrap();
    let kept = top.extract(&img).unwrap();
    assert_eq!(kept.len(), SMALL_K);
    assert_eq!(kept.detected(), every.len());
    assert!(kept.truncated());

    let cfg = ExtractConfig::reference().with_top_k(Some(every.len() + 1));
    let mut roomy = Extractor::new(FixtureBackend::new(&f, "left"), cfg).unwrap();
    let all_kept = roomy.extract(&img).unwrap();
    assert_eq!(
        (all_kept.len(), all_kept.detected()),
        (every.len(), every.len())
    );
    assert!(!all_kept.truncated());
}
