//! liftfeat's own 3x3 convolution (stride 1, padding 1) for the layers
//! that tract's matrix tiles run poorly: few output channels over large
//! maps (the stem, [`super::stem`], and the normal head,
//! [`super::normal_head`]). A tile holds two rows by six channels by 8-32
//! columns in registers over every input channel and tap, and applies the
//! bias, the activation and an optional 2x2 max pool before its store. The
//! maps keep a zero border ([`Layout::padded`]), so no padding pass is
//! needed.
//!
//! Kernel families: AVX-512F and AVX2 + FMA on x86-64 (`x86_64.rs`,
//! chosen at run time), NEON on aarch64 (`aarch64.rs`), and plain Rust
//! ([`scalar`]), the definition the others are tested against; [`Isa`]
//! picks one and dispatches to it.
#![allow(unsafe_code)]

/// Runs `$body` once for each output channel of a block, with `$b` bound
/// to the constant 0, 1, .. 5: the kernels' accumulator arrays are then
/// only indexed by constants and stay in registers.
macro_rules! each_block {
    ($b:ident => $body:block) => {
        each_block!(@ $b, $body, 0 1 2 3 4 5)
    };
    (@ $b:ident, $body:block, $($n:literal)+) => {{
        const _: () = assert!(super::layout::BLOCK == [$($n),+].len());
        $({
            let $b: usize = $n;
            $body
        })+
    }};
}

pub(crate) mod layout;
pub(crate) mod scalar;

#[cfg(target_arch = "aarch64")]
mod aarch64;
#[cfg(target_arch = "x86_64")]
mod x86_64;

#[cfg(test)]
pub(crate) mod tests;

use std::ops::Range;

use rayon::ThreadPool;

pub(crate) use layout::{Activation, Layout, PackedConv, Pass, BORDER, PAIR, TAPS};

/// Columns of the narrowest SIMD tile (AVX2, NEON).
pub(crate) const TILE_COLUMNS: usize = 8;

/// The SIMD kernel family this CPU runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Isa {
    /// x86-64 with AVX-512F.
    #[cfg(target_arch = "x86_64")]
    Avx512,
    /// x86-64 with AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// aarch64 (NEON is part of the base ISA).
    #[cfg(target_arch = "aarch64")]
    Neon,
    /// Plain Rust, slower than tract: only for compiled models, whose
    /// graphs leave the stem and normal head out.
    Scalar,
}

