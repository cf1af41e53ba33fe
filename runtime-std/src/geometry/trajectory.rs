//! Trajectory metrics of visual odometry against ground truth (camera-to-
//! world poses `T_w_cam`, one per frame, in the same order):
//!
//! - ATE, absolute trajectory error: the RMSE of camera positions after the
//!   estimated positions are aligned to the true ones by the least-squares
//!   rigid (or similarity) transform of Umeyama (1991), computed with an SVD
//!   of the 3x3 cross-covariance (nalgebra), with the reflection fix.
//! - RPE, relative pose error over one frame step: for each step
//!   `E_i = (Q_i^-1 Q_{i+1})^-1 (P_i^-1 P_{i+1})` (`Q` true, `P` estimated);
//!   the translation error is `|t(E_i)|`, the rotation error its angle.
//!   Scale-free only for rotation: compare translations only when the
//!   estimate has the true scale (VO with ground-truth step lengths).

use nalgebra::{Matrix3, Vector3};

use super::rigid::RigidTransform;
use crate::error::{Error, Result};

/// How the estimated trajectory is aligned to the true one before the ATE.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Alignment {
    /// None: both trajectories share the first frame's world (VO starts at identity).
    None,
    /// Rotation and translation (the estimate has the true scale).
    Rigid,
    /// Rotation, translation and one scale (monocular VO without scale).
    Similarity,
}

/// The absolute trajectory error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ate {
    /// Root mean square position error after alignment.
    pub rmse: f64,
    /// Mean position error.
    pub mean: f64,
    /// Largest position error.
    pub max: f64,
    /// The alignment applied to estimated positions: `x_gt ~ scale * r x + t`.
    pub alignment: RigidTransform,
    /// Its scale (1 unless [`Alignment::Similarity`]).
    pub scale: f64,
}

/// The relative pose error over one frame step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rpe {
    /// Number of steps (frames - 1).
    pub steps: usize,
    /// RMSE of the translation errors (units of the poses).
    pub translation_rmse: f64,
    /// Mean translation error.
    pub translation_mean: f64,
    /// RMSE of the rotation errors in degrees.
    pub rotation_rmse_deg: f64,
    /// Mean rotation error in degrees.
    pub rotation_mean_deg: f64,
    /// Largest rotation error in degrees.
    pub rotation_max_deg: f64,
}

/// Checks that both trajectories have the same length, at least `min`
/// poses, and finite values.
fn check(est: &[RigidTransform], gt: &[RigidTransform], min: usize) -> Result<()> {
    if est.len() != gt.len() {
        return Err(Error::Eval(format!(
            "trajectories differ in length: {} estimated poses, {} true poses",
            est.len(),
            gt.len()
        )));
    }
    if est.len() < min {
        return Err(Error::Eval(format!(
            "at least {min} poses are needed, found {}",
            est.len()
        )));
    }
    if let Some(i) = est.iter().chain(gt).position(|p| !p.is_finite()) {
        return Err(Error::Eval(format!(
            "pose {} of the {} trajectory is not finite",
            i % est.len(),
            if i < est.len() { "estimated" } else { "true" }
        )));
    }
    Ok(())
}

