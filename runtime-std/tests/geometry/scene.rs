//! Synthetic two-view scenes with exact ground truth, and the measures the
//! tests compare with.

use liftfeat::{Intrinsics, Mat3, Point2};

/// Image size of the synthetic cameras.
pub const WIDTH: f64 = 640.0;
/// Image height.
pub const HEIGHT: f64 = 480.0;

/// A typical camera: 500 px focal length, centred principal point.
pub fn camera() -> Intrinsics {
    Intrinsics::new(500.0, 510.0, 320.0, 240.0)
}

/// Seeded random numbers with Gaussian samples (Box-Muller).
pub struct Rand(fastrand::Rng);

impl Rand {
    pub fn new(seed: u64) -> Self {
        Self(fastrand::Rng::with_seed(seed))
    }

    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.0.f64()
    }

    pub fn gauss(&mut self, sigma: f64) -> f64 {
        let u1 = self.0.f64().max(f64::MIN_POSITIVE);
        let u2 = self.0.f64();
        sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    pub fn pixel(&mut self) -> Point2 {
        [self.uniform(0.0, WIDTH), self.uniform(0.0, HEIGHT)]
    }
}

pub fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    std::array::from_fn(|r| std::array::from_fn(|c| (0..3).map(|k| a[r][k] * b[k][c]).sum()))
}

pub fn transpose(a: &Mat3) -> Mat3 {
    std::array::from_fn(|r| std::array::from_fn(|c| a[c][r]))
}

pub fn apply(m: &Mat3, v: &[f64; 3]) -> [f64; 3] {
    std::array::from_fn(|r| (0..3).map(|k| m[r][k] * v[k]).sum())
}

/// Maps a pixel by a homography.
pub fn map(h: &Mat3, p: &Point2) -> Point2 {
    let v = apply(h, &[p[0], p[1], 1.0]);
    [v[0] / v[2], v[1] / v[2]]
}

