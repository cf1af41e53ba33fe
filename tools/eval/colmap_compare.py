"""COLMAP reconstructions from liftfeat's database against COLMAP's own SIFT.

    python -m tools.eval.colmap_compare --images tests/data/vo/rendered \\
        --liftfeat-bin target/release/liftfeat --work /tmp/colmap-cmp [--known-intrinsics]

For the folder of images (a rendered sequence: `poses.txt` in KITTI format,
camera-to-world, one line per image in name order; `intrinsics.txt` =
fx fy cx cy with pixel centres at integers), it builds two databases:

- `liftfeat colmap IMAGES --database work/liftfeat.db` (extra flags after
  `--liftfeat-args`);
- COLMAP's SIFT: `pycolmap.extract_features` + `pycolmap.match_exhaustive`
  (or `match_sequential` with `--sequential N`, as `--pairs sequential:N`);

runs `pycolmap.incremental_mapping` with the same options on each, and
reports, for the largest model: registered images, 3D points, mean track
length, mean reprojection error, and the camera poses against the ground
truth after a similarity alignment (rotation: the mean rotation offset of the
cameras; scale and translation: least squares on the centres): mean and
largest rotation error (degrees) and position error as a fraction of the
trajectory length. `--single-camera` shares one camera of unknown
intrinsics between the images; `--known-intrinsics` gives both the PINHOLE camera of
`intrinsics.txt` (one for all images) and keeps it fixed in bundle adjustment.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np

#: Added to a pixel coordinate with centres at integers to give COLMAP's.
COLMAP_PIXEL_OFFSET = 0.5
#: Longest a `liftfeat colmap` run may take (seconds).
CLI_TIMEOUT_S = 3600
#: Columns of the printed table, with their JSON keys.
COLUMNS = (("registered", "registered"), ("3D points", "points3d"), ("track length", "track_length"),
           ("reproj. error px", "reprojection_px"), ("rot. err. mean deg", "rotation_mean_deg"),
           ("rot. err. max deg", "rotation_max_deg"), ("pos. err. mean %", "position_mean_pct"),
           ("pos. err. max %", "position_max_pct"))
#: Fractions are printed as percentages.
PERCENT = 100.0


def read_kitti_poses(path: Path) -> list[np.ndarray]:
    """4x4 camera-to-world matrices, one per line of 12 numbers."""
    poses = []
    for line in Path(path).read_text().splitlines():
        if line.strip():
            m = np.eye(4)
            m[:3, :] = np.array([float(v) for v in line.split()]).reshape(3, 4)
            poses.append(m)
    return poses


def project_to_rotation(m: np.ndarray) -> np.ndarray:
    """The rotation matrix nearest to the 3x3 matrix `m` (Frobenius norm)."""
    u, _, vt = np.linalg.svd(m)
    d = np.eye(3)
    d[2, 2] = np.sign(np.linalg.det(u @ vt))
    return u @ d @ vt


def similarity(est_c2w: list[np.ndarray], gt_c2w: list[np.ndarray]) -> tuple[float, np.ndarray, np.ndarray]:
    """(s, R, t) taking the estimated world to the true one.

    R is the chordal mean of the cameras' rotation offsets (gt R_i est R_i^T),
    well defined even when the centres lie on a line, as on a forward-moving
    sequence; s and t then fit the centres by least squares.
    """
    r = project_to_rotation(sum(g[:3, :3] @ e[:3, :3].T for e, g in zip(est_c2w, gt_c2w)))
    src = np.array([e[:3, 3] for e in est_c2w])
    dst = np.array([g[:3, 3] for g in gt_c2w])
    a = (r @ (src - src.mean(0)).T).T
    b = dst - dst.mean(0)
    s = float((a * b).sum() / (a * a).sum())
    return s, r, dst.mean(0) - s * r @ src.mean(0)


def rotation_angle_deg(r: np.ndarray) -> float:
    """Angle of the rotation matrix `r`, degrees."""
    return float(np.degrees(np.arccos(np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0))))


def pose_errors(est_c2w: dict[int, np.ndarray], gt_c2w: list[np.ndarray]) -> dict:
    """Rotation and position errors of the registered cameras (index -> 4x4 c2w).

    The estimated model is aligned to the truth by a similarity (see
    `similarity`);
    position errors are relative to the length of the true trajectory (sum of
    the steps between consecutive true centres).
    """
    idx = sorted(est_c2w)
    if len(idx) < 3:
        return {}
    s, r, t = similarity([est_c2w[i] for i in idx], [gt_c2w[i] for i in idx])
    src = np.array([est_c2w[i][:3, 3] for i in idx])
    dst = np.array([gt_c2w[i][:3, 3] for i in idx])
    centres = np.array([gt[:3, 3] for gt in gt_c2w])
    length = float(np.linalg.norm(np.diff(centres, axis=0), axis=1).sum())
    pos = np.linalg.norm((s * (r @ src.T)).T + t - dst, axis=1) / length
    rot = [rotation_angle_deg(gt_c2w[i][:3, :3].T @ (r @ est_c2w[i][:3, :3])) for i in idx]
    return {"rotation_mean_deg": float(np.mean(rot)), "rotation_max_deg": float(np.max(rot)),
            "position_mean_pct": PERCENT * float(pos.mean()), "position_max_pct": PERCENT * float(pos.max()),
            "trajectory_length": length}


def read_intrinsics(images: Path) -> tuple[float, float, float, float]:
    """fx, fy, cx, cy of `images/intrinsics.txt` (pixel centres at integers)."""
    fx, fy, cx, cy = (float(v) for v in (images / "intrinsics.txt").read_text().split())
    return fx, fy, cx, cy


def liftfeat_database(binary: Path, images: Path, db: Path, pairs: str, extra: list[str],
                      intrinsics=None) -> str:
    """Runs `liftfeat colmap`; returns its summary line."""
    cmd = [str(binary), "colmap", str(images), "--database", str(db), "--pairs", pairs, *extra]
    if intrinsics is not None:
        cmd += ["--intrinsics", ",".join(f"{v:g}" for v in intrinsics)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=CLI_TIMEOUT_S)
    return out.stdout.strip()


def sift_database(pycolmap, images: Path, db: Path, sequential: int | None, intrinsics=None,
                  single_camera: bool = False) -> None:
    """COLMAP's SIFT features and verified matches of `images` in `db`."""
    reader = pycolmap.ImageReaderOptions()
    mode = pycolmap.CameraMode.SINGLE if single_camera else pycolmap.CameraMode.PER_IMAGE
    if intrinsics is not None:
        fx, fy, cx, cy = intrinsics
        reader.camera_model = "PINHOLE"
        reader.camera_params = f"{fx},{fy},{cx + COLMAP_PIXEL_OFFSET},{cy + COLMAP_PIXEL_OFFSET}"
        mode = pycolmap.CameraMode.SINGLE
    pycolmap.extract_features(db, images, camera_mode=mode, reader_options=reader,
                              device=pycolmap.Device.cpu)
    if sequential is None:
        pycolmap.match_exhaustive(db, device=pycolmap.Device.cpu)
    else:
        pairing = pycolmap.SequentialPairingOptions()
        pairing.overlap = sequential
        pairing.loop_detection = False
        pycolmap.match_sequential(db, pairing_options=pairing, device=pycolmap.Device.cpu)


