//! The matches: mutual pairs of the row and column bests, filtered.

use super::config::MatchConfig;
use super::kernel::Kernel;
use super::workspace::Split;
use crate::error::{CapacityError, Error};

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

/// The per-row results of a sweep over rows `row0..row0 + best.len()`.
pub(crate) struct RowBests<'s> {
    best: &'s [u32],
    idx: &'s [u32],
    second: &'s [u32],
    row0: usize,
}

impl<'s> RowBests<'s> {
    /// The rows of `s`, the first being row `row0` of `a`.
    pub(crate) fn of(s: &'s Split<'_>, row0: usize) -> Self {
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
pub(crate) fn emit<K: Kernel>(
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
pub(crate) fn finish(found: usize, out: &[Match]) -> Result<usize, Error> {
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
