"""Estimators and metrics with the shared settings of eval_conventions / EVALUATION.md.

Homography: cv2.findHomography, USAC_MAGSAC, 3.0 px, confidence 0.999,
10,000 iterations (as `cv2.UsacParams`, so that its random state can be
chosen: seed 0 is the plain call); corner error = mean distance of the corners (0,0), (w,0),
(w,h), (0,h) of image 1 mapped by the estimated and true H; MHA@t = fraction
of pairs with error <= t. Pose: cv2.findEssentialMat on normalised points,
cv2.RANSAC, threshold 1.0 px / mean focal, prob 0.99999, 10,000 iterations,
then cv2.recoverPose (best of the returned solutions by inliers); error =
max(rotation angle, translation angle minimised over the sign), AUC@5/10/20
as in SuperGlue / LoFTR (tools/eval/pose.auc). A failed estimate has error
infinity (LoFTR's code uses 90 degrees; counted as a failure either way).

Seeds: one estimate is one draw of the sampler. `seed` picks the homography's
USAC random state; cv2.RANSAC for the essential matrix has a fixed internal
random state, so seed s > 0 shuffles the correspondences with a generator
seeded by s, which changes the samples drawn (seed 0 keeps their order).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .estimators import homography_params
from .pose import auc as pose_auc

#: Homography estimator settings.
H_THRESHOLD_PX, H_CONFIDENCE, MAX_ITERATIONS = 3.0, 0.999, 10_000
#: Essential-matrix estimator settings (threshold in pixels, divided by the mean focal).
E_THRESHOLD_PX, E_CONFIDENCE = 1.0, 0.99999
#: Minimum correspondences of the minimal solvers.
MIN_H_POINTS, MIN_E_POINTS = 4, 5
#: Epipolar distance (pixels) under which a match counts as correct for the precision.
EPIPOLAR_PX = 1.0
#: MHA thresholds (pixels) and pose AUC thresholds (degrees).
MHA_PX = (3, 5, 7)
AUC_DEG = (5, 10, 20)
#: Error of a failed estimate.
FAILED = float("inf")


def corner_error(h_est: np.ndarray | None, h_gt: np.ndarray, wh: tuple[int, int]) -> float:
    """Mean corner distance (px) of image 1 (w, h) under the estimated vs true H."""
    if h_est is None or np.shape(h_est) != (3, 3) or not np.all(np.isfinite(h_est)):
        return FAILED
    w, h = wh
    c = np.array([[0, 0], [w, 0], [w, h], [0, h]], np.float64).reshape(-1, 1, 2)
    err = np.linalg.norm(cv2.perspectiveTransform(c, h_est) - cv2.perspectiveTransform(c, h_gt), axis=2).mean()
    return float(err) if np.isfinite(err) else FAILED


def mha(errors, thresholds=MHA_PX) -> dict:
    """Mean homography accuracy: fraction of errors <= each threshold (empty: NaN)."""
    e = np.asarray(list(errors), np.float64)
    return {f"mha@{t}": float((e <= t).mean()) if e.size else float("nan") for t in thresholds}


def estimate_homography(p0: np.ndarray, p1: np.ndarray, seed: int = 0) -> np.ndarray | None:
    """Robust H mapping p0 to p1 (N x 2 pixels) with sampler seed `seed`, None when it fails."""
    if len(p0) < MIN_H_POINTS:
        return None
    params = homography_params(H_THRESHOLD_PX, seed, H_CONFIDENCE, MAX_ITERATIONS)
    h, _ = cv2.findHomography(np.asarray(p0, np.float64), np.asarray(p1, np.float64), params)
    return h


def _normalise(p: np.ndarray, k: np.ndarray) -> np.ndarray:
    ph = np.concatenate([np.asarray(p, np.float64), np.ones((len(p), 1))], axis=1) @ np.linalg.inv(k).T
    return ph[:, :2] / ph[:, 2:3]


def estimate_pose(p0: np.ndarray, p1: np.ndarray, k0: np.ndarray, k1: np.ndarray, seed: int = 0):
    """(R, t, inlier count) with x1 = R x0 + t, or None when estimation fails
    (OpenCV raising on a degenerate sample included).

    Seed s > 0 shuffles the correspondences first (module docstring).
    """
    if len(p0) < MIN_E_POINTS:
        return None
    p0, p1 = np.asarray(p0), np.asarray(p1)
    if seed:
        order = np.random.default_rng(seed).permutation(len(p0))
        p0, p1 = p0[order], p1[order]
    n0, n1 = _normalise(p0, k0), _normalise(p1, k1)
    thr = E_THRESHOLD_PX / np.mean([k0[0, 0], k0[1, 1], k1[0, 0], k1[1, 1]])
    try:
        e, mask = cv2.findEssentialMat(n0, n1, np.eye(3), method=cv2.RANSAC, prob=E_CONFIDENCE, threshold=thr,
                                       maxIters=MAX_ITERATIONS)
    except cv2.error:
        # OpenCV's 5-point solver asserts on some degenerate minimal samples
        # (solvePoly), which aborts the whole call: a failed estimate.
        return None
    if e is None or e.shape[0] < 3 or e.shape[1] != 3:
        return None
    best = None
    for sol in np.split(e, e.shape[0] // 3):
        n, r, t, _ = cv2.recoverPose(sol, n0, n1, np.eye(3), mask=mask.copy())
        if best is None or n > best[2]:
            best = (r, t.ravel(), int(n))
    return best


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two vectors in degrees (inf for a zero vector)."""
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na == 0 or nb == 0 or not np.isfinite(na * nb):
        return FAILED
    return float(np.degrees(np.arccos(np.clip(np.dot(a, b) / (na * nb), -1.0, 1.0))))


