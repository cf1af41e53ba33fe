//! Running the network from the plan before the native normal head on: the
//! head, then the native keypoint and descriptor heads and lifting where
//! they were taken, and tract's plan for the rest.

use std::time::Instant;

use liftfeat_core::view::GridSize;
use rayon::ThreadPool;
use tract_onnx::prelude::{IntoTValue, TValue, TVec, Tensor, TypedSimpleState};

use super::load::{AfterHead, HeadPlan, LoadedHead};
use super::PartTimings;
use super::{invalid, vector_state};
use crate::error::{Error, Result};
use crate::native::conv_heads::ConvHeads;
use crate::native::normal_head;

/// A plan after the head with its run state.
#[derive(Debug)]
struct PlanRun {
    plan: HeadPlan,
    state: TypedSimpleState,
}

impl PlanRun {
    fn new(plan: HeadPlan) -> Result<Self> {
        let state = plan.plan.spawn().map_err(invalid)?;
        Ok(Self { plan, state })
    }

    fn fork(&self) -> Result<Self> {
        let plan = HeadPlan {
            plan: std::sync::Arc::clone(&self.plan.plan),
            index: self.plan.index.clone(),
        };
        Self::new(plan)
    }

    /// Runs the plan on `inputs`; its outputs in the order of its index.
    fn run(&mut self, inputs: [TValue; 2]) -> Result<Vec<TValue>> {
        let outputs = self
            .state
            .run(inputs.into_iter().collect())
            .map_err(inference);
        vector_state::clear_upper_halves();
        let mut outputs: Vec<Option<TValue>> = outputs?.into_iter().map(Some).collect();
        self.plan
            .index
            .iter()
            .map(|&slot| {
                outputs
                    .get_mut(slot)
                    .and_then(Option::take)
                    .ok_or_else(|| Error::Inference(format!("missing output {slot}")))
            })
            .collect()
    }
}

/// A native normal head and what runs after it.
#[derive(Debug)]
pub(super) struct Head {
    native: normal_head::NormalHead,
    after: AfterHead<PlanRun>,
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
pub(super) fn filled(shape: &[usize], fill: impl FnOnce(&mut [f32])) -> Result<TValue> {
    let mut tensor = Tensor::zero::<f32>(shape).map_err(inference)?;
    {
        let mut view = tensor.try_as_plain_ram_mut().map_err(inference)?;
        fill(view.as_slice_mut::<f32>().map_err(inference)?);
    }
    Ok(tensor.into_tvalue())
}

/// Two zero f32 tensors of `shapes`, filled together by `fill`.
fn filled_pair(
    shapes: [[usize; 4]; 2],
    fill: impl FnOnce(&mut [f32], &mut [f32]),
) -> Result<[TValue; 2]> {
    let mut first = Tensor::zero::<f32>(&shapes[0]).map_err(inference)?;
    let second = {
        let mut view = first.try_as_plain_ram_mut().map_err(inference)?;
        let a = view.as_slice_mut::<f32>().map_err(inference)?;
        filled(&shapes[1], |b| fill(a, b))?
    };
    Ok([first.into_tvalue(), second])
}

impl Head {
    pub(super) fn new(loaded: LoadedHead) -> Result<Self> {
        Ok(Self {
            native: loaded.native,
            after: loaded.after.try_map(|plan, _| PlanRun::new(plan))?,
        })
    }

    pub(super) fn fork(&self) -> Result<Self> {
        let after = match &self.after {
            AfterHead::Tract(run) => AfterHead::Tract(run.fork()?),
            AfterHead::Heads(heads, run) => AfterHead::Heads(heads.fork(), run.fork()?),
            AfterHead::Native(heads, lifting) => {
                AfterHead::Native(heads.fork(), Box::new(lifting.fork()))
            }
        };
        Ok(Self {
            native: self.native.fork(),
            after,
        })
    }

    /// Whether the keypoint and descriptor heads run natively.
    pub(super) fn native_heads(&self) -> bool {
        !matches!(self.after, AfterHead::Tract(_))
    }

    /// Whether the lifting runs natively.
    pub(super) fn native_lifting(&self) -> bool {
        matches!(self.after, AfterHead::Native(..))
    }

    /// From the first plan's output (the head's input) to all three
    /// outputs, in `outputs::OUTPUT_NAMES` order; each part's time is
    /// added to `parts`.
    pub(super) fn run(
        &mut self,
        before: TVec<TValue>,
        input: GridSize,
        pool: Option<&ThreadPool>,
        parts: &mut PartTimings,
    ) -> Result<TVec<TValue>> {
        let features = before
            .into_iter()
            .next()
            .ok_or_else(|| Error::Inference("no normal head input".into()))?;
        let want: usize = self.native.input_shape().iter().product();
        let src = values(&features, "the normal head's input", want)?;
        let t0 = Instant::now();
        let normals = filled(&normal_head::output_shape(input), |dst| {
            self.native.run(src, dst, pool);
        })?;
        let t1 = Instant::now();
        parts.normal_head = t1 - t0;
        let mut heads_run = |heads: &mut ConvHeads| {
            let shapes = [heads.descriptors_shape(), heads.logits_shape()];
            let out = filled_pair(shapes, |raw, logits| heads.run(src, logits, raw, pool));
            parts.heads = t1.elapsed();
            out
        };
        let (d, k) = match &mut self.after {
            AfterHead::Tract(run) => {
                let [d, k] = two(run.run([features.clone(), normals.clone()])?)?;
                parts.tract += t1.elapsed();
                (d, k)
            }
            AfterHead::Heads(heads, run) => {
                let [raw, logits] = heads_run(heads)?;
                let t2 = Instant::now();
                let [d] = one(run.run([raw, normals.clone()])?)?;
                parts.tract += t2.elapsed();
                (d, logits)
            }
            AfterHead::Native(heads, lifting) => {
                let [raw, logits] = heads_run(heads)?;
                let t2 = Instant::now();
                let raw_len = heads.descriptors_shape().iter().product();
                let raw = values(&raw, "the raw descriptors", raw_len)?;
                let n_len = normal_head::output_shape(input).iter().product();
                let n = values(&normals, "the normals", n_len)?;
                let d = filled(&lifting.descriptors_shape(), |d| {
                    lifting.run(raw, n, d, pool)
                })?;
                parts.lifting = t2.elapsed();
                (d, logits)
            }
        };
        Ok([d, k, normals].into_iter().collect())
    }
}

/// The two outputs of a plan that makes both.
fn two(outputs: Vec<TValue>) -> Result<[TValue; 2]> {
    let n = outputs.len();
    outputs
        .try_into()
        .map_err(|_| Error::Inference(format!("{n} outputs after the normal head, expected 2")))
}

/// The one output of a plan that makes only the descriptors.
fn one(outputs: Vec<TValue>) -> Result<[TValue; 1]> {
    let n = outputs.len();
    outputs
        .try_into()
        .map_err(|_| Error::Inference(format!("{n} outputs after the heads, expected 1")))
}
