//! `Model::from_bytes` on arbitrary and truncated ONNX bytes; a model that
//! loads is also run once.
//!
//! Checks: no panic, no unbounded allocation, no hang (the fuzzer's limits).
#![no_main]

use libfuzzer_sys::fuzz_target;
use liftfeat::{Model, ModelConfig};
use liftfeat_core::backend::Backend;

/// The smallest legal input side (one multiple of 32).
const SIDE: usize = 32;
/// The gray value fed to a model that loads.
const GRAY: f32 = 0.5;

fuzz_target!(|data: &[u8]| {
    if let Ok(mut model) = Model::from_bytes(data, ModelConfig::new(SIDE, SIDE)) {
        let _ = model.infer(&[GRAY; SIDE * SIDE]);
    }
});
