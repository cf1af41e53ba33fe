//! An RGB framebuffer that embedded-graphics draws on and that saves as PNG
//! or JPEG.

use std::convert::Infallible;
use std::path::Path;

use embedded_graphics::draw_target::DrawTarget;
use embedded_graphics::pixelcolor::{Rgb888, RgbColor};
use embedded_graphics::prelude::{OriginDimensions, Pixel, Size};

use liftfeat::{ImageView, PixelFormat};

use super::{paths, CliError};

/// Bytes per RGB pixel.
const RGB: usize = 3;

/// `width x height` RGB pixels, row-major.
pub struct Framebuffer {
    width: usize,
    height: usize,
    data: Vec<u8>,
}

impl Framebuffer {
    /// A black framebuffer.
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            data: vec![0; width * height * RGB],
        }
    }

    /// Copies `image` (as gray, for contrast with the coloured overlay) with
    /// its top-left corner at column `x0`.
    pub fn blit_gray(&mut self, image: &ImageView<'_>, x0: usize) {
        let bpp = image.format().bytes_per_pixel();
        for y in 0..image.height().min(self.height) {
            let Some(row) = image.row(y) else { break };
            for x in 0..image.width() {
                let (tx, px) = (x0 + x, &row[x * bpp..(x + 1) * bpp]);
                if tx >= self.width {
                    break;
                }
                let g = match image.format() {
                    PixelFormat::Gray8 => px[0],
                    PixelFormat::Rgb8 | PixelFormat::Rgba8 => {
                        ((u16::from(px[0]) + u16::from(px[1]) + u16::from(px[2])) / 3) as u8
                    }
                };
                let i = (y * self.width + tx) * RGB;
                self.data[i..i + RGB].fill(g);
            }
        }
    }

    /// The RGB bytes.
    #[cfg(test)]
    pub fn as_bytes(&self) -> &[u8] {
        &self.data
    }

    /// Saves as PNG or JPEG, following the extension of `path`.
    ///
    /// # Errors
    /// [`CliError::Usage`] for another extension, [`CliError::Write`] if the
    /// file cannot be written.
    pub fn save(&self, path: &Path) -> Result<(), CliError> {
        let format = paths::picture_format("output", path)?;
        let write = |reason: String| CliError::Write {
            path: path.to_path_buf(),
            reason,
        };
        let img =
            image::RgbImage::from_raw(self.width as u32, self.height as u32, self.data.clone())
                .ok_or_else(|| write("framebuffer size mismatch".into()))?;
        img.save_with_format(path, format)
            .map_err(|e| write(format!("cannot write the picture: {e}")))
    }
}

impl OriginDimensions for Framebuffer {
    fn size(&self) -> Size {
        Size::new(self.width as u32, self.height as u32)
    }
}

impl DrawTarget for Framebuffer {
    type Color = Rgb888;
    type Error = Infallible;

    fn draw_iter<I>(&mut self, pixels: I) -> Result<(), Infallible>
    where
        I: IntoIterator<Item = Pixel<Rgb888>>,
    {
        for Pixel(p, c) in pixels {
            let (Ok(x), Ok(y)) = (usize::try_from(p.x), usize::try_from(p.y)) else {
                continue;
            };
            if x < self.width && y < self.height {
                let i = (y * self.width + x) * RGB;
                self.data[i..i + RGB].copy_from_slice(&[c.r(), c.g(), c.b()]);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use embedded_graphics::prelude::Point;

    #[test]
    fn pixels_outside_are_clipped_and_inside_are_set() {
        let mut fb = Framebuffer::new(2, 2);
        let pixels = [
            Pixel(Point::new(1, 0), Rgb888::RED),
            Pixel(Point::new(-1, 0), Rgb888::RED),
            Pixel(Point::new(2, 1), Rgb888::RED),
        ];
        fb.draw_iter(pixels).unwrap();
        assert_eq!(fb.as_bytes(), &[0, 0, 0, 255, 0, 0, 0, 0, 0, 0, 0, 0]);
    }

    #[test]
    fn blit_places_the_gray_image_at_the_offset() {
        let mut fb = Framebuffer::new(3, 1);
        let px = [30u8, 60, 90];
        fb.blit_gray(&ImageView::rgb(&px, 1, 1).unwrap(), 2);
        assert_eq!(fb.as_bytes(), &[0, 0, 0, 0, 0, 0, 60, 60, 60]);
    }
}
