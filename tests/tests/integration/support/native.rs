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

/// Largest difference allowed between a native part and tract, per
/// descriptor or normal value (both are within 1e-3 of PyTorch:
/// `parity.rs`).
pub const TOLERANCE: f32 = 1e-3;
/// The same for logits, sums over the keypoint head's six layers; tract's
/// own plans of parts of the graph differ by up to 2e-3 from the whole
/// graph's (all within `parity.rs`'s 1e-2 of PyTorch).
pub const LOGIT_TOLERANCE: f32 = 1e-2;

/// Fails unless `got` and `want` (`all_outputs` of a model with `c`)
/// agree within the tolerances.
pub fn assert_close(got: &[f32], want: &[f32], c: ModelConfig, what: &str) {
    let cells = c.input.height / 8 * (c.input.width / 8);
    let (d, k) = (64 * cells, 65 * cells);
    assert_eq!(got.len(), want.len());
    let ranges = [
        (0..d, TOLERANCE),
        (d..d + k, LOGIT_TOLERANCE),
        (d + k..got.len(), TOLERANCE),
    ];
    for (part, (range, tol)) in ["descriptors", "logits", "normals"].iter().zip(ranges) {
        let diff = max_diff(&got[range.clone()], &want[range]);
        assert!(diff <= tol, "{what}: {part} differ by {diff}");
    }
}