def pose_error(r: np.ndarray, t: np.ndarray, t_0to1: np.ndarray) -> float:
    """max(R angle, t angle minimised over the sign) in degrees against a 4x4 T_0to1."""
    r_gt, t_gt = t_0to1[:3, :3], t_0to1[:3, 3]
    r_err = float(np.degrees(np.arccos(np.clip((np.trace(r.T @ r_gt) - 1) / 2, -1.0, 1.0))))
    t_err = angle_deg(t, t_gt)
    if not math.isfinite(t_err):
        return FAILED
    return max(r_err, min(t_err, 180.0 - t_err))


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]], np.float64)


def epipolar_precision(p0: np.ndarray, p1: np.ndarray, k0: np.ndarray, k1: np.ndarray,
                       t_0to1: np.ndarray, threshold_px: float = EPIPOLAR_PX) -> float:
    """Fraction of matches within threshold_px of the true epipolar lines in both images.

    Distances are point-to-line in normalised coordinates times the mean focal;
    the larger of the two images' distances is used. No matches: 0. For a
    rectified pair this is the fraction of matches on the same row; it does not
    check the disparity.
    """
    if len(p0) == 0:
        return 0.0
    e = _skew(t_0to1[:3, 3]) @ t_0to1[:3, :3]
    x0 = np.concatenate([_normalise(p0, k0), np.ones((len(p0), 1))], axis=1)
    x1 = np.concatenate([_normalise(p1, k1), np.ones((len(p1), 1))], axis=1)
    l1, l0 = x0 @ e.T, x1 @ e
    num = np.abs((x1 * l1).sum(axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.maximum(num / np.hypot(l1[:, 0], l1[:, 1]), num / np.hypot(l0[:, 0], l0[:, 1]))
    f = np.mean([k0[0, 0], k0[1, 1], k1[0, 0], k1[1, 1]])
    return float(np.mean(np.nan_to_num(d * f, nan=np.inf) <= threshold_px))


def auc(errors, thresholds=AUC_DEG) -> dict:
    """Pose AUC at each threshold (failures count as misses; empty: NaN)."""
    errors = list(errors)
    if not errors:
        return {f"auc@{t}": float("nan") for t in thresholds}
    return pose_auc(errors, thresholds)
