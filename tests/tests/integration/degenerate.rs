//! Degenerate scenes: uniform, pure noise, tiny and extremely elongated
//! images each give the documented result (`liftfeat` crate docs,
//! "Degenerate images"), never an error from inside tract.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use liftfeat::{
    EmptyReason, ExtractConfig, Extractor, Features, Image, ImageView, Model, ModelConfig,
    ResizeMode, DEFAULT_MAX_PIXELS, DESCRIPTOR_DIM, MIN_IMAGE_SIDE,
};
use liftfeat_tests::{slow_tests, Fixture};

/// Keypoints kept in the top-k tests.
const TOP_K: usize = 64;
/// Tolerance on the unit norm of a descriptor.
const NORM_TOL: f32 = 1e-4;
/// Multiplier and increment of the noise generator (Knuth's MMIX LCG).
const LCG_MUL: u64 = 6_364_136_223_846_793_005;
const LCG_INC: u64 = 1_442_695_040_888_963_407;
/// Gray value of the uniform images.
const MID_GRAY: u8 = 128;

/// Deterministic 8-bit noise.
fn noise(len: usize, seed: u64) -> Vec<u8> {
    let mut s = seed;
    (0..len)
        .map(|_| {
            s = s.wrapping_mul(LCG_MUL).wrapping_add(LCG_INC);
            (s >> 56) as u8
        })
        .collect()
}

/// The seeded fixture model (fixed 128 x 160 input) in an extractor.
fn fixture_extractor(cfg: ExtractConfig) -> (Fixture, Extractor) {
    let f = Fixture::seeded();
    let p = f.manifest.padded_size;
    let model = Model::from_path(f.model_path(), ModelConfig::new(p.height, p.width)).unwrap();
    (f, Extractor::new(model, cfg).unwrap())
}

/// The shipped model, from its file (checked against `SHA256SUMS`), for an image size.
fn shipped_extractor(width: usize, height: usize, cfg: ExtractConfig) -> Extractor {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../runtime-std/models/liftfeat.onnx");
    let model = Model::from_path(path, ModelConfig::for_image(width, height)).unwrap();
    Extractor::new(model, cfg).unwrap()
}

/// Every keypoint inside the image, descriptors unit length, normals finite.
fn assert_well_formed(f: &Features, width: usize, height: usize) {
    assert_eq!(
        (f.image_size().width, f.image_size().height),
        (width, height)
    );
    for kp in f.keypoints() {
        assert!(
            kp.x >= 0.0 && kp.x < width as f32,
            "{kp:?} outside {width}x{height}"
        );
        assert!(
            kp.y >= 0.0 && kp.y < height as f32,
            "{kp:?} outside {width}x{height}"
        );
        assert!(kp.score > 0.0 && kp.score <= 1.0, "{kp:?}");
    }
    for d in f.descriptors().chunks_exact(DESCRIPTOR_DIM) {
        let norm = d.iter().map(|v| v * v).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < NORM_TOL, "descriptor norm {norm}");
    }
    assert!(f.normals().iter().all(|v| v.is_finite()));
    assert_eq!(f.empty_reason().is_some(), f.is_empty());
}

#[test]
fn uniform_images_give_no_keypoints_with_a_reason() {
    let (_, mut ex) = fixture_extractor(ExtractConfig::reference());
    for value in [0u8, MID_GRAY, u8::MAX] {
        let px = vec![value; 160 * 120];
        let f = ex
            .extract(&ImageView::gray(&px, 160, 120).unwrap())
            .unwrap();
        assert!(f.is_empty(), "gray {value}: {} keypoints", f.len());
        assert_eq!(f.empty_reason(), Some(EmptyReason::UniformImage));
        assert_eq!(f.detected(), 0);
    }
    // Colour with equal channel means is uniform to the gray network input too.
    let px: Vec<u8> = [30u8, 60, 90].repeat(40 * 30);
    let f = ex.extract(&ImageView::rgb(&px, 40, 30).unwrap()).unwrap();
    assert_eq!(f.empty_reason(), Some(EmptyReason::UniformImage));
}

