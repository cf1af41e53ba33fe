"""Frame-to-frame visual odometry on the rendered corridor, for any extractor.

The sequence is `tests/data/vo/rendered` (12 frames from `tools/render`,
exact camera-to-world poses in KITTI format, `intrinsics.txt` = fx fy cx cy).
Each step matches frame i to i+1 (MNN), estimates E with USAC_MAGSAC at
1 px, recovers R and the direction of t, and takes the step's length from the
ground truth, as `liftfeat vo --gt` does. Reported: mean rotation error per
step, mean translation error per step, ATE of the chained positions (no
alignment), and each as a fraction of the true mean rotation, mean step and
path length. Unlike the rectified stereo pairs of the pose evaluation, every
step here has a known rotation and a translation that is mostly forward.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from .align import aligned_matches
from .estimators import essential_params
from .extractors import match
from .pose import ESSENTIAL_CONF, ESSENTIAL_PX, MIN_MATCHES

#: The rendered corridor of the Rust VO test.
VO_DIR = Path("tests/data/vo/rendered")
#: Rotation error (degrees) charged to a step whose pose could not be estimated.
FAILED_STEP_DEG = 180.0


def load_sequence(root: Path = VO_DIR):
    """(frames as BGR images, 3x3 K, list of 4x4 camera-to-world poses); None if absent."""
    root = Path(root)
    poses_file = root / "poses.txt"
    if not poses_file.exists():
        return None
    frames = [cv2.imread(str(p)) for p in sorted(root.glob("*.png"))]
    fx, fy, cx, cy = (float(v) for v in (root / "intrinsics.txt").read_text().split())
    k = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    poses = []
    for line in poses_file.read_text().splitlines():
        if line.strip():
            poses.append(np.vstack([np.array(line.split(), np.float64).reshape(3, 4), [0, 0, 0, 1]]))
    if len(poses) != len(frames):
        raise ValueError(f"{root}: {len(frames)} frames but {len(poses)} poses")
    return frames, k, poses


def step_pose(p1: np.ndarray, p2: np.ndarray, k: np.ndarray, length: float, seed: int | None = None):
    """Pose of camera 2 in camera 1 (4x4) from matched pixels, with the given
    length; None on failure. `seed` None: plain cv2.USAC_MAGSAC (the figures
    of earlier runs); else the seeded estimator of `tools.eval.estimators`."""
    if len(p1) < MIN_MATCHES:
        return None
    n1 = cv2.undistortPoints(p1.reshape(-1, 1, 2).astype(np.float64), k, None)
    n2 = cv2.undistortPoints(p2.reshape(-1, 1, 2).astype(np.float64), k, None)
    thr = ESSENTIAL_PX / np.mean([k[0, 0], k[1, 1]])
    if seed is None:
        e, mask = cv2.findEssentialMat(n1, n2, np.eye(3), cv2.USAC_MAGSAC, ESSENTIAL_CONF, thr)
    else:
        eye = np.eye(3)
        e, mask = cv2.findEssentialMat(n1, n2, eye, eye, None, None, essential_params(thr, ESSENTIAL_CONF, seed))
    if e is None or e.shape != (3, 3):
        return None
    _, r, t, _ = cv2.recoverPose(e, n1, n2, np.eye(3), mask=mask)
    # recoverPose maps camera-1 points into camera 2: X2 = R X1 + t.
    out = np.eye(4)
    out[:3, :3] = r.T
    out[:3, 3] = -(r.T @ t.ravel()) * length
    return out


def rotation_deg(m: np.ndarray) -> float:
    """Rotation angle of a 4x4 rigid transform, degrees."""
    return float(np.degrees(np.arccos(np.clip((np.trace(m[:3, :3]) - 1.0) / 2.0, -1.0, 1.0))))


def evaluate(extractor, sequence, align: bool = False, seed: int | None = None, features=None) -> dict:
    """VO metrics of `extractor` (img -> keypoints, descriptors) on a loaded
    sequence; with `align` each step uses the matches that align to
    sub-pixel (`tools.eval.align.aligned_matches`, the Rust `vo --align`).
    `seed` as `step_pose`; `features` reuses the frames' features."""
    frames, k, gt = sequence
    features = [extractor(f) for f in frames] if features is None else features
    estimate = [gt[0]]
    rot_err, trans_err, true_rot, steps, failed = [], [], [], [], 0
    for i in range(len(frames) - 1):
        truth = np.linalg.inv(gt[i]) @ gt[i + 1]
        length = float(np.linalg.norm(truth[:3, 3]))
        (ka, da), (kb, db) = features[i], features[i + 1]
        pairs = match(da, db)
        p1, p2 = ka[pairs[:, 0]], kb[pairs[:, 1]]
        if align:
            p1, p2 = aligned_matches(frames[i], frames[i + 1], p1, p2)
        rel = step_pose(p1, p2, k, length, seed)
        if rel is None:
            failed += 1
            rel = np.eye(4)
            rot_err.append(FAILED_STEP_DEG)
        else:
            rot_err.append(rotation_deg(np.linalg.inv(truth) @ rel))
        trans_err.append(float(np.linalg.norm(rel[:3, 3] - truth[:3, 3])))
        true_rot.append(rotation_deg(truth))
        steps.append(length)
        estimate.append(estimate[-1] @ rel)
    ate = float(np.sqrt(np.mean([np.sum((e[:3, 3] - g[:3, 3]) ** 2) for e, g in zip(estimate, gt)])))
    path = float(np.sum(steps))
    return {
        "steps": len(steps), "failed_steps": failed,
        "rotation_mean_deg": float(np.mean(rot_err)),
        "rotation_fraction": float(np.mean(rot_err) / np.mean(true_rot)),
        "translation_mean": float(np.mean(trans_err)),
        "translation_fraction": float(np.mean(trans_err) / np.mean(steps)),
        "ate_rmse": ate, "ate_fraction": ate / path,
    }


def evaluate_seeds(extractor, sequence, seeds: int, align: bool = False) -> dict:
    """`evaluate` under estimator seeds 0..seeds-1 on one extraction: the
    ATE and the mean rotation error per step, their mean, median, min, max."""
    features = [extractor(f) for f in sequence[0]]
    runs = [evaluate(extractor, sequence, align, s, features) for s in range(seeds)]
    out = {"seeds": seeds, "failed_steps": int(sum(r["failed_steps"] for r in runs))}
    for key in ("ate_rmse", "rotation_mean_deg"):
        v = np.array([r[key] for r in runs])
        out[key] = {"mean": float(v.mean()), "median": float(np.median(v)), "min": float(v.min()), "max": float(v.max())}
    return out
