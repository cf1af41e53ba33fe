"""Keypoint-head statistics of a checkpoint and of XFeat on the held-out pairs.

    python -m tools.train.keypoint_stats --checkpoint runtime-std/models/liftfeat.pth

Labels are XFeat's keypoints (tools.train.teacher.keypoint_labels at
`--label-threshold`). Per model: NLL of the labelled offset at labelled
cells, NLL of "no keypoint" at the other cells, argmax accuracy at labelled
cells, mean "no keypoint" probability, quantiles of the largest offset
probability per cell, and keypoints per image (5x5 NMS) above a few
thresholds. Shows whether a flat heatmap is a calibration problem (right
argmax, low peaks) or a localisation one (wrong argmax).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch
import torch.nn.functional as F

from tools.liftfeat.model import load_checkpoint

from .images import DEFAULT_IMAGE_DIR, load_photos
from .pairs import heldout_pairs, stack
from .teacher import NMS_KERNEL, NO_KEYPOINT, TEACHER_THRESHOLD, XFeatTeacher, heatmap, keypoint_labels
from .train import HELDOUT_CROP, HELDOUT_PAIRS

#: Score thresholds at which keypoints are counted.
COUNT_THRESHOLDS = (0.2, 0.1, 0.05, 0.02)
#: Quantiles of the per-cell peak probability.
QUANTILES = (0.5, 0.9, 0.99)


def stats(logits: torch.Tensor, labels: torch.Tensor) -> dict:
    """The statistics of one model's logits (N x 65 x h x w) against labels (N x h x w)."""
    log_p = F.log_softmax(logits, dim=1)
    pos = labels != NO_KEYPOINT
    peak = log_p[:, :NO_KEYPOINT].exp().amax(dim=1)
    hm = heatmap(logits)
    is_max = hm == F.max_pool2d(hm, NMS_KERNEL, stride=1, padding=NMS_KERNEL // 2)
    return {
        "nll_labelled": float(-log_p.gather(1, labels[:, None]).squeeze(1)[pos].mean()),
        "nll_none": float(-log_p[:, NO_KEYPOINT][~pos].mean()) if bool((~pos).any()) else None,
        "argmax_acc_labelled": float((logits.argmax(dim=1) == labels)[pos].float().mean()),
        "p_none_mean": float(log_p[:, NO_KEYPOINT].exp().mean()),
        "peak_quantiles": {str(q): float(peak.quantile(q)) for q in QUANTILES},
        "keypoints_per_image": {str(t): float((is_max & (hm > t)).sum()) / len(logits) for t in COUNT_THRESHOLDS},
    }


@torch.no_grad()
def main(argv=None) -> None:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", type=Path, required=True)
    p.add_argument("--images", type=Path, default=DEFAULT_IMAGE_DIR)
    p.add_argument("--label-threshold", type=float, default=TEACHER_THRESHOLD)
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    photos = load_photos(args.images)
    batch = stack(heldout_pairs(photos.heldout, HELDOUT_PAIRS, HELDOUT_CROP))
    x = torch.cat([batch.img1, batch.img2])
    _, t_logits = XFeatTeacher()(x)
    labels = keypoint_labels(t_logits, args.label_threshold)
    model = load_checkpoint(args.checkpoint)
    out = {"labelled_cell_fraction": float((labels != NO_KEYPOINT).float().mean()),
           "xfeat": stats(t_logits, labels),
           "ours": stats(model.forward_train(x).logits, labels)}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
