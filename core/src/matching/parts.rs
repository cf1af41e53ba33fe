//! Row-split matching: the rows of `a` cut into consecutive ranges, each
//! swept against all of `b` on its own (for example on its own thread),
//! then merged. The merge gives exactly the matches of one call on the
//! whole set: a row's best depends only on that row, and the column bests
//! are merged in row order, a later part replacing only with a strictly
//! greater score, so ties keep the lowest `i` as in one sweep.

use super::config::MatchConfig;
use super::dispatch;
use super::kernel::{Kernel, NO_MATCH};
use super::kernel_f32::F32;
use super::kernel_i8::I8;
use super::output::{emit, finish, Match, RowBests};
use super::shape::{check_i8_dim, counts};
use super::workspace::MatchWorkspace;
use crate::error::{CapacityError, ConfigError, Error, ShapeError};

/// The element type a part was swept with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Elem {
    F32,
    I8,
}

/// What a part holds after its sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Swept {
    elem: Elem,
    rows: usize,
    cols: usize,
    dim: usize,
}

/// One row range of a row-split match: its scratch, and what was swept into
/// it. Sweep every part, then pass them in row order to [`collect_parts`].
///
/// ```
/// use liftfeat_core::matching::{collect_parts, Match, MatchConfig, MatchPart, MatchWorkspace};
/// let a = [1.0, 0.0, 0.0, 1.0, 0.6, 0.8];
/// let b = [0.0, 1.0, 1.0, 0.0];
/// let (first, second) = a.split_at(2); // row 0; rows 1 and 2
/// let mut w0 = [0; MatchWorkspace::required_len(1, 2)];
/// let mut w1 = [0; MatchWorkspace::required_len(2, 2)];
/// let mut parts = [
///     MatchPart::new(MatchWorkspace::new(&mut w0)),
///     MatchPart::new(MatchWorkspace::new(&mut w1)),
/// ];
/// parts[0].sweep_f32(first, &b, 2).unwrap();
/// parts[1].sweep_f32(second, &b, 2).unwrap();
/// let mut out = [Match::default(); 2];
/// let n = collect_parts(&mut parts, &MatchConfig::default(), &mut out).unwrap();
/// assert_eq!(n, 2);
/// assert_eq!([(out[0].i, out[0].j), (out[1].i, out[1].j)], [(0, 1), (1, 0)]);
/// ```
#[derive(Debug)]
pub struct MatchPart<'w> {
    ws: MatchWorkspace<'w>,
    swept: Option<Swept>,
}

impl<'w> MatchPart<'w> {
    /// A part over `ws`, which must hold
    /// [`MatchWorkspace::required_len(rows, m)`](MatchWorkspace::required_len) words.
    pub fn new(ws: MatchWorkspace<'w>) -> Self {
        Self { ws, swept: None }
    }

    /// Rows swept into this part (0 before a sweep).
    pub fn rows(&self) -> usize {
        self.swept.map_or(0, |s| s.rows)
    }

    /// Sweeps f32 rows `a_rows` (a consecutive range of `a`, row-major)
    /// against all of `b`.
    ///
    /// # Errors
    /// As [`super::match_f32`], for the shapes and the workspace.
    pub fn sweep_f32(&mut self, a_rows: &[f32], b: &[f32], dim: usize) -> Result<(), Error> {
        self.sweep::<F32>(Elem::F32, a_rows, b, dim, dispatch::sweep_f32)
    }

    /// Sweeps int8 rows `a_rows` against all of `b`.
    ///
    /// # Errors
    /// As [`super::match_i8`], for the shapes and the workspace.
    pub fn sweep_i8(&mut self, a_rows: &[i8], b: &[i8], dim: usize) -> Result<(), Error> {
        check_i8_dim(dim)?;
        self.sweep::<I8>(Elem::I8, a_rows, b, dim, dispatch::sweep_i8)
    }

    fn sweep<K: Kernel>(
        &mut self,
        elem: Elem,
        a: &[K::Elem],
        b: &[K::Elem],
        dim: usize,
        sweep: dispatch::SweepFn<K::Elem>,
    ) -> Result<(), Error> {
        self.swept = None;
        let (rows, cols) = counts(a.len(), b.len(), dim)?;
        if !self.ws.fits(rows, cols) {
            return Err(CapacityError {
                what: "match workspace words",
                needed: MatchWorkspace::required_len(rows, cols),
                capacity: self.ws.capacity(),
            }
            .into());
        }
        if rows > 0 && cols > 0 {
            sweep(a, b, dim, &mut self.ws.split(rows, cols));
        }
        self.swept = Some(Swept {
            elem,
            rows,
            cols,
            dim,
        });
        Ok(())
    }
}

