//! Homography: exact, noisy with outliers, pure rotation, degenerate input.

use liftfeat::{estimate_homography, Error, Mat3, RobustConfig};

use crate::geometry::scene::*;

/// A homography with perspective terms, written out by hand.
const H_TRUE: Mat3 = [
    [0.9, -0.12, 35.0],
    [0.08, 1.05, -20.0],
    [1.5e-4, -1.0e-4, 1.0],
];

/// Mean distance of the image corners mapped by `a` and by `b`.
fn corner_error(a: &Mat3, b: &Mat3) -> f64 {
    let corners = [[0.0, 0.0], [WIDTH, 0.0], [WIDTH, HEIGHT], [0.0, HEIGHT]];
    corners
        .iter()
        .map(|c| dist(&map(a, c), &map(b, c)))
        .sum::<f64>()
        / 4.0
}

#[test]
fn exact_points_give_the_exact_homography() {
    let mut rng = Rand::new(1);
    let p0: Vec<_> = (0..60).map(|_| rng.pixel()).collect();
    let p1: Vec<_> = p0.iter().map(|p| map(&H_TRUE, p)).collect();
    let est = estimate_homography(&p0, &p1, &RobustConfig::homography()).unwrap();
    // h is scaled so that h[2][2] = 1, as H_TRUE.
    assert!(max_diff(&est.h, &H_TRUE) < 1e-9, "{:?}", est.h);
    assert!(est.inliers.iter().all(|&i| i));
}

#[test]
fn four_exact_points_are_enough() {
    let p0 = [[10.0, 20.0], [600.0, 30.0], [580.0, 450.0], [40.0, 400.0]];
    let p1: Vec<_> = p0.iter().map(|p| map(&H_TRUE, p)).collect();
    let est = estimate_homography(&p0, &p1, &RobustConfig::homography()).unwrap();
    assert!(max_diff(&est.h, &H_TRUE) < 1e-9, "{:?}", est.h);
}

#[test]
fn noise_and_outliers_are_handled() {
    let mut rng = Rand::new(2);
    let p0: Vec<_> = (0..500).map(|_| rng.pixel()).collect();
    let mut p1: Vec<_> = p0.iter().map(|p| map(&H_TRUE, p)).collect();
    add_noise(&mut rng, &mut p1, 1.0);
    let truth = add_outliers(&mut rng, &p0, &mut p1, 0.4, |a, q| {
        dist(&map(&H_TRUE, a), q) > 15.0
    });
    let est = estimate_homography(&p0, &p1, &RobustConfig::homography()).unwrap();
    let err = corner_error(&est.h, &H_TRUE);
    assert!(err < 1.0, "corner error {err} px");
    let (recall, precision) = recall_precision(&est.inliers, &truth);
    // 3 px at sigma 1 keeps 1 - exp(-4.5) = 98.9 % of the true inliers.
    assert!(recall > 0.96, "recall {recall}");
    assert_eq!(
        precision, 1.0,
        "outliers are 15 px away, none may be accepted"
    );
}

#[test]
fn pure_rotation_gives_k_r_k_inverse() {
    let k = camera();
    let r = rotation([0.2, 1.0, 0.1], 8.0);
    let h_true = mul(&mul(&k.matrix(), &r), &k_inv(&k));
    let mut rng = Rand::new(3);
    let p0: Vec<_> = (0..100).map(|_| rng.pixel()).collect();
    let p1: Vec<_> = p0.iter().map(|p| map(&h_true, p)).collect();
    let est = estimate_homography(&p0, &p1, &RobustConfig::homography()).unwrap();
    assert!(corner_error(&est.h, &h_true) < 1e-7);
}

#[test]
fn same_seed_same_result_and_other_seed_same_answer() {
    let mut rng = Rand::new(4);
    let p0: Vec<_> = (0..200).map(|_| rng.pixel()).collect();
    let mut p1: Vec<_> = p0.iter().map(|p| map(&H_TRUE, p)).collect();
    add_noise(&mut rng, &mut p1, 0.5);
    add_outliers(&mut rng, &p0, &mut p1, 0.3, |a, q| {
        dist(&map(&H_TRUE, a), q) > 15.0
    });
    let cfg = RobustConfig::homography();
    let a = estimate_homography(&p0, &p1, &cfg).unwrap();
    let b = estimate_homography(&p0, &p1, &cfg).unwrap();
    assert_eq!(a, b);
    let c = estimate_homography(&p0, &p1, &cfg.with_seed(99)).unwrap();
    assert!(corner_error(&a.h, &c.h) < 0.5);
}

