//! Configuration, buffer sizes and every error `detect` can return.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use liftfeat_core::detect::{
    detect, scratch_len, DetectConfig, DetectMode, PeakTies, SubPixel, DEFAULT_NMS_RADIUS,
    DEFAULT_THRESHOLD, MAX_NMS_RADIUS, REFERENCE_TOP_K,
};
use liftfeat_core::error::{CapacityError, ConfigError, Error, ShapeError};
use liftfeat_core::view::{GridSize, Logits, LogitsView};
use liftfeat_core::{Keypoint, KEYPOINT_CHANNELS};

#[test]
fn default_is_the_reference_extractor() {
    let cfg = DetectConfig::default();
    assert_eq!(cfg.threshold, 0.1);
    assert_eq!(cfg.nms_radius, 2);
    assert_eq!(cfg.mode, DetectMode::Parity);
    assert_eq!(
        (DEFAULT_THRESHOLD, DEFAULT_NMS_RADIUS, REFERENCE_TOP_K),
        (0.1, 2, 4096)
    );
    assert_eq!(cfg, DetectConfig::new());
    assert!(cfg.validate().is_ok());
}

#[test]
fn builders_set_one_field_each() {
    let cfg = DetectConfig::new()
        .with_threshold(0.3)
        .with_nms_radius(4)
        .with_mode(DetectMode::TopK(7));
    assert_eq!(
        cfg,
        DetectConfig {
            threshold: 0.3,
            nms_radius: 4,
            border: 0,
            subpixel: SubPixel::Off,
            ties: PeakTies::Keep,
            mode: DetectMode::TopK(7)
        }
    );
}

#[test]
fn threshold_must_be_finite_and_in_zero_one() {
    let bad = ConfigError {
        field: "DetectConfig::threshold",
        requirement: "finite and in [0, 1)",
    };
    for t in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -1e-9, 1.0, 1.5] {
        assert_eq!(
            DetectConfig::new().with_threshold(t).validate(),
            Err(bad),
            "threshold {t}"
        );
    }
    for t in [0.0, 1e-30, 0.5, 0.999_999] {
        assert_eq!(
            DetectConfig::new().with_threshold(t).validate(),
            Ok(()),
            "threshold {t}"
        );
    }
}

#[test]
fn radius_is_bounded() {
    assert!(DetectConfig::new()
        .with_nms_radius(MAX_NMS_RADIUS)
        .validate()
        .is_ok());
    let err = DetectConfig::new()
        .with_nms_radius(MAX_NMS_RADIUS + 1)
        .validate()
        .unwrap_err();
    assert_eq!(err.field, "DetectConfig::nms_radius");
}

#[test]
fn scratch_grows_with_width_and_radius_not_height() {
    let cfg = |r| DetectConfig::new().with_nms_radius(r);
    // Documented: (ring rows * 65 + 4) * cell columns, ring rows = min(2 ceil(r / 8) + 1, height).
    let floats = |ring_rows: usize| (ring_rows * KEYPOINT_CHANNELS + 4) * 80;
    assert_eq!(scratch_len(GridSize::new(60, 80), &cfg(2)), floats(3));
    assert_eq!(scratch_len(GridSize::new(600, 80), &cfg(2)), floats(3));
    assert_eq!(scratch_len(GridSize::new(60, 80), &cfg(0)), floats(1));
    assert_eq!(scratch_len(GridSize::new(60, 80), &cfg(8)), floats(3));
    assert_eq!(scratch_len(GridSize::new(60, 80), &cfg(9)), floats(5));
    // Never more rows than the grid has.
    assert_eq!(scratch_len(GridSize::new(1, 80), &cfg(9)), floats(1));
    assert_eq!(
        scratch_len(GridSize::new(usize::MAX, usize::MAX), &cfg(2)),
        usize::MAX
    );
}

fn zeros(cells: GridSize) -> Vec<f32> {
    vec![0.0; KEYPOINT_CHANNELS * cells.height * cells.width]
}

#[test]
fn every_error_is_reported_not_panicked() {
    let cells = GridSize::new(2, 3);
    let data = zeros(cells);
    let logits = Logits::F32(LogitsView::new(&data, cells).unwrap());
    let valid = GridSize::new(16, 24);
    let cfg = DetectConfig::new();
    let need = scratch_len(cells, &cfg);
    let mut scratch = vec![0.0; need];
    let mut out = [Keypoint::default(); 8];

    let short = detect(&logits, valid, &cfg, &mut scratch[..need - 1], &mut out);
    let expected = CapacityError {
        what: "detect scratch",
        needed: need,
        capacity: need - 1,
    };
    assert_eq!(short, Err(Error::Capacity(expected)));

    let bad_cfg = cfg.with_threshold(f32::NAN);
    assert!(matches!(
        detect(&logits, valid, &bad_cfg, &mut scratch, &mut out),
        Err(Error::Config(_))
    ));

    let too_wide = GridSize::new(16, 25);
    let err = detect(&logits, too_wide, &cfg, &mut scratch, &mut out).unwrap_err();
    assert!(
        matches!(
            err,
            Error::Shape(ShapeError {
                expected: 24,
                actual: 25,
                ..
            })
        ),
        "{err:?}"
    );
    let too_high = GridSize::new(17, 24);
    let err = detect(&logits, too_high, &cfg, &mut scratch, &mut out).unwrap_err();
    assert!(
        matches!(
            err,
            Error::Shape(ShapeError {
                expected: 16,
                actual: 17,
                ..
            })
        ),
        "{err:?}"
    );

    let top9 = cfg.with_mode(DetectMode::TopK(9));
    let expected = CapacityError {
        what: "keypoints (top-k)",
        needed: 9,
        capacity: 8,
    };
    assert_eq!(
        detect(&logits, valid, &top9, &mut scratch, &mut out),
        Err(Error::Capacity(expected))
    );
}

#[test]
fn empty_valid_region_and_k_zero_give_nothing() {
    let cells = GridSize::new(1, 1);
    let mut data = zeros(cells);
    data[0] = 10.0;
    let logits = Logits::F32(LogitsView::new(&data, cells).unwrap());
    let mut scratch = vec![0.0; scratch_len(cells, &DetectConfig::new())];
    let mut none: [Keypoint; 0] = [];
    for valid in [
        GridSize::new(0, 8),
        GridSize::new(8, 0),
        GridSize::new(0, 0),
    ] {
        assert_eq!(
            detect(
                &logits,
                valid,
                &DetectConfig::new(),
                &mut scratch,
                &mut none
            ),
            Ok(0)
        );
    }
    let k0 = DetectConfig::new().with_mode(DetectMode::TopK(0));
    assert_eq!(
        detect(&logits, GridSize::new(8, 8), &k0, &mut scratch, &mut none),
        Ok(0)
    );
    // Parity with room for nothing but one keypoint present: an error, not a truncation.
    let err = detect(
        &logits,
        GridSize::new(8, 8),
        &DetectConfig::new(),
        &mut scratch,
        &mut none,
    );
    assert_eq!(
        err,
        Err(Error::Capacity(CapacityError {
            what: "keypoints",
            needed: 1,
            capacity: 0
        }))
    );
}
