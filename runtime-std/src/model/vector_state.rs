//! Leaves the x86-64 vector registers clean after tract has run.
//!
//! tract's assembly kernels use AVX / AVX-512 and return without
//! `vzeroupper`, so after a network run on the calling thread the upper
//! halves of the vector registers stay "dirty". Code compiled for the SSE2
//! baseline (this crate's post-processing, and the caller's own) then pays
//! the SSE/AVX transition cost on every SSE instruction: measured, decode
//! took about 40x longer after a single-threaded run than after a run on
//! tract's thread pool (see BENCHMARKS.md). One `vzeroupper` after the run
//! restores full speed. Elsewhere this is a no-op.
#![allow(unsafe_code)]

/// Clears the upper halves of the AVX registers, if the CPU has AVX.
#[inline]
pub(super) fn clear_upper_halves() {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx") {
        // SAFETY: `vzeroupper` only needs AVX, which the CPU has (checked
        // just above); it changes no memory and no register that compiled
        // Rust code keeps live across this call (the upper halves are never
        // live across a call in the System V ABI).
        unsafe { std::arch::x86_64::_mm256_zeroupper() }
    }
}
