//! x86-64 kernels written with `core::arch` intrinsics; chosen by [`super::dispatch`].
//!
//! They implement the generic [`super::kernel::Kernel`] over the generic
//! sweep of [`super::tiled`]; nothing in the generic layer imports them.
//! Each runtime-chosen kernel compiles the whole tiled sweep inside one
//! `#[target_feature]` entry point that checks the CPU first.

mod cols;
pub(super) mod detect;
pub(super) mod f32_avx;
mod fused_ymm;
mod i8_avx2_mac;
pub(super) mod i8_avx2_pmaddubsw;
pub(super) mod i8_avx2_pmaddwd;
pub(super) mod i8_avx512_vnni;
pub(super) mod i8_pmaddwd_build;
mod lanes;
