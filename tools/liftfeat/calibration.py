"""Keypoint-softmax calibration folded into the keypoint head's final BatchNorm.

The logits K become K' = a * K + b * e_64 (a sharpens the cell distribution,
b shifts the "no keypoint" bin) by rescaling that BatchNorm's affine, so the
exported network and the Rust runtime need no extra operation.
"""

from __future__ import annotations

import math

import torch

from .heads import KEYPOINT_CHANNELS
from .model import LiftFeat

#: Index of the "no keypoint" logit (the last channel).
NO_KEYPOINT = KEYPOINT_CHANNELS - 1


def fold(model: LiftFeat, scale: float, none_offset: float) -> None:
    """Rewrite the keypoint head so that its logits become scale * K + none_offset * e_64.

    Raises:
        ValueError: `scale` is not a positive finite number or `none_offset` is not finite.
    """
    if not (math.isfinite(scale) and scale > 0.0) or not math.isfinite(none_offset):
        raise ValueError(f"need a finite scale > 0 and a finite offset, got {scale}, {none_offset}")
    bn = model.keypoint_head.bn
    with torch.no_grad():
        bn.weight.mul_(scale)
        bn.bias.mul_(scale)
        bn.bias[NO_KEYPOINT] += none_offset


def calibrated_logits(logits: torch.Tensor, scale: float, none_offset: float) -> torch.Tensor:
    """The logits `fold` produces, computed from unfolded ones (B x 65 x h x w)."""
    out = logits * scale
    out[:, NO_KEYPOINT] += none_offset
    return out
