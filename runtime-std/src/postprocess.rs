//! Every call into `liftfeat-core`'s post-processing: detection, sampling,
//! quantization. The buffers live here and in [`Features`], sized once per
//! input size; a frame of a size seen before allocates nothing.

use std::time::{Duration, Instant};

use liftfeat_core::backend::NetworkOutputs;
use liftfeat_core::detect::{self, DetectConfig, DetectMode};
use liftfeat_core::sample::{sample_descriptors, sample_normals, Interpolation};
use liftfeat_core::view::GridSize;
use liftfeat_core::{quant, Error as CoreError, CELL, DESCRIPTOR_DIM, NORMAL_CHANNELS};

use crate::error::Result;
use crate::features::{EmptyReason, Features};
use crate::preprocess::Placement;

/// Pixels of one cell: a cell never holds more keypoints than this.
const CELL_PIXELS: usize = CELL * CELL;

/// Time spent in each post-processing stage.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct PostTimings {
    pub decode: Duration,
    pub sampling: Duration,
}

/// Reusable detector scratch.
#[derive(Debug, Default)]
pub(crate) struct PostProcessor {
    scratch: Vec<f32>,
}

/// Upper bound on the keypoints of a frame with `valid` image pixels.
///
/// Top-k returns at most k (and never more than there are pixels). In parity mode every keypoint has a softmax score
/// above the threshold `t` and the 64 scores of a cell sum to less than 1, so
/// a cell holds fewer than `1 / t` of them (one more is allowed for rounding);
/// `t = 0` allows all 64.
pub(crate) fn max_keypoints(cfg: &DetectConfig, cells: GridSize, valid: GridSize) -> usize {
    let pixels = valid.area().unwrap_or(usize::MAX);
    match cfg.mode {
        DetectMode::TopK(k) => k.min(pixels),
        DetectMode::Parity => {
            let per_cell = if cfg.threshold > 0.0 {
                ((1.0 / cfg.threshold).floor() as usize)
                    .saturating_add(1)
                    .min(CELL_PIXELS)
            } else {
                CELL_PIXELS
            };
            cells
                .area()
                .unwrap_or(usize::MAX)
                .saturating_mul(per_cell)
                .min(pixels)
        }
    }
}

impl PostProcessor {
    /// How many keypoints pass threshold and NMS before a top-k cut: one
    /// more detector pass in parity mode into no output, whose capacity
    /// error carries the exact count. Only run when the top-k heap is full.
    fn count(
        &mut self,
        outputs: &NetworkOutputs<'_>,
        placement: &Placement,
        cfg: &DetectConfig,
        scratch_len: usize,
    ) -> Result<usize> {
        let parity = cfg.with_mode(DetectMode::Parity);
        match detect::detect(
            &outputs.logits,
            placement.valid,
            &parity,
            &mut self.scratch[..scratch_len],
            &mut [],
        ) {
            Ok(n) => Ok(n),
            Err(CoreError::Capacity(c)) => Ok(c.needed),
            Err(e) => Err(e.into()),
        }
    }

    /// Detects keypoints in `outputs`, samples descriptors and normals,
    /// quantizes the descriptors, and maps the keypoints to original pixels.
    pub(crate) fn run(
        &mut self,
        outputs: &NetworkOutputs<'_>,
        input: GridSize,
        placement: &Placement,
        cfg: &DetectConfig,
        interp: Interpolation,
        feats: &mut Features,
    ) -> Result<PostTimings> {
        let t0 = Instant::now();
        let cells = outputs.logits.cells();
        let scratch_len = detect::scratch_len(cells, cfg);
        if self.scratch.len() < scratch_len {
            self.scratch.resize(scratch_len, 0.0);
        }
        let capacity = max_keypoints(cfg, cells, placement.valid);
        // The detector needs room for k; no frame has more keypoints than pixels.
        let cfg = match cfg.mode {
            DetectMode::TopK(_) => cfg.with_mode(DetectMode::TopK(capacity)),
            DetectMode::Parity => *cfg,
        };
        feats.prepare(capacity, feats.image);
        let n = detect::detect(
            &outputs.logits,
            placement.valid,
            &cfg,
            &mut self.scratch[..scratch_len],
            &mut feats.keypoints[..capacity],
        )?;
        feats.detected = match cfg.mode {
            DetectMode::TopK(k) if n == k => self.count(outputs, placement, &cfg, scratch_len)?,
            _ => n,
        };
        let t1 = Instant::now();
        let kps = &feats.keypoints[..n];
        sample_descriptors(
            &outputs.descriptors,
            input,
            kps,
            interp,
            &mut feats.descriptors[..n * DESCRIPTOR_DIM],
        )?;
        sample_normals(
            &outputs.normals,
            kps,
            interp,
            &mut feats.normals[..n * NORMAL_CHANNELS],
        )?;
        quant::quantize(
            &feats.descriptors[..n * DESCRIPTOR_DIM],
            &mut feats.descriptors_i8[..n * DESCRIPTOR_DIM],
        )?;
        for kp in &mut feats.keypoints[..n] {
            (kp.x, kp.y) = placement.to_original(kp.x, kp.y);
        }
        feats.len = n;
        if n == 0 {
            feats.empty = Some(EmptyReason::NoneAboveThreshold);
        }
        Ok(PostTimings {
            decode: t1 - t0,
            sampling: t1.elapsed(),
        })
    }
}