def reconstruct(pycolmap, db: Path, images: Path, out: Path, known_intrinsics: bool):
    """The largest model of incremental mapping on `db`, or None."""
    opts = pycolmap.IncrementalPipelineOptions()
    opts.random_seed = 0
    opts.num_threads = 1
    if known_intrinsics:
        opts.ba_refine_focal_length = False
        opts.ba_refine_principal_point = False
        opts.ba_refine_extra_params = False
    out.mkdir(parents=True, exist_ok=True)
    models = pycolmap.incremental_mapping(db, images, out, options=opts)
    if not models:
        return None
    return max(models.values(), key=lambda m: m.num_reg_images())


def model_metrics(model, names: list[str], gt_c2w: list[np.ndarray] | None) -> dict:
    """The table's figures for `model` (images matched to `names` by name)."""
    if model is None:
        return {"registered": 0, "images": len(names)}
    index = {n: i for i, n in enumerate(names)}
    est = {}
    for image in model.images.values():
        if image.has_pose:
            w2c = np.eye(4)
            w2c[:3, :] = image.cam_from_world().matrix()
            est[index[image.name]] = np.linalg.inv(w2c)
    out = {"registered": model.num_reg_images(), "images": len(names), "points3d": model.num_points3D(),
           "track_length": model.compute_mean_track_length(),
           "reprojection_px": model.compute_mean_reprojection_error()}
    if gt_c2w is not None:
        out.update(pose_errors(est, gt_c2w))
    return out


