"""Tests of the committed rendered VO fixture (tests/data/vo/rendered)."""

from pathlib import Path

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from tools.render.check import (exact_corridor_errors, pair_errors, read_sequence,  # noqa: E402
                                rotation_angle_deg)
from tools.render.sequence import FIXTURE_TEXTURES, SKIMAGE_DIR, corridor, trajectory  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
FIXTURE = REPO / "tests" / "data" / "vo" / "rendered"
#: The fixture's command line: 12 frames of 320 x 240, seed 0.
FRAMES, SIZE, SEED = 12, (320, 240), 0
#: Largest ORB + essential-matrix rotation error accepted per consecutive pair (degrees).
MAX_ROT_ERR_DEG = 1.5


def test_fixture_has_the_vo_layout():
    frames, poses, k = read_sequence(FIXTURE)
    assert len(frames) == FRAMES
    assert all(f.shape == (SIZE[1], SIZE[0]) and f.dtype == np.uint8 for f in frames)
    assert np.allclose(poses[0], np.eye(4), atol=1e-9)
    for p in poses:
        assert np.allclose(p[:3, :3] @ p[:3, :3].T, np.eye(3), atol=1e-6)
    # The camera moves forward (+z of frame 0) every frame.
    z = [p[2, 3] for p in poses]
    assert np.all(np.diff(z) > 0.1)
    assert k[0, 0] > 0 and abs(k[0, 2] - (SIZE[0] - 1) / 2) < 1e-6
    assert (FIXTURE / "README.md").read_text().count("CC0") >= 3
    assert sum(p.stat().st_size for p in FIXTURE.iterdir()) < 1_000_000
    for f in frames:
        # No large blank areas: every 40 x 40 block has texture.
        blocks = f[: SIZE[1] // 40 * 40, : SIZE[0] // 40 * 40].reshape(
            SIZE[1] // 40, 40, SIZE[0] // 40, 40).std(axis=(1, 3))
        assert blocks.min() > 3.0


def test_orb_essential_matrix_recovers_the_rotations():
    cv2.setRNGSeed(0)
    frames, poses, k = read_sequence(FIXTURE)
    errs = []
    for i in range(len(frames) - 1):
        r_err, _, inliers = pair_errors(frames[i], frames[i + 1], k, poses[i], poses[i + 1])
        gt = rotation_angle_deg((np.linalg.inv(poses[i + 1]) @ poses[i])[:3, :3])
        assert gt > 1.0 and inliers > 100
        errs.append(r_err)
    assert max(errs) < MAX_ROT_ERR_DEG


def test_trajectory_matches_poses_file():
    _, poses, _ = read_sequence(FIXTURE)
    ours = trajectory(FRAMES)
    for t, p in zip(ours, poses):
        assert np.allclose(ours[0] @ np.linalg.inv(t), p, atol=1e-8)


def test_fixture_frames_reproduce_when_the_textures_are_fetched():
    tex_dir = REPO / SKIMAGE_DIR
    if not all((tex_dir / name).exists() for name, _ in FIXTURE_TEXTURES):
        pytest.skip("scikit-image photos not fetched (python -m tools.data.fetch)")
    from tools.render.camera import centred_intrinsics
    from tools.render.raycast import render
    from tools.render.sequence import HFOV_DEG, SUPERSAMPLE
    from tools.render.textures import load_textures

    textures = load_textures([tex_dir / name for name, _ in FIXTURE_TEXTURES])
    scene = corridor(np.random.default_rng(SEED), textures)
    image, _ = render(scene, centred_intrinsics(SIZE, HFOV_DEG), trajectory(FRAMES)[0],
                      SIZE, SUPERSAMPLE)
    committed = cv2.imread(str(FIXTURE / "000000.png"), cv2.IMREAD_GRAYSCALE)
    assert np.abs(image.astype(int) - committed).mean() < 0.5


def test_exact_correspondences_of_the_corridor_give_the_poses_file_motion():
    cv2.setRNGSeed(0)
    _, poses, _ = read_sequence(FIXTURE)
    results = exact_corridor_errors(poses, SIZE, SEED)
    assert len(results) == FRAMES - 1
    for r_err, t_err, inliers in results:
        assert r_err < 0.05 and t_err < 0.1 and inliers > 400
