"""XFeat as the distillation teacher: its keypoint heatmap and 65-way labels.

XFeat's network emits, like LiftFeat, 64-d dense descriptors and 65-channel
keypoint logits at 1/8 resolution with the same cell layout (channel
dy * 8 + dx, channel 64 = no keypoint). The network itself is
`tools.eval.dense.XFeatDense`; this module turns its logits into labels.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

#: XFeat's own detection threshold on the 64-way heatmap.
TEACHER_THRESHOLD = 0.05
#: NMS window of XFeat's detector (pixels).
NMS_KERNEL = 5
#: Cell side and number of keypoint channels (64 positions + "none").
CELL = 8
NO_KEYPOINT = 64


def heatmap(logits: torch.Tensor) -> torch.Tensor:
    """B x 65 x h x w logits -> B x 1 x 8h x 8w keypoint probability map."""
    b, _, h, w = logits.shape
    p = F.softmax(logits, dim=1)[:, :NO_KEYPOINT]
    return p.reshape(b, CELL, CELL, h, w).permute(0, 3, 1, 4, 2).reshape(b, 1, h * CELL, w * CELL)


@torch.no_grad()
def keypoint_labels(logits: torch.Tensor, threshold: float = TEACHER_THRESHOLD) -> torch.Tensor:
    """65-way cell labels from the teacher's keypoints (B x h x w, int64).

    A teacher keypoint is a 5x5 local maximum of its heatmap above `threshold`.
    The label of a cell is the offset dy * 8 + dx of its strongest keypoint,
    else 64 (no keypoint).
    """
    return heatmap_labels(heatmap(logits), threshold)


@torch.no_grad()
def heatmap_labels(hm: torch.Tensor, threshold: float = TEACHER_THRESHOLD) -> torch.Tensor:
    """`keypoint_labels` of a B x 1 x 8h x 8w keypoint probability map."""
    peak = (hm == F.max_pool2d(hm, NMS_KERNEL, stride=1, padding=NMS_KERNEL // 2)) & (hm > threshold)
    kept = torch.where(peak, hm, torch.zeros_like(hm))
    b, _, hh, ww = kept.shape
    h, w = hh // CELL, ww // CELL
    cells = kept.reshape(b, h, CELL, w, CELL).permute(0, 1, 3, 2, 4).reshape(b, h, w, CELL * CELL)
    best, arg = cells.max(dim=-1)
    return torch.where(best > 0, arg, torch.full_like(arg, NO_KEYPOINT))
