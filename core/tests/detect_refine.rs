//! Border margin and sub-pixel refinement, specified on small score pictures.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod detect_support;

use detect_support::{logits_from_ascii, positions, reference_detect, run_f32, ASCII_UNIT};
use liftfeat_core::detect::{DetectConfig, PeakTies, SubPixel, USER_BORDER};
use liftfeat_core::view::GridSize;

/// Every digit passes, `'.'` does not.
const BELOW_ALL_LEVELS: f32 = 0.5 * ASCII_UNIT;
/// Tolerance of a refined coordinate against its closed form.
const OFFSET_TOLERANCE: f32 = 1e-3;

/// `rows` empty pixel rows, 16 wide.
fn blank(rows: usize) -> Vec<String> {
    vec![".".repeat(16); rows]
}

fn config() -> DetectConfig {
    DetectConfig::new()
        .with_threshold(BELOW_ALL_LEVELS)
        .with_nms_radius(1)
}

/// One peak per row band, at the corners and the middle of a 16 x 16 image.
const CORNERS_AND_CENTRE: [&str; 16] = [
    "9..............9", //
    "................", //
    "................", //
    "................", //
    "................", //
    "................", //
    "................", //
    "........9.......", //
    "................", //
    "................", //
    "................", //
    "................", //
    "................", //
    "................", //
    "................", //
    "9..............9",
];

#[test]
fn the_reference_keeps_border_peaks() {
    let (data, cells) = logits_from_ascii(&CORNERS_AND_CENTRE);
    let valid = GridSize::new(16, 16);
    let got = run_f32(&data, cells, valid, &config());
    assert_eq!(positions(&got).len(), 5);
}

#[test]
fn a_border_margin_drops_the_peaks_near_the_edge_only() {
    let (data, cells) = logits_from_ascii(&CORNERS_AND_CENTRE);
    let valid = GridSize::new(16, 16);
    let cfg = config().with_border(USER_BORDER);
    let got = run_f32(&data, cells, valid, &cfg);
    assert_eq!(positions(&got), vec![(8, 7)]);
    assert_eq!(got, reference_detect(&data, cells, valid, &cfg));
}

#[test]
fn the_margin_is_measured_from_the_valid_image_not_the_padding() {
    let (data, cells) = logits_from_ascii(&CORNERS_AND_CENTRE);
    // The centre peak (8, 7) is 3 px from the right edge of a 12 px wide image.
    let valid = GridSize::new(16, 12);
    let got = run_f32(&data, cells, valid, &config().with_border(3));
    assert_eq!(positions(&got), vec![(8, 7)]);
    let got = run_f32(&data, cells, valid, &config().with_border(4));
    assert!(got.is_empty(), "{got:?}");
}

#[test]
fn a_symmetric_peak_stays_on_its_pixel() {
    let mut picture = blank(8);
    picture[3] = "......272.......".into();
    picture[2] = ".......2........".into();
    picture[4] = ".......2........".into();
    let rows: Vec<&str> = picture.iter().map(String::as_str).collect();
    let (data, cells) = logits_from_ascii(&rows);
    let cfg = config().with_subpixel(SubPixel::Quadratic);
    let got = run_f32(&data, cells, GridSize::new(8, 16), &cfg);
    assert_eq!(got.len(), 1, "{got:?}");
    assert_eq!((got[0].x, got[0].y), (7.0, 3.0));
}

#[test]
fn an_asymmetric_peak_moves_to_the_parabola_vertex() {
    // Along x: 2, 6, 4 -> vertex 0.5 (2 - 4) / (2 - 12 + 4) = 1/6 to the right.
    // Along y: 3, 6, 1 -> vertex 0.5 (3 - 1) / (3 - 12 + 1) = -1/8 (upwards).
    let mut picture = blank(8);
    picture[2] = "..........3.....".into();
    picture[3] = ".........264....".into();
    picture[4] = "..........1.....".into();
    let rows: Vec<&str> = picture.iter().map(String::as_str).collect();
    let (data, cells) = logits_from_ascii(&rows);
    let cfg = config().with_subpixel(SubPixel::Quadratic);
    let valid = GridSize::new(8, 16);
    let got = run_f32(&data, cells, valid, &cfg);
    assert_eq!(got.len(), 1, "{got:?}");
    assert!(
        (got[0].x - (10.0 + 1.0 / 6.0)).abs() < OFFSET_TOLERANCE,
        "{got:?}"
    );
    assert!(
        (got[0].y - (3.0 - 0.125)).abs() < OFFSET_TOLERANCE,
        "{got:?}"
    );
    assert_eq!(got, reference_detect(&data, cells, valid, &cfg));
    // The score is the peak pixel's.
    let whole = run_f32(&data, cells, valid, &config());
    assert_eq!(got[0].score, whole[0].score);
}

#[test]
fn refinement_reads_neighbours_across_cells_even_without_nms() {
    // The peak at x = 7 is the last column of its cell; its right neighbour
    // lies in the next cell, its lower neighbour in the next cell row.
    let mut picture = blank(16);
    picture[7] = "......197.......".into();
    picture[8] = ".......5........".into();
    let rows: Vec<&str> = picture.iter().map(String::as_str).collect();
    let (data, cells) = logits_from_ascii(&rows);
    let cfg = config()
        .with_nms_radius(0)
        .with_threshold(8.5 * ASCII_UNIT)
        .with_subpixel(SubPixel::Quadratic);
    let valid = GridSize::new(16, 16);
    let got = run_f32(&data, cells, valid, &cfg);
    assert_eq!(got, reference_detect(&data, cells, valid, &cfg));
    assert_eq!(got.len(), 1, "{got:?}");
    assert!(got[0].x > 7.0 && got[0].y > 7.0, "{got:?}");
}

/// Two equal neighbours (a saturated plateau) and a lone peak.
const PLATEAU: [&str; 8] = [
    "................", //
    "..99............", //
    "................", //
    "................", //
    "..........9.....", //
    "..........9.....", //
    "................", //
    "................",
];

#[test]
fn ties_keep_every_plateau_pixel_in_the_reference_and_the_first_for_users() {
    let (data, cells) = logits_from_ascii(&PLATEAU);
    let valid = GridSize::new(8, 16);
    let keep = run_f32(&data, cells, valid, &config());
    assert_eq!(positions(&keep), vec![(2, 1), (3, 1), (10, 4), (10, 5)]);
    let first = config().with_ties(PeakTies::First);
    let got = run_f32(&data, cells, valid, &first);
    assert_eq!(positions(&got), vec![(2, 1), (10, 4)]);
    assert_eq!(got, reference_detect(&data, cells, valid, &first));
    // Refinement of the plateau no longer stacks two keypoints on one point.
    let refined = first.with_subpixel(SubPixel::Quadratic);
    let got = run_f32(&data, cells, valid, &refined);
    assert_eq!(got.len(), 2);
    assert_eq!(got, reference_detect(&data, cells, valid, &refined));
}
