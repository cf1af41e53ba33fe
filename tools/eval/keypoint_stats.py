"""Where the keypoints sit and how their scores spread: border share and top-score ties.

    python -m tools.eval.keypoint_stats --images DIR [--images DIR2 ...] \
        [--backend cli|torch] [--bin target/release/liftfeat] [--model X.onnx] \
        [--checkpoint X.pth --fold A,B] [--json out.json]

For every image below the folders (PNG, JPEG, PNM), two runs:

- `reference`: every keypoint above the threshold, whole pixels, border
  included (the CLI's `--top-k 0`; `tools.liftfeat.reference.extract`);
- `default`: the best `--top-k` (4096) keypoints. With the CLI these are the
  runtime's defaults (sub-pixel positions, no keypoint within its border
  margin, `--max-side`); with the PyTorch reference it is the reference's
  top-k (whole pixels, border included).

Per run: keypoints per image, the share within 1 and 2 px of the image
border (distance min(x, y, W-1-x, H-1-y) <= 1 or 2), the share of kept
keypoints whose score equals the image's top score ("ties"; a saturated
softmax gives many at exactly 1.0), and the lowest kept score. Shares are
pooled over all keypoints of all images; the per-image figures are in the JSON.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

#: Image suffixes that are read.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".ppm", ".pgm", ".pnm")
#: Border distances (pixels) whose shares are reported.
BORDER_PX = (1, 2)
#: Keypoints kept by the runtime's default, and the CLI value of "reference pipeline".
DEFAULT_TOP_K = 4096
REFERENCE_TOP_K = 0
#: Default release binary of the CLI.
DEFAULT_BIN = Path("target/release/liftfeat")
#: Longest a single CLI extraction may take (seconds).
CLI_TIMEOUT_S = 600
#: Run names, in report order.
RUNS = ("reference", "default")


@dataclass
class ImageStats:
    """Keypoint statistics of one image and one run."""

    image: str
    width: int
    height: int
    count: int
    near_border: dict
    top_score: float
    ties_at_top: int
    lowest_score: float


def border_distance(keypoints: np.ndarray, width: int, height: int) -> np.ndarray:
    """Distance (pixels) of each (x, y) keypoint to the nearest image border pixel."""
    if len(keypoints) == 0:
        return np.zeros(0)
    x, y = keypoints[:, 0].astype(np.float64), keypoints[:, 1].astype(np.float64)
    return np.minimum.reduce([x, y, (width - 1) - x, (height - 1) - y])


def image_stats(name: str, keypoints: np.ndarray, scores: np.ndarray, width: int, height: int) -> ImageStats:
    """Statistics of one image's keypoints (N x 2, x, y) and scores (N)."""
    d = border_distance(keypoints, width, height)
    near = {str(px): int((d <= px).sum()) for px in BORDER_PX}
    if len(scores) == 0:
        return ImageStats(name, width, height, 0, near, float("nan"), 0, float("nan"))
    top = float(scores.max())
    return ImageStats(name, width, height, int(len(scores)), near, top,
                      int((scores == top).sum()), float(scores.min()))


def pooled(stats: list[ImageStats]) -> dict:
    """Shares over all keypoints of all images, and per-image extremes."""
    total = sum(s.count for s in stats)
    kept = [s for s in stats if s.count]
    out = {"images": len(stats), "keypoints": total,
           "keypoints_per_image": total / max(1, len(stats))}
    for px in BORDER_PX:
        out[f"border_share_{px}px"] = sum(s.near_border[str(px)] for s in stats) / max(1, total)
    out["tie_share_at_top"] = sum(s.ties_at_top for s in kept) / max(1, total)
    out["tie_share_at_top_worst_image"] = max((s.ties_at_top / s.count for s in kept), default=0.0)
    out["top_score_max"] = max((s.top_score for s in kept), default=float("nan"))
    out["lowest_kept_score"] = min((s.lowest_score for s in kept), default=float("nan"))
    return out


def find_images(folders: list[Path]) -> list[Path]:
    """Image files below the folders (or the files themselves), sorted, without repeats."""
    found = set()
    for f in folders:
        if f.is_file():
            found.add(f)
        else:
            found.update(p for p in f.rglob("*") if p.suffix.lower() in IMAGE_SUFFIXES)
    return sorted(found)


def _image_size(path: Path) -> tuple[int, int]:
    import cv2  # OpenCV only for reading
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise FileNotFoundError(f"cannot read image {path}")
    return img.shape[1], img.shape[0]


