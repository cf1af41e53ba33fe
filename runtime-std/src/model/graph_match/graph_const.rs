//! Reading the constant tensors of an ONNX graph that tract has parsed.

use tract_onnx::prelude::{Datum, InferenceModel, OutletId};
use tract_onnx::tract_hir::ops::konst::Const;

/// The f32 values of constant tensor `name` (an initializer or a
/// `Constant` node's output) if it has `shape`.
pub(crate) fn constant(model: &InferenceModel, name: &str, shape: &[usize]) -> Option<Vec<f32>> {
    let (dims, values) = constant_of_any_shape(model, name)?;
    (dims == shape).then_some(values)
}

/// The shape and f32 values of constant tensor `name`.
pub(crate) fn constant_of_any_shape(
    model: &InferenceModel,
    name: &str,
) -> Option<(Vec<usize>, Vec<f32>)> {
    let outlet = model.find_outlet_label(name).or_else(|| {
        model
            .node_id_by_name(name)
            .ok()
            .map(|id| OutletId::new(id, 0))
    })?;
    let value = model.node(outlet.node).op_as::<Const>()?.val();
    if value.datum_type() != f32::datum_type() {
        return None;
    }
    let values = value
        .try_as_plain_ram()
        .ok()?
        .as_slice::<f32>()
        .ok()
        .map(<[f32]>::to_vec)?;
    Some((value.shape().to_vec(), values))
}
