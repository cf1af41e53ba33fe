"""Dense correspondences of a rendered view pair through depth, with an occlusion check.

Pixel (u, v) of view 0 with depth z0 is the camera-0 point z0 K^-1 (u, v, 1);
it moves to camera 1 through T_0to1 = T1 T0^-1 and projects with K. It is
visible in view 1 when it lands inside the image, in front of the camera,
and at the depth that view 1 rendered there: one of the 4 pixel centres
around the projection has |depth1 - z1| <= rel_tol * z1.
"""

from __future__ import annotations

import numpy as np

from .camera import relative_pose
from .raycast import NEAR

#: Default relative depth tolerance of the occlusion check.
REL_TOL = 0.02


def _depth_agrees(depth1: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray,
                  rel_tol: float) -> np.ndarray:
    """Whether a pixel centre around (x, y) in depth1 has depth z within rel_tol."""
    h, w = depth1.shape
    x0 = np.clip(np.floor(x).astype(np.int64), 0, w - 1)
    y0 = np.clip(np.floor(y).astype(np.int64), 0, h - 1)
    ok = np.zeros(x.shape, bool)
    for dx in (0, 1):
        for dy in (0, 1):
            d = depth1[np.minimum(y0 + dy, h - 1), np.minimum(x0 + dx, w - 1)]
            with np.errstate(invalid="ignore"):
                ok |= np.abs(d - z) <= rel_tol * z
    return ok


def correspondences(depth0: np.ndarray, k: np.ndarray, t0: np.ndarray, t1: np.ndarray,
                    depth1: np.ndarray, rel_tol: float = REL_TOL
                    ) -> tuple[np.ndarray, np.ndarray]:
    """(xy1, valid): where each pixel of view 0 lands in view 1.

    depth0 / depth1: H0 x W0 / H1 x W1 camera z (inf or NaN = nothing);
    k: the shared 3x3 K; t0, t1: world -> camera poses. xy1 is float32
    H0 x W0 x 2 (x, y) pixel coordinates in view 1 (NaN where not valid);
    valid is H0 x W0 bool: visible in view 1 and not occluded.

    Raises:
        ValueError: depths not 2-D, K not 3x3, poses not 4x4, non-finite K / poses,
            or rel_tol not a finite value > 0.
    """
    d0 = np.asarray(depth0, np.float64)
    d1 = np.asarray(depth1, np.float64)
    k = np.asarray(k, np.float64)
    t0, t1 = np.asarray(t0, np.float64), np.asarray(t1, np.float64)
    if d0.ndim != 2 or d1.ndim != 2:
        raise ValueError(f"depths must be H x W, got {d0.shape} and {d1.shape}")
    if k.shape != (3, 3) or t0.shape != (4, 4) or t1.shape != (4, 4):
        raise ValueError("K must be 3x3 and the poses 4x4")
    if not all(np.all(np.isfinite(m)) for m in (k, t0, t1)):
        raise ValueError("K and the poses must be finite")
    if not (np.isfinite(rel_tol) and rel_tol > 0):
        raise ValueError(f"rel_tol must be > 0, got {rel_tol}")
    h, w = d0.shape
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    kinv = np.linalg.inv(k)
    rays = np.stack([u, v, np.ones_like(u)], axis=-1) @ kinv.T
    good0 = np.isfinite(d0) & (d0 > 0)
    pts0 = rays * np.where(good0, d0, 0.0)[..., None]
    rel = relative_pose(t0, t1)
    pts1 = pts0 @ rel[:3, :3].T + rel[:3, 3]
    z1 = pts1[..., 2]
    front = good0 & (z1 > NEAR)
    with np.errstate(divide="ignore", invalid="ignore"):
        proj = pts1 @ k.T
        x1 = proj[..., 0] / proj[..., 2]
        y1 = proj[..., 1] / proj[..., 2]
    h1, w1 = d1.shape
    inside = front & (x1 >= -0.5) & (x1 < w1 - 0.5) & (y1 >= -0.5) & (y1 < h1 - 0.5)
    valid = inside.copy()
    valid[inside] = _depth_agrees(d1, x1[inside], y1[inside], z1[inside], rel_tol)
    xy1 = np.stack([x1, y1], axis=-1).astype(np.float32)
    xy1[~valid] = np.nan
    return xy1, valid
