//! Translation-only alignment of matches ([`align_matches`]).
//!
//! For small motions (consecutive video frames, rectified stereo) the patch
//! around each image-0 point is slid, unwarped, over image 1 around its
//! matched point and scored by ZNCC, as in [`super::align_points`]; a
//! parabola gives the sub-pixel position. Keeping only the matches that
//! align, at their aligned positions, lowers the rotation error of frame-to-
//! frame VO about threefold on the rendered corridor (GEOMETRY.md,
//! "Aligned matches for pose").

use nalgebra::Matrix3;

use super::align::{align_one, AlignConfig, Gray};
use super::Point2;
use crate::error::{Error, Result};
use crate::image_view::ImageView;

/// Where each image-0 point `p0[k]` lies in image 1 near its match `p1[k]`,
/// by ZNCC of its unwarped patch; `None` where a patch leaves an image, is
/// flat, correlates below `cfg.min_ncc`, fits best at the edge of the
/// search, or a point is not finite.
///
/// # Errors
/// [`Error::Config`] for a bad `cfg`; [`Error::Geometry`] when `p0` and `p1`
/// differ in length.
pub fn align_matches(
    img0: &ImageView<'_>,
    img1: &ImageView<'_>,
    p0: &[Point2],
    p1: &[Point2],
    cfg: &AlignConfig,
) -> Result<Vec<Option<Point2>>> {
    cfg.validate()?;
    check_lengths(p0, p1)?;
    Ok(align_gray(&Gray::new(img0), &Gray::new(img1), p0, p1, cfg))
}

/// [`align_matches`] on images already in gray (`cfg` validated, lengths checked).
pub(crate) fn align_gray(
    g0: &Gray,
    g1: &Gray,
    p0: &[Point2],
    p1: &[Point2],
    cfg: &AlignConfig,
) -> Vec<Option<Point2>> {
    p0.iter()
        .zip(p1)
        .map(|(&a, &b)| {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            if !(dx.is_finite() && dy.is_finite()) {
                return None;
            }
            let h = Matrix3::new(1.0, 0.0, dx, 0.0, 1.0, dy, 0.0, 0.0, 1.0);
            let h_inv = Matrix3::new(1.0, 0.0, -dx, 0.0, 1.0, -dy, 0.0, 0.0, 1.0);
            align_one(g0, g1, &h, &h_inv, a, cfg)
        })
        .collect()
}

/// The pairs `(p0[k], q)` whose image-1 point aligned to `q`.
pub fn aligned_pairs(p0: &[Point2], aligned: &[Option<Point2>]) -> (Vec<Point2>, Vec<Point2>) {
    p0.iter()
        .zip(aligned)
        .filter_map(|(&a, q)| q.map(|q| (a, q)))
        .unzip()
}

/// [`Error::Geometry`] unless both point lists have one entry per match.
pub(crate) fn check_lengths(p0: &[Point2], p1: &[Point2]) -> Result<()> {
    if p0.len() == p1.len() {
        Ok(())
    } else {
        Err(Error::Geometry(format!(
            "alignment: {} image-0 points but {} image-1 points",
            p0.len(),
            p1.len()
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: usize = 120;
    const H: usize = 100;
    /// True shift of image 1 against image 0 (pixels).
    const SHIFT: Point2 = [2.3, -1.6];

    /// A smooth, non-repeating texture (sum of sines), 0..255.
    fn texture(x: f64, y: f64) -> u8 {
        (128.0
            + 50.0 * (0.29 * x + 0.13 * y).sin()
            + 40.0 * (0.21 * y - 0.37 * x).sin()
            + 25.0 * (0.11 * x * (1.0 + 0.005 * y)).cos())
        .round()
        .clamp(0.0, 255.0) as u8
    }

    fn shifted_pair() -> (Vec<u8>, Vec<u8>) {
        let a = (0..W * H)
            .map(|i| texture((i % W) as f64, (i / W) as f64))
            .collect();
        let b = (0..W * H)
            .map(|i| texture((i % W) as f64 - SHIFT[0], (i / W) as f64 - SHIFT[1]))
            .collect();
        (a, b)
    }

    fn gray(px: &[u8]) -> ImageView<'_> {
        ImageView::gray(px, W, H).unwrap()
    }

    fn grid() -> Vec<Point2> {
        (0..5)
            .flat_map(|j| (0..5).map(move |i| [25.0 + 15.0 * i as f64, 22.0 + 13.0 * j as f64]))
            .collect()
    }

    #[test]
    fn matches_off_by_a_pixel_or_two_align_to_the_true_shift() {
        let (a, b) = shifted_pair();
        let (va, vb) = (gray(&a), gray(&b));
        let p0 = grid();
        // Matched points off the truth by whole pixels, as detections are.
        let p1: Vec<Point2> = p0
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let off = [(k % 3) as f64 - 1.0, (k % 2) as f64];
                [
                    (p[0] + SHIFT[0]).round() + off[0],
                    (p[1] + SHIFT[1]).round() + off[1],
                ]
            })
            .collect();
        let aligned = align_matches(&va, &vb, &p0, &p1, &AlignConfig::default()).unwrap();
        let (a0, q) = aligned_pairs(&p0, &aligned);
        assert!(a0.len() >= 20, "{} of {} aligned", a0.len(), p0.len());
        let mut errs: Vec<f64> = a0
            .iter()
            .zip(&q)
            .map(|(p, q)| {
                ((q[0] - p[0] - SHIFT[0]).powi(2) + (q[1] - p[1] - SHIFT[1]).powi(2)).sqrt()
            })
            .collect();
        errs.sort_by(f64::total_cmp);
        // Whole-pixel match errors (0.5-1.4 px here) become sub-pixel ones;
        // the parabola locks towards whole pixels by up to about 0.3 px.
        assert!(
            errs[errs.len() / 2] < 0.3,
            "median error {}",
            errs[errs.len() / 2]
        );
        assert!(
            errs[errs.len() - 1] < 0.5,
            "worst error {}",
            errs[errs.len() - 1]
        );
    }

    #[test]
    fn unequal_lengths_bad_settings_and_bad_points_are_handled() {
        let (a, b) = shifted_pair();
        let (va, vb) = (gray(&a), gray(&b));
        let cfg = AlignConfig::default();
        let p = [[50.0, 50.0]];
        assert!(matches!(
            align_matches(&va, &vb, &p, &[], &cfg),
            Err(Error::Geometry(_))
        ));
        let bad = AlignConfig {
            min_ncc: f64::NAN,
            ..cfg
        };
        assert!(matches!(
            align_matches(&va, &vb, &p, &p, &bad),
            Err(Error::Config { .. })
        ));
        let odd = [[f64::NAN, 50.0], [50.0, 50.0], [1.0, 1.0], [1e12, -1e12]];
        let out = align_matches(&va, &vb, &odd, &odd, &cfg).unwrap();
        assert_eq!(out.len(), odd.len());
        assert!(out[0].is_none() && out[2].is_none() && out[3].is_none());
    }
}
