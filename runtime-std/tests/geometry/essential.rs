//! Essential matrix and relative pose: exact, noisy with outliers, planar
//! scenes, two different cameras, degenerate input.

use liftfeat::geometry::Scoring;
use liftfeat::{estimate_pose, Error, Intrinsics, Mat3, RobustConfig};

use crate::geometry::scene::*;

/// Sideways and forward motion with a small rotation, as a robot moves.
fn motion() -> (Mat3, [f64; 3]) {
    (rotation([0.3, 1.0, -0.2], 12.0), [0.8, -0.1, 0.3])
}

fn unit(t: &[f64; 3]) -> [f64; 3] {
    let n = t.iter().map(|v| v * v).sum::<f64>().sqrt();
    t.map(|v| v / n)
}

/// Largest `|q1^T E q0|` over the pairs, in normalized coordinates.
fn epipolar_residual(
    e: &Mat3,
    k0: &Intrinsics,
    k1: &Intrinsics,
    p0: &[[f64; 2]],
    p1: &[[f64; 2]],
) -> f64 {
    p0.iter()
        .zip(p1)
        .map(|(a, b)| {
            let (qa, qb) = (k0.normalize(a), k1.normalize(b));
            let ea = apply(e, &[qa[0], qa[1], 1.0]);
            (qb[0] * ea[0] + qb[1] * ea[1] + ea[2]).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn exact_points_give_the_exact_pose() {
    let (k, (r, t)) = (camera(), motion());
    let mut rng = Rand::new(10);
    let s = two_view(&mut rng, &k, &k, &r, &t, 80, (3.0, 15.0));
    let est = estimate_pose(&s.p0, &s.p1, &k, &k, &RobustConfig::essential()).unwrap();
    assert!(
        rotation_error_deg(&est.r, &r) < 1e-6,
        "R error {}",
        rotation_error_deg(&est.r, &r)
    );
    assert!(angle_deg(&est.t, &unit(&t)) < 1e-6, "t {:?}", est.t);
    assert!((est.t.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-12);
    assert!(est.inliers.iter().all(|&i| i));
    // E = [t]x R up to scale.
    let e_true = canonical(&mul(&skew(&t), &r));
    assert!(max_diff(&canonical(&est.e), &e_true) < 1e-8, "{:?}", est.e);
    assert!(epipolar_residual(&est.e, &k, &k, &s.p0, &s.p1) < 1e-10);
}

#[test]
fn five_exact_points_are_enough() {
    let (k, (r, t)) = (camera(), motion());
    let mut rng = Rand::new(11);
    let s = two_view(&mut rng, &k, &k, &r, &t, 5, (3.0, 15.0));
    let est = estimate_pose(&s.p0, &s.p1, &k, &k, &RobustConfig::essential()).unwrap();
    // Five points have up to ten solutions; all fit exactly, so check the
    // constraint instead of the pose.
    assert!(epipolar_residual(&est.e, &k, &k, &s.p0, &s.p1) < 1e-9);
}

#[test]
fn forward_motion_with_two_cameras() {
    let k0 = camera();
    let k1 = Intrinsics::new(700.0, 690.0, 300.0, 250.0);
    let (r, t) = (rotation([0.0, 1.0, 0.0], 3.0), [0.05, 0.02, 1.0]);
    let mut rng = Rand::new(12);
    let s = two_view(&mut rng, &k0, &k1, &r, &t, 200, (4.0, 30.0));
    let est = estimate_pose(&s.p0, &s.p1, &k0, &k1, &RobustConfig::essential()).unwrap();
    assert!(rotation_error_deg(&est.r, &r) < 1e-6);
    assert!(angle_deg(&est.t, &unit(&t)) < 1e-5);
}

/// 600 pairs of [`motion`] with Gaussian noise of `noise` px per coordinate
/// and 40 % outliers at least 10 px off their epipolar line; the outlier
/// truth mask.
fn noisy_scene(noise: f64) -> (TwoView, Vec<bool>) {
    let (k, (r, t)) = (camera(), motion());
    let mut rng = Rand::new(13);
    let mut s = two_view(&mut rng, &k, &k, &r, &t, 600, (3.0, 15.0));
    add_noise(&mut rng, &mut s.p0, noise);
    add_noise(&mut rng, &mut s.p1, noise);
    let f = fundamental(&k, &k, &r, &t);
    let truth = add_outliers(&mut rng, &s.p0, &mut s.p1, 0.4, |a, q| {
        sampson(&f, a, q) > 10.0
    });
    (s, truth)
}

/// Estimates the pose of [`noisy_scene`] and checks it against [`motion`];
/// returns (recall, precision) of the inlier mask.
fn pose_of_noisy_scene(noise: f64, cfg: &RobustConfig) -> (f64, f64) {
    let (k, (r, t)) = (camera(), motion());
    let (s, truth) = noisy_scene(noise);
    let est = estimate_pose(&s.p0, &s.p1, &k, &k, cfg).unwrap();
    let (re, te) = (rotation_error_deg(&est.r, &r), angle_deg(&est.t, &unit(&t)));
    assert!(re < 0.5 && te < 2.0, "R error {re} deg, t error {te} deg");
    recall_precision(&est.inliers, &truth)
}

#[test]
fn noise_and_outliers_are_handled() {
    let (recall, precision) = pose_of_noisy_scene(0.5, &RobustConfig::essential());
    // Sampson threshold 1 px against a 0.5 px noise per coordinate and image.
    assert!(recall > 0.85, "recall {recall}");
    assert_eq!(precision, 1.0, "outliers are 10 px off their epipolar line");
}

#[test]
fn magsac_scoring_handles_noise_and_outliers_and_exact_points() {
    let (k, (r, t)) = (camera(), motion());
    let magsac = RobustConfig::essential().with_scoring(Scoring::MagsacPlusPlus);
    let mut rng = Rand::new(10);
    let s = two_view(&mut rng, &k, &k, &r, &t, 80, (3.0, 15.0));
    let est = estimate_pose(&s.p0, &s.p1, &k, &k, &magsac).unwrap();
    assert!(rotation_error_deg(&est.r, &r) < 1e-6);
    assert!(angle_deg(&est.t, &unit(&t)) < 1e-6, "t {:?}", est.t);

    // Noise of 1 px per coordinate, against a 1 px sigma_max.
    let (_, precision) = pose_of_noisy_scene(1.0, &magsac);
    assert_eq!(precision, 1.0, "outliers are 10 px off their epipolar line");
}

#[test]
fn magsac_scoring_is_refused_where_it_is_not_implemented() {
    let magsac = RobustConfig::homography().with_scoring(Scoring::MagsacPlusPlus);
    let p: Vec<[f64; 2]> = (0..20)
        .map(|i| {
            [
                f64::from(i % 5) * 10.0,
                f64::from(i / 5) * 7.0 + f64::from(i % 3),
            ]
        })
        .collect();
    for e in [
        liftfeat::geometry::estimate_homography(&p, &p, &magsac).unwrap_err(),
        liftfeat::geometry::estimate_fundamental(&p, &p, &magsac).unwrap_err(),
    ] {
        let text = e.to_string();
        assert!(
            matches!(e, Error::Config { .. }) && text.contains("essential matrix only"),
            "{text}"
        );
    }
}

#[test]
fn planar_scene_satisfies_the_epipolar_constraint() {
    let (k, (r, t)) = (camera(), motion());
    let mut rng = Rand::new(14);
    // Points on the plane z = 8 + 0.3 x in camera 0.
    let (mut p0, mut p1) = (Vec::new(), Vec::new());
    while p0.len() < 100 {
        let a = rng.pixel();
        let ray = unproject(&k, &a, 1.0);
        let depth = 8.0 / (1.0 - 0.3 * ray[0]);
        let x0 = ray.map(|v| v * depth);
        let x1 = apply(&r, &x0);
        let b = project(&k, &[x1[0] + t[0], x1[1] + t[1], x1[2] + t[2]]);
        p0.push(a);
        p1.push(b);
    }
    let est = estimate_pose(&p0, &p1, &k, &k, &RobustConfig::essential()).unwrap();
    // A plane seen from two views has two essential matrices that fit
    // exactly; both must satisfy the constraints on all points.
    assert!(epipolar_residual(&est.e, &k, &k, &p0, &p1) < 1e-9);
    assert!(est.inliers.iter().filter(|&&i| i).count() > 90);
}

#[test]
fn pure_rotation_does_not_panic_and_keeps_the_rotation() {
    let (k, r) = (camera(), rotation([1.0, 0.5, 0.0], 5.0));
    let h = mul(&mul(&k.matrix(), &r), &k_inv(&k));
    let mut rng = Rand::new(15);
    let p0: Vec<_> = (0..100).map(|_| rng.pixel()).collect();
    let p1: Vec<_> = p0.iter().map(|p| map(&h, p)).collect();
    // Without translation the pose is degenerate: any t fits. Either an
    // error or an essential matrix that fits the points.
    if let Ok(est) = estimate_pose(&p0, &p1, &k, &k, &RobustConfig::essential()) {
        assert!(epipolar_residual(&est.e, &k, &k, &p0, &p1) < 1e-6);
    }
}

#[test]
fn degenerate_input_is_a_geometry_error() {
    let (k, cfg) = (camera(), RobustConfig::essential());
    let four = [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0], [5.0, 5.0]];
    let msg = match estimate_pose(&four, &four, &k, &k, &cfg) {
        Err(Error::Geometry(m)) => m,
        other => panic!("{other:?}"),
    };
    assert!(msg.contains("at least 5"), "{msg}");
    let line: Vec<_> = (0..20).map(|i| [i as f64, 3.0]).collect();
    assert!(matches!(
        estimate_pose(&line, &line, &k, &k, &cfg),
        Err(Error::Geometry(_))
    ));
    let mut nan: Vec<_> = (0..20).map(|i| [(i % 5) as f64, (i / 5) as f64]).collect();
    nan[3][0] = f64::INFINITY;
    assert!(matches!(
        estimate_pose(&nan, &nan, &k, &k, &cfg),
        Err(Error::Geometry(_))
    ));
    let ok: Vec<_> = (0..20).map(|i| [(i % 5) as f64, (i / 5) as f64]).collect();
    let bad_k = Intrinsics::new(0.0, 500.0, 320.0, 240.0);
    let msg = match estimate_pose(&ok, &ok, &bad_k, &k, &cfg) {
        Err(Error::Geometry(m)) => m,
        other => panic!("{other:?}"),
    };
    assert!(msg.contains("camera 0"), "{msg}");
}

#[test]
fn random_input_does_not_panic() {
    let k = camera();
    for scoring in [Scoring::Msac, Scoring::MagsacPlusPlus] {
        let cfg = RobustConfig::essential()
            .with_max_iterations(300)
            .with_scoring(scoring);
        let mut rng = Rand::new(16);
        let a: Vec<_> = (0..50).map(|_| rng.pixel()).collect();
        let b: Vec<_> = (0..50).map(|_| rng.pixel()).collect();
        let _ = estimate_pose(&a, &b, &k, &k, &cfg);
        let huge: Vec<_> = (0..50)
            .map(|_| [rng.uniform(-1e300, 1e300), rng.uniform(-1e300, 1e300)])
            .collect();
        let _ = estimate_pose(&huge, &huge, &k, &k, &cfg);
    }
}
