//! Fundamental matrix: exact, noisy with outliers, degenerate input.

use liftfeat::{estimate_fundamental, Error, Intrinsics, RobustConfig};

use crate::geometry::scene::*;

fn scene(rng: &mut Rand, n: usize) -> (TwoView, liftfeat::Mat3) {
    let k0 = camera();
    let k1 = Intrinsics::new(650.0, 640.0, 330.0, 230.0);
    let (r, t) = (rotation([0.1, 1.0, 0.3], 10.0), [-0.7, 0.2, 0.25]);
    (
        two_view(rng, &k0, &k1, &r, &t, n, (3.0, 12.0)),
        fundamental(&k0, &k1, &r, &t),
    )
}

#[test]
fn exact_points_give_the_exact_matrix() {
    let mut rng = Rand::new(20);
    let (s, f_true) = scene(&mut rng, 60);
    let est = estimate_fundamental(
        &s.p0,
        &s.p1,
        &RobustConfig::homography().with_threshold_px(1.0),
    )
    .unwrap();
    assert!(
        max_diff(&canonical(&est.f), &canonical(&f_true)) < 1e-8,
        "{:?}",
        est.f
    );
    assert!(est.inliers.iter().all(|&i| i));
}

#[test]
fn noise_and_outliers_are_handled() {
    let mut rng = Rand::new(21);
    let (mut s, f_true) = scene(&mut rng, 600);
    add_noise(&mut rng, &mut s.p1, 0.5);
    let truth = add_outliers(&mut rng, &s.p0, &mut s.p1, 0.3, |a, q| {
        sampson(&f_true, a, q) > 10.0
    });
    let est = estimate_fundamental(
        &s.p0,
        &s.p1,
        &RobustConfig::homography().with_threshold_px(1.5),
    )
    .unwrap();
    let (recall, precision) = recall_precision(&est.inliers, &truth);
    assert!(recall > 0.9, "recall {recall}");
    assert_eq!(precision, 1.0);
    // The true inliers, noise-free in image 0, lie near the estimated epipolar lines.
    let mean =
        s.p0.iter()
            .zip(&s.p1)
            .zip(&truth)
            .filter(|(_, &t)| t)
            .map(|((a, b), _)| sampson(&est.f, a, b))
            .sum::<f64>()
            / truth.iter().filter(|&&t| t).count() as f64;
    assert!(mean < 0.6, "mean Sampson distance {mean}");
}

#[test]
fn degenerate_input_is_a_geometry_error() {
    let cfg = RobustConfig::homography();
    let seven: Vec<_> = (0..7).map(|i| [(i % 3) as f64, (i / 3) as f64]).collect();
    let msg = match estimate_fundamental(&seven, &seven, &cfg) {
        Err(Error::Geometry(m)) => m,
        other => panic!("{other:?}"),
    };
    assert!(msg.contains("at least 8"), "{msg}");
    let line: Vec<_> = (0..20).map(|i| [1.0, i as f64]).collect();
    assert!(matches!(
        estimate_fundamental(&line, &line, &cfg),
        Err(Error::Geometry(_))
    ));
}
