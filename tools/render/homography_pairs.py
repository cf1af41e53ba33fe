"""Seeded synthetic homography pairs with their exact 1/8-cell correspondences.

Every batch is a pure function of (seed, index): a resumed run draws the same
pairs as an uninterrupted one, with no generator state to save.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from .homography import WarpConfig, cell_correspondence, sample_crop, sample_relative, warp
from .photometric import PhotoConfig, augment

#: Number of fixed held-out pairs.
HELDOUT_PAIRS = 16
#: Crop side of the held-out pairs (fixed, independent of --crop).
HELDOUT_CROP = 256
#: Pixel value scale of the 8-bit photos.
PIXEL_MAX = 255.0
#: A pair needs at least this many corresponding cells (else it is redrawn).
MIN_MATCHES = 16
#: Redraws of a pair before giving up on the minimum.
MAX_REDRAWS = 10


@dataclass
class Pair:
    """One synthetic pair: two float32 crops in [0, 1] and cell correspondences."""

    img1: np.ndarray
    img2: np.ndarray
    idx1: np.ndarray
    idx2: np.ndarray
    h_1to2: np.ndarray


@dataclass
class PairBatch:
    """A batch of pairs as tensors: img1/img2 are B x 1 x S x S.

    normals / normal_valid (optional): labels of the 2B images in model order
    (all first views, then all second views), 2B x 3 x S x S and 2B x S x S.
    h_1to2 (optional): K x 3 x 3 homographies of the first K pairs.
    """

    img1: torch.Tensor
    img2: torch.Tensor
    idx1: list[torch.Tensor] = field(default_factory=list)
    idx2: list[torch.Tensor] = field(default_factory=list)
    normals: torch.Tensor | None = None
    normal_valid: torch.Tensor | None = None
    h_1to2: torch.Tensor | None = None


def make_pair(src: np.ndarray, rng: np.random.Generator, crop: int,
              warp_cfg: WarpConfig = WarpConfig(),
              photo_cfg: PhotoConfig | None = PhotoConfig()) -> Pair:
    """Draw one pair from the 8-bit gray `src`; `photo_cfg=None` disables photometrics."""
    pair = None
    for _ in range(MAX_REDRAWS):
        h1 = sample_crop(rng, src.shape[:2], crop, warp_cfg)
        h_2to1 = sample_relative(rng, crop, warp_cfg)
        h_1to2 = np.linalg.inv(h_2to1)
        idx1, idx2 = cell_correspondence(h_1to2, crop)
        pair = (h1, h_2to1, h_1to2, idx1, idx2)
        if len(idx1) >= MIN_MATCHES:
            break
    h1, h_2to1, h_1to2, idx1, idx2 = pair
    img1 = warp(src, h1, crop).astype(np.float32) / PIXEL_MAX
    img2 = warp(src, h1 @ h_2to1, crop).astype(np.float32) / PIXEL_MAX
    if photo_cfg is not None:
        img1 = augment(img1, rng, photo_cfg)
        img2 = augment(img2, rng, photo_cfg)
    return Pair(img1, img2, idx1, idx2, h_1to2)


def pair_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of batch/pair `index` of a run seeded with `seed`."""
    return np.random.default_rng([seed, index])


def make_batch(photos: list[np.ndarray], seed: int, index: int, batch: int,
               crop: int, extra: list[np.ndarray] | None = None, extra_share: float = 0.0) -> PairBatch:
    """Batch `index` of the run: `batch` pairs from randomly chosen photos.

    With `extra` images each pair comes from them with probability
    `extra_share` (without, the draws are exactly those of earlier runs).
    """
    rng = pair_rng(seed, index)

    def source() -> np.ndarray:
        if extra and rng.random() < extra_share:
            return extra[int(rng.integers(len(extra)))]
        return photos[int(rng.integers(len(photos)))]

    return stack([make_pair(source(), rng, crop) for _ in range(batch)])


def stack(pairs: list[Pair]) -> PairBatch:
    """Stack pairs into a PairBatch."""
    img1 = torch.from_numpy(np.stack([p.img1 for p in pairs]))[:, None]
    img2 = torch.from_numpy(np.stack([p.img2 for p in pairs]))[:, None]
    return PairBatch(img1, img2,
                     [torch.from_numpy(p.idx1) for p in pairs],
                     [torch.from_numpy(p.idx2) for p in pairs],
                     h_1to2=torch.from_numpy(np.stack([p.h_1to2 for p in pairs]).astype(np.float32)))


def heldout_pairs(photos: list[np.ndarray], count: int, crop: int,
                  seed: int = 12345) -> list[Pair]:
    """Fixed held-out pairs (same photometric/geometric ranges as training)."""
    rng = np.random.default_rng(seed)
    return [make_pair(photos[i % len(photos)], rng, crop) for i in range(count)]
