//! The register-tiled sweep (GEMM style) used when a panel of `b` fits.
//!
//! `b` is cut into panels of `C` columns, each repacked k-major
//! (`panel[g][c]`: one word per column per group of
//! [`Kernel::K_PER_WORD`] components) into a stack buffer holding a block of
//! panels. Each tile of `R` rows of `a` is packed the same way once per
//! block, then passes over every panel: the kernel broadcasts one word per
//! row and multiply-adds it into an `R x C` register tile, so no dot product
//! needs a horizontal sum. Panels go by ascending `j` and rows by ascending
//! `i`, and only a strictly greater score replaces a best, so ties keep the
//! lowest index.

use super::kernel::{Kernel, PanelCols, RowBest, MAX_COL_TILE, PANEL_GROUPS};
use super::workspace::Split;

/// Largest panels (`PANEL_GROUPS x MAX_COL_TILE` words) per stack block:
/// 32 KiB on x86-64, where fewer, wider blocks repack the rows of `a` less
/// often (BENCHMARKS.md: int8 and f32 sweeps 10-30 % faster),
/// 8 KiB elsewhere, for microcontroller stacks.
#[cfg(target_arch = "x86_64")]
const BLOCK_PANELS: usize = 4;
/// See the x86-64 value.
#[cfg(not(target_arch = "x86_64"))]
const BLOCK_PANELS: usize = 1;
/// Words in the stack block of panels: at least one panel of
/// `PANEL_GROUPS x MAX_COL_TILE`.
const BLOCK_WORDS: usize = BLOCK_PANELS * PANEL_GROUPS * MAX_COL_TILE;

/// Word groups per column for `dim` components (data and extra words).
fn groups<K: Kernel>(dim: usize) -> usize {
    dim.div_ceil(K::K_PER_WORD) + K::EXTRA_GROUPS
}

/// Whether `dim`-long columns fit a panel.
pub(crate) fn fits<K: Kernel>(dim: usize) -> bool {
    groups::<K>(dim) <= PANEL_GROUPS
}

/// Offers all of `S = A B^T` to the row and column bests in `ws` (already
/// reset), with `R x C` register tiles; the caller has checked [`fits`].
/// Always inlined, so a caller compiled for more instruction sets (a
/// `#[target_feature]` entry point) gets the whole loop compiled for them.
#[inline(always)]
pub(crate) fn sweep<K: Kernel, const R: usize, const C: usize>(
    a: &[K::Elem],
    b: &[K::Elem],
    dim: usize,
    ws: &mut Split<'_>,
) {
    let n = ws.row_best.len();
    let m = ws.col_best.len();
    let g = groups::<K>(dim);
    let panel_words = g * C;
    if panel_words == 0 || panel_words > BLOCK_WORDS {
        return;
    }
    let block_cols = BLOCK_WORDS / panel_words * C;
    let mut buf = [0u32; BLOCK_WORDS];
    let mut jb = 0;
    while jb < m {
        let je = (jb + block_cols).min(m);
        for (p, panel) in buf.chunks_exact_mut(panel_words).enumerate() {
            let j0 = jb + p * C;
            if j0 >= je {
                break;
            }
            let j1 = (j0 + C).min(je);
            pack::<K>(&b[j0 * dim..j1 * dim], dim, C, panel);
        }
        let block = Block {
            panels: &buf,
            panel_words,
            groups: g,
            jb,
            je,
        };
        let mut i0 = 0;
        while i0 + R <= n {
            rows::<K, R, C>(a, dim, i0, &block, ws);
            i0 += R;
        }
        while i0 < n {
            rows::<K, 1, C>(a, dim, i0, &block, ws);
            i0 += 1;
        }
        jb = je;
    }
}

/// The packed panels of columns `jb..je`.
struct Block<'b> {
    panels: &'b [u32],
    panel_words: usize,
    groups: usize,
    jb: usize,
    je: usize,
}

/// Repacks up to `c_tile` columns (`cols`, row-major) into `panel`,
/// zero-filling missing columns.
#[inline(always)]
fn pack<K: Kernel>(cols: &[K::Elem], dim: usize, c_tile: usize, panel: &mut [u32]) {
    panel.fill(0);
    for (c, col) in cols.chunks_exact(dim).enumerate() {
        for (g, word) in panel.iter_mut().skip(c).step_by(c_tile).enumerate() {
            *word = K::pack(col, g);
        }
    }
}

/// Rows `i0..i0 + R` against every panel of `block`.
#[inline(always)]
fn rows<K: Kernel, const R: usize, const C: usize>(
    a: &[K::Elem],
    dim: usize,
    i0: usize,
    block: &Block<'_>,
    ws: &mut Split<'_>,
) {
    let mut aw = [[0u32; PANEL_GROUPS]; R];
    let mut best = [RowBest {
        best: K::WORST,
        second: K::WORST,
        idx: 0,
    }; R];
    for (r, (words, row)) in aw.iter_mut().zip(best.iter_mut()).enumerate() {
        let i = i0 + r;
        let src = &a[i * dim..(i + 1) * dim];
        K::pack_row(src, block.groups, words);
        *row = RowBest {
            best: K::from_word(ws.row_best[i]),
            second: K::from_word(ws.row_second[i]),
            idx: ws.row_idx[i],
        };
    }
    for (p, panel) in block.panels.chunks_exact(block.panel_words).enumerate() {
        let j0 = block.jb + p * C;
        if j0 >= block.je {
            break;
        }
        let valid = (block.je - j0).min(C);
        let cols = PanelCols {
            j0,
            best: &mut ws.col_best[j0..j0 + valid],
            idx: &mut ws.col_idx[j0..j0 + valid],
        };
        K::sweep_panel::<R, C>(&aw, block.groups, panel, &mut best, cols, i0);
    }
    for (r, row) in best.iter().enumerate() {
        ws.row_best[i0 + r] = K::to_word(row.best);
        ws.row_second[i0 + r] = K::to_word(row.second);
        ws.row_idx[i0 + r] = row.idx;
    }
}
