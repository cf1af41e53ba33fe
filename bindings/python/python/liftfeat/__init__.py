"""LiftFeat local features, matching and geometry on CPU, without torch.

    import liftfeat
    ex = liftfeat.Extractor()                       # the built-in model
    a, b = ex.extract(gray_a), ex.extract(gray_b)   # uint8 H x W (or H x W x 3)
    m = liftfeat.match(a, b)                        # (M, 2) indices
    H, inliers = liftfeat.estimate_homography(a.keypoints[m[:, 0]], b.keypoints[m[:, 1]])
"""

import numpy as _np

from ._liftfeat import (
    DESCRIPTOR_DIM,
    USER_BORDER,
    Extractor,
    Features,
    LiftfeatError,
    estimate_pose as _estimate_pose,
    estimate_homography as _estimate_homography,
    match,
    match_descriptors,
)

__all__ = [
    "DESCRIPTOR_DIM",
    "USER_BORDER",
    "Extractor",
    "Features",
    "LiftfeatError",
    "estimate_homography",
    "estimate_pose",
    "match",
    "match_descriptors",
]


def _points(name, pts):
    """``pts`` as a contiguous (N, 2) float64 array."""
    arr = _np.ascontiguousarray(pts, dtype=_np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must be N x 2, got shape {arr.shape}")
    return arr


def estimate_homography(pts0, pts1, threshold=3.0, seed=0):
    """``(H, inliers)``: the homography (3 x 3, ``x1 ~ H x0``) of matched
    pixel coordinates (N x 2 each) by LO-RANSAC with MSAC scoring, and the
    (N,) bool inlier mask. Raises ``LiftfeatError`` when no model is found."""
    return _estimate_homography(_points("pts0", pts0), _points("pts1", pts1), threshold, seed)


def estimate_pose(pts0, pts1, k0, k1, threshold=1.0, seed=0):
    """``(R, t, inliers)``: the relative pose (``x_cam1 = R x_cam0 + t``, unit
    ``t``) of matched pixel coordinates with camera matrices ``k0``, ``k1``
    (3 x 3), from the essential matrix; ``threshold`` in pixels."""
    k0 = _np.ascontiguousarray(k0, dtype=_np.float64)
    k1 = _np.ascontiguousarray(k1, dtype=_np.float64)
    return _estimate_pose(_points("pts0", pts0), _points("pts1", pts1), k0, k1, threshold, seed)
