"""How much a tract setting changes our runtime's output.

    python -m tools.bench.knob_drift --knob TRACT_AMX_BF16=1 \\
        --pair data/eval/stereodemo/.../left.png data/eval/stereodemo/.../right.png [--pair A B ...]

For each image pair, ``liftfeat extract --npz`` runs with the default
settings and with the knob in its environment. Reported per pair and
averaged: keypoint IoU (keypoints at the same pixel, both images), the
cosine of the descriptors and the largest normal difference at those
shared keypoints, and the agreement of the mutual-nearest-neighbour matches
(|both| / |either|, matches compared by their keypoint coordinates). The
same measures as ``tools/liftfeat/drift.py`` for int8, here for the Rust
runtime itself. Needs only numpy and a release binary.
"""

import argparse
import pathlib
import sys
import tempfile

import numpy as np

from . import stats
from .compare import DEFAULT_BINARY, DEFAULT_ONNX, parse_knob

#: Keypoints closer than this (pixels) count as the same keypoint.
SAME_PIXEL = 0.5


def extract(binary, model, image, out, env):
    """Features of ``image`` from ``liftfeat extract --npz`` as a dict of arrays."""
    stats.run_checked([binary, "extract", image, "--npz", out, "--model", model, "--threads", "1"], env)
    with np.load(out) as z:
        return {k: z[k] for k in z.files}


def shared(a, b):
    """Index pairs (i, j) of keypoints of ``a`` and ``b`` at the same pixel."""
    if len(a) == 0 or len(b) == 0:
        return np.zeros((0, 2), int)
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    j = d.argmin(axis=1)
    keep = d[np.arange(len(a)), j] < SAME_PIXEL
    return np.stack([np.nonzero(keep)[0], j[keep]], axis=1)


def mnn(d1, d2):
    """Mutual nearest neighbours by cosine: (i, j) pairs."""
    if len(d1) == 0 or len(d2) == 0:
        return np.zeros((0, 2), int)
    s = d1 @ d2.T
    fwd = s.argmax(axis=1)
    bwd = s.argmax(axis=0)
    i = np.nonzero(bwd[fwd] == np.arange(len(d1)))[0]
    return np.stack([i, fwd[i]], axis=1)


def match_keys(f1, f2):
    """The MNN matches as a set of rounded coordinate 4-tuples."""
    m = mnn(f1["descriptors"], f2["descriptors"])
    k1, k2 = f1["keypoints"][m[:, 0]], f2["keypoints"][m[:, 1]]
    return {tuple(np.round(np.concatenate([p, q]), 1)) for p, q in zip(k1, k2)}


def compare_image(base, knob):
    """Keypoint IoU, mean descriptor cosine and max normal difference of one image."""
    s = shared(base["keypoints"], knob["keypoints"])
    union = len(base["keypoints"]) + len(knob["keypoints"]) - len(s)
    iou = len(s) / union if union else 1.0
    if len(s) == 0:
        return iou, float("nan"), float("nan")
    da, db = base["descriptors"][s[:, 0]], knob["descriptors"][s[:, 1]]
    cos = (da * db).sum(axis=1) / (np.linalg.norm(da, axis=1) * np.linalg.norm(db, axis=1))
    normals = np.abs(base["normals"][s[:, 0]] - knob["normals"][s[:, 1]]).max()
    return iou, float(cos.mean()), float(normals)


def main(argv=None) -> int:
    """Command-line entry point."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--knob", type=parse_knob, required=True, metavar="TRACT_NAME=VALUE")
    p.add_argument("--pair", nargs=2, action="append", required=True, metavar=("A", "B"))
    p.add_argument("--model", type=pathlib.Path, default=DEFAULT_ONNX)
    p.add_argument("--binary", type=pathlib.Path, default=DEFAULT_BINARY)
    args = p.parse_args(argv)
    if not args.binary.is_file():
        p.error(f"{args.binary} missing: cargo build --release -p liftfeat")
    env = dict([args.knob])
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n, (a, b) in enumerate(args.pair):
            feats = {}
            for tag, e in (("base", None), ("knob", env)):
                feats[tag] = [extract(args.binary, args.model, img, f"{tmp}/{n}_{tag}_{k}.npz", e)
                              for k, img in enumerate((a, b))]
            per_image = [compare_image(feats["base"][k], feats["knob"][k]) for k in range(2)]
            mb, mk = match_keys(*feats["base"]), match_keys(*feats["knob"])
            agree = len(mb & mk) / len(mb | mk) if mb | mk else 1.0
            rows.append((f"{pathlib.Path(a).name} / {pathlib.Path(b).name}",
                         np.mean([r[0] for r in per_image]), np.mean([r[1] for r in per_image]),
                         max(r[2] for r in per_image), agree, len(mb), len(mk)))
    key, value = args.knob
    print(f"{key}={value} against the default, model {args.model}")
    print("| pair | keypoint IoU | descriptor cosine | max normal diff | match agreement | matches default / knob |")
    print("|---|---|---|---|---|---|")
    for name, iou, cos, nd, agree, nb, nk in rows:
        print(f"| {name} | {iou:.3f} | {cos:.5f} | {nd:.2e} | {agree:.3f} | {nb} / {nk} |")
    iou, cos, agree = (float(np.mean([r[k] for r in rows])) for k in (1, 2, 4))
    worst_normal = max(r[3] for r in rows)
    print(f"| mean (normals: max) | {iou:.3f} | {cos:.5f} | {worst_normal:.2e} | {agree:.3f} | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
