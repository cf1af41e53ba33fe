"""Where the 65-way keypoint NLL labels come from (`--kpt-labels`).

- `xfeat`: XFeat's keypoints (its heatmap's 5x5 peaks above the threshold).
  Almost every cell gets a label, but XFeat's peaks repeat within 1 px on
  only ~12 % of points (`tools.eval.localisation`).
- `aliked`: ALIKED's keypoints, from its full-resolution score map, as the
  paper does with ALIKE. Sparser (~20 % of cells at 0.05) and far more
  repeatable (~30 % within 1 px); the other cells are labelled "no keypoint".
- `hybrid`: ALIKED's label where ALIKED has a keypoint, XFeat's elsewhere, so
  the label density stays XFeat's.

With `pair_labels`, either heatmap is first averaged over each homography
pair (tools.train.pair_labels).

`shape_targets` keeps more of ALIKED's map than the hard label: for each
labelled cell, the distribution of its keypoint over the cell's 64 pixels
(the `kpt_shape` loss term of tools.train.train).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from .pair_labels import adapt_pairs
from .teacher import CELL, NO_KEYPOINT, TEACHER_THRESHOLD, heatmap, heatmap_labels

#: Label sources accepted by `--kpt-labels`.
SOURCES = ("xfeat", "aliked", "hybrid")
#: Default ALIKED score threshold of a label (ALIKED detects at 0.2; 0.05 keeps ~20 % of cells).
ALIKED_LABEL_THRESHOLD = 0.05
#: Scale of ALIKED's log-odds in `shape_targets`. At 3 the labelled pixel keeps
#: about 57 % of its cell's mass (measured on a training batch), the rest on its shoulders.
SHAPE_GAIN = 3.0
#: Scores are clamped to [SCORE_EPS, 1 - SCORE_EPS] before the log-odds.
SCORE_EPS = 1e-4


def shape_targets(hm: torch.Tensor, gain: float = SHAPE_GAIN) -> torch.Tensor:
    """B x 1 x 8h x 8w score map in [0, 1] -> B x 64 x h x w distribution over each cell's pixels.

    Channel dy * 8 + dx, as in the 65-way logits: softmax of `gain` * logit(score).
    """
    s = hm.clamp(SCORE_EPS, 1.0 - SCORE_EPS)
    return F.softmax(gain * F.pixel_unshuffle(torch.log(s) - torch.log1p(-s), CELL), dim=1)


class KeypointLabeler:
    """Turns a batch (and XFeat's logits on it) into B x h x w int64 cell labels."""

    def __init__(self, source: str = "xfeat", threshold: float = TEACHER_THRESHOLD,
                 aliked_threshold: float = ALIKED_LABEL_THRESHOLD, pair_labels: bool = False,
                 aliked=None) -> None:
        if source not in SOURCES:
            raise ValueError(f"unknown keypoint label source {source!r}; expected one of {SOURCES}")
        self.source = source
        self.threshold = threshold
        self.aliked_threshold = aliked_threshold
        self.pair_labels = pair_labels
        self.aliked = aliked
        #: `shape_targets` of the last call's ALIKED map and its ALIKED labels
        #: (None for `xfeat` labels).
        self.shape = None
        self.shape_labels = None
        if source != "xfeat" and aliked is None:
            from tools.eval.aliked import AlikedTeacher
            self.aliked = AlikedTeacher()

    def _adapted(self, hm: torch.Tensor, h_1to2, b: int, allowed) -> torch.Tensor:
        """The pair-averaged map (with `pair_labels`), cleared where no keypoint is allowed."""
        if self.pair_labels and h_1to2 is not None:
            hm = adapt_pairs(hm, h_1to2, b)
        return hm if allowed is None else hm * allowed.to(hm.dtype)

    def _labels(self, hm: torch.Tensor, threshold: float, h_1to2, b: int, allowed=None) -> torch.Tensor:
        return heatmap_labels(self._adapted(hm, h_1to2, b, allowed), threshold)

    @torch.no_grad()
    def __call__(self, x: torch.Tensor, t_logits: torch.Tensor, h_1to2=None, b: int = 0,
                 allowed: torch.Tensor | None = None) -> torch.Tensor:
        """Labels of `x` (2B x 1 x H x W: views 1 then views 2) given XFeat's logits on it.

        `allowed` (2B x 1 x H x W bool, `tools.train.border.allowed_mask`)
        clears the teacher maps outside it first: no label there.
        """
        if self.source == "xfeat":
            return self._labels(heatmap(t_logits), self.threshold, h_1to2, b, allowed)
        hm = self._adapted(self.aliked.heatmap(x), h_1to2, b, allowed)
        self.shape = shape_targets(hm)
        ali = heatmap_labels(hm, self.aliked_threshold)
        self.shape_labels = ali
        if self.source == "aliked":
            return ali
        xf = self._labels(heatmap(t_logits), self.threshold, h_1to2, b, allowed)
        return torch.where(ali != NO_KEYPOINT, ali, xf)