class CliBackend:
    """The release CLI: `liftfeat extract IMG --npz F --top-k K`."""

    def __init__(self, binary: Path, model: Path | None, threads: int, threshold: float | None) -> None:
        self.binary, self.model, self.threads, self.threshold = binary, model, threads, threshold

    def __call__(self, path: Path, top_k: int) -> tuple[np.ndarray, np.ndarray]:
        """Keypoints and scores of one image with `--top-k top_k`."""
        with tempfile.TemporaryDirectory() as tmp:
            npz = Path(tmp) / "f.npz"
            cmd = [str(self.binary), "extract", str(path), "--npz", str(npz),
                   "--top-k", str(top_k), "--threads", str(self.threads)]
            if self.model is not None:
                cmd += ["--model", str(self.model)]
            if self.threshold is not None:
                cmd += ["--threshold", str(self.threshold)]
            subprocess.run(cmd, check=True, capture_output=True, timeout=CLI_TIMEOUT_S)
            z = np.load(npz)
            return z["keypoints"], z["scores"]


class TorchBackend:
    """The PyTorch reference pipeline (`tools.liftfeat.reference.extract`)."""

    def __init__(self, checkpoint: Path, fold: tuple[float, float] | None, threshold: float | None) -> None:
        from tools.liftfeat.calibration import fold as fold_into
        from tools.liftfeat.model import load_checkpoint
        from tools.liftfeat.reference import DETECTION_THRESHOLD
        self.model = load_checkpoint(checkpoint).eval()
        if fold is not None:
            fold_into(self.model, *fold)
        self.threshold = DETECTION_THRESHOLD if threshold is None else threshold

    def __call__(self, path: Path, top_k: int) -> tuple[np.ndarray, np.ndarray]:
        """Keypoints and scores of one image; top_k 0 keeps every keypoint."""
        import cv2
        from tools.liftfeat import reference
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if img is None:
            raise FileNotFoundError(f"cannot read image {path}")
        f = reference.extract(self.model, img, self.threshold, top_k or None)
        return f.keypoints.numpy(), f.scores.numpy()


def _fold(text: str) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"need SCALE,OFFSET, got {text!r}") from err
    return a, b


def measure(backend, images: list[Path], top_k: int) -> dict:
    """Both runs of every image: {'reference': {...}, 'default': {...}} with pooled and per-image figures."""
    out = {}
    for run, k in zip(RUNS, (REFERENCE_TOP_K, top_k)):
        per = []
        for path in images:
            w, h = _image_size(path)
            kps, scores = backend(path, k)
            per.append(image_stats(str(path), kps, scores, w, h))
        out[run] = {"top_k": k, **pooled(per), "per_image": [asdict(s) for s in per]}
    return out


def main(argv=None) -> int:
    """Entry point; prints one JSON line per run and returns the process status."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--images", type=Path, action="append", required=True, help="folder or file (repeatable)")
    p.add_argument("--backend", choices=("cli", "torch"), default="cli")
    p.add_argument("--bin", type=Path, default=DEFAULT_BIN, help="release CLI binary (cli backend)")
    p.add_argument("--model", type=Path, help="ONNX model for the CLI instead of the embedded one")
    p.add_argument("--checkpoint", type=Path, default=Path("runtime-std/models/liftfeat.pth"),
                   help="weights of the torch backend")
    p.add_argument("--fold", type=_fold, metavar="SCALE,OFFSET",
                   help="fold a keypoint calibration into --checkpoint in memory (torch backend)")
    p.add_argument("--top-k", type=int, default=DEFAULT_TOP_K)
    p.add_argument("--threshold", type=float, help="detection threshold (default: the pipeline's 0.1)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json", type=Path, help="write every figure, per image too")
    args = p.parse_args(argv)
    images = find_images(args.images)
    if not images:
        p.error("no image found below --images")
    if args.backend == "cli":
        backend = CliBackend(args.bin, args.model, args.threads, args.threshold)
    else:
        import torch
        torch.set_num_threads(args.threads)
        backend = TorchBackend(args.checkpoint, args.fold, args.threshold)
    result = measure(backend, images, args.top_k)
    for run in RUNS:
        print(json.dumps({"run": run, **{k: v for k, v in result[run].items() if k != "per_image"}}))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"backend": args.backend, "args": {k: str(v) for k, v in vars(args).items()},
                                         **result}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
