//! `Image::decode` on arbitrary bytes (PNG, JPEG, PNM and anything else).
//!
//! Checks: no panic, no allocation beyond the pixel limit's budget (the
//! fuzzer's malloc limit catches that); a decoded image respects the limit
//! and its buffer matches its size.
#![no_main]

use libfuzzer_sys::fuzz_target;
use liftfeat::Image;

/// Pixel limit used here: small, so that accepted images decode fast.
const MAX_PIXELS: usize = 512 * 512;

fuzz_target!(|data: &[u8]| {
    if let Ok(img) = Image::decode(data, MAX_PIXELS) {
        let pixels = img.width() * img.height();
        assert!(
            pixels > 0 && pixels <= MAX_PIXELS,
            "{}x{}",
            img.width(),
            img.height()
        );
        assert_eq!(
            img.as_bytes().len(),
            pixels * img.format().bytes_per_pixel()
        );
    }
});
