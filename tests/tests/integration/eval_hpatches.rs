//! The HPatches layout reader and the homography metrics against values
//! computed by hand, on a tiny layout written into a temporary folder.
// Test helpers fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use std::path::{Path, PathBuf};

use liftfeat::eval::hpatches::{read_matrix, write_matrix};
use liftfeat::eval::{
    corner_error, read_hpatches, HomographyAccuracy, SequenceKind, MHA_THRESHOLDS_PX,
};
use liftfeat::Error;

const IDENTITY: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("liftfeat-eval-hp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A 2x2 gray image file (its content does not matter to the reader).
fn touch_image(path: &Path) {
    image::GrayImage::from_raw(2, 2, vec![0, 64, 128, 255])
        .unwrap()
        .save(path)
        .unwrap();
}

fn translation(dx: f64, dy: f64) -> [[f64; 3]; 3] {
    [[1.0, 0.0, dx], [0.0, 1.0, dy], [0.0, 0.0, 1.0]]
}

#[test]
fn reader_finds_every_pair_with_image_and_homography() {
    let dir = scratch("layout");
    let (i_seq, v_seq) = (dir.join("i_lamp"), dir.join("v_wall"));
    for d in [&i_seq, &v_seq, &dir.join("other")] {
        std::fs::create_dir_all(d).unwrap();
    }
    std::fs::write(dir.join("i_not_a_folder"), "x").unwrap();
    for name in ["1.png", "2.png", "3.jpg", "5.png"] {
        touch_image(&i_seq.join(name));
    }
    write_matrix(&i_seq.join("H_1_2"), &translation(1.5, -2.0)).unwrap();
    write_matrix(&i_seq.join("H_1_3"), &IDENTITY).unwrap();
    // H_1_4 without image 4, image 5 without H_1_5: both skipped.
    write_matrix(&i_seq.join("H_1_4"), &IDENTITY).unwrap();
    touch_image(&v_seq.join("1.ppm"));
    touch_image(&v_seq.join("6.ppm"));
    std::fs::write(v_seq.join("H_1_6"), "2 0 0\n0 2 0\n0 0 1\n").unwrap();

    let seqs = read_hpatches(&dir).unwrap();
    let names: Vec<&str> = seqs.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["i_lamp", "v_wall"]);
    assert_eq!(seqs[0].kind, SequenceKind::Illumination);
    assert_eq!(seqs[1].kind, SequenceKind::Viewpoint);
    assert_eq!(seqs[0].reference, i_seq.join("1.png"));
    let idx: Vec<usize> = seqs[0].pairs.iter().map(|p| p.index).collect();
    assert_eq!(idx, [2, 3]);
    assert_eq!(seqs[0].pairs[1].image, i_seq.join("3.jpg"));
    assert_eq!(seqs[0].pairs[0].h_gt, translation(1.5, -2.0));
    assert_eq!(seqs[1].pairs.len(), 1);
    assert_eq!(seqs[1].pairs[0].h_gt[0][0], 2.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn reader_errors_say_what_is_missing() {
    let dir = scratch("errors");
    let e = read_hpatches(&dir).unwrap_err().to_string();
    assert!(e.contains("i_* or v_*"), "{e}");
    let seq = dir.join("v_x");
    std::fs::create_dir_all(&seq).unwrap();
    touch_image(&seq.join("2.png"));
    let e = read_hpatches(&dir).unwrap_err().to_string();
    assert!(e.contains("no image 1"), "{e}");
    touch_image(&seq.join("1.png"));
    std::fs::write(seq.join("H_1_2"), "1 0 0 0 1 0 0 0").unwrap();
    let e = read_hpatches(&dir).unwrap_err();
    assert!(matches!(e, Error::EvalData { .. }), "{e:?}");
    assert!(e.to_string().contains("expected 9 numbers, found 8"), "{e}");
    std::fs::write(seq.join("H_1_2"), "1 0 0 0 1 0 0 0 nan").unwrap();
    assert!(read_hpatches(&dir)
        .unwrap_err()
        .to_string()
        .contains("finite"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn matrix_files_round_trip() {
    let dir = scratch("matrix");
    let h = [[0.9, 0.01, 12.5], [-0.02, 1.1, -3.25], [1e-4, -2e-5, 1.0]];
    write_matrix(&dir.join("H"), &h).unwrap();
    assert_eq!(read_matrix(&dir.join("H")).unwrap(), h);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn corner_error_of_a_shift_is_its_length() {
    // Every corner moves by (3, 4): 5 px.
    let e = corner_error(&translation(3.0, 4.0), &IDENTITY, 640.0, 480.0);
    assert!((e - 5.0).abs() < 1e-12, "{e}");
    assert_eq!(corner_error(&IDENTITY, &IDENTITY, 640.0, 480.0), 0.0);
}

#[test]
fn corner_error_of_a_scaling_by_hand() {
    // Image 4x2 scaled by 2: corner errors 0, 4, sqrt(20), 2.
    let scale = [[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 1.0]];
    let expected = (0.0 + 4.0 + 20f64.sqrt() + 2.0) / 4.0;
    let e = corner_error(&scale, &IDENTITY, 4.0, 2.0);
    assert!((e - expected).abs() < 1e-12, "{e} vs {expected}");
    // The same with a projective ground truth: homogeneous scale does not matter.
    let gt_scaled = IDENTITY.map(|r| r.map(|v| v * 7.0));
    assert!((corner_error(&scale, &gt_scaled, 4.0, 2.0) - expected).abs() < 1e-12);
}

#[test]
fn degenerate_estimates_are_failures() {
    let zero = [[0.0; 3]; 3];
    assert_eq!(corner_error(&zero, &IDENTITY, 10.0, 10.0), f64::INFINITY);
    let nan = [[f64::NAN; 3]; 3];
    assert_eq!(corner_error(&nan, &IDENTITY, 10.0, 10.0), f64::INFINITY);
    // A corner mapped to the line at infinity.
    let horizon = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.1, 0.0, -1.0]];
    assert_eq!(corner_error(&horizon, &IDENTITY, 10.0, 10.0), f64::INFINITY);
}

#[test]
fn mha_is_split_by_kind_and_counts_failures() {
    let mut acc = HomographyAccuracy::new();
    for e in [1.0, 4.0, 6.0, f64::INFINITY] {
        acc.push(SequenceKind::Illumination, e);
    }
    for e in [2.0, 8.0] {
        acc.push(SequenceKind::Viewpoint, e);
    }
    let i = Some(SequenceKind::Illumination);
    let v = Some(SequenceKind::Viewpoint);
    let at = |kind, t| acc.mha(kind, t).unwrap();
    assert_eq!(MHA_THRESHOLDS_PX.map(|t| at(i, t)), [0.25, 0.5, 0.75]);
    assert_eq!(MHA_THRESHOLDS_PX.map(|t| at(v, t)), [0.5, 0.5, 0.5]);
    assert_eq!(at(None, 5.0), 3.0 / 6.0);
    // An error exactly at the threshold counts as accurate.
    assert_eq!(at(i, 4.0), 0.5);
    assert_eq!(acc.count(None), 6);
    assert_eq!(HomographyAccuracy::new().mha(None, 3.0), None);
}
