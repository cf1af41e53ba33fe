//! [`Matcher`]: mutual nearest neighbours between two [`Features`], on f32
//! or int8 descriptors, with optional minimum cosine and ratio test, on one
//! or several threads.

mod split;

use liftfeat_core::matching::{MatchConfig, MatchWorkspace, MIN_COSSIM_OFF, RATIO_OFF};
use liftfeat_core::DESCRIPTOR_DIM;

use split::Element;
pub use split::MIN_ROWS_PER_THREAD;

pub use liftfeat_core::matching::Match;

use crate::error::Result;
use crate::features::Features;

/// Which descriptors are compared.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Precision {
    /// f32 unit descriptors: similarity = dot product (the reference).
    #[default]
    F32,
    /// int8 descriptors: exact integer dot products, similarity `dot / 127^2`.
    Int8,
}

/// Settings of a [`Matcher`]. [`Default`] is the reference: plain MNN on f32.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct MatchOptions {
    /// Keep a pair only if its similarity is strictly above this; `<= 0` is off.
    pub min_cossim: f32,
    /// Lowe's ratio test on similarities: keep a pair only if its best
    /// similarity beats the second best by this factor; `>= 1` is off.
    pub ratio: f32,
    /// Which descriptors to compare.
    pub precision: Precision,
    /// Threads to match on (0 and 1: the calling thread only). Each thread
    /// gets at least [`MIN_ROWS_PER_THREAD`] rows of the first set; the
    /// matches are the same for any count.
    pub threads: usize,
}

impl Default for MatchOptions {
    fn default() -> Self {
        Self::new()
    }
}

impl MatchOptions {
    /// The reference: MNN on f32, no minimum similarity, no ratio test.
    pub const fn new() -> Self {
        Self {
            min_cossim: MIN_COSSIM_OFF,
            ratio: RATIO_OFF,
            precision: Precision::F32,
            threads: 1,
        }
    }

    /// Sets the minimum cosine similarity.
    pub const fn with_min_cossim(mut self, min_cossim: f32) -> Self {
        self.min_cossim = min_cossim;
        self
    }

    /// Sets the ratio-test threshold.
    pub const fn with_ratio(mut self, ratio: f32) -> Self {
        self.ratio = ratio;
        self
    }

    /// Sets the precision.
    pub const fn with_precision(mut self, precision: Precision) -> Self {
        self.precision = precision;
        self
    }

    /// Sets the number of threads.
    pub const fn with_threads(mut self, threads: usize) -> Self {
        self.threads = threads;
        self
    }

    fn core(&self) -> MatchConfig {
        MatchConfig::new()
            .with_min_cossim(self.min_cossim)
            .with_ratio(self.ratio)
    }
}

/// The matches of two feature sets, ordered by index in the first set.
#[derive(Clone, Debug, Default)]
pub struct Matches {
    /// Capacity-sized; only the first `len` are valid.
    pairs: Vec<Match>,
    len: usize,
}

impl Matches {
    /// No matches, no buffer yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The matches: `i` indexes the first [`Features`], `j` the second.
    pub fn as_slice(&self) -> &[Match] {
        &self.pairs[..self.len]
    }

    /// Number of matches.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// Matches feature sets, reusing its scratch memory across calls.
#[derive(Clone, Debug)]
pub struct Matcher {
    options: MatchOptions,
    config: MatchConfig,
    words: Vec<u32>,
}

impl Matcher {
    /// A matcher with `options`.
    ///
    /// # Errors
    /// [`crate::Error::Config`] if an option is out of range (NaN), or for a
    /// bad `LIFTFEAT_ISA` ([`crate::isa::ISA_ENV`]).
    pub fn new(options: MatchOptions) -> Result<Self> {
        crate::isa::apply_isa_env()?;
        let config = options.core();
        config.validate()?;
        Ok(Self {
            options,
            config,
            words: Vec::new(),
        })
    }

    /// The options.
    pub fn options(&self) -> &MatchOptions {
        &self.options
    }

    /// Matches `a` against `b` into a new [`Matches`].
    ///
    /// # Errors
    /// As [`Matcher::match_into`].
    pub fn match_features(&mut self, a: &Features, b: &Features) -> Result<Matches> {
        let mut out = Matches::new();
        self.match_into(a, b, &mut out)?;
        Ok(out)
    }

    /// Matches `a` against `b` into `out`, reusing its buffer. On one thread
    /// it allocates only when the feature counts grow beyond earlier calls;
    /// on several, each call also allocates its thread handles.
    ///
    /// # Errors
    /// [`crate::Error::Core`] if the matcher rejects its input (it does not
    /// for features from an [`crate::Extractor`]).
    pub fn match_into(&mut self, a: &Features, b: &Features, out: &mut Matches) -> Result<()> {
        match self.options.precision {
            Precision::F32 => self.run(a.descriptors(), b.descriptors(), out),
            Precision::Int8 => self.run(a.descriptors_i8(), b.descriptors_i8(), out),
        }
    }

    /// Matches raw f32 descriptors (row-major, [`DESCRIPTOR_DIM`] per row,
    /// unit length), e.g. a stored map against a frame, whatever the
    /// precision option.
    ///
    /// # Errors
    /// [`crate::Error::Core`] if a length is not a multiple of [`DESCRIPTOR_DIM`].
    pub fn match_descriptors_f32(&mut self, a: &[f32], b: &[f32], out: &mut Matches) -> Result<()> {
        self.run(a, b, out)
    }

    /// Matches raw int8 descriptors (see [`liftfeat_core::quant`]), whatever
    /// the precision option.
    ///
    /// # Errors
    /// As [`Matcher::match_descriptors_f32`].
    pub fn match_descriptors_i8(&mut self, a: &[i8], b: &[i8], out: &mut Matches) -> Result<()> {
        self.run(a, b, out)
    }

    fn run<E: Element>(&mut self, a: &[E], b: &[E], out: &mut Matches) -> Result<()> {
        let most = (a.len() / DESCRIPTOR_DIM).min(b.len() / DESCRIPTOR_DIM);
        if out.pairs.len() < most {
            out.pairs.resize(most, Match::default());
        }
        out.len = 0;
        let slots = &mut out.pairs[..most];
        let threads = split::threads_for(a.len(), b.len(), self.options.threads);
        out.len = if threads > 1 {
            split::run(&mut self.words, a, b, threads, &self.config, slots)?
        } else {
            let (n, m) = (a.len() / DESCRIPTOR_DIM, b.len() / DESCRIPTOR_DIM);
            let words = MatchWorkspace::required_len(n, m);
            if self.words.len() < words {
                self.words.resize(words, 0);
            }
            E::whole(
                a,
                b,
                &self.config,
                &mut MatchWorkspace::new(&mut self.words),
                slots,
            )?
        };
        Ok(())
    }
}
