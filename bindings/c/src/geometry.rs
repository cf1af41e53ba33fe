//! A robust homography between two matched feature sets.

use liftfeat::{estimate_homography, Point2, RobustConfig};

use crate::error::{guard, Failure, LiftfeatStatus};
use crate::extractor::check_out;
use crate::features::{features_ref, LiftfeatFeatures};
use crate::matching::LiftfeatMatch;

/// Estimates the homography `H` (row-major, 9 doubles, `x_b ~ H x_a`) that
/// maps the first image onto the second from `count` matches, with the
/// library's robust estimator (MSAC, 3 px threshold, a fixed seed).
/// `inliers`, if not null, receives one byte per match: 1 for an inlier.
/// `*inlier_count` receives the number of inliers.
///
/// # Safety
/// `a`, `b` are live features handles; `matches` holds `count` elements;
/// `h` holds 9 writable doubles; `inliers` is null or holds `count` bytes;
/// `inlier_count` is writable.
#[no_mangle]
pub unsafe extern "C" fn liftfeat_estimate_homography(
    a: *const LiftfeatFeatures,
    b: *const LiftfeatFeatures,
    matches: *const LiftfeatMatch,
    count: usize,
    h: *mut f64,
    inliers: *mut u8,
    inlier_count: *mut usize,
) -> LiftfeatStatus {
    guard(|| {
        check_out(h, "h")?;
        check_out(inlier_count, "inlier_count")?;
        // SAFETY: by the caller's contract.
        let (fa, fb) = unsafe { (features_ref(a, "a")?, features_ref(b, "b")?) };
        if count > 0 && matches.is_null() {
            return Err(Failure::argument("matches is null"));
        }
        let given = if count == 0 {
            &[][..]
        } else {
            // SAFETY: `count` readable elements at `matches`.
            unsafe { std::slice::from_raw_parts(matches, count) }
        };
        let (ka, kb) = (fa.keypoints(), fb.keypoints());
        let mut p0: Vec<Point2> = Vec::with_capacity(given.len());
        let mut p1: Vec<Point2> = Vec::with_capacity(given.len());
        for pair in given {
            let (Some(x), Some(y)) = (ka.get(pair.a as usize), kb.get(pair.b as usize)) else {
                return Err(Failure::argument(format!(
                    "match ({}, {}) is out of range of {} and {} keypoints",
                    pair.a,
                    pair.b,
                    ka.len(),
                    kb.len()
                )));
            };
            p0.push([f64::from(x.x), f64::from(x.y)]);
            p1.push([f64::from(y.x), f64::from(y.y)]);
        }
        let estimate = estimate_homography(&p0, &p1, &RobustConfig::homography())?;
        for (k, v) in estimate.h.iter().flatten().enumerate() {
            // SAFETY: `h` holds 9 doubles and `k < 9`.
            unsafe { h.add(k).write(*v) };
        }
        let n = estimate.inliers.iter().filter(|&&i| i).count();
        // SAFETY: checked non-null.
        unsafe { *inlier_count = n };
        if !inliers.is_null() {
            for (k, &i) in estimate.inliers.iter().enumerate() {
                // SAFETY: `inliers` holds `count` bytes and `k < count`.
                unsafe { inliers.add(k).write(u8::from(i)) };
            }
        }
        Ok(())
    })
}
