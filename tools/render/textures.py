"""Gray textures with a mip pyramid and trilinear (mip-mapped bilinear) sampling.

Texel convention: level-0 texel (i, j) covers the square [j, j+1) x [i, i+1)
of continuous texture coordinates (s, t) = (x, y); its centre is (j + 0.5,
i + 0.5). Level L halves the resolution L times (area filter), so a level-0
coordinate s maps to the level-L centre index s / 2**L - 0.5.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

#: Pyramid levels stop when the shorter side would drop below this (texels).
MIN_LEVEL_SIDE = 4
#: Footprints below this (texels) count as this (log2 stays finite).
MIN_FOOTPRINT = 1e-12
#: Pixel value scale of 8-bit images.
PIXEL_MAX = 255.0


@dataclass(frozen=True)
class Texture:
    """A gray texture in [0, 1] with its mip pyramid (`levels[0]` is full size)."""

    levels: tuple[np.ndarray, ...]
    name: str = ""

    @property
    def width(self) -> int:
        """Width of level 0 in texels."""
        return int(self.levels[0].shape[1])

    @property
    def height(self) -> int:
        """Height of level 0 in texels."""
        return int(self.levels[0].shape[0])


def make_texture(image: np.ndarray, name: str = "") -> Texture:
    """Texture from an H x W (gray) or H x W x 3 (averaged) uint8 or float image.

    Integer images are scaled by 1/255; float images are taken as [0, 1].

    Raises:
        ValueError: not 2-D / 3-channel, smaller than 2 x 2, or non-finite values.
    """
    src = np.asarray(image)
    base = src.astype(np.float32)
    if base.ndim == 3 and base.shape[2] == 3:
        base = base.mean(axis=2)
    if base.ndim != 2 or min(base.shape) < 2:
        raise ValueError(f"texture must be H x W (>= 2 x 2) or H x W x 3, got {src.shape}")
    if np.issubdtype(src.dtype, np.integer):
        base = base / PIXEL_MAX
    if not np.all(np.isfinite(base)):
        raise ValueError("texture has non-finite values")
    levels = [np.ascontiguousarray(base)]
    while min(levels[-1].shape) // 2 >= MIN_LEVEL_SIDE:
        h, w = levels[-1].shape
        levels.append(cv2.resize(levels[-1], (w // 2, h // 2), interpolation=cv2.INTER_AREA))
    return Texture(tuple(levels), name)


def _bilinear(level: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear lookup at centre-index coordinates, clamped to the edge."""
    h, w = level.shape
    x = np.clip(x, 0.0, w - 1.0)
    y = np.clip(y, 0.0, h - 1.0)
    x0 = np.minimum(x.astype(np.int64), w - 2)
    y0 = np.minimum(y.astype(np.int64), h - 2)
    fx = (x - x0).astype(np.float32)
    fy = (y - y0).astype(np.float32)
    flat = level.ravel()
    i00 = y0 * w + x0
    top = flat[i00] * (1 - fx) + flat[i00 + 1] * fx
    bot = flat[i00 + w] * (1 - fx) + flat[i00 + w + 1] * fx
    return top * (1 - fy) + bot * fy


def sample(tex: Texture, s: np.ndarray, t: np.ndarray, footprint: np.ndarray) -> np.ndarray:
    """Trilinear samples at level-0 coordinates (s, t) for 1-D arrays of points.

    `footprint` is the size of one output sample in level-0 texels (>= 0); the
    level of detail is log2(footprint), blended between the two nearest levels.
    Non-finite inputs give 0.
    """
    s = np.asarray(s, np.float64)
    t = np.asarray(t, np.float64)
    ok = np.isfinite(s) & np.isfinite(t) & np.isfinite(footprint)
    s = np.where(ok, s, 0.0)
    t = np.where(ok, t, 0.0)
    top = len(tex.levels) - 1
    with np.errstate(divide="ignore"):
        lod = np.clip(np.log2(np.where(ok, np.maximum(footprint, MIN_FOOTPRINT), 1.0)), 0.0, top)
    base = np.minimum(lod.astype(np.int64), max(top - 1, 0))
    frac = (lod - base).astype(np.float32)
    out = np.zeros(s.shape, np.float32)
    for lvl in np.unique(base):
        sel = base == lvl
        ss, tt = s[sel], t[sel]
        lo = _level_sample(tex, int(lvl), ss, tt)
        if top == 0:
            out[sel] = lo
            continue
        hi = _level_sample(tex, int(lvl) + 1, ss, tt)
        f = frac[sel]
        out[sel] = lo * (1 - f) + hi * f
    return np.where(ok, out, 0.0).astype(np.float32)


def _level_sample(tex: Texture, lvl: int, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    scale = 0.5 ** lvl
    return _bilinear(tex.levels[lvl], s * scale - 0.5, t * scale - 0.5)


def load_textures(paths: list[Path]) -> list[Texture]:
    """Textures read from image files (gray = channel mean, as the model input).

    Raises:
        FileNotFoundError: a file cannot be decoded.
    """
    out = []
    for p in paths:
        img = cv2.imread(str(p), cv2.IMREAD_COLOR)
        if img is None:
            raise FileNotFoundError(f"cannot read texture {p}")
        out.append(make_texture(img, Path(p).name))
    return out


def training_textures(root: Path | None = None) -> list[Texture]:
    """Textures of the training photos (tools/data/images; held-out photos excluded).

    Raises:
        FileNotFoundError: no training photos under `root` (run tools/data/fetch).
    """
    from tools.data.images import DEFAULT_IMAGE_DIR, load_photos

    photos = load_photos(DEFAULT_IMAGE_DIR if root is None else Path(root))
    return [make_texture(img, name) for img, name in zip(photos.train, photos.train_names)]
