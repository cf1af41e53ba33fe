"""Parity fixtures for the Rust tests (format: tests/data/README.md).

    python -m tools.liftfeat.fixtures --make-images        # once, from data/eval
    python -m tools.liftfeat.fixtures --seeded --out tests/data/parity/seeded
    python -m tools.liftfeat.fixtures --checkpoint X.pth --out tests/data/parity/trained
    python -m tools.liftfeat.fixtures --checkpoint runtime-std/models/liftfeat.pth \
        --onnx runtime-std/models/liftfeat.onnx --out tests/data/parity/trained   # no ONNX copy

Inputs are the two committed 160x120 RGB PNGs of tests/data/images (the first
rectified OAK-D pair of stereodemo 0.7, MIT). Every array is written as raw
little-endian C-order binary and described in ``manifest.json``.
"""

import argparse
import json
import os
import pathlib
import sys

import numpy as np
import torch
from PIL import Image

from . import reference as ref
from .export import INPUT_NAME, OUTPUT_NAMES, build_model, compare, export
from .seeded import FIXTURE_SEED, KEYPOINT_GAIN

#: Repository root.
REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
#: Committed fixture input images.
IMAGES_DIR = REPO_ROOT / "tests" / "data" / "images"
#: Source of the images in the fetched evaluation data (python -m tools.data.fetch --eval).
OAKD_DIR = REPO_ROOT / "data" / "eval" / "stereodemo" / "stereodemo" / "datasets" / "oak-d"
#: The pair used (first in name order) and the fixture image names.
PAIR = {"left": "bedroom_chair_left.png", "right": "bedroom_chair_right.png"}
#: Fixture image size (W, H); 120 pads to 128, exercising the padding.
IMAGE_SIZE = (160, 120)
#: Top-k used by the top-k fixture.
FIXTURE_TOP_K = 100
#: Longest side of the `ResizeMode::Fit` fixture (the CLI's `--min-side`):
#: the 160x120 images are scaled up to 320x240, which pads to 256 rows.
FIT_SIDE = 320
#: Manifest format version.
FORMAT_VERSION = 1
#: Largest acceptable ONNX-vs-PyTorch difference before the generator refuses.
MAX_ONNX_DIFF = 1e-2


def image_path(side: str) -> pathlib.Path:
    """Committed fixture image of one side."""
    return IMAGES_DIR / f"oakd_{PAIR[side].removesuffix('.png')}_{IMAGE_SIZE[0]}x{IMAGE_SIZE[1]}.png"


def make_images() -> None:
    """Convert the OAK-D pair to RGB and resize it (bilinear) to 160x120."""
    IMAGES_DIR.mkdir(parents=True, exist_ok=True)
    for side, name in PAIR.items():
        src = OAKD_DIR / name
        if not src.is_file():
            raise FileNotFoundError(f"{src} missing: run python -m tools.data.fetch --eval")
        img = Image.open(src).convert("RGB").resize(IMAGE_SIZE, Image.Resampling.BILINEAR)
        img.save(image_path(side))
        print(f"wrote {image_path(side)}")


class Writer:
    """Writes arrays as raw little-endian files and records them."""

    DTYPES = {np.float32: ("float32", "<f4"), np.int32: ("int32", "<i4")}

    def __init__(self, out: pathlib.Path):
        self.out = out
        self.tensors = {}

    def add(self, name: str, array, dtype) -> None:
        """Store ``array`` as ``<name>.bin`` with the given numpy dtype."""
        label, code = self.DTYPES[dtype]
        arr = np.ascontiguousarray(np.asarray(array, dtype=code))
        file = name.replace("/", "_") + ".bin"
        (self.out / file).write_bytes(arr.tobytes())
        self.tensors[name] = {"file": file, "dtype": label, "shape": list(arr.shape)}


def decision_margins(logits, threshold=ref.DETECTION_THRESHOLD) -> dict:
    """How far the detection decisions are from flipping.

    threshold: min |score - threshold| over pixels that are 5x5 maxima;
    nms: min |score - max of the other pixels of its window| over pixels
    above the threshold (0 would be an exact tie). A runtime whose scores
    differ by less than these from PyTorch gives the same keypoints.
    """
    scores = ref.heatmap(logits)
    h, w = scores.shape
    pad = ref.NMS_WINDOW // 2
    padded = torch.nn.functional.pad(scores[None, None], (pad, pad, pad, pad), value=float("-inf"))
    windows = torch.nn.functional.unfold(padded, ref.NMS_WINDOW)[0].t()  # (H*W, 25)
    centre = ref.NMS_WINDOW * ref.NMS_WINDOW // 2
    others = torch.cat([windows[:, :centre], windows[:, centre + 1 :]], dim=1).max(dim=1).values.view(h, w)
    is_max = scores >= others
    above = scores > threshold
    return {
        "threshold": float((scores[is_max] - threshold).abs().min()),
        "nms": float((scores[above] - others[above]).abs().min()),
    }


