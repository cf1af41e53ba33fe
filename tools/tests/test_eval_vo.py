"""Frame-to-frame VO evaluation on the rendered corridor (tools/eval/vo.py)."""

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("cv2")

from tools.eval import vo  # noqa: E402

#: Points of the synthetic scene and their seed.
POINTS, SEED = 400, 3
#: Errors below these count as exact (degrees, scene units).
EXACT_DEG, EXACT_T = 0.05, 1e-3


def project(points_world, pose, k):
    """Pixels of world points seen by a camera with camera-to-world `pose`."""
    cam = (np.linalg.inv(pose) @ np.c_[points_world, np.ones(len(points_world))].T)[:3]
    uv = k @ cam
    return (uv[:2] / uv[2]).T


def scene_extractor(sequence):
    """An extractor that returns the exact projections of a fixed point cloud, frame by frame."""
    frames, k, poses = sequence
    rng = np.random.default_rng(SEED)
    world = np.c_[rng.uniform(-2, 2, POINTS), rng.uniform(-1.5, 1.5, POINTS), rng.uniform(4, 9, POINTS)]
    ids = {id(f): i for i, f in enumerate(frames)}
    eye = np.eye(POINTS, dtype=np.float32)

    def extract(img):
        i = ids[id(img)]
        return project(world, poses[i], k).astype(np.float32), eye
    return extract


@pytest.fixture(scope="module")
def sequence():
    seq = vo.load_sequence()
    if seq is None:
        pytest.skip("tests/data/vo/rendered is missing")
    return seq


def test_the_committed_sequence_loads(sequence):
    frames, k, poses = sequence
    assert len(frames) == len(poses) == 12
    assert all(f is not None and f.ndim == 3 for f in frames)
    assert k[0, 0] > 0 and k[2, 2] == 1.0
    assert np.allclose(poses[0], np.eye(4))


def test_exact_correspondences_give_the_true_motion(sequence):
    import torch

    frames, k, poses = sequence

    def extract(img):
        kps, eye = scene_extractor(sequence)(img)
        return kps, torch.from_numpy(eye)
    r = vo.evaluate(extract, sequence)
    assert r["failed_steps"] == 0 and r["steps"] == 11
    assert r["rotation_mean_deg"] < EXACT_DEG
    assert r["translation_mean"] < EXACT_T and r["ate_rmse"] < EXACT_T


def test_seeded_runs_reuse_one_extraction_and_agree_on_exact_matches(sequence):
    import torch

    calls = []

    def extract(img):
        calls.append(1)
        kps, eye = scene_extractor(sequence)(img)
        return kps, torch.from_numpy(eye)
    r = vo.evaluate_seeds(extract, sequence, 3)
    assert len(calls) == 12 and r["seeds"] == 3 and r["failed_steps"] == 0
    assert r["ate_rmse"]["max"] < EXACT_T
    assert r["ate_rmse"]["min"] <= r["ate_rmse"]["median"] <= r["ate_rmse"]["max"]
    assert r["rotation_mean_deg"]["mean"] < EXACT_DEG


def test_no_matches_are_failed_steps_not_a_crash(sequence):
    empty = lambda img: (np.zeros((0, 2), np.float32), np.zeros((0, 32), np.uint8))  # noqa: E731
    r = vo.evaluate(empty, sequence)
    assert r["failed_steps"] == 11
    assert r["rotation_mean_deg"] == vo.FAILED_STEP_DEG
    # Identity steps: the error is the whole step, a fraction of about 1.
    assert r["translation_fraction"] == pytest.approx(1.0, abs=1e-9)


def test_a_frame_count_mismatch_is_an_error(tmp_path):
    import cv2

    cv2.imwrite(str(tmp_path / "000000.png"), np.zeros((8, 8, 3), np.uint8))
    (tmp_path / "intrinsics.txt").write_text("100 100 4 4\n")
    (tmp_path / "poses.txt").write_text("1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 1\n")
    with pytest.raises(ValueError, match="1 frames but 2 poses"):
        vo.load_sequence(tmp_path)
