//! The network parts that liftfeat runs with its own kernels instead of tract (pure arithmetic, no tract types).
//!
//! | module | what it does |
//! |---|---|
//! | `conv3x3` | the 3x3 convolution: per-architecture SIMD kernels (`x86_64.rs`, `aarch64.rs`), the scalar definition, run-time dispatch (`Isa`) |
//! | `stem` | the input normalisation and the first three stages |
//! | `normal_head` | the normal head (three x2 decoder steps to unit normals) |
//! | `conv_heads` | the keypoint and descriptor heads (chains of 3x3 convolutions on the 1/8 map) |
//! | `fusion` | stages 4-5 and the fusion of stages 3-5 into the 1/8 feature map |
//! | `shared` | a pointer the workers of one phase share |
//! | `upsample` | the bilinear x2 upsampling as the exporter writes it |
//! | `lifting` | the 3D-GFL lifting: dense layers and attention over the cells, then the L2 normalisation |
//!
//! `crate::model` finds these parts in an ONNX graph
//! (`model::graph_match`), hands their weights here and runs tract on the
//! rest; nothing here depends on `model`.

pub(crate) mod conv3x3;
pub(crate) mod conv_heads;
pub(crate) mod fusion;
pub(crate) mod lifting;
pub(crate) mod normal_head;
pub(crate) mod shared;
pub(crate) mod stem;
pub(crate) mod upsample;
