"""Where the homography accuracy is lost: how close matched keypoints land.

    python -m tools.eval.localisation --checkpoint runtime-std/models/liftfeat.pth [--pairs 32]

On the held-out synthetic pairs of `tools.eval.evaluate`, for our reference
pipeline, XFeat, ALIKED and SIFT: the detector's repeatability (share of view-1
keypoints, inside view 2 once mapped, with a view-2 keypoint within
1 / 2 / 3 px), the share of MNN matches whose keypoint in view 2
lies within 1 / 2 / 3 / 8 px of the true position of its view-1 keypoint,
and the median corner error of (a) an oracle least-squares homography on the
matches within 3 px and (b) the evaluation's estimator (USAC_MAGSAC, 3 px).
A small (a) with a large (b) means the matches are in the right place only
to a few pixels: localisation, not matching, limits the accuracy.
"""

from __future__ import annotations

import argparse

import cv2
import numpy as np
import torch

from tools.data.images import DEFAULT_IMAGE_DIR
from tools.liftfeat.model import load_checkpoint
from tools.render.homography import apply_h
from tools.render.homography_pairs import HELDOUT_CROP

from .aliked import DEFAULT_MODEL, AlikedExtractor
from .evaluate import MIN_MATCHES, RANSAC_PX, THRESHOLDS, corner_error, synthetic_pairs
from .extractors import TOP_K, CvExtractor, ForwardCache, OursExtractor, XFeatExtractor, match

#: Methods measured, in print order.
METHODS = ("ours", "xfeat", "aliked", "sift")
#: Distances (pixels) at which the share of matches is reported.
RADII = (1.0, 2.0, 3.0, 8.0)
#: Matches within this distance feed the oracle fit.
ORACLE_PX = 3.0
#: Fewest oracle matches for a least-squares fit.
ORACLE_MIN = 8


def residuals(h_1to2: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Distance of each q from the true image H p of its match p (pixels)."""
    return np.linalg.norm(apply_h(h_1to2, p) - q, axis=1)


def nearest_detection(h_1to2: np.ndarray, k1: np.ndarray, k2: np.ndarray, hw: tuple[int, int]) -> np.ndarray:
    """For each view-1 keypoint that maps inside view 2, the distance to the nearest view-2 keypoint."""
    if len(k1) == 0 or len(k2) == 0:
        return np.zeros(0)
    q = apply_h(h_1to2, k1.astype(np.float64))
    inside = (q[:, 0] >= 0) & (q[:, 0] <= hw[1] - 1) & (q[:, 1] >= 0) & (q[:, 1] <= hw[0] - 1)
    q = q[inside]
    return np.sqrt(((q[:, None, :] - k2[None, :, :].astype(np.float64)) ** 2).sum(-1)).min(1)


def summarise(errors: list[np.ndarray], oracle: list[float], robust: list[float],
              nearest: list[np.ndarray] = ()) -> dict:
    """Repeatability, shares of all matches within RADII and the median corner errors."""
    d = np.concatenate(nearest) if len(nearest) else np.zeros(0)
    out = {f"repeat_{int(t)}px": float((d <= t).mean()) if len(d) else 0.0 for t in RADII[:3]}
    r = np.concatenate(errors) if errors else np.zeros(0)
    out.update({f"within_{int(t)}px": float((r <= t).mean()) if len(r) else 0.0 for t in RADII})
    out["matches_mean"] = float(len(r) / max(len(errors), 1))
    out["oracle_corner_error_median"] = float(np.median(oracle)) if oracle else float("inf")
    out["corner_error_median"] = float(np.median(robust)) if robust else float("inf")
    out[f"@{THRESHOLDS[0]}px"] = float(np.mean(np.array(robust) <= THRESHOLDS[0])) if robust else 0.0
    return out


def measure(extractor, pairs) -> dict:
    """`summarise` of one extractor over (name, img1, img2, H) pairs."""
    errors, oracle, robust, nearest = [], [], [], []
    for _, a, b, h in pairs:
        k1, d1 = extractor(a)
        k2, d2 = extractor(b)
        nearest.append(nearest_detection(h, k1, k2, b.shape[:2]))
        m = match(d1, d2)
        if len(m) < MIN_MATCHES:
            robust.append(float("inf"))
            continue
        p = k1[m[:, 0]].astype(np.float64)
        q = k2[m[:, 1]].astype(np.float64)
        r = residuals(h, p, q)
        errors.append(r)
        near = r <= ORACLE_PX
        if near.sum() >= ORACLE_MIN:
            h_ls, _ = cv2.findHomography(p[near], q[near], 0)
            oracle.append(corner_error(h_ls, h, a.shape[:2]))
        h_rob, _ = cv2.findHomography(p, q, cv2.USAC_MAGSAC, RANSAC_PX)
        robust.append(corner_error(h_rob, h, a.shape[:2]))
    return summarise(errors, oracle, robust, nearest)


def main(argv=None) -> None:
    """Entry point: print one line per method."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--pairs", type=int, default=32)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--aliked-model", default=DEFAULT_MODEL)
    ap.add_argument("--methods", default=",".join(METHODS), help="comma-separated subset of " + ",".join(METHODS))
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    _, _, pairs = synthetic_pairs(DEFAULT_IMAGE_DIR, args.pairs, HELDOUT_CROP)
    build = {"ours": lambda: OursExtractor(ForwardCache(load_checkpoint(args.checkpoint))),
             "xfeat": XFeatExtractor, "aliked": lambda: AlikedExtractor(TOP_K, args.aliked_model), "sift": lambda: CvExtractor("sift")}
    for name in args.methods.split(","):
        s = measure(build[name](), pairs)
        print(name, " ".join(f"{k}={v:.3f}" for k, v in s.items()))


if __name__ == "__main__":
    main()
