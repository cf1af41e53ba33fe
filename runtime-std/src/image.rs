//! Owned 8-bit images decoded from PNG, JPEG or PNM, with a pixel limit that
//! is checked before any pixel is decoded, and truncated JPEG and PNG files
//! refused (their decoders would fill the missing rows).

mod complete;

use std::io::Cursor;
use std::path::Path;

use crate::error::{Error, Result};
use crate::image_view::{ImageView, PixelFormat};

/// Default largest image accepted, in pixels (4096 x 4096).
pub const DEFAULT_MAX_PIXELS: usize = 4096 * 4096;

/// Bytes per pixel the decoder may allocate beyond the final image (a 16-bit
/// RGBA intermediate), used to bound its memory.
const DECODER_BYTES_PER_PIXEL: u64 = 8;

/// An owned 8-bit gray, RGB or RGBA image.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    data: Vec<u8>,
    width: usize,
    height: usize,
    format: PixelFormat,
}

impl Image {
    /// Reads and decodes a PNG, JPEG or PNM file.
    ///
    /// # Errors
    /// [`Error::ImageRead`] if the file cannot be read, [`Error::ImageDecode`]
    /// if it is not a valid image or a JPEG or PNG file is truncated (no
    /// end-of-image marker, no `IEND` chunk), [`Error::EmptyImage`] or
    /// [`Error::ImageTooLarge`] for its size (checked from the header, before decoding).
    pub fn open(path: impl AsRef<Path>, max_pixels: usize) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| Error::ImageRead {
            path: path.to_path_buf(),
            source,
        })?;
        Self::decode_inner(&bytes, max_pixels).map_err(|e| match e {
            Error::ImageDecode { reason, .. } => Error::ImageDecode {
                path: Some(path.to_path_buf()),
                reason,
            },
            other => other,
        })
    }

    /// Decodes a PNG, JPEG or PNM image held in memory.
    ///
    /// # Errors
    /// As [`Image::open`], without the file errors.
    pub fn decode(bytes: &[u8], max_pixels: usize) -> Result<Self> {
        Self::decode_inner(bytes, max_pixels)
    }

    fn decode_inner(bytes: &[u8], max_pixels: usize) -> Result<Self> {
        let decode_err = |e: image::ImageError| Error::ImageDecode {
            path: None,
            reason: e.to_string(),
        };
        let reader = || image::ImageReader::new(Cursor::new(bytes)).with_guessed_format();
        let io_err = |e: std::io::Error| Error::ImageDecode {
            path: None,
            reason: e.to_string(),
        };
        let guessed = reader().map_err(io_err)?;
        let format = guessed.format();
        let (w, h) = guessed.into_dimensions().map_err(decode_err)?;
        let (width, height) = (w as usize, h as usize);
        check_size(width, height, max_pixels)?;
        if let Some(format) = format {
            complete::check_complete(bytes, format)
                .map_err(|reason| Error::ImageDecode { path: None, reason })?;
        }
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(w);
        limits.max_image_height = Some(h);
        limits.max_alloc = Some((width as u64) * (height as u64) * DECODER_BYTES_PER_PIXEL);
        let mut r = reader().map_err(io_err)?;
        r.limits(limits);
        let decoded = r.decode().map_err(decode_err)?;
        Ok(Self::from_dynamic(decoded))
    }

    /// Converts a decoded image, keeping 8-bit gray / RGB / RGBA as they are
    /// and converting other formats to 8-bit RGB.
    fn from_dynamic(img: image::DynamicImage) -> Self {
        let (width, height) = (img.width() as usize, img.height() as usize);
        let (data, format) = match img {
            image::DynamicImage::ImageLuma8(g) => (g.into_raw(), PixelFormat::Gray8),
            image::DynamicImage::ImageRgba8(c) => (c.into_raw(), PixelFormat::Rgba8),
            other => (other.into_rgb8().into_raw(), PixelFormat::Rgb8),
        };
        Self {
            data,
            width,
            height,
            format,
        }
    }

    /// Wraps tightly packed pixels.
    ///
    /// # Errors
    /// [`Error::EmptyImage`] for a zero side, [`Error::ImageBuffer`] if
    /// `data.len() != width * height * bytes_per_pixel`.
    pub fn from_raw(
        data: Vec<u8>,
        width: usize,
        height: usize,
        format: PixelFormat,
    ) -> Result<Self> {
        let stride = width.saturating_mul(format.bytes_per_pixel());
        ImageView::new(&data, width, height, stride, format)?;
        let expected = stride.saturating_mul(height);
        if data.len() != expected {
            return Err(Error::ImageBuffer {
                what: "pixel data",
                expected,
                actual: data.len(),
            });
        }
        Ok(Self {
            data,
            width,
            height,
            format,
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Pixel layout.
    pub fn format(&self) -> PixelFormat {
        self.format
    }

    /// The raw, tightly packed pixels.
    pub fn as_bytes(&self) -> &[u8] {
        &self.data
    }

    /// A borrowed view for [`crate::Extractor::extract`].
    pub fn view(&self) -> ImageView<'_> {
        ImageView::from_parts(&self.data, self.width, self.height, self.format)
    }
}

/// Checks that an image is non-empty and has at most `max_pixels` pixels.
pub(crate) fn check_size(width: usize, height: usize, max_pixels: usize) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(Error::EmptyImage { width, height });
    }
    match width.checked_mul(height) {
        Some(n) if n <= max_pixels => Ok(()),
        _ => Err(Error::ImageTooLarge {
            width,
            height,
            limit: max_pixels,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A seed of the `image_decode` fuzz corpus.
    fn seed(name: &str) -> Vec<u8> {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../fuzz/corpus/image_decode/");
        std::fs::read(format!("{dir}{name}")).unwrap_or_else(|e| panic!("{name}: {e}"))
    }

    #[test]
    fn truncated_seeds_of_the_fuzz_corpus_are_refused() {
        for whole in ["rgb.jpg", "progressive.jpg", "rgb.png"] {
            assert!(
                Image::decode(&seed(whole), DEFAULT_MAX_PIXELS).is_ok(),
                "{whole}"
            );
            let (stem, ext) = whole.split_once('.').unwrap_or_default();
            for cut in [format!("{stem}_half.{ext}"), format!("{stem}_no_end.{ext}")] {
                let err = Image::decode(&seed(&cut), DEFAULT_MAX_PIXELS).unwrap_err();
                // Cut inside the header, the decoder refuses it; cut later,
                // the completeness check does.
                assert!(matches!(&err, Error::ImageDecode { .. }), "{cut}: {err}");
                if cut.contains("no_end") {
                    assert!(err.to_string().contains("truncated"), "{cut}: {err}");
                }
            }
        }
    }
}
