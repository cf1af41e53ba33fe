//! `liftfeat vo` end to end on a few shifted copies of a demo image: the
//! plumbing (frames, intrinsics file, ground truth, picture, JSON, KITTI
//! output). A planar shift is no 3D scene, so accuracy is tested elsewhere
//! (tests/tests/integration/vo.rs, on the rendered sequence).
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use std::path::{Path, PathBuf};

mod common;
use common::{check_ok, data, liftfeat};

fn demo() -> image::GrayImage {
    let p = data().join("images/oakd_bedroom_chair_left_160x120.png");
    image::open(p).unwrap().to_luma8()
}

fn scratch(name: &str) -> PathBuf {
    common::scratch("vo-cli", name)
}

/// Frames `00000i.png` shifted right by `2 i` pixels, poses 0.1 apart along x.
fn sequence(dir: &Path, frames: u32) {
    let base = demo();
    let (w, h) = base.dimensions();
    let mut poses = String::new();
    for i in 0..frames {
        let shift = 2 * i;
        let frame =
            image::GrayImage::from_fn(w, h, |x, y| *base.get_pixel((x + shift).min(w - 1), y));
        frame.save(dir.join(format!("{i:06}.png"))).unwrap();
        poses += &format!("1 0 0 {} 0 1 0 0 0 0 1 0\n", 0.1 * f64::from(i));
    }
    std::fs::write(dir.join("poses.txt"), poses).unwrap();
    std::fs::write(dir.join("intrinsics.txt"), "120 120 80 60\n").unwrap();
    std::fs::write(dir.join("README.md"), "not a frame\n").unwrap();
}

#[test]
fn vo_writes_trajectory_picture_json_and_poses() {
    let dir = scratch("plumbing");
    sequence(&dir, 4);
    let (png, json, txt) = (dir.join("t.png"), dir.join("t.json"), dir.join("est.txt"));
    let gt = dir.join("poses.txt");
    let out = liftfeat(&[
        "vo".as_ref(),
        dir.as_os_str(),
        "--gt".as_ref(),
        gt.as_os_str(),
        "--out".as_ref(),
        png.as_os_str(),
        "--json".as_ref(),
        json.as_os_str(),
        "--poses".as_ref(),
        txt.as_os_str(),
    ]);
    let stdout = check_ok(&out);
    assert!(
        stdout.contains("4 frames 160x120") && stdout.contains("ATE RMSE"),
        "{stdout}"
    );
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let frames = report["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 4);
    assert_eq!(report["intrinsics"][0], 120.0);
    assert_eq!(report["epipolar_px"], 1.0);
    assert_eq!(report["scoring"], "msac");
    assert_eq!(report["align"], false);
    assert_eq!(report["scale_from_gt"], true);
    // Ground-truth step lengths: every estimated step is 0.1 long.
    for pair in frames.windows(2) {
        let pos = |f: &serde_json::Value| [3, 7, 11].map(|i| f["pose"][i].as_f64().unwrap());
        let (a, b) = (pos(&pair[0]), pos(&pair[1]));
        let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
        assert!((d - 0.1).abs() < 1e-9, "step {d}");
    }
    assert!(report["metrics"]["ate_rmse"].as_f64().unwrap().is_finite());
    assert_eq!(std::fs::read_to_string(&txt).unwrap().lines().count(), 4);
    let picture = image::open(&png).unwrap();
    assert_eq!((picture.width(), picture.height()), (640, 480));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn vo_needs_intrinsics_and_enough_poses() {
    let dir = scratch("errors");
    sequence(&dir, 3);
    std::fs::remove_file(dir.join("intrinsics.txt")).unwrap();
    let run = |extra: &[&str]| {
        let mut args: Vec<&std::ffi::OsStr> = vec!["vo".as_ref(), dir.as_os_str()];
        args.extend(extra.iter().map(|a| std::ffi::OsStr::new(*a)));
        let out = liftfeat(&args);
        assert!(!out.status.success());
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let e = run(&[]);
    assert!(e.contains("intrinsics"), "{e}");
    let short = dir.join("short.txt");
    std::fs::write(&short, "1 0 0 0 0 1 0 0 0 0 1 0\n").unwrap();
    let e = run(&[
        "--intrinsics",
        "120,120,80,60",
        "--gt",
        short.to_str().unwrap(),
    ]);
    assert!(e.contains("1 poses for 3 frames"), "{e}");
    let e = run(&["--intrinsics", "120,120,80"]);
    assert!(e.contains("expected 4 numbers"), "{e}");
    for bad in ["0", "-1", "nan", "inf"] {
        let flag = format!("--epipolar-px={bad}");
        let e = run(&["--intrinsics", "120,120,80,60", &flag]);
        assert!(e.contains("positive number of pixels"), "{bad}: {e}");
    }
    let e = run(&["--intrinsics", "120,120,80,60", "--epipolar-px", "one"]);
    assert!(e.contains("`one`"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Inliers per frame of `liftfeat vo DIR --epipolar-px PX` (JSON).
fn inliers_at(dir: &Path, px: &str) -> Vec<u64> {
    let json = dir.join(format!("t{px}.json"));
    let out = liftfeat(&[
        "vo".as_ref(),
        dir.as_os_str(),
        "--epipolar-px".as_ref(),
        px.as_ref(),
        "--json".as_ref(),
        json.as_os_str(),
    ]);
    check_ok(&out);
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(
        report["epipolar_px"].as_f64().unwrap(),
        px.parse::<f64>().unwrap()
    );
    let frames = report["frames"].as_array().unwrap();
    frames
        .iter()
        .map(|f| f["inliers"].as_u64().unwrap())
        .collect()
}

#[test]
fn the_epipolar_threshold_reaches_the_estimator() {
    let dir = scratch("threshold");
    sequence(&dir, 3);
    let (tight, wide) = (inliers_at(&dir, "0.05"), inliers_at(&dir, "8"));
    let total = |v: &[u64]| v.iter().sum::<u64>();
    assert!(
        total(&wide) > total(&tight),
        "0.05 px: {tight:?}, 8 px: {wide:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn vo_align_aligns_the_matches_and_says_so() {
    let dir = scratch("align");
    sequence(&dir, 3);
    let json = dir.join("t.json");
    let out = liftfeat(&[
        "vo".as_ref(),
        dir.as_os_str(),
        "--align".as_ref(),
        "--json".as_ref(),
        json.as_os_str(),
    ]);
    let stdout = check_ok(&out);
    assert!(
        stdout.contains("aligned to sub-pixel (--align)"),
        "{stdout}"
    );
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(report["align"], true);
    let frames = report["frames"].as_array().unwrap();
    assert_eq!(frames[0]["aligned"], 0);
    for f in &frames[1..] {
        let (aligned, matches) = (
            f["aligned"].as_u64().unwrap(),
            f["matches"].as_u64().unwrap(),
        );
        // A pure 2 px shift: about half align (flat patches do not; measured 42 of 85).
        assert!(4 * aligned > matches && aligned <= matches, "{f}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
