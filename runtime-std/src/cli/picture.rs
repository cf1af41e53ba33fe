//! The picture of `liftfeat match`: both images side by side in gray, the
//! keypoints and an even selection of the match lines, drawn by
//! `liftfeat-core`'s draw routines. With an estimated geometry, inliers and
//! outliers get different colours; markers and lines grow with the image.

use std::path::Path;

use embedded_graphics::pixelcolor::Rgb888;
use embedded_graphics::prelude::{Point, Primitive};
use embedded_graphics::primitives::{Circle, PrimitiveStyle};
use embedded_graphics::Drawable;
use liftfeat::{Features, ImageView, Match, Matches};
use liftfeat_core::draw::{draw_matches, Marker, MatchStyle, DEFAULT_MARKER_RADIUS};

use super::framebuffer::Framebuffer;
use super::CliError;

/// Match lines drawn unless `--max-lines` says otherwise.
pub const DEFAULT_MAX_LINES: usize = 200;
/// Colour of keypoints without a match.
const KEYPOINT_COLOR: Rgb888 = Rgb888::new(0, 160, 255);
/// Colour of match lines when no geometry was estimated.
const MATCH_COLOR: Rgb888 = Rgb888::new(255, 220, 0);
/// Colour of the lines of inliers of the estimated geometry.
const INLIER_COLOR: Rgb888 = Rgb888::new(0, 230, 0);
/// Colour of the lines of its outliers.
const OUTLIER_COLOR: Rgb888 = Rgb888::new(230, 0, 0);
/// Pixels of the picture's longest side per pixel of marker radius.
const PIXELS_PER_MARKER_RADIUS: usize = 300;
/// Pixels of the picture's longest side per pixel of line width.
const PIXELS_PER_LINE_WIDTH: usize = 1200;
/// Radius of the unmatched keypoints' circles relative to the match markers.
const KEYPOINT_RADIUS_DIVISOR: u32 = 2;

/// What to draw on the picture.
pub struct MatchPicture<'a> {
    /// Features of image A.
    pub fa: &'a Features,
    /// Features of image B.
    pub fb: &'a Features,
    /// Their matches.
    pub matches: &'a Matches,
    /// `inliers[k]`: match `k` is an inlier of the estimated geometry.
    pub inliers: Option<&'a [bool]>,
    /// Most match lines drawn (0: all).
    pub max_lines: usize,
}

/// Up to `max` of `0..n`, spread evenly (every `n / max`-th); all for `max == 0`.
pub fn even_selection(n: usize, max: usize) -> Vec<usize> {
    if max == 0 || n <= max {
        return (0..n).collect();
    }
    (0..max).map(|k| k * n / max).collect()
}

/// Marker radius and line width for a picture whose longest side is `longest`.
fn scaled_style(longest: usize) -> (u32, u32) {
    let radius = (longest / PIXELS_PER_MARKER_RADIUS).max(DEFAULT_MARKER_RADIUS as usize);
    let width = (longest / PIXELS_PER_LINE_WIDTH).max(1);
    (
        u32::try_from(radius).unwrap_or(u32::MAX),
        u32::try_from(width).unwrap_or(u32::MAX),
    )
}

/// The matches to draw, in drawing order: outliers first, inliers on top,
/// each set thinned evenly; inliers get the line budget first.
fn selected(p: &MatchPicture<'_>) -> (Vec<Match>, Vec<Match>) {
    let all = p.matches.as_slice();
    let take = |set: &[usize], budget: usize| -> Vec<Match> {
        even_selection(set.len(), budget)
            .into_iter()
            .map(|k| all[set[k]])
            .collect()
    };
    let every: Vec<usize> = (0..all.len()).collect();
    let Some(inliers) = p.inliers else {
        return (Vec::new(), take(&every, p.max_lines));
    };
    let (ins, outs): (Vec<usize>, Vec<usize>) = every
        .into_iter()
        .partition(|&k| inliers.get(k).copied().unwrap_or(false));
    if p.max_lines == 0 {
        return (take(&outs, 0), take(&ins, 0));
    }
    let in_budget = p.max_lines.min(ins.len());
    let out_budget = p.max_lines - in_budget;
    let outs_drawn = if out_budget == 0 {
        Vec::new()
    } else {
        take(&outs, out_budget)
    };
    (outs_drawn, take(&ins, in_budget))
}

/// Draws `a` and `b` side by side with keypoints and matches and saves the
/// picture (PNG or JPEG, after the extension of `path`).
pub fn save_matches(
    a: &ImageView<'_>,
    b: &ImageView<'_>,
    p: &MatchPicture<'_>,
    path: &Path,
) -> Result<(), CliError> {
    let (w, h) = (a.width() + b.width(), a.height().max(b.height()));
    let mut fb_px = Framebuffer::new(w, h);
    fb_px.blit_gray(a, 0);
    fb_px.blit_gray(b, a.width());
    let offset_b = Point::new(i32::try_from(a.width()).unwrap_or(i32::MAX), 0);
    let (radius, line_width) = scaled_style(w.max(h));
    let kp_radius = (radius / KEYPOINT_RADIUS_DIVISOR).max(1);
    for (features, offset) in [(p.fa, Point::zero()), (p.fb, offset_b)] {
        let style = PrimitiveStyle::with_stroke(KEYPOINT_COLOR, 1);
        for k in features.keypoints() {
            if !(k.x.is_finite() && k.y.is_finite()) {
                continue;
            }
            let centre = offset + Point::new(k.x as i32, k.y as i32);
            let top_left = centre - Point::new(kp_radius as i32, kp_radius as i32);
            let Ok(()) = Circle::new(top_left, 2 * kp_radius + 1)
                .into_styled(style)
                .draw(&mut fb_px);
        }
    }
    let (outliers, inliers) = selected(p);
    let inlier_color = if p.inliers.is_some() {
        INLIER_COLOR
    } else {
        MATCH_COLOR
    };
    for (set, color) in [(&outliers, OUTLIER_COLOR), (&inliers, inlier_color)] {
        let style = MatchStyle::new(color, color)
            .with_line_width(line_width)
            .with_marker(Marker::Circle, radius);
        let Ok(()) = draw_matches(
            &mut fb_px,
            p.fa.keypoints(),
            p.fb.keypoints(),
            set,
            offset_b,
            &style,
        );
    }
    fb_px.save(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_selection_is_an_even_deterministic_spread() {
        assert_eq!(even_selection(10, 5), vec![0, 2, 4, 6, 8]);
        assert_eq!(even_selection(3, 5), vec![0, 1, 2]);
        assert_eq!(even_selection(4, 0), vec![0, 1, 2, 3]);
        assert_eq!(even_selection(1000, 3), vec![0, 333, 666]);
    }

    #[test]
    fn markers_and_lines_grow_with_the_picture() {
        assert_eq!(scaled_style(320), (DEFAULT_MARKER_RADIUS, 1));
        let (r, w) = scaled_style(8000);
        assert!(r > 20 && w > 5, "{r} {w}");
    }
}
