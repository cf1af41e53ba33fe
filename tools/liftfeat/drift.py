"""Drift of an int8 model against its f32 original on real photos.

    python -m tools.liftfeat.drift --f32 model.onnx --int8 model_int8.onnx --report tools/liftfeat/DRIFT.md

For each odd-indexed fetched photo (never a calibration photo), two views are
made: A = the photo fitted to the model size, B = the photo fitted at
VIEW_SCALE times the size, cropped at an offset of VIEW_SHIFT times the size and darkened by
VIEW_GAIN (a real-photo pair with known motion). Both models run under
onnxruntime, the reference pipeline (reference.py) post-processes them, and:

- keypoint IoU = |K_f32 & K_int8| / |K_f32 | K_int8| (exact pixel match), view A;
- match agreement = |M_f32 & M_int8| / |M_f32|, matches A->B compared as
  coordinate quadruples (x1, y1, x2, y2), MNN with min_cossim off;
- descriptor cosine: mean cos(d_f32, d_int8) at the keypoints both found;
- match precision: share of matches within CORRECT_PX of the known motion
  x_B = VIEW_SCALE (x_A + 0.5) - 0.5 - dx (same for y), per model;
- control: keypoint IoU of the f32 model against itself with Gaussian noise
  of NOISE_SIGMA gray levels added to the input, i.e. how sensitive the
  network's keypoints are anyway (a floor for what int8 can reach).
"""

import argparse
import pathlib
import sys

import numpy as np
import torch

from . import reference as ref
from .export import INPUT_NAME, OUTPUT_NAMES
from .photos import PHOTO_DIR, evaluation_photos, fit, gray_input
from .quantize import input_size

#: Photos measured by default.
DEFAULT_COUNT = 12
#: Second view: scale, crop offset as a fraction of the size, brightness gain.
VIEW_SCALE = 1.1
VIEW_SHIFT = 0.04
VIEW_GAIN = 0.85
#: Targets from the brief.
TARGET_IOU = 0.9
TARGET_AGREEMENT = 0.9
#: A match is correct when it lands within this many pixels of the true position.
CORRECT_PX = 3.0
#: Input noise of the control run, in 8-bit gray levels.
NOISE_SIGMA = 1.0
#: Seed of the control noise.
NOISE_SEED = 0
#: Intra-op threads of onnxruntime.
THREADS = 2


def ort_model(path):
    """The ONNX model loaded in onnxruntime on CPU."""
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = THREADS
    opts.inter_op_num_threads = 1
    return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])


def views(path, height, width):
    """The two 8-bit RGB views (A, B) of a photo."""
    a = fit(path, height, width)
    big = fit(path, height, width, VIEW_SCALE)
    dx, dy = round(VIEW_SHIFT * width), round(VIEW_SHIFT * height)
    b = big[dy : dy + height, dx : dx + width].astype(np.float32) * VIEW_GAIN
    return a, np.clip(b, 0, 255).astype(np.uint8)


def features(sess, rgb, noise=None):
    """Reference Features of one view from an onnxruntime model (optional input noise)."""
    x = gray_input(rgb)
    if noise is not None:
        x = (x + noise.normal(0.0, NOISE_SIGMA / ref.PIXEL_MAX, x.shape)).astype(np.float32)
    outs = sess.run(list(OUTPUT_NAMES), {INPUT_NAME: x})
    r, k, d = (torch.from_numpy(o) for o in outs)
    return ref.extract_from_outputs(r, k, d, rgb.shape[:2])


def keypoint_set(f):
    """Keypoints as a set of (x, y)."""
    return {tuple(p) for p in f.keypoints.tolist()}


def match_set(fa, fb):
    """MNN matches as a set of (x1, y1, x2, y2)."""
    pairs, _ = ref.match_mnn(fa.descriptors, fb.descriptors)
    ka, kb = fa.keypoints.tolist(), fb.keypoints.tolist()
    return {(*ka[i], *kb[j]) for i, j in pairs.tolist()}


def precision(matches, shift):
    """Share of (x1, y1, x2, y2) matches consistent with the view-B motion."""
    if not matches:
        return float("nan")
    m = np.array(sorted(matches), dtype=np.float64)
    expected = VIEW_SCALE * (m[:, :2] + 0.5) - 0.5 - np.array(shift, dtype=np.float64)
    return float((np.linalg.norm(m[:, 2:] - expected, axis=1) <= CORRECT_PX).mean())


def descriptor_cosine(f1, f2):
    """Mean cosine of the two descriptors at keypoints found by both."""
    pos2 = {tuple(p): n for n, p in enumerate(f2.keypoints.tolist())}
    common = [(n, pos2[tuple(p)]) for n, p in enumerate(f1.keypoints.tolist()) if tuple(p) in pos2]
    if not common:
        return float("nan")
    i, j = zip(*common)
    return float((f1.descriptors[list(i)] * f2.descriptors[list(j)]).sum(dim=1).mean())


