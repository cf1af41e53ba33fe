//! aarch64 kernels (NEON, dot-product extension); chosen by [`super::dispatch`].
//!
//! The portable kernels already compile to NEON on aarch64 (it is the
//! baseline there); this folder holds what differs from them.

#[cfg(target_feature = "dotprod")]
pub(super) mod i8_dotprod;
