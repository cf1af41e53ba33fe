"""Timing of rendered training pairs on one thread.

    OMP_NUM_THREADS=1 python -m tools.render.bench --pairs 20 --size 256

Prints the median CPU milliseconds (process time, so that other jobs on a
shared machine do not inflate it) of: rendering the two views (`render` x 2),
the correspondences both ways, and a whole `random_pair` (scene + poses +
views + correspondences + normal labels). Textures: the scikit-image photos
when fetched, else seeded noise.

    python -m tools.render.bench --normals 10

instead compares the finite-difference normal labels (metric depth and
(f/2) log Z inputs) with the exact normals of the rendered rectangles: mean
angle over pixels whose 3 x 3 neighbourhood sees one rectangle.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from .camera import random_pose_pair
from .correspond import correspondences
from .pair import LABEL_INPUTS, normal_labels, random_pair
from .raycast import render
from .scenes import random_scene
from .sequence import FIXTURE_TEXTURES, SKIMAGE_DIR
from .surface import geometric_normals
from .textures import Texture, load_textures, make_texture

#: Side of the seeded noise textures used when no photos are fetched.
NOISE_SIDE = 512


def bench_textures() -> list[Texture]:
    """The fixture's scikit-image photos if present, else 6 seeded noise textures."""
    paths = [SKIMAGE_DIR / name for name, _ in FIXTURE_TEXTURES]
    if all(p.exists() for p in paths):
        return load_textures(paths)
    rng = np.random.default_rng(0)
    return [make_texture((rng.random((NOISE_SIDE, NOISE_SIDE)) * 255).astype(np.uint8))
            for _ in range(6)]


def _interior(quad: np.ndarray) -> np.ndarray:
    """Pixels whose 4-neighbours and diagonals show the same rectangle (not background)."""
    h, w = quad.shape
    out = np.zeros((h, w), bool)
    c = quad[1:-1, 1:-1]
    ok = c >= 0
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            ok &= quad[1 + dy:h - 1 + dy, 1 + dx:w - 1 + dx] == c
    out[1:-1, 1:-1] = ok
    return out


def normal_errors(pairs: int, size: int, seed: int) -> None:
    """Print the mean angle of each label input against the exact normals."""
    textures = bench_textures()
    rng = np.random.default_rng(seed)
    errs = {mode: [] for mode in LABEL_INPUTS}
    tilt = []
    for _ in range(pairs):
        p = random_pair(rng, textures, (size, size))
        geo, _ = geometric_normals(p.scene, p.t0, p.quad0)
        inner = _interior(p.quad0)
        tilt.append(np.degrees(np.arccos(np.clip(geo[2][inner], -1, 1))).mean())
        for mode in LABEL_INPUTS:
            n, ok = normal_labels(p.depth0, label_input=mode, focal=p.k[0, 0])
            cos = np.clip(np.sum(n * geo, axis=0)[ok & inner], -1, 1)
            errs[mode].append(np.degrees(np.arccos(cos)).mean())
    print(f"{pairs} pairs of {size}x{size}: exact normals lie {np.mean(tilt):.1f} deg "
          "from the optical axis on average")
    for mode in LABEL_INPUTS:
        print(f"label input {mode:5s}: mean angle to the exact normals {np.mean(errs[mode]):.1f} deg")


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=20)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--normals", type=int, default=0, metavar="PAIRS",
                    help="compare normal labels with exact normals on PAIRS pairs instead")
    args = ap.parse_args(argv)
    if args.normals > 0:
        normal_errors(args.normals, args.size, args.seed)
        return
    textures = bench_textures()
    size = (args.size, args.size)
    rng = np.random.default_rng(args.seed)
    views, corr, whole, quads = [], [], [], []
    random_pair(np.random.default_rng(args.seed), textures, size)  # warm-up (imports)
    for _ in range(args.pairs):
        scene = random_scene(rng, textures)
        k, t0, t1 = random_pose_pair(rng, scene, size)
        start = time.process_time()
        _, d0 = render(scene, k, t0, size)
        _, d1 = render(scene, k, t1, size)
        mid = time.process_time()
        correspondences(d0, k, t0, t1, d1)
        correspondences(d1, k, t1, t0, d0)
        end = time.process_time()
        random_pair(rng, textures, size)
        whole.append(time.process_time() - end)
        views.append(mid - start)
        corr.append(end - mid)
        quads.append(len(scene.quads))
    ms = 1000.0
    print(f"{args.pairs} pairs of {args.size}x{args.size}, median {np.median(quads):.0f} rectangles")
    print(f"render 2 views      {np.median(views) * ms:7.1f} ms")
    print(f"correspondences x2  {np.median(corr) * ms:7.1f} ms")
    print(f"random_pair         {np.median(whole) * ms:7.1f} ms")


if __name__ == "__main__":
    main()