/// The least-squares `(T, s)` with `dst_i ~ s R src_i + t` (Umeyama 1991);
/// `with_scale = false` fixes `s = 1`.
///
/// # Errors
/// [`Error::Eval`] for lists of different or zero length, or non-finite points.
pub fn umeyama(
    src: &[[f64; 3]],
    dst: &[[f64; 3]],
    with_scale: bool,
) -> Result<(RigidTransform, f64)> {
    if src.len() != dst.len() || src.is_empty() {
        return Err(Error::Eval(format!(
            "alignment needs two point lists of the same non-zero length, found {} and {}",
            src.len(),
            dst.len()
        )));
    }
    if src.iter().chain(dst).flatten().any(|v| !v.is_finite()) {
        return Err(Error::Eval("alignment points must be finite".into()));
    }
    let to_v = |p: &[f64; 3]| Vector3::new(p[0], p[1], p[2]);
    let n = src.len() as f64;
    let mu_s = src.iter().map(to_v).sum::<Vector3<f64>>() / n;
    let mu_d = dst.iter().map(to_v).sum::<Vector3<f64>>() / n;
    let mut cov = Matrix3::zeros();
    let mut var_s = 0.0;
    for (s, d) in src.iter().zip(dst) {
        let (cs, cd) = (to_v(s) - mu_s, to_v(d) - mu_d);
        cov += cd * cs.transpose();
        var_s += cs.norm_squared();
    }
    cov /= n;
    var_s /= n;
    let svd = cov.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(Error::Eval("alignment SVD did not converge".into()));
    };
    let mut sign = Matrix3::identity();
    if u.determinant() * v_t.determinant() < 0.0 {
        sign[(2, 2)] = -1.0;
    }
    let r = u * sign * v_t;
    let scale = if with_scale && var_s > 0.0 {
        (Matrix3::from_diagonal(&svd.singular_values) * sign).trace() / var_s
    } else {
        1.0
    };
    let t = mu_d - scale * r * mu_s;
    let rows = [0, 1, 2].map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]);
    Ok((RigidTransform::new(rows, [t[0], t[1], t[2]]), scale))
}

/// The absolute trajectory error of `est` against `gt`.
///
/// # Errors
/// [`Error::Eval`] for trajectories of different or zero length, or
/// non-finite poses.
pub fn absolute_trajectory_error(
    est: &[RigidTransform],
    gt: &[RigidTransform],
    alignment: Alignment,
) -> Result<Ate> {
    check(est, gt, 1)?;
    let p_est: Vec<[f64; 3]> = est.iter().map(|p| p.t).collect();
    let p_gt: Vec<[f64; 3]> = gt.iter().map(|p| p.t).collect();
    let (align, scale) = match alignment {
        Alignment::None => (RigidTransform::IDENTITY, 1.0),
        Alignment::Rigid => umeyama(&p_est, &p_gt, false)?,
        Alignment::Similarity => umeyama(&p_est, &p_gt, true)?,
    };
    let errors: Vec<f64> = p_est
        .iter()
        .zip(&p_gt)
        .map(|(e, g)| {
            let scaled = [e[0] * scale, e[1] * scale, e[2] * scale];
            let a = align.apply(&scaled);
            let d = [a[0] - g[0], a[1] - g[1], a[2] - g[2]];
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        })
        .collect();
    let n = errors.len() as f64;
    Ok(Ate {
        rmse: (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
        mean: errors.iter().sum::<f64>() / n,
        max: errors.iter().copied().fold(0.0, f64::max),
        alignment: align,
        scale,
    })
}

/// The relative pose error of `est` against `gt` over one frame step.
///
/// # Errors
/// [`Error::Eval`] for trajectories of different length, fewer than 2
/// poses, or non-finite poses.
pub fn relative_pose_error(est: &[RigidTransform], gt: &[RigidTransform]) -> Result<Rpe> {
    check(est, gt, 2)?;
    let (mut t_sq, mut t_sum, mut r_sq, mut r_sum, mut r_max) = (0.0, 0.0, 0.0, 0.0, 0.0_f64);
    for (e, g) in est.windows(2).zip(gt.windows(2)) {
        let step_est = e[0].inverse().compose(&e[1]);
        let step_gt = g[0].inverse().compose(&g[1]);
        let err = step_gt.inverse().compose(&step_est);
        let (t, r) = (err.translation_norm(), err.rotation_angle_deg());
        t_sq += t * t;
        t_sum += t;
        r_sq += r * r;
        r_sum += r;
        r_max = r_max.max(r);
    }
    let steps = est.len() - 1;
    let n = steps as f64;
    Ok(Rpe {
        steps,
        translation_rmse: (t_sq / n).sqrt(),
        translation_mean: t_sum / n,
        rotation_rmse_deg: (r_sq / n).sqrt(),
        rotation_mean_deg: r_sum / n,
        rotation_max_deg: r_max,
    })
}
