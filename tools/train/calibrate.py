"""Calibrate the keypoint softmax for the reference threshold, folded into the weights.

    python -m tools.train.calibrate --checkpoint runs/NAME/best.pth --out runs/NAME/calibrated.pth

The reference extractor keeps pixels whose 65-way softmax score is above 0.1.
A student distilled from XFeat can rank keypoints usefully while its scores
stay below that threshold (a flat heatmap). This tool rescales the logits
K' = a * K + b * e_64 (a sharpens the cell distribution, b < 0 lowers the
"no keypoint" bin) and writes a and b into the affine of the keypoint head's
final BatchNorm, so the exported network, the Rust runtime and the threshold
stay exactly as specified.

(a, b) is chosen on seeded synthetic pairs cropped from the **training**
photos (never the held-out ones): the grid point with the best mean
homography accuracy at 3/5/7 px under the runtime's settings (threshold 0.1,
5x5 NMS, top-4096, lifted descriptors, MNN, USAC_MAGSAC at 3 px).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np
import torch

from tools.data.images import DEFAULT_IMAGE_DIR, load_photos
from tools.eval.evaluate import MIN_MATCHES, RANSAC_PX, THRESHOLDS, corner_error
from tools.eval.extractors import TOP_K
from tools.liftfeat import reference
from tools.liftfeat.calibration import calibrated_logits, fold
from tools.liftfeat.model import LiftFeat, load_checkpoint
from tools.render.homography_pairs import heldout_pairs

from . import checkpoint

#: Seed of the calibration pairs (distinct from the held-out seed 12345).
CALIBRATION_SEED = 777
#: Number and crop side of the calibration pairs.
CALIBRATION_PAIRS = 16
CALIBRATION_CROP = 256
#: Grid of logit scales a and "no keypoint" offsets b that is searched.
SCALES = (1.0, 2.0, 3.0, 4.0, 6.0, 8.0)
NONE_OFFSETS = (0.0, -2.0, -4.0)


def _to8(img: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(img * 255), 0, 255).astype(np.uint8)


@torch.no_grad()
def _features(model: LiftFeat, img8: np.ndarray):
    x = reference.preprocess(img8)
    out = model.forward_train(x)
    return x.shape[2:], out.logits, out.lifted


def _keypoints_and_descriptors(cached, scale, none_offset, hw):
    padded, logits, lifted = cached
    kps, _ = reference.detect(calibrated_logits(logits, scale, none_offset), hw, top_k=TOP_K)
    return kps, reference.sample_descriptors(lifted, kps, padded)


def homography_score(cache, pairs, scale: float, none_offset: float) -> dict:
    """Accuracy at 3/5/7 px and mean matches over the cached pairs for one (a, b)."""
    errors, counts = [], []
    for (c1, c2), p in zip(cache, pairs):
        hw = p.img1.shape[:2]
        k1, d1 = _keypoints_and_descriptors(c1, scale, none_offset, hw)
        k2, d2 = _keypoints_and_descriptors(c2, scale, none_offset, hw)
        matches = reference.match_mnn(d1, d2)[0].numpy() if len(d1) and len(d2) else np.zeros((0, 2), int)
        counts.append(len(matches))
        if len(matches) < MIN_MATCHES:
            errors.append(float("inf"))
            continue
        h, _ = cv2.findHomography(k1[matches[:, 0]].double().numpy(), k2[matches[:, 1]].double().numpy(),
                                  cv2.USAC_MAGSAC, RANSAC_PX)
        errors.append(corner_error(h, p.h_1to2, hw))
    e = np.array(errors)
    acc = {f"@{t}px": float((e <= t).mean()) for t in THRESHOLDS}
    return {**acc, "mean_acc": float(np.mean(list(acc.values()))), "matches_mean": float(np.mean(counts))}


def _pair(text: str) -> tuple[float, float]:
    """(scale, offset) from "a,b"."""
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"need SCALE,OFFSET, got {text!r}") from err
    return a, b


def main(argv=None) -> int:
    """Entry point; returns the process status."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True, help="calibrated plain state_dict")
    p.add_argument("--images", type=Path, default=DEFAULT_IMAGE_DIR)
    p.add_argument("--pairs", type=int, default=CALIBRATION_PAIRS)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--fixed", type=_pair, metavar="SCALE,OFFSET",
                   help="fold these values without a search, e.g. those of the weights a "
                        "--train-only run started from, whose keypoint head it left untouched")
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(1)
    model = load_checkpoint(args.checkpoint)
    if args.fixed is not None:
        fold(model, *args.fixed)
        checkpoint.save_weights(args.out, model)
        print(json.dumps({"chosen_scale": args.fixed[0], "chosen_none_offset": args.fixed[1], "searched": False}))
        return 0
    photos = load_photos(args.images)
    pairs = heldout_pairs(photos.train, args.pairs, CALIBRATION_CROP, seed=CALIBRATION_SEED)
    cache = [(_features(model, _to8(q.img1)), _features(model, _to8(q.img2))) for q in pairs]
    grid = {}
    for a in SCALES:
        for b in NONE_OFFSETS:
            grid[(a, b)] = homography_score(cache, pairs, a, b)
            print(json.dumps({"scale": a, "none_offset": b, **grid[(a, b)]}), flush=True)
    # Best mean accuracy; ties go to the smallest change (first in grid order).
    best = max(grid, key=lambda k: grid[k]["mean_acc"])
    fold(model, *best)
    checkpoint.save_weights(args.out, model)
    print(json.dumps({"chosen_scale": best[0], "chosen_none_offset": best[1], **grid[best]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
