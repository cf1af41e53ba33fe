//! What the native-layer tests share: the fixture's configuration, output
//! differences, and whether this CPU has native kernels.
// Helpers fail the calling test by panicking, as tests do.
#![allow(clippy::panic)]

use liftfeat::ModelConfig;
use liftfeat_tests::Fixture;

/// The fixture's model at its padded size, one thread.
pub fn config(f: &Fixture) -> ModelConfig {
    let p = f.manifest.padded_size;
    ModelConfig::new(p.height, p.width)
}

/// Largest `|a - b|` of two equally long output lists.
pub fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// Whether this CPU has native kernels (AVX-512F, or AVX2 + FMA, on
/// x86-64; NEON on aarch64): `Model::native_stem` and
/// `Model::native_normals` then hold where the graph allows.
pub fn kernel_here() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx512f")
        || std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma");
    #[cfg(not(target_arch = "x86_64"))]
    return cfg!(target_arch = "aarch64");
}