/// Merges `parts` (swept, in the row order of `a`) and writes the mutual
/// nearest neighbours that pass `cfg` into `out`, ordered by `i` (an index
/// into all of `a`). Returns how many: the same matches as one
/// [`super::match_f32`] / [`super::match_i8`] call on the whole of `a`.
/// The parts' column scratch is overwritten; sweep again before reuse.
///
/// # Errors
/// - [`Error::Config`] if `cfg` fails [`MatchConfig::validate`], or a part
///   was not swept, or the parts differ in element type, `b` size or `dim`;
/// - [`Error::Shape`] if the rows together do not fit `u32`;
/// - [`Error::Capacity`] if `out` cannot hold every match.
pub fn collect_parts(
    parts: &mut [MatchPart<'_>],
    cfg: &MatchConfig,
    out: &mut [Match],
) -> Result<usize, Error> {
    cfg.validate()?;
    let mut first: Option<Swept> = None;
    let mut total = 0usize;
    for part in parts.iter() {
        let swept = part.swept.ok_or(ConfigError {
            field: "match parts",
            requirement: "every part swept before collect_parts",
        })?;
        let same = first.get_or_insert(swept);
        if (same.elem, same.cols, same.dim) != (swept.elem, swept.cols, swept.dim) {
            return Err(ConfigError {
                field: "match parts",
                requirement: "the same element type, dimension and b in every part",
            }
            .into());
        }
        total = total.saturating_add(swept.rows);
    }
    if total >= NO_MATCH as usize {
        return Err(ShapeError {
            what: "rows of all match parts",
            expected: NO_MATCH as usize - 1,
            actual: total,
        }
        .into());
    }
    match first {
        Some(s) if s.cols > 0 && total > 0 => match s.elem {
            Elem::F32 => merge::<F32>(parts, s.cols, cfg, out),
            Elem::I8 => merge::<I8>(parts, s.cols, cfg, out),
        },
        _ => Ok(0),
    }
}

/// Folds the column bests of every part into the first non-empty one, then
/// emits each part's mutual pairs.
fn merge<K: Kernel>(
    parts: &mut [MatchPart<'_>],
    cols: usize,
    cfg: &MatchConfig,
    out: &mut [Match],
) -> Result<usize, Error> {
    let Some(b0) = parts.iter().position(|p| p.rows() > 0) else {
        return Ok(0);
    };
    let (head, tail) = parts.split_at_mut(b0 + 1);
    let base = &mut head[b0];
    let base_rows = base.rows();
    let s0 = base.ws.split(base_rows, cols);
    for (row0, part) in offsets(tail, base_rows) {
        let sp = part.ws.split(part.rows(), cols);
        for (((best, idx), &pb), &pi) in s0
            .col_best
            .iter_mut()
            .zip(s0.col_idx.iter_mut())
            .zip(sp.col_best.iter())
            .zip(sp.col_idx.iter())
        {
            if K::from_word(pb) > K::from_word(*best) {
                *best = pb;
                *idx = pi.saturating_add(row0 as u32);
            }
        }
    }
    let mut found = 0;
    emit::<K>(&RowBests::of(&s0, 0), s0.col_idx, cfg, out, &mut found);
    for (row0, part) in offsets(tail, base_rows) {
        let sp = part.ws.split(part.rows(), cols);
        emit::<K>(&RowBests::of(&sp, row0), s0.col_idx, cfg, out, &mut found);
    }
    finish(found, out)
}

/// The non-empty parts of `parts`, each with the index in `a` of its first
/// row, counting from `row0`.
fn offsets<'p, 'w>(
    parts: &'p mut [MatchPart<'w>],
    row0: usize,
) -> impl Iterator<Item = (usize, &'p mut MatchPart<'w>)> {
    parts
        .iter_mut()
        .filter(|p| p.rows() > 0)
        .scan(row0, |next, p| {
            let first = *next;
            *next += p.rows();
            Some((first, p))
        })
}
