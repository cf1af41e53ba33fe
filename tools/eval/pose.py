"""Relative pose evaluation on the rectified stereo pairs of DATA.md.

Ground truth: R = I and t along the x axis (the right camera is displaced by
the baseline along +x, so in x2 = R x1 + t the direction is -x). Pose error =
max(angle error of R, angle error of t), t's sign ignored as is usual for
essential-matrix poses; AUC of the recall curve up to 5/10/20 degrees.

The estimator is OpenCV's USAC_MAGSAC with a chosen random state
(`estimators.py`); `pose_errors` runs several seeds, because one seed is not a
measurement on these pairs.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from .estimators import SEEDS, essential_params
from .real_sets import (MOTO_CX, MOTO_CY, MOTO_DOFFS, MOTO_F, MOTORCYCLE_DATA, OAKD_DATA,
                        OAKD_ROW_OFFSET_PX, OAKD_ROW_SCALE, corrected_right_k)

#: Essential-matrix inlier threshold (pixels) and confidence.
ESSENTIAL_PX = 1.0
ESSENTIAL_CONF = 0.99999
#: AUC thresholds (degrees).
AUC_DEG = (5, 10, 20)
#: Minimum matches for an essential matrix.
MIN_MATCHES = 5
#: Error given to a failed estimate (degrees).
FAILED_DEG = 180.0
#: Ground-truth translation direction.
T_GT = np.array([-1.0, 0.0, 0.0])


#: Row tolerance (pixels) of a correct match in a rectified pair.
ROW_TOL_PX = 1.5
#: Disparity tolerance (pixels) against motorcycle's ground-truth disparity.
DISP_TOL_PX = 3.0


def match_precision(p1: np.ndarray, p2: np.ndarray, disp_range=None, disp_map=None) -> float:
    """Fraction of matches of a rectified pair that are geometrically correct.

    A match is correct when it stays on its row (|dy| <= ROW_TOL_PX) and its
    disparity d = x1 - x2 lies in `disp_range` (min, max), or, given a
    ground-truth left disparity map, within DISP_TOL_PX of it. Empty: 0.
    """
    if len(p1) == 0:
        return 0.0
    dy = np.abs(p1[:, 1] - p2[:, 1])
    d = p1[:, 0] - p2[:, 0]
    ok = dy <= ROW_TOL_PX
    if disp_map is not None:
        xi = np.clip(np.rint(p1[:, 0]).astype(int), 0, disp_map.shape[1] - 1)
        yi = np.clip(np.rint(p1[:, 1]).astype(int), 0, disp_map.shape[0] - 1)
        gt = disp_map[yi, xi]
        ok &= np.isfinite(gt) & (np.abs(d - np.nan_to_num(gt, nan=1e9)) <= DISP_TOL_PX)
    elif disp_range is not None:
        ok &= (d >= disp_range[0] - ROW_TOL_PX) & (d <= disp_range[1] + ROW_TOL_PX)
    return float(ok.mean())


def intrinsics(f, cx, cy) -> np.ndarray:
    """3x3 pinhole matrix."""
    return np.array([[f, 0, cx], [0, f, cy], [0, 0, 1.0]])


def stereo_pairs(root: Path, row_corrected: bool = True) -> list[tuple]:
    """(name, left, right, K_left, K_right, truth) of the pairs that are present.

    truth is {"disp_range": (min, max)} from the OAK-D depth range, or
    {"disp_map": H x W} for motorcycle (NaN = unknown). With `row_corrected`
    the OAK-D right camera carries the rig's measured row model
    (`tools.eval.stereo_rows`); without it, the nominal calibration.
    """
    out = []
    oak = Path(root) / OAKD_DATA
    calib = oak / "stereodemo_calibration.json"
    if calib.exists():
        c = json.loads(calib.read_text())
        k0 = intrinsics(c["fx"], c["cx0"], c["cy"])
        k1 = intrinsics(c["fx"], c["cx1"], c["cy"])
        if row_corrected:
            k1 = corrected_right_k(k1, OAKD_ROW_OFFSET_PX, OAKD_ROW_SCALE)
        z_min, z_max = c["depth_range"]
        fb = c["fx"] * c["baseline_meters"]
        truth = {"disp_range": (fb / z_max, fb / z_min)}
        for left in sorted(oak.glob("*_left.png")):
            right = left.with_name(left.name.replace("_left", "_right"))
            out.append((f"oak-d/{left.stem[:-5]}", cv2.imread(str(left)), cv2.imread(str(right)), k0, k1, truth))
    moto = Path(root) / MOTORCYCLE_DATA
    if (moto / "motorcycle_left.png").exists():
        k0 = intrinsics(MOTO_F, MOTO_CX, MOTO_CY)
        k1 = intrinsics(MOTO_F, MOTO_CX + MOTO_DOFFS, MOTO_CY)
        disp = np.load(moto / "motorcycle_disp.npz")["arr_0"].astype(np.float64)
        out.append(("motorcycle", cv2.imread(str(moto / "motorcycle_left.png")),
                    cv2.imread(str(moto / "motorcycle_right.png")), k0, k1, {"disp_map": disp}))
    return out


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    cos = float(np.dot(a, b) / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-12))
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def estimate_essential(p1: np.ndarray, p2: np.ndarray, k1: np.ndarray, k2: np.ndarray, seed: int = 0):
    """(n1, n2, E, inlier mask) of the seeded USAC_MAGSAC essential matrix of
    matched pixels (n1, n2: normalised coordinates), or None when it fails."""
    if len(p1) < MIN_MATCHES:
        return None
    n1 = cv2.undistortPoints(p1.reshape(-1, 1, 2).astype(np.float64), k1, None)
    n2 = cv2.undistortPoints(p2.reshape(-1, 1, 2).astype(np.float64), k2, None)
    thr = ESSENTIAL_PX / np.mean([k1[0, 0], k1[1, 1], k2[0, 0], k2[1, 1]])
    eye = np.eye(3)
    e, mask = cv2.findEssentialMat(n1, n2, eye, eye, None, None, essential_params(thr, ESSENTIAL_CONF, seed))
    if e is None or e.shape != (3, 3):
        return None
    return n1, n2, e, mask


def pose_error(p1: np.ndarray, p2: np.ndarray, k1: np.ndarray, k2: np.ndarray, seed: int = 0,
               r_gt: np.ndarray | None = None, t_gt: np.ndarray = T_GT) -> float:
    """Pose error (degrees) of the essential matrix estimated from matched pixels,
    against the truth x2 = r_gt x1 + t (r_gt None: the identity of a rectified pair)."""
    est = estimate_essential(p1, p2, k1, k2, seed)
    if est is None:
        return FAILED_DEG
    n1, n2, e, mask = est
    _, r, t, _ = cv2.recoverPose(e, n1, n2, np.eye(3), mask=mask)
    r_rel = r if r_gt is None else r_gt.T @ r
    r_err = float(np.degrees(np.arccos(np.clip((np.trace(r_rel) - 1) / 2, -1.0, 1.0))))
    t_err = _angle(t.ravel(), t_gt)
    return max(r_err, min(t_err, 180.0 - t_err))


def pose_errors(p1: np.ndarray, p2: np.ndarray, k1: np.ndarray, k2: np.ndarray,
                seeds: int = SEEDS, r_gt: np.ndarray | None = None, t_gt: np.ndarray = T_GT) -> list[float]:
    """`pose_error` under estimator seeds 0..seeds-1."""
    return [pose_error(p1, p2, k1, k2, s, r_gt, t_gt) for s in range(seeds)]


def seeded_auc(errors: dict[str, list[float]], thresholds=AUC_DEG) -> dict:
    """AUC over pairs, per estimator seed, then its mean, min and max over seeds.

    `errors` maps each pair to its errors under seeds 0..S-1. Also the median
    error over every (pair, seed).
    """
    per_seed = [auc([e[s] for e in errors.values()], thresholds) for s in range(len(next(iter(errors.values()))))]
    out = {}
    for k in per_seed[0]:
        v = [a[k] for a in per_seed]
        out[k] = float(np.mean(v))
        out[f"{k}_min"] = float(np.min(v))
        out[f"{k}_max"] = float(np.max(v))
    out["median_deg"] = float(np.median([x for e in errors.values() for x in e]))
    out["seeds"] = len(per_seed)
    return out


def auc(errors: list[float], thresholds=AUC_DEG) -> dict:
    """Area under the recall-vs-error curve up to each threshold (as in SuperGlue)."""
    e = np.sort(np.array(errors, np.float64))
    recall = (np.arange(len(e)) + 1) / len(e)
    e = np.concatenate([[0.0], e])
    recall = np.concatenate([[0.0], recall])
    out = {}
    for t in thresholds:
        i = np.searchsorted(e, t)
        x = np.concatenate([e[:i], [t]])
        y = np.concatenate([recall[:i], [recall[i - 1]]])
        out[f"auc@{t}"] = float(np.trapezoid(y, x) / t)
    return out
