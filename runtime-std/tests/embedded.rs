//! The embedded default model loads at any padded size and finds keypoints
//! on the committed demo pair.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use liftfeat::{
    ExtractConfig, Extractor, Image, MatchOptions, Matcher, Model, ModelConfig, DEFAULT_MAX_PIXELS,
};

fn image(side: &str) -> Image {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!(
        "../tests/data/images/oakd_bedroom_chair_{side}_160x120.png"
    ));
    Image::open(p, DEFAULT_MAX_PIXELS).unwrap()
}

#[test]
fn embedded_model_runs_at_the_demo_size_and_another() {
    let (a, b) = (image("left"), image("right"));
    let model = Model::embedded(ModelConfig::for_image(a.width(), a.height())).unwrap();
    let mut ex = Extractor::new(model, ExtractConfig::new()).unwrap();
    let (fa, fb) = (ex.extract(&a).unwrap(), ex.extract(&b).unwrap());
    assert!(!fa.is_empty() && !fb.is_empty());
    let m = Matcher::new(MatchOptions::new())
        .unwrap()
        .match_features(&fa, &fb)
        .unwrap();
    assert!(!m.is_empty());
    // The same graph pinned to another size (its input is dynamic).
    assert!(Model::embedded(ModelConfig::new(64, 96)).is_ok());
}

/// Keypoints of the left demo image with `config`.
fn left_keypoints(config: ExtractConfig) -> Vec<liftfeat::Keypoint> {
    let a = image("left");
    let model = Model::embedded(ModelConfig::for_image(a.width(), a.height())).unwrap();
    let mut ex = Extractor::new(model, config).unwrap();
    ex.extract(&a).unwrap().keypoints().to_vec()
}

#[test]
fn users_defaults_drop_border_keypoints_and_refine_positions_the_reference_does_not() {
    let (w, h) = (160.0f32, 120.0f32);
    let near_border = |k: &liftfeat::Keypoint, margin: f32| {
        k.x < margin || k.y < margin || k.x > w - 1.0 - margin || k.y > h - 1.0 - margin
    };
    let reference = left_keypoints(ExtractConfig::reference());
    // The network fires along the border of this image (the zero padding).
    assert!(reference.iter().any(|k| near_border(k, 1.0)));
    assert!(reference
        .iter()
        .all(|k| k.x.fract() == 0.0 && k.y.fract() == 0.0));

    let users = left_keypoints(ExtractConfig::new());
    assert!(!users.is_empty());
    // Within half a pixel of the margin at most: refinement moves a peak by
    // up to half a pixel.
    let margin = liftfeat::USER_BORDER as f32 - 0.5;
    assert!(users.iter().all(|k| !near_border(k, margin)), "{users:?}");
    assert!(users
        .iter()
        .any(|k| k.x.fract() != 0.0 || k.y.fract() != 0.0));
    // The border margin only removes keypoints; refinement only moves them.
    assert!(users.len() < reference.len());
}

#[test]
fn the_library_refuses_a_pytorch_checkpoint_with_the_export_command() {
    let err = Model::from_bytes(b"PK\x03\x04archive/data.pkl", ModelConfig::new(64, 64))
        .expect_err("a zip archive is no ONNX model");
    let text = err.to_string();
    assert!(
        text.contains("PyTorch checkpoint") && text.contains("python -m tools.liftfeat.export"),
        "{text}"
    );
}
