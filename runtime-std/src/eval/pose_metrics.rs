//! Relative-pose metrics (the LoFTR definitions): rotation and translation
//! angle errors, the pose error and the AUC of its recall curve.

use super::Mat3;
use crate::geometry::rigid::{mat_mul, norm, rotation_angle_deg, transpose, DEG_PER_RAD};

/// The thresholds of the paper's table, in degrees.
pub const AUC_THRESHOLDS_DEG: [f64; 3] = [5.0, 10.0, 20.0];

/// `acos((trace(R_est^T R_gt) - 1) / 2)` in degrees, in `[0, 180]`; NaN
/// entries give infinity.
pub fn rotation_error_deg(r_est: &Mat3, r_gt: &Mat3) -> f64 {
    let e = rotation_angle_deg(&mat_mul(&transpose(r_est), r_gt));
    if e.is_nan() {
        f64::INFINITY
    } else {
        e
    }
}

/// Angle between the translation directions in degrees, minimised over the
/// sign (`min(a, 180 - a)`, an essential matrix fixes `t` up to sign), in
/// `[0, 90]`. A zero or non-finite `t_est` gives infinity; a zero `t_gt`
/// (pure rotation, no direction to compare) gives 0.
pub fn translation_error_deg(t_est: &[f64; 3], t_gt: &[f64; 3]) -> f64 {
    let (ne, ng) = (norm(t_est), norm(t_gt));
    if !(ne > 0.0 && ne.is_finite()) {
        return f64::INFINITY;
    }
    if ng == 0.0 {
        return 0.0;
    }
    if !ng.is_finite() {
        return f64::INFINITY;
    }
    let cos = (t_est[0] * t_gt[0] + t_est[1] * t_gt[1] + t_est[2] * t_gt[2]) / (ne * ng);
    let a = cos.clamp(-1.0, 1.0).acos() * DEG_PER_RAD;
    a.min(180.0 - a)
}

/// `max(rotation error, translation error)` in degrees.
pub fn pose_error_deg(r_est: &Mat3, t_est: &[f64; 3], r_gt: &Mat3, t_gt: &[f64; 3]) -> f64 {
    rotation_error_deg(r_est, r_gt).max(translation_error_deg(t_est, t_gt))
}

/// Fraction of `errors` at or below `threshold` (NaN counts as a miss);
/// 0 for an empty list.
pub fn recall(errors: &[f64], threshold: f64) -> f64 {
    if errors.is_empty() {
        return 0.0;
    }
    errors.iter().filter(|&&e| e <= threshold).count() as f64 / errors.len() as f64
}

/// Area under the recall-vs-error curve from 0 to `threshold`, divided by
/// `threshold` (the standard `pose_auc`): errors sorted, recall `(i+1)/n`
/// at the i-th error, the curve starts at `(0, 0)`, trapezoids up to the
/// threshold. Failed pairs (infinity, or NaN, read as infinity) lower it.
/// 0 for an empty list or a threshold that is not positive and finite.
pub fn pose_auc(errors: &[f64], threshold: f64) -> f64 {
    if errors.is_empty() || !(threshold > 0.0 && threshold.is_finite()) {
        return 0.0;
    }
    let mut sorted: Vec<f64> = errors
        .iter()
        .map(|&e| if e.is_nan() { f64::INFINITY } else { e })
        .collect();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len() as f64;
    let (mut area, mut prev_e, mut prev_r) = (0.0, 0.0, 0.0);
    for (i, &e) in sorted.iter().enumerate() {
        if e >= threshold {
            break;
        }
        let r = (i + 1) as f64 / n;
        area += (e - prev_e) * (r + prev_r) / 2.0;
        (prev_e, prev_r) = (e, r);
    }
    // The flat piece from the last error below the threshold to the threshold.
    area += (threshold - prev_e) * prev_r;
    area / threshold
}
