//! Homography-guided patch alignment ([`align_points`],
//! [`refine_homography_by_alignment`]).
//!
//! Each image-0 point is looked for in image 1 near where a first homography
//! puts it: image 0's patch around the point, resampled through that
//! homography, is slid over image 1 and scored by zero-mean normalised
//! cross-correlation (ZNCC); a parabola through the best score and its
//! neighbours gives the sub-pixel position. The homography is then
//! estimated again from the points that aligned. Matches that are right to
//! a few pixels become sub-pixel ones: the detector's pixel error stops
//! limiting the homography (GEOMETRY.md beside this file, "Guided patch
//! alignment for homographies").

use nalgebra::Matrix3;

use super::config::RobustConfig;
use super::homography::{estimate_homography, HomographyEstimate};
use super::{Mat3, Point2};
use crate::error::{Error, Result};
use crate::image_view::{ImageView, PixelFormat};

/// Largest patch half side and search range accepted (pixels).
pub const MAX_ALIGN_RADIUS: usize = 16;
/// Fewest aligned points that give a homography.
const MIN_POINTS: usize = 4;
/// Patches whose gray values vary less than this (standard deviation, on
/// the 0..255 scale) carry no position: they are not aligned.
const MIN_PATCH_STD: f64 = 1e-3;
/// Below this `|w|` a point maps to infinity.
const MIN_W: f64 = 1e-12;
/// Channels averaged into gray for RGB and RGBA images.
const COLOUR_CHANNELS: usize = 3;

/// Settings of [`align_points`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlignConfig {
    /// Half side of the square patch compared (pixels): 5 is an 11 x 11 patch.
    pub radius: usize,
    /// Whole-pixel search range around the predicted position (pixels).
    /// The first homography must be right to about this much.
    pub search: usize,
    /// Points whose best ZNCC is below this are not aligned, in `[-1, 1]`.
    pub min_ncc: f64,
}

impl Default for AlignConfig {
    /// An 11 x 11 patch, a +-3 px search and ZNCC >= 0.6: the settings of
    /// the Python probe (`tools.train.patch_refine`).
    fn default() -> Self {
        Self {
            radius: 5,
            search: 3,
            min_ncc: 0.6,
        }
    }
}

