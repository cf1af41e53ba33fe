//! Running the network from the plan before the native normal head on: the
//! head, then the native keypoint and descriptor heads where they were
//! taken, then the plan after them.

use std::sync::Arc;

use liftfeat_core::view::GridSize;
use rayon::ThreadPool;
use tract_onnx::prelude::{IntoTValue, TValue, TVec, Tensor, TypedRunnableModel, TypedSimpleState};

use super::load::{AfterHead, LoadedHead};
use super::{invalid, vector_state};
use crate::error::{Error, Result};
use crate::native::normal_head;

/// A native normal head with the plan after it and that plan's state.
#[derive(Debug)]
pub(super) struct Head {
    native: normal_head::NormalHead,
    plan: Arc<TypedRunnableModel>,
    state: TypedSimpleState,
    after: AfterHead,
}

fn inference(e: tract_onnx::prelude::TractError) -> Error {
    Error::Inference(format!("{e:#}"))
}

/// The f32 values of `value`, which must number `want`.
fn values<'a>(value: &'a TValue, what: &str, want: usize) -> Result<&'a [f32]> {
    let src = value
        .try_as_plain_ram()
        .and_then(|v| v.as_slice::<f32>())
        .map_err(inference)?;
    if src.len() != want {
        return Err(Error::Inference(format!(
            "{what} has {} values, expected {want}",
            src.len()
        )));
    }
    Ok(src)
}

/// A zero f32 tensor of `shape`, filled by `fill` on its values.
fn filled(shape: &[usize], fill: impl FnOnce(&mut [f32])) -> Result<TValue> {
    let mut tensor = Tensor::zero::<f32>(shape).map_err(inference)?;
    {
        let mut view = tensor.try_as_plain_ram_mut().map_err(inference)?;
        fill(view.as_slice_mut::<f32>().map_err(inference)?);
    }
    Ok(tensor.into_tvalue())
}

impl Head {
    pub(super) fn new(loaded: LoadedHead) -> Result<Self> {
        let state = loaded.plan.spawn().map_err(invalid)?;
        Ok(Self {
            native: loaded.native,
            plan: loaded.plan,
            state,
            after: loaded.after,
        })
    }

    pub(super) fn fork(&self) -> Result<Self> {
        let after = match &self.after {
            AfterHead::Tract(index) => AfterHead::Tract(*index),
            AfterHead::Native(heads) => AfterHead::Native(heads.fork()),
        };
        Ok(Self {
            native: self.native.fork(),
            plan: Arc::clone(&self.plan),
            state: self.plan.spawn().map_err(invalid)?,
            after,
        })
    }

    /// Whether the keypoint and descriptor heads run natively.
    pub(super) fn native_heads(&self) -> bool {
        matches!(self.after, AfterHead::Native(_))
    }

    /// From the first plan's output (the head's input) to all three
    /// outputs, in `outputs::OUTPUT_NAMES` order.
    pub(super) fn run(
        &mut self,
        before: TVec<TValue>,
        input: GridSize,
        pool: Option<&ThreadPool>,
    ) -> Result<TVec<TValue>> {
        let features = before
            .into_iter()
            .next()
            .ok_or_else(|| Error::Inference("no normal head input".into()))?;
        let want: usize = self.native.input_shape().iter().product();
        let src = values(&features, "the normal head's input", want)?;
        let normals = filled(&normal_head::output_shape(input), |dst| {
            self.native.run(src, dst, pool);
        })?;
        // The logits, or where the plan puts them and the descriptors.
        let (inputs, logits) = match &mut self.after {
            AfterHead::Tract(index) => ([features, normals.clone()], Err(*index)),
            AfterHead::Native(heads) => {
                let mut raw = Tensor::zero::<f32>(&heads.descriptors_shape()).map_err(inference)?;
                let logits = {
                    let mut view = raw.try_as_plain_ram_mut().map_err(inference)?;
                    let raw = view.as_slice_mut::<f32>().map_err(inference)?;
                    filled(&heads.logits_shape(), |logits| {
                        heads.run(src, logits, raw, pool)
                    })?
                };
                ([raw.into_tvalue(), normals.clone()], Ok(logits))
            }
        };
        let outputs = self
            .state
            .run(inputs.into_iter().collect())
            .map_err(inference);
        vector_state::clear_upper_halves();
        let mut outputs: Vec<Option<TValue>> = outputs?.into_iter().map(Some).collect();
        let mut take = |slot: usize| {
            outputs
                .get_mut(slot)
                .and_then(Option::take)
                .ok_or_else(|| Error::Inference(format!("missing output {slot}")))
        };
        let (d, k) = match logits {
            Ok(logits) => (take(0)?, logits),
            Err([d, k]) => (take(d)?, take(k)?),
        };
        Ok([d, k, normals].into_iter().collect())
    }
}
