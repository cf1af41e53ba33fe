//! Network input from an 8-bit image (MODEL.md §1): divide by 255, plain
//! mean of the three channels, zero padding at the bottom and right. The
//! instance normalisation is inside the exported graph.

use liftfeat_core::view::GridSize;

use crate::error::{Error, Result};
use crate::image_view::{ImageView, PixelFormat};

/// Largest 8-bit value, the divisor that maps pixels to `[0, 1]`.
const PIXEL_MAX: f32 = 255.0;
/// Number of colour channels averaged into the gray input.
const COLOR_CHANNELS: f32 = 3.0;
/// Pixel centres sit half a pixel from pixel edges.
const HALF_PIXEL: f32 = 0.5;

/// How an image is brought to the model's fixed input size.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ResizeMode {
    /// Zero padding at the bottom and right only, as the reference does. The
    /// image must fit the model input; coordinates need no mapping.
    #[default]
    Pad,
    /// Bilinear scaling by one factor (aspect ratio kept) so the image fills
    /// the model input as far as it can, then padding. Keypoints are mapped
    /// back to the original image (pixel centres at integer coordinates).
    Fit,
}

/// Where the image landed in the network input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Placement {
    /// The part of the input covered by image pixels (top-left anchored).
    pub valid: GridSize,
    /// Input pixels per original pixel, horizontally (1 for [`ResizeMode::Pad`]).
    pub scale_x: f32,
    /// Input pixels per original pixel, vertically.
    pub scale_y: f32,
}

impl Placement {
    /// Maps an input-pixel coordinate back to the original image.
    #[inline]
    pub fn to_original(self, x: f32, y: f32) -> (f32, f32) {
        if self.scale_x == 1.0 && self.scale_y == 1.0 {
            return (x, y);
        }
        (
            (x + HALF_PIXEL) / self.scale_x - HALF_PIXEL,
            (y + HALF_PIXEL) / self.scale_y - HALF_PIXEL,
        )
    }
}

/// Size of a `width x height` image scaled by one factor so that its longest
/// side becomes `side` pixels; each side is rounded to whole pixels and kept
/// at least 1. This is the size [`ResizeMode::Fit`] fills in a model input
/// made for it (`ModelConfig::for_image`).
///
/// Small images give few keypoints; running them larger helps (the CLI's
/// `--min-side`, measured in runtime-std/models/MODEL.md, "Evaluation"):
///
/// ```no_run
/// use liftfeat::{scaled_to_longest_side, ExtractConfig, Extractor, Image, Model, ModelConfig, ResizeMode};
/// # fn main() -> liftfeat::Result<()> {
/// let img = Image::open("small.png", liftfeat::DEFAULT_MAX_PIXELS)?;
/// let (w, h) = scaled_to_longest_side(img.width(), img.height(), 512);
/// let model = Model::from_path("liftfeat.onnx", ModelConfig::for_image(w, h))?;
/// let config = ExtractConfig::new().with_resize(ResizeMode::Fit);
/// let features = Extractor::new(model, config)?.extract(&img)?; // in original pixels
/// # Ok(()) }
/// ```
pub fn scaled_to_longest_side(width: usize, height: usize, side: usize) -> (usize, usize) {
    let longest = width.max(height).max(1);
    let scale = |v: usize| ((v * side + longest / 2) / longest).max(1);
    (scale(width), scale(height))
}

/// One bilinear tap pair along an axis: `v = (1 - w) * src[i] + w * src[i + 1]`.
#[derive(Clone, Copy, Debug, Default)]
struct Tap {
    index: usize,
    next: usize,
    weight: f32,
}

/// Reusable buffers for preprocessing; they grow on a new image size only.
#[derive(Debug)]
pub(crate) struct Preprocessor {
    /// `v / 255` for every 8-bit value.
    unit: [f32; 256],
    /// The gray value of a gray pixel, computed as the mean of three equal channels.
    gray: [f32; 256],
    /// Full-resolution gray image (resize mode only).
    full: Vec<f32>,
    taps_x: Vec<Tap>,
    taps_y: Vec<Tap>,
}

