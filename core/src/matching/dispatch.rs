//! The one place that chooses a kernel for each matching call: from the
//! element type, the dimension, the CPU and the cap of [`super::isa`].
//!
//! It is the only module that imports both the generic layer and the
//! architecture folders (`x86/`, `aarch64/`).

use super::isa::{max_isa, Isa};
use super::kernel_f32::{self, F32};
use super::kernel_i8::I8;
use super::sweep;
use super::tiled;
use super::workspace::Split;

#[cfg(all(target_arch = "aarch64", target_feature = "dotprod"))]
use super::aarch64;
#[cfg(target_arch = "x86_64")]
use super::x86;

/// A sweep entry point of this module: `(a, b, dim, workspace)`.
pub(crate) type SweepFn<E> = fn(&[E], &[E], usize, &mut Split<'_>);

/// The int8 kernels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum I8Path {
    /// The portable column-blocked sweep (`dim > 128`).
    Blocked,
    /// The column-blocked sweep with `sdot`.
    #[cfg(all(target_arch = "aarch64", target_feature = "dotprod"))]
    BlockedDotprod,
    /// The portable tiled sweep.
    #[cfg(not(target_arch = "x86_64"))]
    Portable,
    /// The `pmaddwd` tile of the build's own instruction set.
    #[cfg(target_arch = "x86_64")]
    Build,
    /// AVX2: `vpmaddubsw` where the norms allow, else `vpmaddwd`.
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// AVX-512 VNNI `vpdpbusd`.
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl I8Path {
    /// The level reported for this kernel.
    fn isa(self) -> Isa {
        match self {
            I8Path::Blocked => Isa::Scalar,
            #[cfg(all(target_arch = "aarch64", target_feature = "dotprod"))]
            I8Path::BlockedDotprod => Isa::Neon,
            #[cfg(not(target_arch = "x86_64"))]
            I8Path::Portable => Isa::Scalar,
            #[cfg(target_arch = "x86_64")]
            I8Path::Build => Isa::Scalar,
            #[cfg(target_arch = "x86_64")]
            I8Path::Avx2 => Isa::Avx2,
            #[cfg(target_arch = "x86_64")]
            I8Path::Avx512 => Isa::Avx512,
        }
    }
}

/// The f32 kernels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum F32Path {
    /// The portable column-blocked sweep (`dim > 64`).
    Blocked,
    /// The portable tiled sweep.
    Portable,
    /// The AVX tile with AVX column bests.
    #[cfg(target_arch = "x86_64")]
    Avx,
}

impl F32Path {
    /// The level reported for this kernel.
    fn isa(self) -> Isa {
        match self {
            F32Path::Blocked | F32Path::Portable => Isa::Scalar,
            #[cfg(target_arch = "x86_64")]
            F32Path::Avx => Isa::Avx2,
        }
    }
}

