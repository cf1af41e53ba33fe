"""Pinhole cameras in the OpenCV convention and random view pairs.

A pose `T` is the 4x4 world -> camera transform: x_cam = R x_world + t, with
camera axes x right, y down, z forward. Pixel (u, v) (integer = pixel centre)
sees the ray K^-1 (u, v, 1) in camera coordinates. `K` is the 3x3 matrix
[[fx, 0, cx], [0, fy, cy], [0, 0, 1]].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scenes import Scene

#: World up direction (scenes are y up).
WORLD_UP = np.array([0.0, 1.0, 0.0])
#: Smallest |sin| between the viewing direction and `up` for `look_at`.
MIN_UP_SIN = 1e-3
#: Draws of a camera position before accepting the last one.
MAX_TRIES = 50
#: Fallback pair when no draw succeeds: distance (in `min_distance` units) and baseline (m).
FALLBACK_DISTANCE = 2.0
FALLBACK_BASELINE = 0.1
#: Default image size (width, height) of `random_pose_pair`.
DEFAULT_SIZE = (256, 256)


def intrinsics(fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """The 3x3 camera matrix."""
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def centred_intrinsics(size: tuple[int, int], hfov_deg: float) -> np.ndarray:
    """Square-pixel K of a `size` = (width, height) image with a horizontal field of view.

    The principal point is the image centre ((w - 1) / 2, (h - 1) / 2).
    """
    w, h = size
    f = (w / 2.0) / np.tan(np.deg2rad(hfov_deg) / 2.0)
    return intrinsics(f, f, (w - 1) / 2.0, (h - 1) / 2.0)


def pose(r: np.ndarray, t: np.ndarray) -> np.ndarray:
    """4x4 transform from rotation `r` (3x3) and translation `t` (3)."""
    out = np.eye(4)
    out[:3, :3] = r
    out[:3, 3] = np.asarray(t, np.float64).reshape(3)
    return out


def look_at(eye, target, up=WORLD_UP, roll: float = 0.0) -> np.ndarray:
    """World -> camera pose of a camera at `eye` looking at `target`.

    The image x axis is horizontal (perpendicular to `up`) and image y points
    away from `up`; `roll` (radians) then rotates the camera about its axis.

    Raises:
        ValueError: eye == target, or the view direction is parallel to `up`.
    """
    eye = np.asarray(eye, np.float64)
    fwd = np.asarray(target, np.float64) - eye
    dist = np.linalg.norm(fwd)
    if not np.isfinite(dist) or dist == 0:
        raise ValueError("look_at needs a finite target distinct from eye")
    z = fwd / dist
    x = np.cross(z, np.asarray(up, np.float64))
    if np.linalg.norm(x) < MIN_UP_SIN:
        raise ValueError("look_at: view direction parallel to up")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    c, s = np.cos(roll), np.sin(roll)
    r = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.stack([x, y, z])
    return pose(r, -r @ eye)


def camera_centre(t: np.ndarray) -> np.ndarray:
    """World position of the camera of pose `t` (world -> camera)."""
    return -t[:3, :3].T @ t[:3, 3]


def relative_pose(t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
    """T_0to1 = T1 T0^-1: camera-0 coordinates -> camera-1 coordinates."""
    return t1 @ np.linalg.inv(t0)


@dataclass(frozen=True)
class PoseConfig:
    """Ranges of `random_pose_pair`."""

    #: Horizontal field of view (degrees).
    hfov_deg: tuple[float, float] = (50.0, 90.0)
    #: Baseline between the cameras as a fraction of the distance to the target.
    baseline: tuple[float, float] = (0.05, 0.5)
    #: Largest camera roll of view 0 and extra roll of view 1 (degrees).
    roll_deg: float = 10.0
    roll_delta_deg: float = 25.0
    #: Jitter of the look-at target (metres) of view 0 and of view 1 around it.
    target_jitter: float = 1.0
    target_delta: float = 0.3
    #: Cameras keep at least this distance (metres) from boxes and from the target.
    clearance: float = 0.25
    min_distance: float = 1.0


def _free(scene: Scene, p: np.ndarray, cfg: PoseConfig) -> bool:
    lo, hi = scene.camera_box
    return bool(np.all(p >= lo) and np.all(p <= hi)) and \
        not scene.contains_solid(p, cfg.clearance)


def random_pose_pair(rng: np.random.Generator, scene: Scene,
                     size: tuple[int, int] = DEFAULT_SIZE,
                     cfg: PoseConfig = PoseConfig()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(K, T0, T1): shared intrinsics for `size` = (width, height) and two poses.

    Both cameras look at nearby points around `scene.focus`, so their views
    overlap; overlap is not guaranteed (check the correspondences).
    """
    k = centred_intrinsics(size, rng.uniform(*cfg.hfov_deg))
    lo, hi = scene.camera_box
    roll = np.deg2rad(cfg.roll_deg)
    droll = np.deg2rad(cfg.roll_delta_deg)
    for _ in range(MAX_TRIES):
        eye0 = rng.uniform(lo, hi)
        target0 = scene.focus + rng.uniform(-1, 1, size=3) * cfg.target_jitter
        dist = np.linalg.norm(target0 - eye0)
        if not _free(scene, eye0, cfg) or dist < cfg.min_distance:
            continue
        step = rng.normal(size=3)
        step *= rng.uniform(*cfg.baseline) * dist / np.linalg.norm(step)
        eye1 = eye0 + step
        target1 = target0 + rng.uniform(-1, 1, size=3) * cfg.target_delta
        if not _free(scene, eye1, cfg) or np.linalg.norm(target1 - eye1) < cfg.min_distance:
            continue
        r0 = rng.uniform(-roll, roll)
        try:
            t0 = look_at(eye0, target0, roll=r0)
            t1 = look_at(eye1, target1, roll=r0 + rng.uniform(-droll, droll))
        except ValueError:
            continue
        return k, t0, t1
    eye = scene.focus + np.array([0.0, 0.0, -FALLBACK_DISTANCE * cfg.min_distance])
    return k, look_at(eye, scene.focus), look_at(eye + [FALLBACK_BASELINE, 0.0, 0.0],
                                                 scene.focus)