def table(rows: dict[str, dict]) -> str:
    """Markdown table of the methods' figures."""
    head = "| method | " + " | ".join(c for c, _ in COLUMNS) + " |"
    lines = [head, "|---|" + "---:|" * len(COLUMNS)]
    for name, m in rows.items():
        cells = []
        for _, key in COLUMNS:
            v = m.get(key)
            if key == "registered":
                cells.append(f"{v}/{m['images']}")
            elif v is None:
                cells.append("-")
            elif isinstance(v, int):
                cells.append(str(v))
            else:
                cells.append(f"{v:.3g}" if abs(v) < 1 else f"{v:.2f}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--images", type=Path, required=True, help="folder of images (poses.txt, intrinsics.txt)")
    ap.add_argument("--liftfeat-bin", type=Path, default=Path("target/release/liftfeat"))
    ap.add_argument("--work", type=Path, required=True, help="folder for the databases and models (emptied)")
    ap.add_argument("--sequential", type=int, default=None,
                    help="match each image with its next N (both methods) instead of all pairs")
    ap.add_argument("--known-intrinsics", action="store_true",
                    help="fixed PINHOLE camera of intrinsics.txt for both methods")
    ap.add_argument("--single-camera", action="store_true",
                    help="one camera of unknown intrinsics for all images (both methods)")
    ap.add_argument("--json", type=Path, help="write the figures as JSON")
    ap.add_argument("--liftfeat-args", nargs=argparse.REMAINDER, default=[],
                    help="further flags of `liftfeat colmap` (last on the line)")
    args = ap.parse_args(argv)
    try:
        import pycolmap
    except ImportError:
        print("pycolmap is not importable: tools/.venv/bin/pip install pycolmap==4.2.1")
        return 2
    images = args.images.resolve()
    names = sorted(p.name for p in images.iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg"))
    poses = images / "poses.txt"
    gt = read_kitti_poses(poses)[:len(names)] if poses.exists() else None
    intrinsics = read_intrinsics(images) if args.known_intrinsics else None
    shutil.rmtree(args.work, ignore_errors=True)
    args.work.mkdir(parents=True)
    pairs = "exhaustive" if args.sequential is None else f"sequential:{args.sequential}"
    extra = [*args.liftfeat_args, *(["--camera", "single"] if args.single_camera else [])]
    rows = {}
    summary = liftfeat_database(args.liftfeat_bin, images, args.work / "liftfeat.db", pairs, extra, intrinsics)
    print(summary)
    rows["liftfeat"] = model_metrics(reconstruct(pycolmap, args.work / "liftfeat.db", images,
                                                 args.work / "liftfeat", intrinsics is not None), names, gt)
    sift_database(pycolmap, images, args.work / "sift.db", args.sequential, intrinsics, args.single_camera)
    rows["COLMAP SIFT"] = model_metrics(reconstruct(pycolmap, args.work / "sift.db", images,
                                                    args.work / "sift", intrinsics is not None), names, gt)
    print(table(rows))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