/// The int8 kernel for `dim` under the cap `cap` on this CPU.
fn i8_path(dim: usize, cap: Isa) -> I8Path {
    if !tiled::fits::<I8>(dim) {
        #[cfg(all(target_arch = "aarch64", target_feature = "dotprod"))]
        if cap.allows(Isa::Neon) {
            return I8Path::BlockedDotprod;
        }
        return I8Path::Blocked;
    }
    #[cfg(target_arch = "x86_64")]
    {
        if cap.allows(Isa::Avx512) && x86::detect::avx512_vnni() {
            I8Path::Avx512
        } else if cap.allows(Isa::Avx2) && x86::detect::avx2() {
            I8Path::Avx2
        } else {
            I8Path::Build
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = cap;
        I8Path::Portable
    }
}

/// The f32 kernel for `dim` under the cap `cap` on this CPU.
fn f32_path(dim: usize, cap: Isa) -> F32Path {
    if !tiled::fits::<F32>(dim) {
        return F32Path::Blocked;
    }
    #[cfg(target_arch = "x86_64")]
    if cap.allows(Isa::Avx2) && x86::detect::avx() {
        return F32Path::Avx;
    }
    let _ = cap;
    F32Path::Portable
}

/// Fills `ws` with the row and column bests of int8 `a` (`n x dim`)
/// against `b` (`m x dim`), `n` and `m` being the lengths of the workspace
/// parts, with the kernel [`active_isa_i8`] names.
pub(crate) fn sweep_i8(a: &[i8], b: &[i8], dim: usize, ws: &mut Split<'_>) {
    sweep::reset::<I8>(ws);
    match i8_path(dim, max_isa()) {
        I8Path::Blocked => sweep::blocked::<I8>(a, b, dim, ws),
        #[cfg(all(target_arch = "aarch64", target_feature = "dotprod"))]
        I8Path::BlockedDotprod => aarch64::i8_dotprod::sweep(a, b, dim, ws),
        #[cfg(not(target_arch = "x86_64"))]
        I8Path::Portable => {
            use super::kernel_i8::{COL_TILE, ROW_TILE};
            tiled::sweep::<I8, ROW_TILE, COL_TILE>(a, b, dim, ws);
        }
        #[cfg(target_arch = "x86_64")]
        I8Path::Build => x86::i8_pmaddwd_build::sweep(a, b, dim, ws),
        #[cfg(target_arch = "x86_64")]
        I8Path::Avx2 => {
            if !x86::i8_avx2_pmaddubsw::try_sweep(a, b, dim, ws)
                && !x86::i8_avx2_pmaddwd::try_sweep(a, b, dim, ws)
            {
                x86::i8_pmaddwd_build::sweep(a, b, dim, ws);
            }
        }
        #[cfg(target_arch = "x86_64")]
        I8Path::Avx512 => {
            if !x86::i8_avx512_vnni::try_sweep(a, b, dim, ws) {
                x86::i8_pmaddwd_build::sweep(a, b, dim, ws);
            }
        }
    }
}

/// As [`sweep_i8`], for f32 descriptors, with the kernel [`active_isa_f32`] names.
pub(crate) fn sweep_f32(a: &[f32], b: &[f32], dim: usize, ws: &mut Split<'_>) {
    sweep::reset::<F32>(ws);
    match f32_path(dim, max_isa()) {
        F32Path::Blocked => sweep::blocked::<F32>(a, b, dim, ws),
        F32Path::Portable => {
            tiled::sweep::<F32, { kernel_f32::ROW_TILE }, { kernel_f32::COL_TILE }>(a, b, dim, ws);
        }
        #[cfg(target_arch = "x86_64")]
        F32Path::Avx => {
            if !x86::f32_avx::try_sweep(a, b, dim, ws) {
                tiled::sweep::<F32, { kernel_f32::ROW_TILE }, { kernel_f32::COL_TILE }>(
                    a, b, dim, ws,
                );
            }
        }
    }
}

/// The instruction-set level a [`match_i8`](super::match_i8) (or
/// [`MatchPart::sweep_i8`](super::MatchPart::sweep_i8)) call with
/// descriptors of length `dim` would use now, on this CPU under the cap
/// [`max_isa`]: for a bench to report beside its timings.
///
/// ```
/// use liftfeat_core::matching::{active_isa_i8, set_max_isa, Isa};
/// set_max_isa(Isa::Scalar);
/// assert_eq!(active_isa_i8(64), Isa::Scalar);
/// set_max_isa(Isa::Avx512);
/// ```
pub fn active_isa_i8(dim: usize) -> Isa {
    i8_path(dim, max_isa()).isa()
}

/// As [`active_isa_i8`], for [`match_f32`](super::match_f32) (f32 has no
/// AVX-512 kernel: at most [`Isa::Avx2`]).
pub fn active_isa_f32(dim: usize) -> Isa {
    f32_path(dim, max_isa()).isa()
}

/// Whether this CPU (and build) has the kernels of `isa`:
/// [`Isa::Scalar`] everywhere, [`Isa::Avx2`] and [`Isa::Avx512`] on
/// x86-64 CPUs with those instruction sets (AVX-512: F, BW and VNNI),
/// [`Isa::Neon`] on aarch64.
pub fn host_supports(isa: Isa) -> bool {
    match isa {
        Isa::Scalar => true,
        Isa::Neon => cfg!(target_arch = "aarch64"),
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => x86::detect::avx2(),
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => x86::detect::avx512_vnni(),
        #[cfg(not(target_arch = "x86_64"))]
        Isa::Avx2 | Isa::Avx512 => false,
    }
}
