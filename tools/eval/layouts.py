"""Readers and writers of the two evaluation layouts (eval_conventions).

HPatches: ``DIR/<seq>/`` with ``seq`` starting ``i_`` (illumination) or
``v_`` (viewpoint), images ``1.ppm`` .. ``6.ppm`` (``.png`` / ``.jpg`` with
the same stem also accepted) and ``H_1_k`` text files (3x3, row-major,
mapping image 1 pixels to image k).

Pose pairs: one pair per line, ``path0 path1 rot0 rot1 K0(9) K1(9) T_0to1(16)``
(38 tokens), ``#`` comments; paths relative to the file's folder.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

#: Image stems 1..6 of an HPatches sequence.
FIRST_IMAGE, LAST_IMAGE = 1, 6
#: Image extensions accepted, in order of preference.
IMAGE_EXTS = (".ppm", ".png", ".jpg")
#: Sequence name prefixes and their kind.
KINDS = {"i_": "illumination", "v_": "viewpoint"}
#: Tokens of one pose-pair line.
PAIR_TOKENS = 38
#: Digits written for matrices.
MATRIX_DIGITS = 12


class LayoutError(ValueError):
    """A layout file or folder is malformed."""


@dataclass
class HPair:
    """One HPatches pair: image 1 -> image k with the true homography."""

    sequence: str
    kind: str
    index: int
    image1: Path
    image_k: Path
    h_1k: np.ndarray


@dataclass
class PosePair:
    """One pose pair: images, EXIF rotations, intrinsics, T_0to1 (4x4)."""

    image0: Path
    image1: Path
    rot0: int
    rot1: int
    k0: np.ndarray
    k1: np.ndarray
    t_0to1: np.ndarray
    #: The first image's path as written in the file, without extension.
    name: str = ""


def format_matrix(m: np.ndarray) -> str:
    """Rows of a matrix, whitespace-separated, full precision."""
    return "\n".join(" ".join(f"{v:.{MATRIX_DIGITS}g}" for v in row) for row in np.asarray(m, np.float64))


def read_matrix(path: Path) -> np.ndarray:
    """A 3x3 homography text file."""
    try:
        values = np.array(path.read_text().split(), np.float64)
    except ValueError as err:
        raise LayoutError(f"{path}: not numbers ({err})") from err
    if values.size != 9 or not np.all(np.isfinite(values)):
        raise LayoutError(f"{path}: expected 9 finite numbers, got {values.size}")
    return values.reshape(3, 3)


def find_image(folder: Path, stem: str) -> Path | None:
    """The image ``stem.ppm`` (or .png / .jpg) in folder, if any."""
    for ext in IMAGE_EXTS:
        p = folder / f"{stem}{ext}"
        if p.is_file():
            return p
    return None


def write_sequence(root: Path, name: str, images: list[np.ndarray], homographies: list[np.ndarray]) -> Path:
    """Write one sequence: images[0] = 1.ppm, images[j] = (j+1).ppm with H_1_(j+1)."""
    if name[:2] not in KINDS:
        raise LayoutError(f"sequence name {name!r} must start with one of {sorted(KINDS)}")
    if len(images) != len(homographies) + 1 or not FIRST_IMAGE < len(images) <= LAST_IMAGE:
        raise LayoutError(f"{name}: need 2..6 images and one H per image after the first")
    folder = root / name
    folder.mkdir(parents=True, exist_ok=True)
    for j, img in enumerate(images, start=FIRST_IMAGE):
        if not cv2.imwrite(str(folder / f"{j}.ppm"), img):
            raise LayoutError(f"could not write {folder / f'{j}.ppm'}")
    for j, h in enumerate(homographies, start=FIRST_IMAGE + 1):
        (folder / f"H_1_{j}").write_text(format_matrix(h) + "\n")
    return folder


def read_hpatches(root: Path) -> list[HPair]:
    """Every pair 1 -> k of every sequence that has image k and H_1_k."""
    root = Path(root)
    if not root.is_dir():
        raise LayoutError(f"{root}: not a folder")
    pairs = []
    for seq in sorted(p for p in root.iterdir() if p.is_dir() and p.name[:2] in KINDS):
        ref = find_image(seq, str(FIRST_IMAGE))
        if ref is None:
            continue
        for k in range(FIRST_IMAGE + 1, LAST_IMAGE + 1):
            img = find_image(seq, str(k))
            h_path = seq / f"H_1_{k}"
            if img is not None and h_path.is_file():
                pairs.append(HPair(seq.name, KINDS[seq.name[:2]], k, ref, img, read_matrix(h_path)))
    if not pairs:
        raise LayoutError(f"{root}: no i_*/v_* sequence with 1.ppm, k.ppm and H_1_k")
    return pairs


def pair_line(path0: str, path1: str, k0: np.ndarray, k1: np.ndarray, t_0to1: np.ndarray,
              rot0: int = 0, rot1: int = 0) -> str:
    """One 38-token pose-pair line."""
    nums = [*np.asarray(k0, np.float64).ravel(), *np.asarray(k1, np.float64).ravel(),
            *np.asarray(t_0to1, np.float64).ravel()]
    if len(nums) != PAIR_TOKENS - 4:
        raise LayoutError("K0, K1 must be 3x3 and T_0to1 4x4")
    return " ".join([path0, path1, str(rot0), str(rot1), *(f"{v:.{MATRIX_DIGITS}g}" for v in nums)])


def read_pairs(path: Path, root: Path | None = None) -> list[PosePair]:
    """Parse a pose-pairs file; image paths are resolved against root (default: its folder)."""
    path = Path(path)
    base = Path(root) if root is not None else path.parent
    out = []
    for n, raw in enumerate(path.read_text().splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        tok = line.split()
        if len(tok) != PAIR_TOKENS:
            raise LayoutError(f"{path}:{n}: expected {PAIR_TOKENS} tokens, got {len(tok)}")
        try:
            rot0, rot1 = int(tok[2]), int(tok[3])
            nums = np.array(tok[4:], np.float64)
        except ValueError as err:
            raise LayoutError(f"{path}:{n}: {err}") from err
        if not np.all(np.isfinite(nums)):
            raise LayoutError(f"{path}:{n}: non-finite number")
        if rot0 != 0 or rot1 != 0:
            raise LayoutError(f"{path}:{n}: EXIF rotations {rot0}, {rot1} are not supported (want 0 0)")
        out.append(PosePair(base / tok[0], base / tok[1], rot0, rot1, nums[:9].reshape(3, 3),
                            nums[9:18].reshape(3, 3), nums[18:].reshape(4, 4),
                            str(Path(tok[0]).with_suffix(""))))
    if not out:
        raise LayoutError(f"{path}: no pairs")
    return out