#[test]
fn one_differing_pixel_is_not_uniform() {
    let (_, mut ex) = fixture_extractor(ExtractConfig::reference().with_top_k(Some(TOP_K)));
    let mut px = vec![MID_GRAY; 160 * 120];
    px[60 * 160 + 80] = 0;
    let f = ex
        .extract(&ImageView::gray(&px, 160, 120).unwrap())
        .unwrap();
    assert_ne!(f.empty_reason(), Some(EmptyReason::UniformImage));
    assert_well_formed(&f, 160, 120);
}

#[test]
fn pure_noise_is_processed_normally_and_deterministically() {
    let (_, mut ex) = fixture_extractor(ExtractConfig::reference().with_top_k(Some(TOP_K)));
    let px = noise(160 * 120, 1);
    let view = ImageView::gray(&px, 160, 120).unwrap();
    let a = ex.extract(&view).unwrap();
    assert_well_formed(&a, 160, 120);
    assert!(a.len() <= TOP_K);
    assert_eq!(a, ex.extract(&view).unwrap(), "same noise, same features");
}

#[test]
fn images_below_one_cell_give_no_keypoints() {
    let (_, mut ex) = fixture_extractor(ExtractConfig::reference());
    for (w, h) in [
        (1, 1),
        (MIN_IMAGE_SIDE - 1, 100),
        (100, MIN_IMAGE_SIDE - 1),
        (2, 3),
    ] {
        let px = noise(w * h, 2);
        let f = ex.extract(&ImageView::gray(&px, w, h).unwrap()).unwrap();
        assert_eq!(f.empty_reason(), Some(EmptyReason::TooSmall), "{w}x{h}");
        assert!(f.is_empty());
    }
}

#[test]
fn tiny_images_are_padded_and_keep_keypoints_inside() {
    let (f, mut ex) = fixture_extractor(ExtractConfig::reference());
    let left = Image::open(f.image_path("left"), DEFAULT_MAX_PIXELS).unwrap();
    for (w, h) in [(8, 8), (31, 17), (17, 31)] {
        // A crop of the textured fixture image, so the network sees structure.
        let crop: Vec<u8> = (0..h)
            .flat_map(|y| left.as_bytes()[(y + 40) * left.width() * 3 + 60 * 3..][..w * 3].to_vec())
            .collect();
        let feats = ex.extract(&ImageView::rgb(&crop, w, h).unwrap()).unwrap();
        assert_well_formed(&feats, w, h);
    }
}

#[test]
fn extreme_aspect_ratios_fit_or_pad_without_tract_errors() {
    // With the fixed 128 x 160 fixture model: scaled into it (Fit) ...
    let (_, mut ex) = fixture_extractor(ExtractConfig::reference().with_resize(ResizeMode::Fit));
    for (w, h) in [(4096, 8), (8, 2048)] {
        let px = noise(w * h, 3);
        let f = ex.extract(&ImageView::gray(&px, w, h).unwrap()).unwrap();
        assert_well_formed(&f, w, h);
    }
    // ... or refused in Pad mode with the error that says how to fit it.
    let (_, mut ex) = fixture_extractor(ExtractConfig::reference());
    let px = noise(4096 * 8, 3);
    let err = ex
        .extract(&ImageView::gray(&px, 4096, 8).unwrap())
        .unwrap_err();
    assert!(
        matches!(err, liftfeat::Error::ImageDoesNotFit { .. }),
        "{err}"
    );
}

#[test]
fn extreme_aspect_ratios_run_at_full_size_on_the_shipped_model() {
    // Networks on 32k and 16k pixels: about two minutes under qemu, so
    // there only with LIFTFEAT_SLOW_TESTS=1 (the Fit and Pad paths of these
    // shapes, in the test above, stay on).
    if !slow_tests("extreme_aspect_ratios_run_at_full_size_on_the_shipped_model") {
        return;
    }
    for (w, h) in [(4096, 8), (8, 2048)] {
        let mut ex = shipped_extractor(w, h, ExtractConfig::reference().with_top_k(Some(TOP_K)));
        let px = noise(w * h, 4);
        let f = ex.extract(&ImageView::gray(&px, w, h).unwrap()).unwrap();
        assert_well_formed(&f, w, h);
    }
}