def write_fit(writer, model, rgb: np.ndarray, side: str) -> None:
    """`{side}/fit_keypoints`: float32 (x, y) in original pixels of the
    reference run on `rgb` scaled to a longest side of FIT_SIDE in float
    (`reference.preprocess_fit`), in the scaled image's row-major order;
    `fit/size`: int32 (width, height) of the scaled image."""
    h0, w0 = rgb.shape[:2]
    longest = max(w0, h0)
    fw, fh = ((v * FIT_SIDE + longest // 2) // longest for v in (w0, h0))
    x = ref.preprocess_fit(rgb, fw, fh)
    with torch.no_grad():
        lifted, logits, normals = model(x)
    f = ref.extract_from_outputs(lifted, logits, normals, (fh, fw))
    k = f.keypoints.float().numpy()
    sx, sy = fw / w0, fh / h0
    back = np.stack([(k[:, 0] + 0.5) / sx - 0.5, (k[:, 1] + 0.5) / sy - 0.5], axis=1)
    writer.add(f"{side}/fit_keypoints", back, np.float32)
    writer.add("fit/size", np.array([fw, fh]), np.int32)


def generate(out: pathlib.Path, checkpoint=None, seed=None, onnx=None) -> dict:
    """Write the fixtures of one model into ``out``; return the manifest.

    With ``onnx`` (an existing export of the same weights, e.g. the shipped
    dynamic model) no ONNX copy is written: the manifest names that file by
    its path relative to ``out``, and onnxruntime checks it against PyTorch.
    """
    out.mkdir(parents=True, exist_ok=True)
    model = build_model(checkpoint, seed)
    w0, h0 = IMAGE_SIZE
    hp, wp = ref.padded_size(h0, w0)
    if onnx is None:
        model_file = f"liftfeat_{'seeded' if checkpoint is None else 'trained'}_{hp}x{wp}.onnx"
        export(model, out / model_file, hp, wp)
    else:
        if not pathlib.Path(onnx).is_file():
            raise FileNotFoundError(f"{onnx}: no such ONNX model")
        model_file = os.path.relpath(pathlib.Path(onnx).resolve(), out.resolve())
    writer = Writer(out)
    features, onnx_diff, margins = {}, {}, {}
    for side in PAIR:
        rgb = np.array(Image.open(image_path(side)).convert("RGB"))
        x = ref.preprocess(rgb)
        with torch.no_grad():
            lifted, logits, normals = model(x)
        onnx_diff[side] = compare(model, out / model_file, x)
        if max(onnx_diff[side].values()) > MAX_ONNX_DIFF:
            raise RuntimeError(f"onnxruntime disagrees with PyTorch on {side}: {onnx_diff[side]}")
        f = ref.extract_from_outputs(lifted, logits, normals, (h0, w0))
        top = ref.extract_from_outputs(lifted, logits, normals, (h0, w0), top_k=FIXTURE_TOP_K)
        features[side] = f
        margins[side] = decision_margins(logits)
        writer.add(f"{side}/input", x, np.float32)
        for name, t in zip(OUTPUT_NAMES, (lifted, logits, normals)):
            writer.add(f"{side}/{name}", t, np.float32)
        writer.add(f"{side}/keypoints", f.keypoints, np.int32)
        writer.add(f"{side}/scores", f.scores, np.float32)
        writer.add(f"{side}/sampled_scores", ref.sampled_scores(logits, f.keypoints), np.float32)
        writer.add(f"{side}/keypoint_descriptors", f.descriptors, np.float32)
        writer.add(f"{side}/keypoint_normals", f.normals, np.float32)
        writer.add(f"{side}/topk_keypoints", top.keypoints, np.int32)
        writer.add(f"{side}/topk_scores", top.scores, np.float32)
        if onnx is not None:
            # A dynamic model: the upscaled run of the Rust `ResizeMode::Fit`.
            write_fit(writer, model, rgb, side)
    pairs, sims = ref.match_mnn(features["left"].descriptors, features["right"].descriptors)
    writer.add("matches/pairs", pairs, np.int32)
    writer.add("matches/similarity", sims, np.float32)
    manifest = {
        "format_version": FORMAT_VERSION,
        "layout": "raw little-endian, C order; keypoints are (x, y) int32 pixels",
        "weights": {"checkpoint": None if checkpoint is None else pathlib.Path(checkpoint).name,
                    "seed": seed, "keypoint_gain": KEYPOINT_GAIN if checkpoint is None else None},
        "model": {"file": model_file, "input": INPUT_NAME, "input_shape": [1, 1, hp, wp],
                  "outputs": list(OUTPUT_NAMES)},
        "images": {side: str(pathlib.Path("..", "..", "images", image_path(side).name)) for side in PAIR},
        "original_size": {"height": h0, "width": w0},
        "padded_size": {"height": hp, "width": wp},
        "detection_threshold": ref.DETECTION_THRESHOLD,
        "nms_window": ref.NMS_WINDOW,
        "top_k": FIXTURE_TOP_K,
        "min_cossim": ref.MIN_COSSIM_OFF,
        "onnx_vs_pytorch_max_abs_diff": onnx_diff,
        "score_decision_margins": margins,
        "tensors": writer.tensors,
    }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    return manifest


def main(argv=None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description="Write parity fixtures")
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--make-images", action="store_true", help="(re)create tests/data/images from data/eval")
    mode.add_argument("--seeded", action="store_true", help=f"seeded weights (seed {FIXTURE_SEED})")
    mode.add_argument("--checkpoint", type=pathlib.Path, help="authors'-format checkpoint")
    parser.add_argument("--seed", type=int, default=FIXTURE_SEED)
    parser.add_argument("--out", type=pathlib.Path)
    parser.add_argument("--onnx", type=pathlib.Path,
                        help="existing ONNX of the same weights to reference instead of writing a copy")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    try:
        if args.make_images:
            make_images()
            return 0
        if args.out is None:
            parser.error("--out is required")
        m = generate(args.out, args.checkpoint, None if args.checkpoint else args.seed, args.onnx)
    except (OSError, RuntimeError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    counts = {k: v["shape"][0] for k, v in m["tensors"].items() if k.endswith("keypoints") or k == "matches/pairs"}
    print(f"wrote {args.out}: {counts}; onnx diff {m['onnx_vs_pytorch_max_abs_diff']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
