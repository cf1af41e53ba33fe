//! Visual odometry on the rendered corridor (`tests/data/vo/rendered`, made
//! by `tools/render`: 12 frames with exact poses) with the trained default
//! model: the rotation of every step must be recovered to within a bound
//! that a pipeline returning no rotation, or a wrong one, cannot meet, and
//! aligning the matches to sub-pixel must lower that error.
// Test helpers fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use std::path::{Path, PathBuf};

use liftfeat::eval::{
    absolute_trajectory_error, read_kitti_poses, relative_pose_error, Alignment, RigidTransform,
};
use liftfeat::geometry::{AlignConfig, Intrinsics, RobustConfig};
use liftfeat::vo::{FrameToFrame, MIN_ALIGNED_MATCHES};
use liftfeat::{
    ExtractConfig, Extractor, Image, MatchOptions, Matcher, Model, ModelConfig, DEFAULT_MAX_PIXELS,
};
use liftfeat_tests::slow_tests;

/// Keypoints per frame: enough for about 500 matches per step here, and
/// fewer than the CLI's 4096 so that matching stays quick in a debug build.
const TOP_K: usize = 1000;
/// Detection threshold: the distilled default model scores this rendered
/// texture low; at the reference 0.1 only about 40 keypoints per frame survive.
const DETECTION_THRESHOLD: f32 = 0.02;
/// Largest accepted mean rotation error per step, degrees (measured: 0.98).
const MAX_RPE_ROTATION_DEG: f64 = 1.5;
/// The mean rotation error must also stay below this fraction of the true
/// mean rotation per step, 3.1 degrees here (a pipeline that never rotates
/// scores 1, one that inverts the rotation 2).
const MAX_RPE_ROTATION_FRACTION: f64 = 0.5;
/// Largest accepted mean translation error per step as a fraction of the
/// mean step length (measured: 0.17; a reversed direction scores 2, no motion 1).
const MAX_RPE_TRANSLATION_FRACTION: f64 = 0.35;
/// Largest accepted ATE (with true step lengths) as a fraction of the path
/// length (measured: 0.05).
const MAX_ATE_FRACTION: f64 = 0.1;
/// With aligned matches the mean rotation error per step must fall below
/// this fraction of the unaligned one (measured with this test's settings
/// on x86_64: see GEOMETRY.md, "Aligned matches for pose").
const MAX_ALIGNED_ROTATION_RATIO: f64 = 0.6;

fn sequence() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/vo/rendered")
}

fn model_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../runtime-std/models/liftfeat.onnx")
}

fn frames(dir: &Path) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    out.sort();
    out
}

fn intrinsics(dir: &Path) -> Intrinsics {
    let text = std::fs::read_to_string(dir.join("intrinsics.txt")).unwrap();
    let v: Vec<f64> = text
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect();
    Intrinsics::new(v[0], v[1], v[2], v[3])
}

/// What one run of the front end over the rendered corridor gives.
struct Run {
    rpe: liftfeat::eval::Rpe,
    ate: f64,
    true_rotation: f64,
    path: f64,
    mean_step: f64,
}

/// Frame-to-frame VO over the rendered corridor, with matches aligned to
/// sub-pixel when `align` is set.
fn run_vo(align: bool) -> Run {
    let dir = sequence();
    let paths = frames(&dir);
    let gt = read_kitti_poses(&dir.join("poses.txt")).unwrap();
    assert_eq!(paths.len(), gt.len());
    let first = Image::open(&paths[0], DEFAULT_MAX_PIXELS).unwrap();
    let input = ModelConfig::for_image(first.width(), first.height());
    let model = Model::from_path(model_path(), input).unwrap();
    let config = ExtractConfig::reference()
        .with_top_k(Some(TOP_K))
        .with_threshold(DETECTION_THRESHOLD);
    let extractor = Extractor::new(model, config).unwrap();
    let matcher = Matcher::new(MatchOptions::new()).unwrap();
    let mut vo = FrameToFrame::new(
        extractor,
        matcher,
        intrinsics(&dir),
        RobustConfig::essential(),
    );
    if align {
        vo = vo.with_alignment(AlignConfig::default()).unwrap();
    }
    let mut estimate: Vec<RigidTransform> = Vec::new();
    for (i, path) in paths.iter().enumerate() {
        let frame = Image::open(path, DEFAULT_MAX_PIXELS).unwrap();
        let length = (i > 0).then(|| gt[i - 1].inverse().compose(&gt[i]).translation_norm());
        let step = vo.push(&frame.view(), length).unwrap();
        assert!(
            i == 0 || step.estimated,
            "step {i}: no pose ({} matches)",
            step.matches
        );
        assert!(
            align || step.aligned == 0,
            "step {i}: aligned without alignment"
        );
        assert!(
            !align || i == 0 || step.aligned >= MIN_ALIGNED_MATCHES,
            "step {i}: {} of {} matches aligned",
            step.aligned,
            step.matches
        );
        estimate.push(step.pose);
    }
    assert_eq!(vo.frames(), paths.len());

    let rpe = relative_pose_error(&estimate, &gt).unwrap();
    let true_rotation = gt
        .windows(2)
        .map(|w| w[0].inverse().compose(&w[1]).rotation_angle_deg())
        .sum::<f64>()
        / (gt.len() - 1) as f64;
    let path: f64 = gt
        .windows(2)
        .map(|w| w[0].inverse().compose(&w[1]).translation_norm())
        .sum();
    let ate = absolute_trajectory_error(&estimate, &gt, Alignment::None)
        .unwrap()
        .rmse;
    println!(
        "align {align}: RPE rotation mean {:.3} deg (true mean step {true_rotation:.3} deg), \
         translation mean {:.4} m, ATE {ate:.4} m over {path:.2} m",
        rpe.rotation_mean_deg, rpe.translation_mean
    );
    let mean_step = path / (gt.len() - 1) as f64;
    Run {
        rpe,
        ate,
        true_rotation,
        path,
        mean_step,
    }
}

#[test]
fn frame_to_frame_vo_recovers_the_rendered_motion() {
    // The VO code is the same on every target; the network's outputs on
    // aarch64 are covered by the parity tests, which stay on under qemu.
    if !slow_tests("frame_to_frame_vo_recovers_the_rendered_motion") {
        return;
    }
    let Run {
        rpe,
        ate,
        true_rotation,
        path,
        mean_step,
    } = run_vo(false);
    assert!(rpe.rotation_mean_deg < MAX_RPE_ROTATION_DEG, "{rpe:?}");
    assert!(
        rpe.rotation_mean_deg < MAX_RPE_ROTATION_FRACTION * true_rotation,
        "{rpe:?} vs true {true_rotation}"
    );
    assert!(
        rpe.translation_mean < MAX_RPE_TRANSLATION_FRACTION * mean_step,
        "{rpe:?} vs step {mean_step}"
    );
    assert!(ate < MAX_ATE_FRACTION * path, "{ate} over {path}");

    // Matches aligned to sub-pixel before the pose.
    let aligned = run_vo(true);
    assert!(
        aligned.rpe.rotation_mean_deg < MAX_ALIGNED_ROTATION_RATIO * rpe.rotation_mean_deg,
        "aligned {:?} vs plain {rpe:?}",
        aligned.rpe
    );
    assert!(
        aligned.ate < ate,
        "ATE aligned {} vs plain {ate}",
        aligned.ate
    );
}
