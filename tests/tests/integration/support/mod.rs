//! Helpers shared by the integration tests of this crate.

pub mod onnx;
pub mod outputs;