impl AlignConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::Config`] for a radius or search of 0 or above
    /// [`MAX_ALIGN_RADIUS`], or `min_ncc` outside `[-1, 1]`.
    pub fn validate(&self) -> Result<()> {
        if !(1..=MAX_ALIGN_RADIUS).contains(&self.radius) {
            return Err(Error::Config {
                field: "AlignConfig::radius",
                requirement: "between 1 and MAX_ALIGN_RADIUS pixels",
            });
        }
        if !(1..=MAX_ALIGN_RADIUS).contains(&self.search) {
            return Err(Error::Config {
                field: "AlignConfig::search",
                requirement: "between 1 and MAX_ALIGN_RADIUS pixels",
            });
        }
        if !(-1.0..=1.0).contains(&self.min_ncc) {
            return Err(Error::Config {
                field: "AlignConfig::min_ncc",
                requirement: "a correlation in [-1, 1]",
            });
        }
        Ok(())
    }
}

/// A gray image as `f64` values on the 0..255 scale.
#[derive(Debug, Clone)]
pub(crate) struct Gray {
    px: Vec<f64>,
    width: usize,
    height: usize,
}

impl Gray {
    /// The gray values of `view` (RGB: the mean of the three channels).
    pub(crate) fn new(view: &ImageView<'_>) -> Self {
        let (width, height) = (view.width(), view.height());
        let bpp = view.format().bytes_per_pixel();
        let mut px = Vec::with_capacity(width * height);
        for y in 0..height {
            let row = view.row(y).unwrap_or(&[]);
            for p in row.chunks_exact(bpp).take(width) {
                px.push(match view.format() {
                    PixelFormat::Gray8 => f64::from(p[0]),
                    PixelFormat::Rgb8 | PixelFormat::Rgba8 => {
                        p[..COLOUR_CHANNELS]
                            .iter()
                            .map(|&v| f64::from(v))
                            .sum::<f64>()
                            / COLOUR_CHANNELS as f64
                    }
                });
            }
            // A validated view has every row; a short one reads as black.
            px.resize((y + 1) * width, 0.0);
        }
        Self { px, width, height }
    }

    fn at(&self, x: usize, y: usize) -> f64 {
        self.px[y * self.width + x]
    }

    /// Bilinear value at `(x, y)`, if the 2 x 2 neighbourhood is inside.
    fn bilinear(&self, x: f64, y: f64) -> Option<f64> {
        let inside = x >= 0.0 && y >= 0.0;
        let (x0, y0) = (x.floor(), y.floor());
        if !inside || x0 + 1.0 >= self.width as f64 || y0 + 1.0 >= self.height as f64 {
            return None;
        }
        let (fx, fy) = (x - x0, y - y0);
        let (xi, yi) = (x0 as usize, y0 as usize);
        let top = self.at(xi, yi) * (1.0 - fx) + self.at(xi + 1, yi) * fx;
        let bottom = self.at(xi, yi + 1) * (1.0 - fx) + self.at(xi + 1, yi + 1) * fx;
        Some(top * (1.0 - fy) + bottom * fy)
    }
}

fn map(h: &Matrix3<f64>, p: Point2) -> Option<Point2> {
    let v = h * nalgebra::Vector3::new(p[0], p[1], 1.0);
    (v[2].abs() > MIN_W).then(|| [v[0] / v[2], v[1] / v[2]])
}

/// Zero-mean copy of `v` and its norm.
fn centred(v: &mut [f64]) -> f64 {
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    v.iter_mut().for_each(|x| *x -= mean);
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Vertex offset of the parabola through (-1, lo), (0, mid), (1, hi), in
/// `[-0.5, 0.5]`; 0 where the three do not bend down.
fn parabola(lo: f64, mid: f64, hi: f64) -> f64 {
    let den = lo - 2.0 * mid + hi;
    if den >= 0.0 {
        0.0
    } else {
        (0.5 * (lo - hi) / den).clamp(-0.5, 0.5)
    }
}

/// Aligns one point: the image-1 position of `p`, or `None`.
pub(super) fn align_one(
    g0: &Gray,
    g1: &Gray,
    h: &Matrix3<f64>,
    h_inv: &Matrix3<f64>,
    p: Point2,
    cfg: &AlignConfig,
) -> Option<Point2> {
    let q = map(h, p)?;
    let (r, s) = (cfg.radius as i64, cfg.search as i64);
    let reach = (r + s) as f64;
    let (cx, cy) = (q[0].round(), q[1].round());
    if !(cx.is_finite() && cy.is_finite())
        || cx < reach
        || cy < reach
        || cx + reach >= g1.width as f64
        || cy + reach >= g1.height as f64
    {
        return None;
    }
    // Image 0 seen from image 1 around q, through the first homography.
    let mut tpl = Vec::with_capacity(((2 * r + 1) * (2 * r + 1)) as usize);
    for dy in -r..=r {
        for dx in -r..=r {
            let x0 = map(h_inv, [q[0] + dx as f64, q[1] + dy as f64])?;
            tpl.push(g0.bilinear(x0[0], x0[1])?);
        }
    }
    let tpl_norm = centred(&mut tpl);
    if tpl_norm < MIN_PATCH_STD * (tpl.len() as f64).sqrt() {
        return None;
    }
    let side = (2 * s + 1) as usize;
    let patch = (2 * r + 1) as usize;
    let n = tpl.len() as f64;
    let mut scores = vec![f64::NEG_INFINITY; side * side];
    let (cx, cy) = (cx as i64, cy as i64);
    for oy in -s..=s {
        for ox in -s..=s {
            // In range: |offset| <= r + s = reach from the checked centre.
            let (x0, y0) = ((cx + ox - r) as usize, (cy + oy - r) as usize);
            let (mut sum, mut sq, mut dot) = (0.0, 0.0, 0.0);
            for (row, t) in tpl.chunks_exact(patch).enumerate() {
                let start = (y0 + row) * g1.width + x0;
                for (&w, &t) in g1.px[start..start + patch].iter().zip(t) {
                    sum += w;
                    sq += w * w;
                    dot += t * w;
                }
            }
            // The template is zero-mean, so its dot with the raw window is
            // its dot with the centred window.
            let var = sq - sum * sum / n;
            if var > 0.0 {
                scores[((oy + s) as usize) * side + (ox + s) as usize] =
                    dot / (tpl_norm * var.sqrt());
            }
        }
    }
    let (best_at, &best) = scores
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))?;
    let (by, bx) = (best_at / side, best_at % side);
    if best < cfg.min_ncc || bx == 0 || by == 0 || bx + 1 == side || by + 1 == side {
        return None;
    }
    let sub_x = parabola(scores[best_at - 1], best, scores[best_at + 1]);
    let sub_y = parabola(scores[best_at - side], best, scores[best_at + side]);
    Some([
        (cx + bx as i64 - s) as f64 + sub_x,
        (cy + by as i64 - s) as f64 + sub_y,
    ])
}

/// Where each image-0 point `p0[k]` lies in image 1, found by ZNCC of its
/// patch near its position under `h` (image 0 to image 1); `None` where the
/// patch leaves an image, is flat, correlates below `cfg.min_ncc`, or fits
/// best at the edge of the search.
///
/// # Errors
/// [`Error::Config`] for a bad `cfg`; [`Error::Geometry`] if `h` is not
/// finite or not invertible.
pub fn align_points(
    img0: &ImageView<'_>,
    img1: &ImageView<'_>,
    h: &Mat3,
    p0: &[Point2],
    cfg: &AlignConfig,
) -> Result<Vec<Option<Point2>>> {
    cfg.validate()?;
    let hm = Matrix3::from_fn(|r, c| h[r][c]);
    let h_inv = hm
        .try_inverse()
        .filter(|m| m.iter().all(|v| v.is_finite()) && hm.iter().all(|v| v.is_finite()))
        .ok_or_else(|| {
            Error::Geometry("alignment: the homography is not finite or not invertible".into())
        })?;
    let (g0, g1) = (Gray::new(img0), Gray::new(img1));
    Ok(p0
        .iter()
        .map(|&p| align_one(&g0, &g1, &hm, &h_inv, p, cfg))
        .collect())
}

/// Refines a homography by alignment: [`align_points`] under `first`, then
/// [`estimate_homography`] on the points that aligned. The returned
/// `inliers` index `p0`; a point that did not align is not an inlier.
///
/// # Errors
/// Those of [`align_points`] and [`estimate_homography`], and
/// [`Error::Geometry`] when fewer than 4 points align (keep `first` then).
pub fn refine_homography_by_alignment(
    img0: &ImageView<'_>,
    img1: &ImageView<'_>,
    p0: &[Point2],
    first: &Mat3,
    robust: &RobustConfig,
    cfg: &AlignConfig,
) -> Result<HomographyEstimate> {
    let aligned = align_points(img0, img1, first, p0, cfg)?;
    let (idx, (a, b)): (Vec<usize>, (Vec<Point2>, Vec<Point2>)) = aligned
        .iter()
        .enumerate()
        .filter_map(|(k, q)| q.map(|q| (k, (p0[k], q))))
        .unzip();
    if idx.len() < MIN_POINTS {
        return Err(Error::Geometry(format!(
            "alignment: {} of {} points aligned, {MIN_POINTS} needed \
             (is the first homography right to AlignConfig::search pixels?)",
            idx.len(),
            p0.len()
        )));
    }
    let est = estimate_homography(&a, &b, robust)?;
    let mut inliers = vec![false; p0.len()];
    for (&k, &inlier) in idx.iter().zip(&est.inliers) {
        inliers[k] = inlier;
    }
    Ok(HomographyEstimate { h: est.h, inliers })
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: usize = 160;
    const H: usize = 120;

    /// A smooth, non-repeating texture (sum of sines), 0..255.
    fn texture(x: f64, y: f64) -> f64 {
        128.0
            + 45.0 * (0.31 * x + 0.17 * y).sin()
            + 35.0 * (0.23 * y - 0.41 * x).sin()
            + 25.0 * (0.13 * x * (1.0 + 0.004 * y)).cos()
            + 20.0 * (0.37 * y + 0.05 * x * x / W as f64).sin()
    }

    /// Image 0 and image 1 = image 0 seen through `h` (image 0 to image 1).
    fn pair(h: &Matrix3<f64>) -> (Vec<u8>, Vec<u8>) {
        let inv = h.try_inverse().unwrap();
        let mut a = Vec::with_capacity(W * H);
        let mut b = Vec::with_capacity(W * H);
        for y in 0..H {
            for x in 0..W {
                a.push(texture(x as f64, y as f64).round().clamp(0.0, 255.0) as u8);
                let p = map(&inv, [x as f64, y as f64]).unwrap();
                b.push(texture(p[0], p[1]).round().clamp(0.0, 255.0) as u8);
            }
        }
        (a, b)
    }

    /// A gray view of a W x H test image.
    fn gray(px: &[u8]) -> ImageView<'_> {
        ImageView::gray(px, W, H).unwrap()
    }

    fn truth() -> Matrix3<f64> {
        Matrix3::new(1.02, 0.03, 2.3, -0.02, 0.99, -1.6, 1e-4, -5e-5, 1.0)
    }

    /// Mean distance between the image corners mapped by `a` and by `b`
    /// (infinite where a corner cannot be mapped).
    fn mean_corner_distance(a: &Mat3, b: &Mat3) -> f64 {
        let map = |h: &Mat3, p: [f64; 2]| {
            let v = h.map(|row| row[0] * p[0] + row[1] * p[1] + row[2]);
            [v[0] / v[2], v[1] / v[2]]
        };
        let (w, h) = (W as f64, H as f64);
        let corners = [[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]];
        let sum: f64 = corners
            .iter()
            .map(|&c| {
                let (p, q) = (map(a, c), map(b, c));
                (p[0] - q[0]).hypot(p[1] - q[1])
            })
            .sum();
        let mean = sum / corners.len() as f64;
        if mean.is_finite() {
            mean
        } else {
            f64::INFINITY
        }
    }

    fn to_mat3(m: &Matrix3<f64>) -> Mat3 {
        [0, 1, 2].map(|r| [0, 1, 2].map(|c| m[(r, c)]))
    }

    fn grid() -> Vec<Point2> {
        (0..48)
            .map(|k| [20.0 + (k % 8) as f64 * 16.3, 18.0 + (k / 8) as f64 * 14.7])
            .collect()
    }

    /// A first estimate off by about 1.5 px.
    fn first_estimate() -> Mat3 {
        let mut off = truth();
        off[(0, 2)] += 1.2;
        off[(1, 2)] -= 0.9;
        to_mat3(&off)
    }

    #[test]
    fn aligned_points_land_on_the_true_homography() {
        let (a, b) = pair(&truth());
        let (va, vb) = (gray(&a), gray(&b));
        let p0 = grid();
        let got = align_points(&va, &vb, &first_estimate(), &p0, &AlignConfig::default()).unwrap();
        let mut errs: Vec<f64> = p0
            .iter()
            .zip(&got)
            .filter_map(|(p, q)| {
                let t = map(&truth(), *p).unwrap();
                q.map(|q| ((q[0] - t[0]).powi(2) + (q[1] - t[1]).powi(2)).sqrt())
            })
            .collect();
        assert!(errs.len() >= p0.len() * 3 / 4, "{} aligned", errs.len());
        errs.sort_by(f64::total_cmp);
        assert!(
            errs[errs.len() / 2] < 0.2,
            "median error {}",
            errs[errs.len() / 2]
        );
    }

    #[test]
    fn refined_homography_beats_the_first_estimate() {
        let (a, b) = pair(&truth());
        let (va, vb) = (gray(&a), gray(&b));
        let p0 = grid();
        let robust = RobustConfig::homography();
        let est = refine_homography_by_alignment(
            &va,
            &vb,
            &p0,
            &first_estimate(),
            &robust,
            &AlignConfig::default(),
        )
        .unwrap();
        assert_eq!(est.inliers.len(), p0.len());
        let corner = |h: &Mat3| mean_corner_distance(h, &to_mat3(&truth()));
        let (before, after) = (corner(&first_estimate()), corner(&est.h));
        assert!(
            before > 1.0 && after < 0.3,
            "corner error {before} -> {after}"
        );
    }

    #[test]
    fn rgb_images_align_as_their_gray_mean() {
        let (a, b) = pair(&truth());
        let rgb = |g: &[u8]| g.iter().flat_map(|&v| [v, v, v]).collect::<Vec<u8>>();
        let (ra, rb) = (rgb(&a), rgb(&b));
        let (va, vb) = (
            ImageView::rgb(&ra, W, H).unwrap(),
            ImageView::rgb(&rb, W, H).unwrap(),
        );
        let (ga, gb) = (gray(&a), gray(&b));
        let cfg = AlignConfig::default();
        let p0 = grid();
        assert_eq!(
            align_points(&va, &vb, &first_estimate(), &p0, &cfg).unwrap(),
            align_points(&ga, &gb, &first_estimate(), &p0, &cfg).unwrap()
        );
    }

    #[test]
    fn points_off_the_image_non_finite_or_on_flat_patches_do_not_align() {
        let (a, b) = pair(&truth());
        let (va, vb) = (gray(&a), gray(&b));
        let cfg = AlignConfig::default();
        let odd = [
            [1.0, 1.0],
            [f64::NAN, 5.0],
            [1e300, 2.0],
            [-40.0, 60.0],
            [W as f64 - 2.0, 60.0],
        ];
        let got = align_points(&va, &vb, &first_estimate(), &odd, &cfg).unwrap();
        assert!(got.iter().all(Option::is_none), "{got:?}");
        let flat = vec![128u8; W * H];
        let vf = gray(&flat);
        let got = align_points(&vf, &vf, &first_estimate(), &grid(), &cfg).unwrap();
        assert!(got.iter().all(Option::is_none));
        let err = refine_homography_by_alignment(
            &vf,
            &vf,
            &grid(),
            &first_estimate(),
            &RobustConfig::homography(),
            &cfg,
        )
        .unwrap_err();
        assert!(err.to_string().contains("0 of 48 points aligned"), "{err}");
    }

    #[test]
    fn bad_settings_and_singular_homographies_are_errors() {
        let (a, _) = pair(&truth());
        let va = gray(&a);
        let h = first_estimate();
        for cfg in [
            AlignConfig {
                radius: 0,
                ..AlignConfig::default()
            },
            AlignConfig {
                search: MAX_ALIGN_RADIUS + 1,
                ..AlignConfig::default()
            },
            AlignConfig {
                min_ncc: f64::NAN,
                ..AlignConfig::default()
            },
        ] {
            let err = align_points(&va, &va, &h, &grid(), &cfg).unwrap_err();
            assert!(matches!(err, Error::Config { .. }), "{err}");
        }
        for bad in [
            [[0.0; 3]; 3],
            [[f64::NAN, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        ] {
            let err = align_points(&va, &va, &bad, &grid(), &AlignConfig::default()).unwrap_err();
            assert!(matches!(err, Error::Geometry(_)), "{err}");
        }
    }
}