pub fn dist(a: &Point2, b: &Point2) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Rotation by `angle_deg` about `axis` (Rodrigues).
pub fn rotation(axis: [f64; 3], angle_deg: f64) -> Mat3 {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let [x, y, z] = axis.map(|a| a / n);
    let (s, c) = angle_deg.to_radians().sin_cos();
    let v = 1.0 - c;
    [
        [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
        [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
        [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
    ]
}

/// Angle of the rotation `R_a^T R_b`, degrees.
pub fn rotation_error_deg(a: &Mat3, b: &Mat3) -> f64 {
    let m = mul(&transpose(a), b);
    let cos = ((m[0][0] + m[1][1] + m[2][2] - 1.0) / 2.0).clamp(-1.0, 1.0);
    cos.acos().to_degrees()
}

/// Angle between two directions, degrees (sign matters).
pub fn angle_deg(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let dot: f64 = (0..3).map(|k| a[k] * b[k]).sum();
    let na = a.iter().map(|v| v * v).sum::<f64>().sqrt();
    let nb = b.iter().map(|v| v * v).sum::<f64>().sqrt();
    (dot / (na * nb)).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Projects a camera-frame point to pixels.
pub fn project(k: &Intrinsics, x: &[f64; 3]) -> Point2 {
    [k.fx * x[0] / x[2] + k.cx, k.fy * x[1] / x[2] + k.cy]
}

/// Back-projects a pixel to depth `depth` in camera coordinates.
pub fn unproject(k: &Intrinsics, p: &Point2, depth: f64) -> [f64; 3] {
    [
        (p[0] - k.cx) / k.fx * depth,
        (p[1] - k.cy) / k.fy * depth,
        depth,
    ]
}

/// A two-view scene: inlier correspondences of 3D points visible in both
/// cameras (`x1 = R x0 + t`).
pub struct TwoView {
    pub p0: Vec<Point2>,
    pub p1: Vec<Point2>,
}

/// `n` points with random pixels in camera 0 and depths in `depth` (near, far),
/// kept when they project inside image 1 in front of camera 1.
pub fn two_view(
    rng: &mut Rand,
    k0: &Intrinsics,
    k1: &Intrinsics,
    r: &Mat3,
    t: &[f64; 3],
    n: usize,
    depth: (f64, f64),
) -> TwoView {
    let (mut p0, mut p1) = (Vec::new(), Vec::new());
    while p0.len() < n {
        let a = rng.pixel();
        let x0 = unproject(k0, &a, rng.uniform(depth.0, depth.1));
        let x1 = apply(r, &x0);
        let x1 = [x1[0] + t[0], x1[1] + t[1], x1[2] + t[2]];
        if x1[2] <= 0.1 {
            continue;
        }
        let b = project(k1, &x1);
        if (0.0..WIDTH).contains(&b[0]) && (0.0..HEIGHT).contains(&b[1]) {
            p0.push(a);
            p1.push(b);
        }
    }
    TwoView { p0, p1 }
}

/// `[t]x`.
pub fn skew(t: &[f64; 3]) -> Mat3 {
    [[0.0, -t[2], t[1]], [t[2], 0.0, -t[0]], [-t[1], t[0], 0.0]]
}

/// Inverse of a camera matrix.
pub fn k_inv(k: &Intrinsics) -> Mat3 {
    [
        [1.0 / k.fx, 0.0, -k.cx / k.fx],
        [0.0, 1.0 / k.fy, -k.cy / k.fy],
        [0.0, 0.0, 1.0],
    ]
}

/// The true fundamental matrix `K1^-T [t]x R K0^-1`.
pub fn fundamental(k0: &Intrinsics, k1: &Intrinsics, r: &Mat3, t: &[f64; 3]) -> Mat3 {
    mul(&transpose(&k_inv(k1)), &mul(&mul(&skew(t), r), &k_inv(k0)))
}

/// Sampson distance (pixels) of `a -> b` under `f`.
pub fn sampson(f: &Mat3, a: &Point2, b: &Point2) -> f64 {
    let fa = apply(f, &[a[0], a[1], 1.0]);
    let ftb = apply(&transpose(f), &[b[0], b[1], 1.0]);
    let num = b[0] * fa[0] + b[1] * fa[1] + fa[2];
    (num * num / (fa[0] * fa[0] + fa[1] * fa[1] + ftb[0] * ftb[0] + ftb[1] * ftb[1])).sqrt()
}

/// `m` scaled to unit Frobenius norm with a positive largest-magnitude entry,
/// so two matrices equal up to scale compare equal.
pub fn canonical(m: &Mat3) -> Mat3 {
    let flat: Vec<f64> = m.iter().flatten().copied().collect();
    let norm = flat.iter().map(|v| v * v).sum::<f64>().sqrt();
    let big = flat
        .iter()
        .copied()
        .fold(0.0, |acc: f64, v| if v.abs() > acc.abs() { v } else { acc });
    let s = big.signum() / norm;
    m.map(|row| row.map(|v| v * s))
}

/// Largest entry-wise difference.
pub fn max_diff(a: &Mat3, b: &Mat3) -> f64 {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Replaces a fraction of the pairs by outliers: a random pixel in image 1
/// that `is_far` accepts. Returns which pairs are true inliers.
pub fn add_outliers(
    rng: &mut Rand,
    p0: &[Point2],
    p1: &mut [Point2],
    fraction: f64,
    is_far: impl Fn(&Point2, &Point2) -> bool,
) -> Vec<bool> {
    let mut truth = vec![true; p0.len()];
    let count = (p0.len() as f64 * fraction).round() as usize;
    for k in 0..count {
        let i = (k * p0.len()) / count.max(1);
        loop {
            let q = rng.pixel();
            if is_far(&p0[i], &q) {
                p1[i] = q;
                break;
            }
        }
        truth[i] = false;
    }
    truth
}

/// Recall (of true inliers found) and precision (of found that are true).
pub fn recall_precision(found: &[bool], truth: &[bool]) -> (f64, f64) {
    let tp = found.iter().zip(truth).filter(|(f, t)| **f && **t).count() as f64;
    let found_n = found.iter().filter(|f| **f).count() as f64;
    let truth_n = truth.iter().filter(|t| **t).count() as f64;
    (tp / truth_n, tp / found_n)
}

pub fn add_noise(rng: &mut Rand, points: &mut [Point2], sigma: f64) {
    for p in points {
        p[0] += rng.gauss(sigma);
        p[1] += rng.gauss(sigma);
    }
}
