"""Score checkpoints on the validation textures, for choosing between them.

    python -m tools.eval.validate --checkpoint runs/NAME/snap_100.pth runs/NAME/snap_200.pth \
        --fold 6,-2 [--peers] [--json out.json]

The validation textures (`python -m tools.data.fetch --val`, data/val_images/:
32 ufoai-textures photographs) are never used for training, and none of them
is an evaluation file, so choosing a snapshot here leaves the evaluation of
`tools.eval.evaluate` untouched. Two kinds of pairs, fixed by their seeds:

- seeded synthetic homography pairs (the training generator, 256 px crops):
  homography accuracy at 3/5/7 px over estimator seeds, the median corner
  error, match precision and the dense 1/8-cell MNN accuracy;
- rendered 3D scenes of the textures (`tools.render`) seen from two poses:
  relative pose AUC at 5/10/20 degrees (essential matrix, USAC_MAGSAC).

Every method uses the same matcher and estimators as `tools.eval.evaluate`.
With `--align` every method's matches are refined by patch alignment, as
`tools.eval.evaluate --align`: guided alignment for the homographies,
translation-only alignment for the poses (`tools.eval.align`).
`--fold` applies a calibration (`tools.train.calibrate`) in memory to raw
snapshots; the shipped file is already folded.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np
import torch

from tools.data.images import find_images, load_gray
from tools.liftfeat.calibration import fold
from tools.liftfeat.model import load_checkpoint
from tools.render.camera import relative_pose
from tools.render.homography_pairs import HELDOUT_CROP, heldout_pairs
from tools.render.pair import random_pair
from tools.render.textures import make_texture

from .align import aligned_matches
from .dense import heldout_accuracy, student_fn
from .estimators import SEEDS
from .evaluate import THRESHOLDS, accuracy, corner_error, estimate
from .extractors import CvExtractor, ForwardCache, MinSide, OursExtractor, XFeatExtractor, match
from .pose import AUC_DEG, pose_errors, seeded_auc

#: Folder of the validation textures (tools/data/fetch --val).
VAL_DIR = Path("data/val_images")
#: Seeds of the validation pairs (distinct from the held-out pairs' 12345).
HOMOGRAPHY_SEED = 777
RENDER_SEED = 778
#: Default pair counts and estimator seeds (cheaper than the evaluation's 40).
HOMOGRAPHY_PAIRS = 128
RENDERED_PAIRS = 48
VAL_SEEDS = 10
#: Size (width, height) of the rendered pairs.
RENDER_SIZE = (320, 240)


def load_validation(root: Path = VAL_DIR) -> tuple[list[np.ndarray], list[str]]:
    """The validation textures as 8-bit gray arrays, with their names.

    Raises:
        FileNotFoundError: no image under `root` (run `tools.data.fetch --val`).
    """
    paths = find_images(Path(root))
    if not paths:
        raise FileNotFoundError(f"no images under {root}; run python -m tools.data.fetch --val")
    return [load_gray(p) for p in paths], [str(p.relative_to(root)) for p in paths]


def rendered_truth(pair) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) of a rendered pair: x1 = R x0 + t in camera coordinates."""
    rel = relative_pose(pair.t0, pair.t1)
    return rel[:3, :3], rel[:3, 3]


def rendered_pairs(images: list[np.ndarray], count: int, seed: int = RENDER_SEED,
                   size: tuple[int, int] = RENDER_SIZE) -> list[tuple]:
    """`count` rendered pairs as (img0, img1, K, R 0->1, t 0->1)."""
    textures = [make_texture(im) for im in images]
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        p = random_pair(rng, textures, size=size)
        out.append((p.image0, p.image1, p.k, *rendered_truth(p)))
    return out


def score(extractor, homographies: list, renders: list, seeds: int, align: bool = False) -> dict:
    """Homography and pose figures of one extractor on the validation pairs;
    with `align` its matches are refined by patch alignment first."""
    errs, prec, nm = [], [], []
    for p in homographies:
        a, b = to8(p.img1), to8(p.img2)
        hs, n, q = estimate(extractor, a, b, p.h_1to2, seeds, align)
        errs.append([corner_error(h, p.h_1to2, a.shape[:2]) for h in hs])
        prec.append(q)
        nm.append(n)
    pose = {}
    for i, (a, b, k, r, t) in enumerate(renders):
        ka, da = extractor(a)
        kb, db = extractor(b)
        pairs = match(da, db)
        p1, p2 = ka[pairs[:, 0]], kb[pairs[:, 1]]
        if align:
            p1, p2 = aligned_matches(a, b, p1, p2)
        pose[f"render-{i}"] = pose_errors(p1, p2, k, k, seeds, r, t)
    nan = float("nan")
    out = {"homography": {**accuracy(errs), "corner_error_median": float(np.median(errs)) if errs else nan,
                          "match_precision": float(np.mean(prec)) if prec else nan,
                          "matches_mean": float(np.mean(nm)) if nm else nan}}
    if pose:
        out["pose"] = seeded_auc(pose, AUC_DEG)
    return out


