"""Write the evaluation's held-out synthetic pairs in the HPatches layout,
so the Rust CLI can be run on the same pairs as `tools.eval.evaluate`.

    python -m tools.eval.synthetic_layout --out data/synthetic_hpatches [--pairs 256]
    liftfeat eval hpatches data/synthetic_hpatches --seeds 10 [--min-side 512]

Each pair becomes a sequence `v_synth_NNN` with 1.ppm, 2.ppm and H_1_2.
The photos are the held-out ones of `tools.data.images` (never cropped for
training); the folder is generated, never committed.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2

from tools.data.images import DEFAULT_IMAGE_DIR
from tools.render.homography_pairs import HELDOUT_CROP, HELDOUT_PAIRS

from .evaluate import synthetic_pairs
from .layouts import write_sequence


def _bgr(img):
    """A gray image as 3 equal channels (PPM is colour); colour images as they are."""
    return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR) if img.ndim == 2 else img


def write_layout(out: Path, images: Path, count: int, crop: int = HELDOUT_CROP) -> int:
    """Write `count` held-out synthetic pairs under `out`; returns the number written."""
    _, _, pairs = synthetic_pairs(images, count, crop)
    for i, (_, a, b, h) in enumerate(pairs):
        write_sequence(out, f"v_synth_{i:03d}", [_bgr(a), _bgr(b)], [h])
    return len(pairs)


def main(argv=None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--images", type=Path, default=DEFAULT_IMAGE_DIR)
    p.add_argument("--pairs", type=int, default=HELDOUT_PAIRS)
    p.add_argument("--crop", type=int, default=HELDOUT_CROP)
    args = p.parse_args(argv)
    n = write_layout(args.out, args.images, args.pairs, args.crop)
    print(f"wrote {n} pairs to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