fn is_geometry_error<T: std::fmt::Debug>(r: liftfeat::Result<T>) -> String {
    match r {
        Err(Error::Geometry(msg)) => msg,
        other => panic!("expected Error::Geometry, got {other:?}"),
    }
}

#[test]
fn degenerate_input_is_a_geometry_error() {
    let cfg = RobustConfig::homography();
    let three = [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]];
    let msg = is_geometry_error(estimate_homography(&three, &three, &cfg));
    assert!(msg.contains("at least 4"), "{msg}");
    let line: Vec<_> = (0..20).map(|i| [i as f64, 2.0 * i as f64 + 1.0]).collect();
    let msg = is_geometry_error(estimate_homography(&line, &line, &cfg));
    assert!(msg.contains("line"), "{msg}");
    let mut nan: Vec<_> = (0..20).map(|i| [(i % 5) as f64, (i / 5) as f64]).collect();
    nan[7][1] = f64::NAN;
    let msg = is_geometry_error(estimate_homography(&nan, &nan, &cfg));
    assert!(msg.contains("point 7"), "{msg}");
    let msg = is_geometry_error(estimate_homography(&nan[..5], &nan[..6], &cfg));
    assert!(msg.contains("same length"), "{msg}");
    // Three of four points coincide: no sample has a homography.
    let same = [[1.0, 1.0], [1.0, 1.0], [1.0, 1.0], [5.0, 7.0], [9.0, 2.0]];
    is_geometry_error(estimate_homography(&same, &same, &cfg));
}

#[test]
fn bad_config_is_a_config_error() {
    let p: Vec<_> = (0..20).map(|i| [(i % 5) as f64, (i / 5) as f64]).collect();
    for cfg in [
        RobustConfig::homography().with_threshold_px(0.0),
        RobustConfig::homography().with_threshold_px(f64::NAN),
        RobustConfig::homography().with_confidence(1.0),
        RobustConfig::homography().with_max_iterations(0),
    ] {
        assert!(
            matches!(estimate_homography(&p, &p, &cfg), Err(Error::Config { .. })),
            "{cfg:?}"
        );
    }
}

#[test]
fn huge_and_random_input_does_not_panic() {
    let cfg = RobustConfig::homography().with_max_iterations(200);
    let mut rng = Rand::new(5);
    let huge: Vec<_> = (0..30)
        .map(|_| [rng.uniform(-1e300, 1e300), rng.uniform(-1e300, 1e300)])
        .collect();
    let _ = estimate_homography(&huge, &huge, &cfg);
    let a: Vec<_> = (0..30).map(|_| rng.pixel()).collect();
    let b: Vec<_> = (0..30).map(|_| rng.pixel()).collect();
    let _ = estimate_homography(&a, &b, &cfg);
}

/// Mean corner error over 20 noisy scenes; prints it for GEOMETRY.md and
/// bounds it (1 px noise, 200 inliers, 30 % outliers).
#[test]
fn mean_corner_error_over_many_scenes() {
    let mut total = 0.0;
    let runs = 20;
    for seed in 0..runs {
        let mut rng = Rand::new(100 + seed);
        let p0: Vec<_> = (0..290).map(|_| rng.pixel()).collect();
        let mut p1: Vec<_> = p0.iter().map(|p| map(&H_TRUE, p)).collect();
        add_noise(&mut rng, &mut p1, 1.0);
        add_outliers(&mut rng, &p0, &mut p1, 0.3, |a, q| {
            dist(&map(&H_TRUE, a), q) > 15.0
        });
        let est = estimate_homography(&p0, &p1, &RobustConfig::homography()).unwrap();
        total += corner_error(&est.h, &H_TRUE);
    }
    let mean = total / runs as f64;
    println!("mean corner error {mean:.4} px over {runs} scenes");
    assert!(mean < 0.5, "mean corner error {mean}");
}
