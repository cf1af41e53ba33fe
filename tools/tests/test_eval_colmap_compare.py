"""tools.eval.colmap_compare: the pose metrics, and a `liftfeat colmap`
database read back and reconstructed by pycolmap."""

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tools.eval import colmap_compare as cc

#: Repository root.
ROOT = Path(__file__).resolve().parents[2]
#: The rendered corridor.
RENDERED = ROOT / "tests/data/vo/rendered"
#: Frames of the corridor the pycolmap test reconstructs.
FRAMES = 4
#: Skip reason when pycolmap is missing.
PYCOLMAP_MISSING = "pycolmap is not importable: tools/.venv/bin/pip install pycolmap==4.2.1"


def _rotation(axis, deg):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    a = np.radians(deg)
    return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * k @ k


def test_similarity_is_found_from_collinear_centres():
    g = np.eye(4)
    g[:3, :3] = _rotation([1, 2, 3], 40)
    g[:3, 3] = [1.0, -2.0, 0.5]
    gt, est = [], []
    for i in range(4):
        c2w = np.eye(4)
        c2w[:3, :3] = _rotation([0, 1, 0], 3 * i)
        c2w[:3, 3] = [0.0, 0.0, float(i)]
        gt.append(c2w)
        e = np.linalg.inv(g) @ c2w
        e[:3, 3] /= 2.5
        est.append(e)
    s, r, t = cc.similarity(est, gt)
    assert s == pytest.approx(2.5)
    np.testing.assert_allclose(r, g[:3, :3], atol=1e-9)


def test_pose_errors_vanish_for_a_similar_trajectory():
    gt, est = [], {}
    g = np.eye(4)
    g[:3, :3] = _rotation([0, 1, 0], 30)
    g[:3, 3] = [3.0, 0.0, 1.0]
    for i in range(5):
        c2w = np.eye(4)
        c2w[:3, :3] = _rotation([0, 1, 0], 5 * i)
        c2w[:3, 3] = [0.1 * i, 0.0, i]
        gt.append(c2w)
        scaled = c2w.copy()
        scaled[:3, 3] *= 0.5
        est[i] = np.linalg.inv(g) @ scaled
    e = cc.pose_errors(est, gt)
    # arccos near 1 keeps about 1e-6 degrees of rounding.
    assert e["rotation_max_deg"] < 1e-4 and e["position_max_pct"] < 1e-6
    assert e["trajectory_length"] == pytest.approx(4 * np.hypot(0.1, 1.0))


def _liftfeat_binary():
    """LIFTFEAT_BIN, else the most recently built binary under target/ (or
    CARGO_TARGET_DIR): a stale release build must not hide a newer debug one."""
    if os.environ.get("LIFTFEAT_BIN"):
        return Path(os.environ["LIFTFEAT_BIN"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    built = [target / profile / "liftfeat" for profile in ("release", "debug")]
    built = [b for b in built if b.exists()]
    return max(built, key=lambda b: b.stat().st_mtime, default=None)


def test_pycolmap_reads_and_reconstructs_a_liftfeat_database(tmp_path):
    pycolmap = pytest.importorskip("pycolmap", reason=PYCOLMAP_MISSING)
    binary = _liftfeat_binary()
    if binary is None:
        pytest.skip("no liftfeat binary: cargo build --release -p liftfeat (or set LIFTFEAT_BIN)")
    images = tmp_path / "images"
    images.mkdir()
    names = sorted(p.name for p in RENDERED.glob("*.png"))[:FRAMES]
    for n in names:
        shutil.copy(RENDERED / n, images / n)
    db = tmp_path / "db.db"
    subprocess.run([str(binary), "colmap", str(images), "--database", str(db)], check=True,
                   capture_output=True, timeout=cc.CLI_TIMEOUT_S)
    database = pycolmap.Database.open(str(db))
    try:
        assert database.num_images() == FRAMES and database.num_frames() == FRAMES
        image = database.read_image_with_name(names[0])
        kp = database.read_keypoints(image.image_id)
        assert kp.shape[1] == 2 and kp.shape[0] > 0
        # COLMAP's pixel convention: the image spans [0, w] x [0, h].
        assert kp.min() >= 0.0 and kp[:, 0].max() <= 320 and kp[:, 1].max() <= 240
        other = database.read_image_with_name(names[1])
        tvg = database.read_two_view_geometry(image.image_id, other.image_id)
        assert tvg.config == pycolmap.TwoViewGeometryConfiguration.UNCALIBRATED
        assert tvg.inlier_matches.shape[0] >= 15
    finally:
        database.close()
    model = cc.reconstruct(pycolmap, db, images, tmp_path / "sparse", known_intrinsics=False)
    assert model is not None and model.num_reg_images() == FRAMES