def measure(f32_path, int8_path, count=DEFAULT_COUNT, photo_dir=PHOTO_DIR):
    """Per-photo rows: name, keypoints, IoU, matches, agreement, cosine."""
    height, width = input_size(f32_path)
    s32, s8 = ort_model(f32_path), ort_model(int8_path)
    rows = []
    noise = np.random.default_rng(NOISE_SEED)
    for path in evaluation_photos(photo_dir)[:count]:
        a, b = views(path, height, width)
        shift = (round(VIEW_SHIFT * width), round(VIEW_SHIFT * height))
        fa32, fb32, fa8, fb8 = features(s32, a), features(s32, b), features(s8, a), features(s8, b)
        k32, k8 = keypoint_set(fa32), keypoint_set(fa8)
        knoisy = keypoint_set(features(s32, a, noise))
        m32, m8 = match_set(fa32, fb32), match_set(fa8, fb8)
        rows.append({
            "photo": path.name if path.name[0].isalpha() else path.parent.parent.parent.name,
            "kp_f32": len(k32), "kp_int8": len(k8),
            "iou": len(k32 & k8) / max(1, len(k32 | k8)),
            "matches_f32": len(m32), "matches_int8": len(m8),
            "agreement": len(m32 & m8) / max(1, len(m32)),
            "precision_f32": precision(m32, shift), "precision_int8": precision(m8, shift),
            "cosine": descriptor_cosine(fa32, fa8),
            "noise_iou": len(k32 & knoisy) / max(1, len(k32 | knoisy)),
        })
    return (height, width), rows


def report(size, rows, f32_path, int8_path, note=""):
    """Markdown report of a measurement."""
    mean = {k: float(np.nanmean([r[k] for r in rows])) for k in ("iou", "agreement", "cosine", "noise_iou", "precision_f32", "precision_int8")}
    lines = [
        "# int8 drift (f32 vs int8, onnxruntime CPU, reference post-processing)",
        "",
        f"f32 model `{pathlib.Path(f32_path).name}`, int8 model `{pathlib.Path(int8_path).name}`, "
        f"input {size[0]}x{size[1]}, {len(rows)} photos (odd-indexed fetched training photos; "
        "calibration used the even-indexed ones).",
        note,
        "",
        f"Mean keypoint IoU **{mean['iou']:.3f}** (target >= {TARGET_IOU}), "
        f"mean match agreement **{mean['agreement']:.3f}** (target >= {TARGET_AGREEMENT}), "
        f"mean descriptor cosine {mean['cosine']:.4f}. Control: f32 vs f32 with input noise "
        f"sigma {NOISE_SIGMA:g} gray level gives keypoint IoU {mean['noise_iou']:.3f}. "
        f"Match precision (within {CORRECT_PX:g} px of the known motion): f32 "
        f"{mean['precision_f32']:.3f}, int8 {mean['precision_int8']:.3f}.",
        "",
        "| photo | kp f32 | kp int8 | IoU | matches f32 | matches int8 | agreement | prec f32 | prec int8 "
        "| desc cos | noise IoU |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['photo']} | {r['kp_f32']} | {r['kp_int8']} | {r['iou']:.3f} | {r['matches_f32']} | "
            f"{r['matches_int8']} | {r['agreement']:.3f} | {r['precision_f32']:.3f} | {r['precision_int8']:.3f} | "
            f"{r['cosine']:.4f} | {r['noise_iou']:.3f} |"
        )
    return "\n".join(lines) + "\n", mean


def main(argv=None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description="f32 vs int8 drift on real photos")
    parser.add_argument("--f32", type=pathlib.Path, required=True)
    parser.add_argument("--int8", type=pathlib.Path, required=True)
    parser.add_argument("--count", type=int, default=DEFAULT_COUNT)
    parser.add_argument("--photos", type=pathlib.Path, default=PHOTO_DIR)
    parser.add_argument("--report", type=pathlib.Path, help="write the markdown report here")
    parser.add_argument("--note", default="", help="one line added to the report (weights, command)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    try:
        size, rows = measure(args.f32, args.int8, args.count, args.photos)
    except (OSError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    text, mean = report(size, rows, args.f32, args.int8, args.note)
    print(text)
    if args.report:
        args.report.write_text(text)
    ok = mean["iou"] >= TARGET_IOU and mean["agreement"] >= TARGET_AGREEMENT
    print("targets met" if ok else "targets NOT met")
    return 0


if __name__ == "__main__":
    sys.exit(main())