impl Preprocessor {
    pub(crate) fn new() -> Self {
        let mut unit = [0.0; 256];
        let mut gray = [0.0; 256];
        for v in 0..=u8::MAX {
            let a = f32::from(v) / PIXEL_MAX;
            unit[usize::from(v)] = a;
            gray[usize::from(v)] = (a + a + a) / COLOR_CHANNELS;
        }
        Self {
            unit,
            gray,
            full: Vec::new(),
            taps_x: Vec::new(),
            taps_y: Vec::new(),
        }
    }

    /// Writes the network input for `image` into `out` (`input` pixels).
    ///
    /// # Errors
    /// [`Error::ImageDoesNotFit`] in [`ResizeMode::Pad`] when the image is
    /// larger than the input.
    pub(crate) fn run(
        &mut self,
        image: &ImageView<'_>,
        input: GridSize,
        mode: ResizeMode,
        out: &mut [f32],
    ) -> Result<Placement> {
        let (w, h) = (image.width(), image.height());
        let fits = w <= input.width && h <= input.height;
        out.fill(0.0);
        match mode {
            ResizeMode::Fit if !(w == input.width && h == input.height) => {
                self.resize(image, input, out)
            }
            _ if !fits => Err(Error::ImageDoesNotFit {
                width: w,
                height: h,
                input_width: input.width,
                input_height: input.height,
            }),
            _ => {
                self.gray_rows(image, out, input.width);
                Ok(Placement {
                    valid: GridSize::new(h, w),
                    scale_x: 1.0,
                    scale_y: 1.0,
                })
            }
        }
    }

    /// Gray conversion of every row into `out` with row stride `stride`.
    fn gray_rows(&self, image: &ImageView<'_>, out: &mut [f32], stride: usize) {
        for y in 0..image.height() {
            let dst = &mut out[y * stride..y * stride + image.width()];
            let Some(src) = image.row(y) else { return };
            match image.format() {
                PixelFormat::Gray8 => {
                    for (d, &v) in dst.iter_mut().zip(src) {
                        *d = self.gray[usize::from(v)];
                    }
                }
                PixelFormat::Rgb8 => self.mean_rows(dst, src, 3),
                PixelFormat::Rgba8 => self.mean_rows(dst, src, 4),
            }
        }
    }

    fn mean_rows(&self, dst: &mut [f32], src: &[u8], step: usize) {
        for (d, px) in dst.iter_mut().zip(src.chunks_exact(step)) {
            let u = |i: usize| self.unit[usize::from(px[i])];
            *d = (u(0) + u(1) + u(2)) / COLOR_CHANNELS;
        }
    }

    /// Scales the gray image into the top-left of `out`.
    fn resize(
        &mut self,
        image: &ImageView<'_>,
        input: GridSize,
        out: &mut [f32],
    ) -> Result<Placement> {
        let (w, h) = (image.width(), image.height());
        let scale = (input.width as f32 / w as f32).min(input.height as f32 / h as f32);
        let rw = ((w as f32 * scale).round() as usize).clamp(1, input.width);
        let rh = ((h as f32 * scale).round() as usize).clamp(1, input.height);
        self.full.resize(w * h, 0.0);
        let mut full = std::mem::take(&mut self.full);
        self.gray_rows(image, &mut full, w);
        let placement = Placement {
            valid: GridSize::new(rh, rw),
            scale_x: rw as f32 / w as f32,
            scale_y: rh as f32 / h as f32,
        };
        fill_taps(&mut self.taps_x, rw, w, placement.scale_x);
        fill_taps(&mut self.taps_y, rh, h, placement.scale_y);
        for (oy, ty) in self.taps_y.iter().enumerate() {
            let (r0, r1) = (&full[ty.index * w..][..w], &full[ty.next * w..][..w]);
            let dst = &mut out[oy * input.width..][..rw];
            for (d, tx) in dst.iter_mut().zip(&self.taps_x) {
                let top = r0[tx.index] + tx.weight * (r0[tx.next] - r0[tx.index]);
                let bottom = r1[tx.index] + tx.weight * (r1[tx.next] - r1[tx.index]);
                *d = top + ty.weight * (bottom - top);
            }
        }
        self.full = full;
        Ok(placement)
    }
}

