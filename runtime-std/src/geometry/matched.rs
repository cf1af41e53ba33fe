//! [`matched_points`]: pixel positions of matched keypoints.

use super::Point2;
use crate::features::Features;
use crate::matcher::Matches;

/// The pixel positions of the matched keypoints: entry `k` of the first list
/// is keypoint `m[k].i` of `a`, of the second keypoint `m[k].j` of `b`.
/// A match whose index is out of range for `a` or `b` (matches of other
/// feature sets) is skipped, so both lists always have the same length.
pub fn matched_points(a: &Features, b: &Features, m: &Matches) -> (Vec<Point2>, Vec<Point2>) {
    let (ka, kb) = (a.keypoints(), b.keypoints());
    m.as_slice()
        .iter()
        .filter_map(|mt| {
            let pa = ka.get(usize::try_from(mt.i).ok()?)?;
            let pb = kb.get(usize::try_from(mt.j).ok()?)?;
            Some((
                [f64::from(pa.x), f64::from(pa.y)],
                [f64::from(pb.x), f64::from(pb.y)],
            ))
        })
        .unzip()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matcher::{MatchOptions, Matcher};
    use liftfeat_core::view::GridSize;
    use liftfeat_core::DESCRIPTOR_DIM;

    /// Features whose keypoint `k` sits at `(10 k + 1, 2 k)` with the unit
    /// descriptor `e_{code(k)}`.
    fn features(n: usize, code: impl Fn(usize) -> usize) -> Features {
        let mut f = Features::new();
        f.prepare(n, GridSize::new(64, 64));
        for k in 0..n {
            f.keypoints[k].x = 10.0 * k as f32 + 1.0;
            f.keypoints[k].y = 2.0 * k as f32;
            f.descriptors[k * DESCRIPTOR_DIM + code(k)] = 1.0;
        }
        f.len = n;
        f
    }

    #[test]
    fn positions_follow_the_match_indices() {
        // b holds a's descriptors in reverse order: a[k] matches b[3 - k].
        let a = features(4, |k| k);
        let b = features(4, |k| 3 - k);
        let m = Matcher::new(MatchOptions::new())
            .and_then(|mut m| m.match_features(&a, &b))
            .unwrap_or_default();
        let (pa, pb) = matched_points(&a, &b, &m);
        assert_eq!(pa, vec![[1.0, 0.0], [11.0, 2.0], [21.0, 4.0], [31.0, 6.0]]);
        assert_eq!(pb, vec![[31.0, 6.0], [21.0, 4.0], [11.0, 2.0], [1.0, 0.0]]);
        // Matches of bigger sets than `a`: out-of-range indices are skipped.
        let (pa, pb) = matched_points(&features(2, |k| k), &b, &m);
        assert_eq!((pa.len(), pb.len()), (2, 2));
    }
}
