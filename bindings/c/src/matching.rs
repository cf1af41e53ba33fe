//! Mutual nearest-neighbour matching of two feature sets.

use liftfeat::{MatchOptions, Matcher, Precision};

use crate::error::{guard, Failure, LiftfeatStatus};
use crate::extractor::check_out;
use crate::features::{features_ref, LiftfeatFeatures};

/// Settings of [`liftfeat_match`]. Start from
/// [`liftfeat_match_options_default`].
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct LiftfeatMatchOptions {
    /// Keep a pair only if its cosine similarity is strictly above this;
    /// `<= 0` is off.
    pub min_similarity: f32,
    /// Lowe's ratio test on similarities; `>= 1` is off.
    pub ratio: f32,
    /// Non-zero: compare the int8 descriptors (faster, the same matches up
    /// to rounding); zero: f32, as the reference.
    pub int8: u8,
    /// Threads (0 and 1: the calling thread).
    pub threads: usize,
}

/// The default options: plain mutual nearest neighbours on f32 descriptors.
#[no_mangle]
pub extern "C" fn liftfeat_match_options_default() -> LiftfeatMatchOptions {
    let o = MatchOptions::new();
    LiftfeatMatchOptions {
        min_similarity: o.min_cossim,
        ratio: o.ratio,
        int8: 0,
        threads: o.threads,
    }
}

/// One match: keypoint `a` of the first set with keypoint `b` of the second.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LiftfeatMatch {
    /// Index into the first set's keypoints.
    pub a: u32,
    /// Index into the second set's keypoints.
    pub b: u32,
    /// Cosine similarity of the two descriptors.
    pub similarity: f32,
}

/// Matches `a` against `b`, writing up to `capacity` matches to `out` and
/// their count to `*count` (also when the buffer is too small, then with
/// [`LiftfeatStatus::Capacity`]). `options` may be null for the defaults.
/// There are never more matches than the smaller set has keypoints.
///
/// # Safety
/// `a`, `b` are live features handles; `options` is null or valid; `out`
/// holds `capacity` elements (null if 0); `count` is writable.
#[no_mangle]
pub unsafe extern "C" fn liftfeat_match(
    a: *const LiftfeatFeatures,
    b: *const LiftfeatFeatures,
    options: *const LiftfeatMatchOptions,
    out: *mut LiftfeatMatch,
    capacity: usize,
    count: *mut usize,
) -> LiftfeatStatus {
    guard(|| {
        check_out(count, "count")?;
        // SAFETY: by the caller's contract.
        let (fa, fb) = unsafe { (features_ref(a, "a")?, features_ref(b, "b")?) };
        let o = if options.is_null() {
            liftfeat_match_options_default()
        } else {
            // SAFETY: non-null and valid by the caller's contract.
            unsafe { *options }
        };
        let mut opts = MatchOptions::new();
        opts.min_cossim = o.min_similarity;
        opts.ratio = o.ratio;
        opts.threads = o.threads;
        opts.precision = if o.int8 != 0 {
            Precision::Int8
        } else {
            Precision::F32
        };
        let matches = Matcher::new(opts)?.match_features(fa, fb)?;
        let found = matches.as_slice();
        // SAFETY: checked non-null.
        unsafe { *count = found.len() };
        if found.len() > capacity {
            return Err(Failure::new(
                LiftfeatStatus::Capacity,
                format!(
                    "matches: {} needed, the buffer holds {capacity}",
                    found.len()
                ),
            ));
        }
        if found.is_empty() {
            return Ok(());
        }
        check_out(out, "out")?;
        for (k, m) in found.iter().enumerate() {
            let pair = LiftfeatMatch {
                a: m.i,
                b: m.j,
                similarity: m.similarity,
            };
            // SAFETY: `k < found.len() <= capacity` elements at `out`.
            unsafe { out.add(k).write(pair) };
        }
        Ok(())
    })
}