impl Isa {
    /// The best kernel family of this CPU within the process's cap
    /// ([`crate::isa::max_isa`], `LIFTFEAT_ISA`), `None` where there is none.
    pub fn detect() -> Option<Self> {
        #[allow(unused_variables)]
        let cap = crate::isa::max_isa();
        #[cfg(target_arch = "x86_64")]
        {
            use crate::isa::Isa as Cap;
            if cap.allows(Cap::Avx512) && std::arch::is_x86_feature_detected!("avx512f") {
                return Some(Self::Avx512);
            }
            if cap.allows(Cap::Avx2)
                && std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Some(Self::Avx2);
            }
        }
        #[cfg(target_arch = "aarch64")]
        if cap.allows(crate::isa::Isa::Neon) {
            return Some(Self::Neon);
        }
        #[allow(unreachable_code)]
        None
    }

    /// The name of this family, as `LIFTFEAT_ISA` spells it.
    pub fn name(self) -> &'static str {
        match self {
            #[cfg(target_arch = "x86_64")]
            Self::Avx512 => "avx512",
            #[cfg(target_arch = "x86_64")]
            Self::Avx2 => "avx2",
            #[cfg(target_arch = "aarch64")]
            Self::Neon => "neon",
            Self::Scalar => "scalar",
        }
    }

    /// Columns one tile covers; every map width must be a multiple of it.
    pub fn width_multiple(self) -> usize {
        match self {
            #[cfg(target_arch = "x86_64")]
            Self::Avx512 => 16,
            #[cfg(target_arch = "x86_64")]
            Self::Avx2 => 8,
            #[cfg(target_arch = "aarch64")]
            Self::Neon => 8,
            Self::Scalar => 1,
        }
    }

    /// This family, or a narrower one of the same CPU, for maps `width`
    /// wide; `None` if none of them tiles it (AVX-512 CPUs have AVX2 + FMA).
    pub fn for_width(self, width: usize) -> Option<Self> {
        if width.is_multiple_of(self.width_multiple()) {
            return Some(self);
        }
        #[cfg(target_arch = "x86_64")]
        if self == Self::Avx512 {
            return Self::Avx2.for_width(width);
        }
        None
    }

    /// The family of this CPU (this one or a narrower) and the column
    /// count to compute for maps `width` wide: `width` where a family tiles
    /// it, else `width` rounded up to [`TILE_COLUMNS`]; the caller keeps
    /// the extra columns zero, so that they read as the zero border.
    pub fn tiling(self, width: usize) -> Option<(Self, usize)> {
        if let Some(isa) = self.for_width(width) {
            return Some((isa, width));
        }
        let columns = width.next_multiple_of(TILE_COLUMNS);
        Some((self.for_width(columns)?, columns))
    }

    /// Runs the kernel of this family.
    ///
    /// # Safety
    /// As [`scalar::conv`], on raw pointers: `pass.src` holds `pass.sl`
    /// with its zero border, `pass.dst` holds `pass.dl`, the input width
    /// suits the family ([`Isa::width_multiple`]), and no other thread
    /// writes the rows of `pass.dst` that `pairs` covers.
    pub unsafe fn conv(self, pass: &Pass<'_>, pairs: Range<usize>) {
        match self {
            #[cfg(target_arch = "x86_64")]
            Self::Avx512 => x86_64::conv_avx512(pass, pairs),
            #[cfg(target_arch = "x86_64")]
            Self::Avx2 => x86_64::conv_avx2(pass, pairs),
            #[cfg(target_arch = "aarch64")]
            Self::Neon => aarch64::conv_neon(pass, pairs),
            Self::Scalar => {
                let src = std::slice::from_raw_parts(pass.src, pass.sl.len());
                let dst = pass.dst;
                let write = |at: usize, v: f32| *dst.add(at) = v;
                let Pass {
                    sl,
                    conv,
                    dl,
                    act,
                    pool,
                    ..
                } = *pass;
                scalar::conv(src, sl, conv, dl, pairs, act, pool, write);
            }
        }
    }
}

/// Zeroes columns `width..columns` of rows `0..height` of channels
/// `channels` of `map` (laid out as `layout`, `columns` wide): the extra
/// columns of a map computed wider than it is ([`Isa::tiling`]).
pub(crate) fn zero_extra_columns(
    map: &mut [f32],
    layout: &Layout,
    channels: Range<usize>,
    width: usize,
) {
    if width >= layout.width {
        return;
    }
    for c in channels {
        for y in 0..layout.height as isize {
            let at = layout.index(c, y, 0);
            map[at + width..at + layout.width].fill(0.0);
        }
    }
}

/// Copies the first `width` columns of every row of `map` (laid out as
/// `layout`) into the dense `out`.
pub(crate) fn copy_out(map: &[f32], layout: &Layout, width: usize, out: &mut [f32]) {
    let rows = layout.channels * layout.height;
    debug_assert_eq!(out.len(), rows * width);
    for (r, dst) in out.chunks_exact_mut(width).enumerate() {
        let at = layout.index(r / layout.height, (r % layout.height) as isize, 0);
        dst.copy_from_slice(&map[at..at + width]);
    }
}

/// Copies the dense `src` (`layout.channels x layout.height x width`)
/// into the first `width` columns of every row of `map`.
pub(crate) fn copy_in(src: &[f32], layout: &Layout, width: usize, map: &mut [f32]) {
    for (r, row) in src.chunks_exact(width).enumerate() {
        let at = layout.index(r / layout.height, (r % layout.height) as isize, 0);
        map[at..at + width].copy_from_slice(row);
    }
}

/// Calls `f` on contiguous runs of `0..count` split over the workers of
/// `pool`, or once on the calling thread without one.
pub(crate) fn split_rows(count: usize, pool: Option<&ThreadPool>, f: impl Fn(Range<usize>) + Sync) {
    let workers = pool.map_or(1, |p| p.current_num_threads().max(1));
    let Some(pool) = pool.filter(|_| workers > 1 && count > 1) else {
        f(0..count);
        return;
    };
    let chunk = count.div_ceil(workers.min(count));
    pool.scope(|scope| {
        for start in (0..count).step_by(chunk) {
            let f = &f;
            scope.spawn(move |_| f(start..(start + chunk).min(count)));
        }
    });
}
