//! Finding the natively run parts of an ONNX graph ([`crate::native`]), reading their weights, and cutting tract's graph around them.

pub(crate) mod conv_heads;
pub(crate) mod conv_node;
pub(crate) mod fingerprint;
pub(crate) mod fusion;
pub(crate) mod graph_const;
pub(crate) mod lifting;
pub(crate) mod normal_head;
pub(crate) mod stem;

#[cfg(test)]
mod tests;