def to8(img: np.ndarray) -> np.ndarray:
    """A [0, 1] float image as uint8."""
    return np.clip(np.rint(img * 255), 0, 255).astype(np.uint8)


def parse_fold(text: str) -> tuple[float, float]:
    """"a,b" -> (a, b)."""
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"want SCALE,OFFSET, got {text!r}") from None
    return a, b


def parse_size(text: str) -> tuple[int, int]:
    """"640x480" -> (640, 480); both sides positive."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"want WIDTHxHEIGHT, got {text!r}") from None
    if w < 1 or h < 1:
        raise argparse.ArgumentTypeError(f"want positive sides, got {text!r}")
    return w, h


def summary_line(name: str, r: dict) -> str:
    """One markdown row: homography @3/5/7, corner error, pose AUC, cells."""
    h = r["homography"]
    cells = f"{r['cells']:.3f}" if "cells" in r else "-"
    pose = " | ".join(f"{r['pose'][f'auc@{t}']:.3f}" for t in AUC_DEG) if "pose" in r else "- | - | -"
    return (f"| {name} | " + " | ".join(f"{h[f'@{t}px']:.3f}" for t in THRESHOLDS)
            + f" | {h['corner_error_median']:.2f} | {h['match_precision']:.3f} | {pose} | {cells} |")


def main(argv=None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", type=Path, nargs="+", required=True)
    p.add_argument("--fold", type=parse_fold, metavar="SCALE,OFFSET",
                   help="fold this keypoint calibration into each checkpoint first")
    p.add_argument("--val-dir", type=Path, default=VAL_DIR)
    p.add_argument("--pairs", type=int, default=HOMOGRAPHY_PAIRS, help="synthetic homography pairs")
    p.add_argument("--rendered", type=int, default=RENDERED_PAIRS, help="rendered pose pairs")
    p.add_argument("--render-size", type=parse_size, default=RENDER_SIZE, metavar="WxH",
                   help=f"size of the rendered pairs (default {RENDER_SIZE[0]}x{RENDER_SIZE[1]})")
    p.add_argument("--seeds", type=int, default=VAL_SEEDS, help=f"estimator seeds (evaluation: {SEEDS})")
    p.add_argument("--peers", action="store_true", help="also score XFeat, ORB and SIFT")
    p.add_argument("--min-side", type=int, metavar="N",
                   help="run every method on images scaled up so their longest side is at least N px "
                        "(ours in float as the CLI's --min-side, the peers on 8 bits: extractors.MinSide)")
    p.add_argument("--align", action="store_true",
                   help="refine every method's matches by patch alignment (as tools.eval.evaluate --align)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json", type=Path, help="write the results here")
    args = p.parse_args(argv)
    if args.min_side is not None and args.min_side < 1:
        p.error("--min-side must be at least 1")
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(1)
    peer = (lambda ext: ext) if args.min_side is None else (lambda ext: MinSide(ext, args.min_side))
    try:
        images, names = load_validation(args.val_dir)
    except FileNotFoundError as err:
        print(f"error: {err}")
        return 1
    homographies = heldout_pairs(images, args.pairs, HELDOUT_CROP, seed=HOMOGRAPHY_SEED)
    renders = rendered_pairs(images, args.rendered, size=args.render_size)
    res = {"textures": len(names), "pairs": args.pairs, "rendered": args.rendered, "seeds": args.seeds,
           "fold": args.fold, "min_side": args.min_side, "align": args.align,
           "render_size": list(args.render_size), "methods": {}}
    for ck in args.checkpoint:
        model = load_checkpoint(ck).eval()
        if args.fold is not None:
            fold(model, *args.fold)
        fwd = ForwardCache(model)
        with torch.no_grad():
            r = score(OursExtractor(fwd, min_side=args.min_side), homographies, renders, args.seeds, args.align)
            if homographies:
                r["cells"] = heldout_accuracy(student_fn(model), homographies)["lifted"]
        res["methods"][str(ck)] = r
    if args.peers:
        for name, ext in (("xfeat", XFeatExtractor()), ("orb", CvExtractor("orb")), ("sift", CvExtractor("sift"))):
            res["methods"][name] = score(peer(ext), homographies, renders, args.seeds, args.align)
    print("| method | H@3 | H@5 | H@7 | corner err (px) | match prec. | pose AUC@5 | @10 | @20 | cells |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, r in res["methods"].items():
        print(summary_line(name, r))
    if args.json:
        args.json.write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
