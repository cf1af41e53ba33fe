"""Surface-normal pseudo ground truth from a depth map (MODEL.md section 6).

The paper's finite-difference formula, on depth Z indexed (v, u) = (row, col):
dZ/du = Z(u+1, v) - Z(u-1, v), dZ/dv = Z(u, v+1) - Z(u, v-1),
n = (-dZ/du, -dZ/dv, 1) / ||(-dZ/du, -dZ/dv, 1)||.
The same function serves rendered scenes and a user's own depth maps
(`load_depth`, for a `--depth-dir` of .npy files named like the images).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: Suffix of depth maps in a depth directory (float32 H x W, <= 0 or NaN = unknown).
DEPTH_SUFFIX = ".npy"


def normals_from_depth(depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals (3 x H x W, float32) and their validity mask (H x W, bool).

    A pixel is valid when it and its 4 neighbours have a finite depth > 0;
    the one-pixel border is invalid. Invalid normals are zero.
    """
    z = np.asarray(depth, dtype=np.float64)
    if z.ndim != 2:
        raise ValueError(f"depth must be H x W, got shape {z.shape}")
    h, w = z.shape
    n = np.zeros((3, h, w), np.float32)
    valid = np.zeros((h, w), bool)
    if h < 3 or w < 3:
        return n, valid
    good = np.isfinite(z) & (z > 0)
    du = z[1:-1, 2:] - z[1:-1, :-2]
    dv = z[2:, 1:-1] - z[:-2, 1:-1]
    ok = good[1:-1, 1:-1] & good[1:-1, 2:] & good[1:-1, :-2] & good[2:, 1:-1] & good[:-2, 1:-1]
    vec = np.stack([-du, -dv, np.ones_like(du)])
    with np.errstate(invalid="ignore", over="ignore"):
        norm = np.linalg.norm(vec, axis=0)
        ok &= np.isfinite(norm)
        unit = np.where(ok, vec / np.where(ok, norm, 1.0), 0.0)
    n[:, 1:-1, 1:-1] = unit.astype(np.float32)
    valid[1:-1, 1:-1] = ok
    return n, valid


def load_depth(depth_dir: Path, image_path: Path) -> np.ndarray | None:
    """The depth map for `image_path` in `depth_dir` (same stem, .npy), or None."""
    p = Path(depth_dir) / (Path(image_path).stem + DEPTH_SUFFIX)
    if not p.exists():
        return None
    return np.load(p).astype(np.float32)