/// Bilinear taps for `n_out` output pixels over `n_in` source pixels with
/// half-pixel centres; positions are clamped to the source.
fn fill_taps(taps: &mut Vec<Tap>, n_out: usize, n_in: usize, scale: f32) {
    taps.clear();
    let last = (n_in - 1) as f32;
    taps.extend((0..n_out).map(|o| {
        let pos = ((o as f32 + HALF_PIXEL) / scale - HALF_PIXEL).clamp(0.0, last);
        let index = pos.floor() as usize;
        Tap {
            index,
            next: (index + 1).min(n_in - 1),
            weight: pos - index as f32,
        }
    }));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(
        view: &ImageView<'_>,
        input: GridSize,
        mode: ResizeMode,
    ) -> (Vec<f32>, Result<Placement>) {
        let mut out = vec![f32::NAN; input.height * input.width];
        let p = Preprocessor::new().run(view, input, mode, &mut out);
        (out, p)
    }

    #[test]
    fn longest_side_scaling_keeps_the_aspect_ratio() {
        assert_eq!(scaled_to_longest_side(256, 256, 512), (512, 512));
        assert_eq!(scaled_to_longest_side(320, 240, 512), (512, 384));
        assert_eq!(scaled_to_longest_side(300, 200, 512), (512, 341));
        assert_eq!(scaled_to_longest_side(1000, 562, 500), (500, 281));
        assert_eq!(scaled_to_longest_side(1000, 1, 10), (10, 1));
    }

    #[test]
    fn pad_places_gray_top_left_and_zeros_the_rest() {
        let px = [0u8, 255, 51, 102];
        let view = ImageView::gray(&px, 2, 2).unwrap();
        let (out, p) = run(&view, GridSize::new(3, 4), ResizeMode::Pad);
        assert_eq!(p.unwrap().valid, GridSize::new(2, 2));
        let expect = [0.0, 1.0, 0.0, 0.0, 0.2, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        for (a, b) in out.iter().zip(expect) {
            assert!((a - b).abs() < 1e-6, "{out:?}");
        }
    }

    #[test]
    fn rgb_is_the_plain_channel_mean() {
        let px = [30u8, 60, 90, 255, 0, 0];
        let view = ImageView::rgb(&px, 2, 1).unwrap();
        let (out, _) = run(&view, GridSize::new(1, 2), ResizeMode::Pad);
        assert!((out[0] - 60.0 / 255.0).abs() < 1e-6);
        assert!((out[1] - 85.0 / 255.0).abs() < 1e-6);
    }

    #[test]
    fn pad_mode_rejects_an_image_larger_than_the_input() {
        let px = [0u8; 6];
        let view = ImageView::gray(&px, 3, 2).unwrap();
        let (_, p) = run(&view, GridSize::new(2, 2), ResizeMode::Pad);
        assert!(matches!(
            p,
            Err(Error::ImageDoesNotFit {
                width: 3,
                height: 2,
                ..
            })
        ));
    }

    #[test]
    fn fit_halves_a_double_size_image_and_maps_centres_back() {
        let px: Vec<u8> = (0..16).map(|i| (i * 10) as u8).collect();
        let view = ImageView::gray(&px, 4, 4).unwrap();
        let (out, p) = run(&view, GridSize::new(2, 2), ResizeMode::Fit);
        let p = p.unwrap();
        assert_eq!(p.valid, GridSize::new(2, 2));
        // Output (0,0) lies between source pixels (0..1, 0..1): mean of 0, 10, 40, 50.
        assert!((out[0] - 25.0 / 255.0).abs() < 1e-6, "{out:?}");
        assert_eq!(p.to_original(0.0, 1.0), (0.5, 2.5));
    }
}
