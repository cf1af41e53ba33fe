//! Helpers shared by the integration tests of this crate.

pub mod native;
pub mod onnx;
pub mod outputs;
