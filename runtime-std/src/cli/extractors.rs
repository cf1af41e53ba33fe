//! Extractors for images of many sizes: a model is pinned to one input size,
//! so the evaluation commands keep a few, keyed by input size and resize mode.

use liftfeat::{Extractor, Features, Image, Model, ModelConfig, ResizeMode};

use super::{CliError, CommonArgs};

/// Extractors kept at once; the oldest is dropped beyond this. HPatches
/// sequences share sizes within a sequence, so a few cover a whole run.
const CACHE_SIZE: usize = 4;

/// A small cache of extractors over one model's bytes.
pub struct Extractors<'a> {
    common: &'a CommonArgs,
    bytes: &'a [u8],
    /// Longest image side; larger images are scaled down to it (smaller
    /// ones are scaled up by `--min-side`, [`CommonArgs`]).
    max_side: Option<usize>,
    cache: Vec<(ModelConfig, ResizeMode, Extractor)>,
}

impl<'a> Extractors<'a> {
    /// No extractor yet; `max_side` scales larger images down (keypoints
    /// are still reported in original pixels).
    pub fn new(common: &'a CommonArgs, bytes: &'a [u8], max_side: Option<usize>) -> Self {
        Self {
            common,
            bytes,
            max_side,
            cache: Vec::new(),
        }
    }

    /// The features of `image`, from an extractor for its size (and for
    /// `--board`, the board's largest input), as single extractions get.
    pub fn extract(&mut self, image: &Image, out: &mut Features) -> Result<(), CliError> {
        let (config, resize) =
            self.common
                .input_at(image.width(), image.height(), self.max_side)?;
        let found = self
            .cache
            .iter()
            .position(|(c, r, _)| *c == config && *r == resize);
        let index = match found {
            Some(i) => i,
            None => {
                if self.cache.len() >= CACHE_SIZE {
                    self.cache.remove(0);
                }
                let model = Model::from_bytes(self.bytes, config)?;
                let ex = Extractor::new(model, self.common.extract_config().with_resize(resize))?;
                self.cache.push((config, resize, ex));
                self.cache.len() - 1
            }
        };
        let (_, _, ex) = &mut self.cache[index];
        ex.extract_into(&image.view(), out)?;
        Ok(())
    }
}
