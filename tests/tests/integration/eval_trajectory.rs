//! KITTI pose files and the trajectory metrics (ATE, RPE) against values
//! computed by hand.
// Test helpers fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use std::path::PathBuf;

use liftfeat::eval::kitti::{format_kitti_poses, parse_kitti_poses};
use liftfeat::eval::{
    absolute_trajectory_error, read_kitti_poses, relative_pose_error, write_kitti_poses, Alignment,
    RigidTransform,
};
use liftfeat::geometry::trajectory::umeyama;

/// Rotation by `deg` degrees about the y axis (a turn of a ground robot).
fn rot_y(deg: f64) -> [[f64; 3]; 3] {
    let (s, c) = deg.to_radians().sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

/// A curved trajectory: 1 unit forward and 5 degrees of turn per frame.
fn curve(frames: usize) -> Vec<RigidTransform> {
    let step = RigidTransform::new(rot_y(5.0), [0.0, 0.0, 1.0]);
    let mut pose = RigidTransform::IDENTITY;
    let mut out = vec![pose];
    for _ in 1..frames {
        pose = pose.compose(&step);
        out.push(pose);
    }
    out
}

#[test]
fn kitti_files_round_trip_and_reject_bad_lines() {
    let dir = std::env::temp_dir().join(format!("liftfeat-eval-kitti-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let poses = curve(4);
    let file = dir.join("poses.txt");
    write_kitti_poses(&file, &poses).unwrap();
    assert_eq!(read_kitti_poses(&file).unwrap(), poses);
    assert_eq!(format_kitti_poses(&poses).lines().count(), 4);
    std::fs::remove_dir_all(&dir).unwrap();

    let origin = PathBuf::from("gt.txt");
    let good = "1 0 0 0 0 1 0 0 0 0 1 0\n";
    let first = parse_kitti_poses(good, &origin).unwrap();
    assert_eq!(first, [RigidTransform::IDENTITY]);
    let e = parse_kitti_poses(&format!("{good}1 0 0 0 0 1 0 0 0 0 1\n"), &origin)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("line 2") && e.contains("expected 12 numbers, found 11"),
        "{e}"
    );
    let e = parse_kitti_poses("", &origin).unwrap_err().to_string();
    assert!(e.contains("no pose"), "{e}");
}

#[test]
fn ate_without_alignment_by_hand() {
    let gt = vec![
        RigidTransform::IDENTITY,
        RigidTransform::new(rot_y(0.0), [1.0, 0.0, 0.0]),
    ];
    // Position errors 3 and 4: RMSE sqrt((9 + 16) / 2), mean 3.5, max 4.
    let est = vec![
        RigidTransform::new(rot_y(0.0), [0.0, 0.0, 3.0]),
        RigidTransform::new(rot_y(0.0), [1.0, 4.0, 0.0]),
    ];
    let ate = absolute_trajectory_error(&est, &gt, Alignment::None).unwrap();
    assert!((ate.rmse - 12.5f64.sqrt()).abs() < 1e-12, "{ate:?}");
    assert!((ate.mean - 3.5).abs() < 1e-12 && (ate.max - 4.0).abs() < 1e-12);
}

#[test]
fn alignment_removes_a_rigid_motion_and_a_scale() {
    let gt = curve(12);
    let world = RigidTransform::new(rot_y(30.0), [5.0, -1.0, 2.0]);
    let moved: Vec<RigidTransform> = gt.iter().map(|p| world.compose(p)).collect();
    let unaligned = absolute_trajectory_error(&moved, &gt, Alignment::None).unwrap();
    assert!(unaligned.rmse > 1.0, "{unaligned:?}");
    let rigid = absolute_trajectory_error(&moved, &gt, Alignment::Rigid).unwrap();
    assert!(rigid.rmse < 1e-9, "{rigid:?}");
    // The alignment is the inverse of the applied motion.
    let back = rigid.alignment.compose(&world);
    assert!(back.rotation_angle_deg() < 1e-6 && back.translation_norm() < 1e-9);

    // Twice the size: only the similarity alignment removes it, with scale 1/2.
    let scaled: Vec<RigidTransform> = moved
        .iter()
        .map(|p| RigidTransform::new(p.r, p.t.map(|v| 2.0 * v)))
        .collect();
    let rigid = absolute_trajectory_error(&scaled, &gt, Alignment::Rigid).unwrap();
    assert!(rigid.rmse > 1.0, "{rigid:?}");
    let sim = absolute_trajectory_error(&scaled, &gt, Alignment::Similarity).unwrap();
    assert!(sim.rmse < 1e-9 && (sim.scale - 0.5).abs() < 1e-9, "{sim:?}");
}

#[test]
fn umeyama_keeps_a_proper_rotation_for_mirrored_points() {
    // Mirrored in x: the best proper rotation is not the mirror (det stays 1).
    let src = [
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 1.0, 1.0],
    ];
    let dst = src.map(|p| [-p[0], p[1], p[2]]);
    let (t, _) = umeyama(&src, &dst, false).unwrap();
    assert!(t.rotation_defect() < 1e-9, "{t:?}");
    assert!(umeyama(&src, &dst[..2], false).is_err());
    assert!(umeyama(&[[f64::NAN; 3]], &[[0.0; 3]], false).is_err());
}

#[test]
fn rpe_by_hand() {
    let gt = curve(4);
    // The second step turns 2 degrees more than the truth, nothing else.
    let extra = RigidTransform::new(rot_y(2.0), [0.0; 3]);
    let mut est = gt.clone();
    for p in est.iter_mut().skip(2) {
        *p = gt[1].compose(&extra).compose(&gt[1].inverse().compose(p));
    }
    let rpe = relative_pose_error(&est, &gt).unwrap();
    assert_eq!(rpe.steps, 3);
    // Rotation errors 0, 2, 0 degrees.
    assert!((rpe.rotation_max_deg - 2.0).abs() < 1e-9, "{rpe:?}");
    assert!((rpe.rotation_mean_deg - 2.0 / 3.0).abs() < 1e-9, "{rpe:?}");
    assert!(
        (rpe.rotation_rmse_deg - (4.0f64 / 3.0).sqrt()).abs() < 1e-9,
        "{rpe:?}"
    );
    // The second step's end lands 2 degrees off the 1-unit step: |2 sin(1 deg)|.
    let chord = 2.0 * 1f64.to_radians().sin();
    assert!(
        (rpe.translation_rmse - (chord * chord / 3.0).sqrt()).abs() < 1e-9,
        "{rpe:?}"
    );
    let same = relative_pose_error(&gt, &gt).unwrap();
    assert!(same.rotation_max_deg < 1e-9 && same.translation_rmse < 1e-12);
}

#[test]
fn trajectory_metrics_reject_bad_inputs() {
    let gt = curve(3);
    assert!(relative_pose_error(&gt[..1], &gt[..1]).is_err());
    let e = absolute_trajectory_error(&gt[..2], &gt, Alignment::Rigid).unwrap_err();
    assert!(e.to_string().contains("differ in length"), "{e}");
    let mut bad = gt.clone();
    bad[1].t[0] = f64::INFINITY;
    let e = relative_pose_error(&bad, &gt).unwrap_err().to_string();
    assert!(e.contains("pose 1 of the estimated"), "{e}");
}
