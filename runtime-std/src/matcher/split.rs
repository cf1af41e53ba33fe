//! Matching on several threads: the rows of `a` cut into one range per
//! thread (core's [`MatchPart`]), merged by [`collect_parts`] into exactly
//! the matches of one single-threaded call.

use std::thread;

use liftfeat_core::matching::{
    collect_parts, match_f32, match_i8, Match, MatchConfig, MatchPart, MatchWorkspace,
};
use liftfeat_core::DESCRIPTOR_DIM;

use crate::error::Result;

/// Rows of `a` per thread below which another thread costs more than it saves.
pub const MIN_ROWS_PER_THREAD: usize = 256;

/// A descriptor component the matcher compares: f32 or int8.
pub(super) trait Element: Copy + Sync {
    /// One single-threaded match of `a` against `b`.
    fn whole(
        a: &[Self],
        b: &[Self],
        cfg: &MatchConfig,
        ws: &mut MatchWorkspace<'_>,
        out: &mut [Match],
    ) -> Result<usize>;
    /// Sweeps rows `a` (a range of the first set) against all of `b`.
    fn sweep(part: &mut MatchPart<'_>, a: &[Self], b: &[Self]) -> Result<()>;
}

/// [`Element`] for a component type, its one-call matcher and its part sweep.
macro_rules! element {
    ($t:ty, $whole:ident, $sweep:ident) => {
        impl Element for $t {
            fn whole(
                a: &[$t],
                b: &[$t],
                cfg: &MatchConfig,
                ws: &mut MatchWorkspace<'_>,
                out: &mut [Match],
            ) -> Result<usize> {
                Ok($whole(a, b, DESCRIPTOR_DIM, cfg, ws, out)?)
            }
            fn sweep(part: &mut MatchPart<'_>, a: &[$t], b: &[$t]) -> Result<()> {
                Ok(part.$sweep(a, b, DESCRIPTOR_DIM)?)
            }
        }
    };
}
element!(f32, match_f32, sweep_f32);
element!(i8, match_i8, sweep_i8);

/// Threads worth using for `a_len` components of `a` with `threads`
/// allowed: 1 when the rows are few or the length is not whole rows (the
/// single call then reports the shape error).
pub(super) fn threads_for(a_len: usize, b_len: usize, threads: usize) -> usize {
    if !a_len.is_multiple_of(DESCRIPTOR_DIM) || !b_len.is_multiple_of(DESCRIPTOR_DIM) {
        return 1;
    }
    threads
        .min(a_len / DESCRIPTOR_DIM / MIN_ROWS_PER_THREAD)
        .max(1)
}

/// Matches `a` against `b` with `threads` (> 1) parts, growing `words` as
/// needed. A part whose thread cannot be started is swept on this thread.
pub(super) fn run<E: Element>(
    words: &mut Vec<u32>,
    a: &[E],
    b: &[E],
    threads: usize,
    cfg: &MatchConfig,
    out: &mut [Match],
) -> Result<usize> {
    let (n, m) = (a.len() / DESCRIPTOR_DIM, b.len() / DESCRIPTOR_DIM);
    let per_part = n.div_ceil(threads);
    let ranges: Vec<(usize, usize)> = (0..threads)
        .map(|k| ((k * per_part).min(n), ((k + 1) * per_part).min(n)))
        .collect();
    let need: usize = ranges
        .iter()
        .map(|&(r0, r1)| MatchWorkspace::required_len(r1 - r0, m))
        .sum();
    if words.len() < need {
        words.resize(need, 0);
    }
    let mut parts = Vec::with_capacity(threads);
    let mut rest = words.as_mut_slice();
    for &(r0, r1) in &ranges {
        let (w, tail) = rest.split_at_mut(MatchWorkspace::required_len(r1 - r0, m));
        rest = tail;
        let rows = &a[r0 * DESCRIPTOR_DIM..r1 * DESCRIPTOR_DIM];
        parts.push((MatchPart::new(MatchWorkspace::new(w)), rows));
    }
    let mut inline = Vec::new();
    thread::scope(|s| -> Result<()> {
        let mut iter = parts.iter_mut().enumerate();
        let first = iter.next();
        let handles: Vec<_> = iter
            .map(|(k, (part, rows))| {
                let rows: &[E] = rows;
                thread::Builder::new()
                    .spawn_scoped(s, move || E::sweep(part, rows, b))
                    .map_err(|_| k)
            })
            .collect();
        if let Some((_, (part, rows))) = first {
            E::sweep(part, rows, b)?;
        }
        for h in handles {
            match h {
                Ok(h) => h.join().unwrap_or_else(|p| std::panic::resume_unwind(p))?,
                Err(k) => inline.push(k),
            }
        }
        Ok(())
    })?;
    for k in inline {
        let (part, rows) = &mut parts[k];
        E::sweep(part, rows, b)?;
    }
    let mut parts: Vec<MatchPart<'_>> = parts.into_iter().map(|(p, _)| p).collect();
    Ok(collect_parts(&mut parts, cfg, out)?)
}
