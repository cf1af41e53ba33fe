"""A probe: does classical patch alignment put matches on the true pixel?

    python -m tools.train.patch_refine --checkpoint runtime-std/models/liftfeat.pth \\
        [--pairs 64] [--seeds 5] [--methods ours,orb,sift] [--radius 5] [--search 3]

The 3 px gap of the model card is pixel-level detector repeatability. This
probe leaves the network alone and moves each MNN match's view-2 keypoint
to where the view-1 patch around its partner fits best (zero-mean
normalised cross-correlation, whole-pixel search then a parabola per axis).
Two forms:

- `ncc`: translation only, around the detected view-2 keypoint. Usable for
  any pair (pose too), blind to rotation and scale between the views.
- `guided`: first a robust homography from the raw matches, then view 1 is
  warped by it and each match is re-aligned at its predicted position, so
  the patches differ only by the estimate's residual; the final homography
  is estimated again from the refined matches. Homography pairs only.

On the held-out synthetic pairs of `tools.train.eval` it prints, per method
and form, the share of matches within 1 / 2 / 3 px of the truth and the
homography accuracy at 3 / 5 / 7 px (USAC_MAGSAC 3 px, estimator seeds
0..seeds-1), so the refinement is measured for the peers too.
"""

from __future__ import annotations

import argparse

import cv2
import numpy as np
import torch

from tools.liftfeat.model import load_checkpoint

from .align import RADIUS, SEARCH, guided_homography, refine_ncc
from .estimators import homography_params
from .eval import MIN_MATCHES, RANSAC_PX, THRESHOLDS, corner_error, synthetic_pairs
from .homography import apply_h
from .images import DEFAULT_IMAGE_DIR
from .peers import CvExtractor, ForwardCache, OursExtractor, match
from .train import HELDOUT_CROP

#: Distances (pixels) at which the share of matches is reported.
RADII = (1.0, 2.0, 3.0)
#: Forms of the refinement, in print order.
FORMS = ("none", "ncc", "guided", "guided2")


def evaluate(extractor, pairs, seeds: int, radius: int, search: int) -> dict:
    """Shares within RADII and homography accuracy of each form over the pairs."""
    kw = {"radius": radius, "search": search}
    dists = {f: [] for f in FORMS}
    errors = {f: [] for f in FORMS}
    for _, a, b, h_gt in pairs:
        k1, d1 = extractor(a)
        k2, d2 = extractor(b)
        m = match(d1, d2)
        if len(m) < MIN_MATCHES:
            for f in FORMS:
                errors[f].append([float("inf")] * seeds)
            continue
        p1 = k1[m[:, 0]].astype(np.float64)
        p2 = k2[m[:, 1]].astype(np.float64)
        truth = apply_h(h_gt, p1)
        for f in FORMS:
            errs = []
            for s in range(seeds):
                h_raw = cv2.findHomography(p1, p2, homography_params(RANSAC_PX, s))[0]
                if f == "none":
                    q, h_f = p2, h_raw
                else:
                    if f == "ncc":
                        q = refine_ncc(a, b, p1, p2, **kw)
                        h_f = cv2.findHomography(p1, q, homography_params(RANSAC_PX, s))[0]
                    elif h_raw is None:
                        q, h_f = p2, None
                    else:
                        q, h_f = guided_homography(a, b, p1, p2, h_raw, s, RANSAC_PX, **kw)
                        if f == "guided2":
                            q, h_f = guided_homography(a, b, p1, p2, h_f, s, RANSAC_PX, **kw)
                errs.append(corner_error(h_f, h_gt, a.shape[:2]))
                if s == 0:
                    dists[f].append(np.linalg.norm(q - truth, axis=1))
            errors[f].append(errs)
    out = {}
    for f in FORMS:
        d = np.concatenate(dists[f]) if dists[f] else np.zeros(0)
        e = np.array(errors[f], np.float64)
        row = {f"within_{int(t)}px": float((d <= t).mean()) if len(d) else 0.0 for t in RADII}
        row.update({f"@{t}px": float((e <= t).mean()) for t in THRESHOLDS})
        out[f] = row
    return out


def main(argv=None) -> None:
    """Entry point: one line per method and form."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--pairs", type=int, default=64)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--methods", default="ours,orb,sift")
    ap.add_argument("--radius", type=int, default=RADIUS)
    ap.add_argument("--search", type=int, default=SEARCH)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    _, _, pairs = synthetic_pairs(DEFAULT_IMAGE_DIR, args.pairs, HELDOUT_CROP)
    build = {"ours": lambda: OursExtractor(ForwardCache(load_checkpoint(args.checkpoint))),
             "orb": lambda: CvExtractor("orb"), "sift": lambda: CvExtractor("sift")}
    for name in args.methods.split(","):
        res = evaluate(build[name](), pairs, args.seeds, args.radius, args.search)
        for f, row in res.items():
            print(f"{name:5s} {f:7s} " + " ".join(f"{k}={v:.3f}" for k, v in row.items()), flush=True)


if __name__ == "__main__":
    main()
