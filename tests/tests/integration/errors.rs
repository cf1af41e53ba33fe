//! Every image and configuration error is an `Error` with a clear message,
//! never a panic.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use liftfeat::{
    Error, ExtractConfig, Extractor, Image, ImageView, MatchOptions, Matcher, PixelFormat,
    ResizeMode, DEFAULT_MAX_PIXELS,
};
use liftfeat_tests::{Fixture, FixtureBackend};

fn left_png(f: &Fixture) -> Vec<u8> {
    std::fs::read(f.image_path("left")).unwrap()
}

#[test]
fn missing_image_file_is_a_read_error_naming_the_file() {
    let err = Image::open("/nonexistent/a.png", DEFAULT_MAX_PIXELS).unwrap_err();
    assert!(matches!(err, Error::ImageRead { .. }), "{err}");
    assert!(err.to_string().contains("/nonexistent/a.png"), "{err}");
}

#[test]
fn corrupt_or_truncated_images_are_decode_errors() {
    let f = Fixture::seeded();
    let mut png = left_png(&f);
    png.truncate(png.len() / 2);
    for bytes in [&png[..], b"definitely not an image", &[][..]] {
        let err = Image::decode(bytes, DEFAULT_MAX_PIXELS).unwrap_err();
        assert!(matches!(err, Error::ImageDecode { .. }), "{err}");
    }
    let dir = std::env::temp_dir().join(format!("liftfeat-errors-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("truncated.png");
    std::fs::write(&path, &png).unwrap();
    let err = Image::open(&path, DEFAULT_MAX_PIXELS).unwrap_err();
    assert!(
        matches!(&err, Error::ImageDecode { path: Some(p), .. } if *p == path),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn zero_size_images_are_rejected() {
    let err = ImageView::gray(&[], 0, 10).unwrap_err();
    assert!(
        matches!(
            err,
            Error::EmptyImage {
                width: 0,
                height: 10
            }
        ),
        "{err}"
    );
    let err = Image::from_raw(Vec::new(), 4, 0, PixelFormat::Rgb8).unwrap_err();
    assert!(
        matches!(
            err,
            Error::EmptyImage {
                width: 4,
                height: 0
            }
        ),
        "{err}"
    );
    // A valid PGM header with a zero width.
    let err = Image::decode(b"P5\n0 4\n255\n", DEFAULT_MAX_PIXELS).unwrap_err();
    assert!(
        matches!(err, Error::EmptyImage { .. } | Error::ImageDecode { .. }),
        "{err}"
    );
}

#[test]
fn images_above_the_limit_are_rejected_before_decoding() {
    let f = Fixture::seeded();
    let limit = 160 * 120 - 1;
    let err = Image::decode(&left_png(&f), limit).unwrap_err();
    assert!(
        matches!(
            err,
            Error::ImageTooLarge {
                width: 160,
                height: 120,
                ..
            }
        ),
        "{err}"
    );
    // A header claiming 100000 x 100000 pixels with no data: rejected from the header.
    let err = Image::decode(b"P5\n100000 100000\n255\n", DEFAULT_MAX_PIXELS).unwrap_err();
    assert!(
        matches!(
            err,
            Error::ImageTooLarge {
                width: 100_000,
                height: 100_000,
                ..
            }
        ),
        "{err}"
    );
    let img = Image::decode(&left_png(&f), DEFAULT_MAX_PIXELS).unwrap();
    let cfg = ExtractConfig::reference().with_max_pixels(limit);
    let mut ex = Extractor::new(FixtureBackend::new(&f, "left"), cfg).unwrap();
    let err = ex.extract(&img).unwrap_err();
    assert!(matches!(err, Error::ImageTooLarge { .. }), "{err}");
    assert!(err.to_string().contains("max_pixels"), "{err}");
}

#[test]
fn short_buffers_and_strides_are_rejected() {
    let err = ImageView::rgb(&[0; 11], 2, 2).unwrap_err();
    assert!(
        matches!(
            err,
            Error::ImageBuffer {
                what: "pixel data",
                expected: 12,
                actual: 11
            }
        ),
        "{err}"
    );
    let err = ImageView::new(&[0; 64], 4, 4, 3, PixelFormat::Gray8).unwrap_err();
    assert!(
        matches!(
            err,
            Error::ImageBuffer {
                what: "row stride",
                ..
            }
        ),
        "{err}"
    );
    // A padded stride is fine when the last row is complete.
    assert!(ImageView::new(&[0; 2 * 8 + 4], 4, 3, 8, PixelFormat::Gray8).is_ok());
}

#[test]
fn an_image_larger_than_the_model_input_needs_resize_mode() {
    let f = Fixture::seeded();
    let big = Image::from_raw(vec![0; 200 * 100], 200, 100, PixelFormat::Gray8).unwrap();
    let mut ex =
        Extractor::new(FixtureBackend::new(&f, "left"), ExtractConfig::reference()).unwrap();
    let err = ex.extract(&big).unwrap_err();
    assert!(
        matches!(
            err,
            Error::ImageDoesNotFit {
                width: 200,
                height: 100,
                ..
            }
        ),
        "{err}"
    );
    let cfg = ExtractConfig::reference().with_resize(ResizeMode::Fit);
    let mut ex = Extractor::new(FixtureBackend::new(&f, "left"), cfg).unwrap();
    assert!(ex.extract(&big).is_ok());
}

#[test]
fn unsupported_pixel_formats_are_named() {
    let img = image::DynamicImage::ImageLuma16(image::ImageBuffer::new(4, 4));
    let f = Fixture::seeded();
    let mut ex =
        Extractor::new(FixtureBackend::new(&f, "left"), ExtractConfig::reference()).unwrap();
    let err = ex.extract(&img).unwrap_err();
    assert!(
        matches!(&err, Error::UnsupportedPixelFormat(s) if s.contains("L16")),
        "{err}"
    );
}

#[test]
fn out_of_range_settings_are_config_errors() {
    let f = Fixture::seeded();
    for cfg in [
        ExtractConfig::reference().with_threshold(f32::NAN),
        ExtractConfig::reference().with_threshold(1.5),
        ExtractConfig::reference().with_top_k(Some(0)),
        ExtractConfig::reference().with_nms_radius(1000),
        ExtractConfig::reference().with_max_pixels(0),
    ] {
        let err = Extractor::new(FixtureBackend::new(&f, "left"), cfg).unwrap_err();
        assert!(matches!(err, Error::Config { .. }), "{err}");
    }
    let err = Matcher::new(MatchOptions::new().with_min_cossim(f32::NAN)).unwrap_err();
    assert!(matches!(err, Error::Config { .. }), "{err}");
}
