"""Classical check of a VO sequence: ORB + essential matrix on consecutive frames vs poses.txt.

    python -m tools.render.check tests/data/vo/rendered
    python -m tools.render.check tests/data/vo/rendered --exact-corridor

Prints, per consecutive pair, the rotation error and the translation-direction
error (degrees) of OpenCV ORB + mutual matching + findEssentialMat (RANSAC)
+ recoverPose against the ground truth, and their maxima. `--exact-corridor`
replaces ORB by the renderer's exact correspondences of the fixture's
corridor (tools.render.sequence, seed 0, geometry only).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

#: ORB features per frame.
ORB_FEATURES = 2000
#: RANSAC threshold (pixels) and confidence of the essential matrix.
THRESHOLD_PX = 1.0
CONFIDENCE = 0.999
#: Exact correspondences per pair and their RANSAC threshold (pixels).
EXACT_POINTS = 500
EXACT_THRESHOLD_PX = 0.1
#: Gray value of the flat stand-in textures (geometry does not depend on texture content).
FLAT_GRAY = 128
FLAT_SIDE = 64


def read_sequence(root: Path) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray]:
    """Frames (uint8 gray), 4x4 T_w_cam poses and K of a VO-layout folder.

    Raises:
        FileNotFoundError: a frame, poses.txt or intrinsics.txt is missing.
        ValueError: pose / intrinsics lines are malformed or counts differ.
    """
    frames = []
    for p in sorted(root.glob("*.png")):
        img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise FileNotFoundError(f"cannot read frame {p}")
        frames.append(img)
    poses = []
    for line in (root / "poses.txt").read_text().split("\n"):
        if not line.strip():
            continue
        vals = np.array(line.split(), np.float64)
        if vals.size != 12:
            raise ValueError(f"pose line needs 12 numbers, got {vals.size}")
        poses.append(np.vstack([vals.reshape(3, 4), [0.0, 0.0, 0.0, 1.0]]))
    if len(poses) != len(frames):
        raise ValueError(f"{len(frames)} frames but {len(poses)} poses")
    intr = np.array((root / "intrinsics.txt").read_text().split(), np.float64)
    if intr.size != 4:
        raise ValueError("intrinsics.txt needs `fx fy cx cy`")
    fx, fy, cx, cy = intr
    return frames, poses, np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])


def rotation_angle_deg(r: np.ndarray) -> float:
    """Angle of a rotation matrix in degrees."""
    return float(np.degrees(np.arccos(np.clip((np.trace(r) - 1) / 2, -1.0, 1.0))))


#: Fewest point pairs the 5-point estimator is given.
MIN_POINTS = 5


def pose_errors(p0, p1, k, t_w_c0, t_w_c1, threshold_px: float = THRESHOLD_PX
                ) -> tuple[float, float, int]:
    """(rotation error, translation-direction error in degrees, inliers) of matched points.

    Errors are inf when there are too few points or no pose is found.
    """
    if len(p0) < MIN_POINTS:
        return np.inf, np.inf, 0
    e, mask = cv2.findEssentialMat(p0, p1, k, cv2.RANSAC, CONFIDENCE, threshold_px)
    if e is None or e.shape != (3, 3):
        return np.inf, np.inf, 0
    n, r, t, _ = cv2.recoverPose(e, p0, p1, k, mask=mask)
    rel = np.linalg.inv(t_w_c1) @ t_w_c0
    r_err = rotation_angle_deg(r.T @ rel[:3, :3])
    t_gt = rel[:3, 3] / np.linalg.norm(rel[:3, 3])
    cos = float(np.clip(t.ravel() @ t_gt / np.linalg.norm(t), -1.0, 1.0))
    return r_err, float(np.degrees(np.arccos(cos))), int(n)


def pair_errors(img0, img1, k, t_w_c0, t_w_c1) -> tuple[float, float, int]:
    """`pose_errors` of ORB + cross-checked Hamming matches of two frames."""
    orb = cv2.ORB_create(ORB_FEATURES)
    k0, d0 = orb.detectAndCompute(img0, None)
    k1, d1 = orb.detectAndCompute(img1, None)
    if d0 is None or d1 is None:
        return np.inf, np.inf, 0
    matches = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True).match(d0, d1)
    p0 = np.float64([k0[m.queryIdx].pt for m in matches]).reshape(-1, 2)
    p1 = np.float64([k1[m.trainIdx].pt for m in matches]).reshape(-1, 2)
    return pose_errors(p0, p1, k, t_w_c0, t_w_c1)


def exact_corridor_errors(poses: list[np.ndarray], size: tuple[int, int], seed: int = 0
                          ) -> list[tuple[float, float, int]]:
    """`pose_errors` of exact correspondences of the corridor for consecutive frames.

    The corridor and trajectory are rebuilt from tools.render.sequence with
    flat textures; `poses` (T_w_cam) are the ground truth under test.
    """
    from .camera import centred_intrinsics
    from .correspond import correspondences
    from .raycast import render
    from .sequence import FIXTURE_TEXTURES, HFOV_DEG, corridor, trajectory
    from .textures import make_texture

    flat = [make_texture(np.full((FLAT_SIDE, FLAT_SIDE), FLAT_GRAY, np.uint8))
            for _ in FIXTURE_TEXTURES]
    scene = corridor(np.random.default_rng(seed), flat)
    k = centred_intrinsics(size, HFOV_DEG)
    cams = trajectory(len(poses))
    pick_rng = np.random.default_rng(seed)
    out = []
    depth = [render(scene, k, t, size)[1] for t in cams]
    for i in range(len(cams) - 1):
        xy1, valid = correspondences(depth[i], k, cams[i], cams[i + 1], depth[i + 1])
        v, u = np.nonzero(valid)
        pick = pick_rng.choice(len(u), min(EXACT_POINTS, len(u)), replace=False)
        p0 = np.stack([u[pick], v[pick]], 1).astype(np.float64)
        p1 = xy1[v[pick], u[pick]].astype(np.float64)
        out.append(pose_errors(p0, p1, k, poses[i], poses[i + 1], EXACT_THRESHOLD_PX))
    return out


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", type=Path)
    ap.add_argument("--exact-corridor", action="store_true",
                    help="exact correspondences of the fixture's corridor instead of ORB")
    args = ap.parse_args(argv)
    cv2.setRNGSeed(0)
    frames, poses, k = read_sequence(args.root)
    if args.exact_corridor:
        size = (frames[0].shape[1], frames[0].shape[0])
        results = exact_corridor_errors(poses, size)
    else:
        results = [pair_errors(frames[i], frames[i + 1], k, poses[i], poses[i + 1])
                   for i in range(len(frames) - 1)]
    r_all, t_all = [], []
    print("pair  gt_rot_deg  rot_err_deg  t_err_deg  inliers")
    for i, (r_err, t_err, n) in enumerate(results):
        gt = rotation_angle_deg((np.linalg.inv(poses[i + 1]) @ poses[i])[:3, :3])
        print(f"{i:2d}-{i + 1:<2d} {gt:10.3f} {r_err:12.3f} {t_err:10.3f} {n:8d}")
        r_all.append(r_err)
        t_all.append(t_err)
    print(f"max rotation error {max(r_all):.3f} deg, max translation error {max(t_all):.3f} deg")


if __name__ == "__main__":
    main()
