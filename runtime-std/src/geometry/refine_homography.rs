//! Levenberg-Marquardt refinement of a homography on its inliers:
//! minimises the sum of squared transfer errors `|x1 - H x0|^2`, which the
//! linear DLT only approximates.

use nalgebra::{Matrix3, SMatrix, SVector};

use super::Point2;

/// Free parameters: the first eight entries, with `h[2][2] = 1`.
const PARAMS: usize = 8;
/// Most Levenberg-Marquardt steps.
const MAX_STEPS: usize = 20;
/// Initial damping, relative to the diagonal of `J^T J`.
const INITIAL_DAMPING: f64 = 1e-3;
/// Damping grows or shrinks by this factor after a rejected or accepted step.
const DAMPING_FACTOR: f64 = 10.0;
/// Damping above this means no step improves the cost: stop.
const MAX_DAMPING: f64 = 1e8;
/// Stop when a step lowers the cost by less than this fraction.
const MIN_RELATIVE_DECREASE: f64 = 1e-12;
/// `|h[2][2]|` below this cannot be fixed to 1: no refinement.
const MIN_SCALE: f64 = 1e-8;
/// `|w|` below this maps a point to infinity.
const MIN_W: f64 = 1e-12;

type Params = SVector<f64, PARAMS>;

fn to_params(h: &Matrix3<f64>) -> Option<Params> {
    let s = h[(2, 2)];
    (s.abs() > MIN_SCALE).then(|| Params::from_fn(|k, _| h[(k / 3, k % 3)] / s))
}

fn to_matrix(p: &Params) -> Matrix3<f64> {
    Matrix3::new(p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], 1.0)
}

/// Sum of squared transfer errors of the pairs `idx`, with the normal
/// equations `J^T J` and `J^T r` when `normal` is given.
fn cost(
    p: &Params,
    x0: &[Point2],
    x1: &[Point2],
    idx: &[usize],
    mut normal: Option<(&mut SMatrix<f64, PARAMS, PARAMS>, &mut Params)>,
) -> f64 {
    let mut total = 0.0;
    for &i in idx {
        let ([x, y], [u, v]) = (x0[i], x1[i]);
        let w = p[6] * x + p[7] * y + 1.0;
        if w.abs() < MIN_W {
            return f64::INFINITY;
        }
        let px = (p[0] * x + p[1] * y + p[2]) / w;
        let py = (p[3] * x + p[4] * y + p[5]) / w;
        let (rx, ry) = (px - u, py - v);
        total += rx * rx + ry * ry;
        if let Some((jtj, jtr)) = normal.as_mut() {
            let (a, b, c) = (x / w, y / w, 1.0 / w);
            let jx = Params::from_column_slice(&[a, b, c, 0.0, 0.0, 0.0, -px * a, -px * b]);
            let jy = Params::from_column_slice(&[0.0, 0.0, 0.0, a, b, c, -py * a, -py * b]);
            **jtj += jx * jx.transpose() + jy * jy.transpose();
            **jtr += jx * rx + jy * ry;
        }
    }
    total
}

/// Refines `h` (mapping `x0` to `x1`, both in the same well-scaled
/// coordinates) on the pairs `idx`. Returns `h` unchanged when no step helps
/// or the parametrization does not apply.
pub(crate) fn refine(
    h: &Matrix3<f64>,
    x0: &[Point2],
    x1: &[Point2],
    idx: &[usize],
) -> Matrix3<f64> {
    let Some(mut p) = to_params(h) else {
        return *h;
    };
    let mut damping = INITIAL_DAMPING;
    for _ in 0..MAX_STEPS {
        let mut jtj = SMatrix::<f64, PARAMS, PARAMS>::zeros();
        let mut jtr = Params::zeros();
        let current = cost(&p, x0, x1, idx, Some((&mut jtj, &mut jtr)));
        if !current.is_finite() || current == 0.0 {
            break;
        }
        let mut improved = false;
        while damping < MAX_DAMPING {
            let mut a = jtj;
            for k in 0..PARAMS {
                a[(k, k)] += damping * jtj[(k, k)].max(f64::EPSILON);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&-jtr)) else {
                damping *= DAMPING_FACTOR;
                continue;
            };
            let candidate = p + step;
            let next = cost(&candidate, x0, x1, idx, None);
            if next < current {
                p = candidate;
                damping /= DAMPING_FACTOR;
                improved = current - next > MIN_RELATIVE_DECREASE * current;
                break;
            }
            damping *= DAMPING_FACTOR;
        }
        if !improved {
            break;
        }
    }
    let out = to_matrix(&p);
    if out.iter().all(|v| v.is_finite()) {
        out
    } else {
        *h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn converges_to_the_true_homography_from_a_perturbed_start() {
        let truth = Matrix3::new(0.9, -0.1, 0.2, 0.05, 1.1, -0.3, 0.08, -0.04, 1.0);
        let x0: Vec<Point2> = (0..30)
            .map(|k| [f64::from(k % 6) * 0.4 - 1.0, f64::from(k / 6) * 0.5 - 1.0])
            .collect();
        let x1: Vec<Point2> = x0
            .iter()
            .map(|p| {
                let v = truth * nalgebra::Vector3::new(p[0], p[1], 1.0);
                [v[0] / v[2], v[1] / v[2]]
            })
            .collect();
        let idx: Vec<usize> = (0..x0.len()).collect();
        let start = truth + Matrix3::from_fn(|r, c| 0.01 * ((r * 3 + c) as f64).sin());
        let start = start / start[(2, 2)];
        let refined = refine(&start, &x0, &x1, &idx);
        assert!((refined - truth).abs().max() < 1e-9, "{refined}");
        assert!((start - truth).abs().max() > 1e-3);
    }
}
