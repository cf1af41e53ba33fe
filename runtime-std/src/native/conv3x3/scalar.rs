//! The 3x3 convolution in plain Rust: the definition the SIMD kernels are
//! tested against, and the kernel of compiled models on CPUs that have no
//! SIMD kernel.

use std::ops::Range;

use super::layout::{Activation, Layout, PackedConv, PAIR};

/// Side of the 2x2 pooling window.
const POOL: usize = 2;

/// `act(conv3x3(src) + bias)` for the row pairs `pairs` of the
/// convolution output, max-pooled 2x2 when `pool` (one output row per
/// pair), else two rows per pair. Each value goes to `write(index, value)`,
/// `index` in `dl`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn conv(
    src: &[f32],
    sl: &Layout,
    conv: &PackedConv,
    dl: &Layout,
    pairs: Range<usize>,
    act: Activation,
    pool: bool,
    mut write: impl FnMut(usize, f32),
) {
    for pair in pairs {
        for o in 0..conv.outputs {
            let at = |y: usize, x: usize| act.apply(tap_sum(src, sl, conv, o, y, x) + conv.bias[o]);
            if pool {
                for x in 0..sl.width / POOL {
                    let mut best = f32::NEG_INFINITY;
                    for (dy, dx) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                        best = best.max(at(pair * PAIR + dy, x * POOL + dx));
                    }
                    write(dl.index(o, pair as isize, x as isize), best);
                }
            } else {
                for y in pair * PAIR..(pair + 1) * PAIR {
                    for x in 0..sl.width {
                        write(dl.index(o, y as isize, x as isize), at(y, x));
                    }
                }
            }
        }
    }
}

/// The 3x3 sum of output channel `o` at `(y, x)`, reading the zero border.
fn tap_sum(src: &[f32], sl: &Layout, conv: &PackedConv, o: usize, y: usize, x: usize) -> f32 {
    let mut sum = 0.0;
    for i in 0..conv.inputs {
        for ky in 0..3 {
            for kx in 0..3 {
                let at = sl.index(
                    i,
                    y as isize + ky as isize - 1,
                    x as isize + kx as isize - 1,
                );
                sum += conv.weight(o, i, ky, kx) * src[at];
            }
        }
    }
    sum
}
