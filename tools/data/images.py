"""Loading of the training photos as 8-bit gray arrays.

The photos come from `tools/data/fetch` (data/train_images/). A few photos are
reserved: they are never cropped for training and supply the held-out
synthetic pairs that measure accuracy during training.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

#: Default folder the fetch tool writes the training photos to.
DEFAULT_IMAGE_DIR = Path("data/train_images")
#: File suffixes that are read as photos.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
#: Basenames reserved for held-out pairs (never used for training crops).
HELDOUT_NAMES = ("china.jpg", "flower.jpg")
#: Photos are downscaled (area filter) so that their longest side is at most this.
MAX_SIDE = 1280
#: Longest side of the extra training images (`train --extra-images`), to bound memory.
EXTRA_MAX_SIDE = 512


@dataclass
class PhotoSet:
    """Training and held-out photos, 8-bit gray, each H x W uint8."""

    train: list[np.ndarray]
    train_names: list[str]
    heldout: list[np.ndarray]
    heldout_names: list[str]


def load_gray(path: Path, max_side: int = MAX_SIDE) -> np.ndarray:
    """Read one image as uint8 gray (plain channel mean, as the model input).

    Raises:
        FileNotFoundError: the file cannot be decoded.
    """
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise FileNotFoundError(f"cannot read image {path}")
    gray = img.astype(np.float32).mean(axis=2)
    h, w = gray.shape
    scale = max_side / max(h, w)
    if scale < 1.0:
        size = (max(1, round(w * scale)), max(1, round(h * scale)))
        gray = cv2.resize(gray, size, interpolation=cv2.INTER_AREA)
    return np.clip(np.rint(gray), 0, 255).astype(np.uint8)


def find_images(root: Path) -> list[Path]:
    """All image files below `root`, sorted for determinism."""
    return sorted(p for p in root.rglob("*") if p.suffix.lower() in IMAGE_SUFFIXES)


def load_photos(root: Path = DEFAULT_IMAGE_DIR,
                heldout_names: tuple[str, ...] = HELDOUT_NAMES) -> PhotoSet:
    """Load every photo under `root`, split into training and held-out sets.

    Raises:
        FileNotFoundError: no image under `root`, or no training / held-out image.
    """
    paths = find_images(Path(root))
    if not paths:
        raise FileNotFoundError(f"no images under {root}; run tools/data/fetch first")
    out = PhotoSet([], [], [], [])
    for p in paths:
        name = str(p.relative_to(root))
        if p.name in heldout_names:
            out.heldout.append(load_gray(p))
            out.heldout_names.append(name)
        else:
            out.train.append(load_gray(p))
            out.train_names.append(name)
    if not out.train or not out.heldout:
        raise FileNotFoundError(
            f"need training and held-out photos under {root} (held-out: {heldout_names})")
    return out


def load_extra(root: Path, max_side: int = EXTRA_MAX_SIDE) -> tuple[list[np.ndarray], list[str]]:
    """Every image under `root` (e.g. `tools.data.textures`), gray, with its name.

    Raises:
        FileNotFoundError: no image under `root`.
    """
    paths = find_images(Path(root))
    if not paths:
        raise FileNotFoundError(f"no images under {root}; run python -m tools.data.textures first")
    return [load_gray(p, max_side) for p in paths], [str(p.relative_to(root)) for p in paths]
