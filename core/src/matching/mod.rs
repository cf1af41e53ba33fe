//! Mutual nearest neighbour (MNN) matching of descriptor sets, on f32 unit
//! vectors (dot product = cosine similarity) and on int8 quantized ones
//! (exact `i32` dot products, similarity `dot / 127^2`).
//!
//! Both kernels make one cache-blocked pass over the similarity matrix
//! `S = A B^T`, keeping each row's best (and second best, for the ratio test)
//! and each column's best, so `S` is never stored. Argmax ties go to the
//! lowest index, as PyTorch's `argmax` does. NaN similarities never win (nor
//! does `-inf`), so a row or column of only NaN has no match.
//!
//! [`MatchPart`] and [`collect_parts`] split the rows of `a` into ranges
//! that can be swept on separate threads, with the same result.
//!
//! The kernel is chosen per call from the CPU, up to the
//! cap [`set_max_isa`] (see `dispatch.rs`); every kernel gives bit-identical results.
//!
//! Folders: `x86/` and `aarch64/` hold the architecture kernels; everything
//! else here is the portable, generic layer (module graph in MATCHING.md).
//!
//! Matches come out ordered by `i` ascending. There are at most
//! `min(N, M)` of them (each `i` and each `j` is used at most once), so an
//! `out` of that length always suffices.

#[cfg(target_arch = "aarch64")]
mod aarch64;
mod config;
mod dispatch;
mod isa;
mod kernel;
mod kernel_f32;
mod kernel_i8;
mod output;
mod parts;
mod shape;
mod sweep;
mod tiled;
mod workspace;
#[cfg(target_arch = "x86_64")]
mod x86;

pub use config::{MatchConfig, MIN_COSSIM_OFF, RATIO_OFF};
pub use dispatch::{active_isa_f32, active_isa_i8, host_supports};
pub use isa::{max_isa, set_max_isa, Isa, ParseIsaError};
pub use kernel_i8::MAX_I8_DIM;
pub use output::Match;
pub use parts::{collect_parts, MatchPart};
pub use workspace::{MatchWorkspace, WORDS_PER_COL, WORDS_PER_ROW};

use crate::error::{CapacityError, Error};
use output::{emit, finish, RowBests};
use shape::{check_i8_dim, counts};

use kernel::Kernel;
use kernel_f32::F32;
use kernel_i8::I8;

/// Matches f32 descriptors: `a` holds `N x dim` values and `b` holds
/// `M x dim`, row-major. Writes the mutual nearest neighbours that pass `cfg`
/// into `out` (ordered by `i`) and returns how many.
///
/// # Errors
/// - [`Error::Shape`] if `dim == 0`, a length is not a multiple of `dim`, or a
///   count does not fit `u32`;
/// - [`Error::Config`] if `cfg` fails [`MatchConfig::validate`];
/// - [`Error::Capacity`] if `ws` is smaller than
///   [`MatchWorkspace::required_len`] or `out` cannot hold every match (its
///   `needed` is then the total; `out` holds the first ones).
///
/// # Example
/// ```
/// use liftfeat_core::matching::{match_f32, Match, MatchConfig, MatchWorkspace};
/// let a = [1.0, 0.0, 0.0, 1.0];
/// let b = [0.0, 1.0, 1.0, 0.0];
/// let mut words = [0; MatchWorkspace::required_len(2, 2)];
/// let mut ws = MatchWorkspace::new(&mut words);
/// let mut out = [Match::default(); 2];
/// let n = match_f32(&a, &b, 2, &MatchConfig::default(), &mut ws, &mut out).unwrap();
/// assert_eq!(n, 2);
/// assert_eq!((out[0].i, out[0].j), (0, 1));
/// ```
pub fn match_f32(
    a: &[f32],
    b: &[f32],
    dim: usize,
    cfg: &MatchConfig,
    ws: &mut MatchWorkspace<'_>,
    out: &mut [Match],
) -> Result<usize, Error> {
    run::<F32>(a, b, dim, cfg, ws, out, dispatch::sweep_f32)
}

/// Matches int8 descriptors (see [`crate::quant`]): like [`match_f32`] with
/// exact `i32` dot products; reported similarities are `dot / 127^2`.
///
/// # Errors
/// As [`match_f32`], and [`Error::Shape`] if `dim > MAX_I8_DIM` (the `i32`
/// accumulator could overflow).
pub fn match_i8(
    a: &[i8],
    b: &[i8],
    dim: usize,
    cfg: &MatchConfig,
    ws: &mut MatchWorkspace<'_>,
    out: &mut [Match],
) -> Result<usize, Error> {
    check_i8_dim(dim)?;
    run::<I8>(a, b, dim, cfg, ws, out, dispatch::sweep_i8)
}

/// Checks, sweeps with `sweep` (a `dispatch` entry) and emits.
fn run<K: Kernel>(
    a: &[K::Elem],
    b: &[K::Elem],
    dim: usize,
    cfg: &MatchConfig,
    ws: &mut MatchWorkspace<'_>,
    out: &mut [Match],
    sweep: dispatch::SweepFn<K::Elem>,
) -> Result<usize, Error> {
    cfg.validate()?;
    let (n, m) = counts(a.len(), b.len(), dim)?;
    if !ws.fits(n, m) {
        return Err(CapacityError {
            what: "match workspace words",
            needed: MatchWorkspace::required_len(n, m),
            capacity: ws.capacity(),
        }
        .into());
    }
    if n == 0 || m == 0 {
        return Ok(0);
    }
    let mut s = ws.split(n, m);
    sweep(a, b, dim, &mut s);
    let mut found = 0;
    emit::<K>(&RowBests::of(&s, 0), s.col_idx, cfg, out, &mut found);
    finish(found, out)
}
