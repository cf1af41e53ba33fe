"""Training pairs with normal labels: rendered 3D scenes and a user's images with depth.

`tools.render` ray-casts textured planes and boxes
from two camera poses with exact depth; the cell correspondences come from
that depth and the normal labels from the paper's finite-difference formula
(`tools.render.normals.normals_from_depth`, MODEL.md section 6).

`--depth-dir DIR` (a user's own data) holds image + depth map pairs:

    DIR/<name>.png | .jpg | .jpeg   the image (any size >= the crop side)
    DIR/<name>.npy                  float32 H x W depth of that image, in
                                    millimetres; <= 0, NaN or inf = unknown

No intrinsics file is needed: the finite-difference formula works on depth
per pixel step, so only the depth unit matters (millimetres, as motorcycle's
ground truth in the evaluation). A depth image gives a pair whose first view
is an axis-aligned crop (its normal labels are the crop of the depth
normals) and whose second view is a random homography of it, like the
synthetic pairs; only the first view carries normal labels.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from tools.data.images import find_images, load_gray
from tools.render.homography import WarpConfig, cell_correspondence, sample_relative, warp
from tools.render.homography_pairs import PIXEL_MAX, PairBatch
from tools.render.normals import load_depth, normals_from_depth
from tools.render.photometric import PhotoConfig, augment

#: Millimetres per metre: rendered depth (metres) is labelled in millimetres.
RENDER_DEPTH_SCALE = 1000.0
#: Extra stream index of the rendered / depth pairs in the per-step generator,
#: so that adding them does not change the homography pairs of a seed.
RENDER_STREAM = 1
DEPTH_STREAM = 2


@dataclass
class NormalPair:
    """Two float32 views in [0, 1], cell matches and per-view normal labels.

    normals: 2 x 3 x S x S; valid: 2 x S x S (False where there is no label).
    """

    img1: np.ndarray
    img2: np.ndarray
    idx1: np.ndarray
    idx2: np.ndarray
    normals: np.ndarray
    valid: np.ndarray


@dataclass
class DepthImage:
    """One image of a depth directory with its normal labels (full size)."""

    name: str
    image: np.ndarray
    normals: np.ndarray
    valid: np.ndarray


def rendered_pair(textures, rng: np.random.Generator, crop: int,
                  photo_cfg: PhotoConfig | None = PhotoConfig()) -> NormalPair:
    """A rendered pair of `crop` x `crop` views (tools.render) with normal labels."""
    from tools.render.pair import cell_matches, random_pair

    p = random_pair(rng, textures, size=(crop, crop), depth_scale=RENDER_DEPTH_SCALE)
    idx1, idx2 = cell_matches(p)
    img1 = p.image0.astype(np.float32) / PIXEL_MAX
    img2 = p.image1.astype(np.float32) / PIXEL_MAX
    if photo_cfg is not None:
        img1, img2 = augment(img1, rng, photo_cfg), augment(img2, rng, photo_cfg)
    return NormalPair(img1, img2, idx1, idx2, np.stack([p.normals0, p.normals1]),
                      np.stack([p.nvalid0, p.nvalid1]))


def load_depth_dir(root: Path, min_side: int) -> list[DepthImage]:
    """Every image of `root` that has a depth map, with its normal labels.

    Raises:
        FileNotFoundError: no image with a depth map under `root`.
        ValueError: a depth map whose shape differs from its image, or an
            image smaller than `min_side`.
    """
    out = []
    for path in find_images(Path(root)):
        depth = load_depth(path.parent, path)
        if depth is None:
            continue
        if depth.ndim != 2:
            raise ValueError(f"{path.name}: depth must be H x W, got shape {depth.shape}")
        img = load_gray(path, max_side=max(depth.shape))
        if depth.shape != img.shape:
            raise ValueError(f"{path.name}: depth {depth.shape} differs from image {img.shape}")
        if min(img.shape) < min_side:
            raise ValueError(f"{path.name}: {img.shape} is smaller than the crop {min_side}")
        normals, valid = normals_from_depth(depth)
        out.append(DepthImage(path.name, img, normals, valid))
    if not out:
        raise FileNotFoundError(f"no image with a .npy depth map under {root}")
    return out


def depth_pair(item: DepthImage, rng: np.random.Generator, crop: int,
               warp_cfg: WarpConfig = WarpConfig(),
               photo_cfg: PhotoConfig | None = PhotoConfig()) -> NormalPair:
    """An axis-aligned crop of `item` (normal labels) and a random homography of it."""
    h, w = item.image.shape
    y0 = int(rng.integers(h - crop + 1))
    x0 = int(rng.integers(w - crop + 1))
    view = item.image[y0:y0 + crop, x0:x0 + crop]
    h_2to1 = sample_relative(rng, crop, warp_cfg)
    idx1, idx2 = cell_correspondence(np.linalg.inv(h_2to1), crop)
    img1 = view.astype(np.float32) / PIXEL_MAX
    img2 = warp(view, h_2to1, crop).astype(np.float32) / PIXEL_MAX
    if photo_cfg is not None:
        img1, img2 = augment(img1, rng, photo_cfg), augment(img2, rng, photo_cfg)
    normals = np.zeros((2, 3, crop, crop), np.float32)
    valid = np.zeros((2, crop, crop), bool)
    normals[0] = item.normals[:, y0:y0 + crop, x0:x0 + crop]
    valid[0] = item.valid[y0:y0 + crop, x0:x0 + crop]
    return NormalPair(img1, img2, idx1, idx2, normals, valid)


def normal_pairs(seed: int, index: int, crop: int, textures=None, rendered: int = 0,
                 depth_items: list[DepthImage] | None = None, depth: int = 0) -> list[NormalPair]:
    """The `rendered` + `depth` normal-labelled pairs of batch `index` (pure in seed, index)."""
    out = []
    if rendered:
        rng = np.random.default_rng([seed, index, RENDER_STREAM])
        out += [rendered_pair(textures, rng, crop) for _ in range(rendered)]
    if depth:
        rng = np.random.default_rng([seed, index, DEPTH_STREAM])
        out += [depth_pair(depth_items[int(rng.integers(len(depth_items)))], rng, crop)
                for _ in range(depth)]
    return out


def append(batch: PairBatch, pairs: list[NormalPair]) -> PairBatch:
    """`batch` followed by `pairs`, with normal labels for every image.

    The homography pairs of `batch` get no labels (valid all False). Images
    are ordered as the model sees them: all first views, then all second.
    """
    b, _, s, _ = batch.img1.shape
    n = len(pairs)
    normals = torch.zeros(2, b + n, 3, s, s)
    valid = torch.zeros(2, b + n, s, s, dtype=torch.bool)
    for i, p in enumerate(pairs):
        normals[:, b + i] = torch.from_numpy(p.normals)
        valid[:, b + i] = torch.from_numpy(p.valid)
    img1 = torch.cat([batch.img1, torch.from_numpy(np.stack([p.img1 for p in pairs]))[:, None]]) if n else batch.img1
    img2 = torch.cat([batch.img2, torch.from_numpy(np.stack([p.img2 for p in pairs]))[:, None]]) if n else batch.img2
    return PairBatch(img1, img2,
                     batch.idx1 + [torch.from_numpy(p.idx1) for p in pairs],
                     batch.idx2 + [torch.from_numpy(p.idx2) for p in pairs],
                     normals.reshape(2 * (b + n), 3, s, s), valid.reshape(2 * (b + n), s, s),
                     batch.h_1to2)
