//! Criterion benchmarks of the robust estimators on 1000 synthetic matches
//! with 30 % outliers and 0.5 px noise, with the shared estimator settings.
#![allow(missing_docs)]
// A benchmark whose estimator fails has nothing to measure; failing loudly is the intent.
#![allow(clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use liftfeat::{
    align_matches, align_points, estimate_fundamental, estimate_homography, estimate_pose,
    AlignConfig, ImageView, Intrinsics, Mat3, Point2, RobustConfig,
};

const MATCHES: usize = 1000;
const OUTLIER_EVERY: usize = 10;
const OUTLIERS_PER_TEN: usize = 3;
const NOISE_PX: f64 = 0.5;
const WIDTH: f64 = 640.0;
const HEIGHT: f64 = 480.0;

struct Rand(fastrand::Rng);

impl Rand {
    fn pixel(&mut self) -> Point2 {
        [self.0.f64() * WIDTH, self.0.f64() * HEIGHT]
    }
    /// Uniform noise with the standard deviation `NOISE_PX`.
    fn noise(&mut self) -> f64 {
        (self.0.f64() - 0.5) * NOISE_PX * 12f64.sqrt()
    }
}

fn apply(m: &Mat3, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

/// Replaces 3 of every 10 matches by random pixels.
fn corrupt(rng: &mut Rand, p1: &mut [Point2]) {
    for (i, p) in p1.iter_mut().enumerate() {
        if i % OUTLIER_EVERY < OUTLIERS_PER_TEN {
            *p = rng.pixel();
        } else {
            p[0] += rng.noise();
            p[1] += rng.noise();
        }
    }
}

fn homography_pairs(rng: &mut Rand) -> (Vec<Point2>, Vec<Point2>) {
    let h = [
        [0.9, -0.12, 35.0],
        [0.08, 1.05, -20.0],
        [1.5e-4, -1.0e-4, 1.0],
    ];
    let p0: Vec<Point2> = (0..MATCHES).map(|_| rng.pixel()).collect();
    let mut p1: Vec<Point2> = p0
        .iter()
        .map(|p| {
            let v = apply(&h, [p[0], p[1], 1.0]);
            [v[0] / v[2], v[1] / v[2]]
        })
        .collect();
    corrupt(rng, &mut p1);
    (p0, p1)
}

/// A 10 degree rotation about y and a sideways step, points 3 to 15 m away.
fn two_view_pairs(rng: &mut Rand, k: &Intrinsics) -> (Vec<Point2>, Vec<Point2>) {
    let (s, c) = 10f64.to_radians().sin_cos();
    let r = [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]];
    let t = [0.8, -0.1, 0.3];
    let p0: Vec<Point2> = (0..MATCHES).map(|_| rng.pixel()).collect();
    let mut p1: Vec<Point2> = p0
        .iter()
        .map(|p| {
            let depth = 3.0 + 12.0 * rng.0.f64();
            let x0 = [
                (p[0] - k.cx) / k.fx * depth,
                (p[1] - k.cy) / k.fy * depth,
                depth,
            ];
            let x1 = apply(&r, x0);
            let x1 = [x1[0] + t[0], x1[1] + t[1], x1[2] + t[2]];
            [k.fx * x1[0] / x1[2] + k.cx, k.fy * x1[1] / x1[2] + k.cy]
        })
        .collect();
    corrupt(rng, &mut p1);
    (p0, p1)
}

/// A smooth gray texture of the benchmark's size (sum of sines).
fn texture() -> Vec<u8> {
    let (w, h) = (WIDTH as usize, HEIGHT as usize);
    (0..w * h)
        .map(|k| {
            let (x, y) = ((k % w) as f64, (k / w) as f64);
            let v = 128.0 + 60.0 * (0.31 * x + 0.17 * y).sin() + 50.0 * (0.23 * y - 0.41 * x).sin();
            v.clamp(0.0, 255.0) as u8
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let mut rng = Rand(fastrand::Rng::with_seed(7));
    let k = Intrinsics::new(500.0, 500.0, 320.0, 240.0);
    let (h0, h1) = homography_pairs(&mut rng);
    let (e0, e1) = two_view_pairs(&mut rng, &k);
    let h_cfg = RobustConfig::homography();
    let e_cfg = RobustConfig::essential();
    c.bench_function("homography 1000 matches 30% outliers", |b| {
        b.iter(|| estimate_homography(&h0, &h1, &h_cfg).unwrap())
    });
    c.bench_function("essential + pose 1000 matches 30% outliers", |b| {
        b.iter(|| estimate_pose(&e0, &e1, &k, &k, &e_cfg).unwrap())
    });
    c.bench_function("fundamental 1000 matches 30% outliers", |b| {
        b.iter(|| estimate_fundamental(&e0, &e1, &h_cfg.with_threshold_px(1.0)).unwrap())
    });
    let pixels = texture();
    let view = ImageView::gray(&pixels, WIDTH as usize, HEIGHT as usize).unwrap();
    // Off by (1, -1) px: every point inside the margins aligns.
    let shift = [[1.0, 0.0, 1.0], [0.0, 1.0, -1.0], [0.0, 0.0, 1.0]];
    let align_cfg = AlignConfig::default();
    c.bench_function("align 1000 points, 640x480, 11x11 patch, +-3 px", |b| {
        b.iter(|| align_points(&view, &view, &shift, &h0, &align_cfg).unwrap())
    });
    let shifted: Vec<Point2> = h0.iter().map(|p| [p[0] + 1.0, p[1] - 1.0]).collect();
    c.bench_function(
        "align 1000 matches (translation), 640x480, 11x11 patch, +-3 px",
        |b| b.iter(|| align_matches(&view, &view, &h0, &shifted, &align_cfg).unwrap()),
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
