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
//! Matches come out ordered by `i` ascending. There are at most
//! `min(N, M)` of them (each `i` and each `j` is used at most once), so an
//! `out` of that length always suffices.

#[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
mod avx2_x86;
#[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
mod avx_f32_x86;
#[cfg(target_arch = "x86_64")]
mod cols_x86;
mod config;
mod kernel_f32;
mod kernel_i8;
#[cfg(target_arch = "x86_64")]
mod lanes_x86;
#[cfg(target_arch = "x86_64")]
mod madd_x86;
#[cfg(target_arch = "x86_64")]
mod maddubs_x86;
mod parts;
mod sweep;
mod tiled;
#[cfg(target_arch = "x86_64")]
mod vnni_x86;
mod workspace;

pub use config::{MatchConfig, MIN_COSSIM_OFF, RATIO_OFF};
pub use kernel_i8::MAX_I8_DIM;
pub use parts::{collect_parts, MatchPart};
pub use workspace::{MatchWorkspace, WORDS_PER_COL, WORDS_PER_ROW};

use crate::error::{CapacityError, Error, ShapeError};
use sweep::{Kernel, NO_MATCH};

/// One mutual nearest neighbour pair.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Match {
    /// Index into the first descriptor set `a`.
    pub i: u32,
    /// Index into the second descriptor set `b`.
    pub j: u32,
    /// Cosine similarity (for int8: `dot / 127^2`).
    pub similarity: f32,
}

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
    run::<kernel_f32::F32>(a, b, dim, cfg, ws, out)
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
    run::<kernel_i8::I8>(a, b, dim, cfg, ws, out)
}

/// Refuses int8 dimensions whose `i32` dot products could overflow.
fn check_i8_dim(dim: usize) -> Result<(), Error> {
    if dim > MAX_I8_DIM {
        return Err(ShapeError {
            what: "int8 descriptor dimension (maximum)",
            expected: MAX_I8_DIM,
            actual: dim,
        }
        .into());
    }
    Ok(())
}

/// Numbers of descriptors in `a` and `b` (lengths in elements), checked.
fn counts(a_len: usize, b_len: usize, dim: usize) -> Result<(usize, usize), Error> {
    if dim == 0 {
        return Err(ShapeError {
            what: "descriptor dimension",
            expected: 1,
            actual: 0,
        }
        .into());
    }
    Ok((
        count("descriptors a (multiple of dim)", a_len, dim)?,
        count("descriptors b (multiple of dim)", b_len, dim)?,
    ))
}

/// Number of descriptors in `data`, checked.
fn count(what: &'static str, len: usize, dim: usize) -> Result<usize, Error> {
    let n = len / dim;
    if n * dim != len {
        return Err(ShapeError {
            what,
            expected: n.saturating_add(1) * dim,
            actual: len,
        }
        .into());
    }
    if u32::try_from(n).map_or(true, |v| v == NO_MATCH) {
        return Err(ShapeError {
            what,
            expected: NO_MATCH as usize,
            actual: n,
        }
        .into());
    }
    Ok(n)
}

fn run<K: Kernel>(
    a: &[K::Elem],
    b: &[K::Elem],
    dim: usize,
    cfg: &MatchConfig,
    ws: &mut MatchWorkspace<'_>,
    out: &mut [Match],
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
    sweep::sweep::<K>(a, b, dim, &mut s);
    let mut found = 0;
    emit::<K>(&RowBests::of(&s, 0), s.col_idx, cfg, out, &mut found);
    finish(found, out)
}

/// The per-row results of a sweep over rows `row0..row0 + best.len()`.
struct RowBests<'s> {
    best: &'s [u32],
    idx: &'s [u32],
    second: &'s [u32],
    row0: usize,
}

impl<'s> RowBests<'s> {
    /// The rows of `s`, the first being row `row0` of `a`.
    fn of(s: &'s workspace::Split<'_>, row0: usize) -> Self {
        Self {
            best: s.row_best,
            idx: s.row_idx,
            second: s.row_second,
            row0,
        }
    }
}

/// Writes the mutual pairs of `rows` that pass the filters to `out` from
/// slot `found` on, counting past the end of `out`. `col_idx` holds each
/// column's best row (an index into all of `a`).
fn emit<K: Kernel>(
    rows: &RowBests<'_>,
    col_idx: &[u32],
    cfg: &MatchConfig,
    out: &mut [Match],
    found: &mut usize,
) {
    let unit = K::UNIT;
    let floor = cfg.min_cossim * unit;
    let ratio_sq = cfg.ratio * cfg.ratio;
    for (r, (&j, (&best, &second))) in rows
        .idx
        .iter()
        .zip(rows.best.iter().zip(rows.second.iter()))
        .enumerate()
    {
        let i = rows.row0 + r;
        let Some(&back) = col_idx.get(j as usize) else {
            continue;
        };
        if back as usize != i {
            continue;
        }
        let best = K::score_f32(K::from_word(best));
        if cfg.min_cossim_on() && !strictly_less(floor, best) {
            continue;
        }
        if cfg.ratio_on() {
            let second = K::from_word(second);
            if second != K::WORST
                && !strictly_less(unit - best, ratio_sq * (unit - K::score_f32(second)))
            {
                continue;
            }
        }
        if let Some(slot) = out.get_mut(*found) {
            *slot = Match {
                i: i as u32,
                j,
                similarity: best / unit,
            };
        }
        *found += 1;
    }
}

/// `found` matches, or the capacity error if `out` could not hold them.
fn finish(found: usize, out: &[Match]) -> Result<usize, Error> {
    if found > out.len() {
        return Err(CapacityError {
            what: "matches",
            needed: found,
            capacity: out.len(),
        }
        .into());
    }
    Ok(found)
}

/// `a < b`, false when either is NaN.
fn strictly_less(a: f32, b: f32) -> bool {
    matches!(a.partial_cmp(&b), Some(core::cmp::Ordering::Less))
}
