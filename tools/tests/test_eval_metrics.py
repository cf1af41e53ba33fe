"""Shared estimators and metrics against hand-computed values and exact synthetic scenes."""

import math

import cv2
import numpy as np
import pytest

from tools.eval import metrics


def _rot(axis, deg):
    r, _ = cv2.Rodrigues(np.asarray(axis, np.float64) / np.linalg.norm(axis) * np.deg2rad(deg))
    return r


def test_corner_error_by_hand():
    shift = np.array([[1.0, 0, 3], [0, 1, 4], [0, 0, 1]])
    assert metrics.corner_error(shift, np.eye(3), (640, 480)) == pytest.approx(5.0)
    # scaling by 2 about the origin: corners move by 0, w, sqrt(w^2+h^2), h
    scale = np.diag([2.0, 2.0, 1.0])
    assert metrics.corner_error(scale, np.eye(3), (30, 40)) == pytest.approx((0 + 30 + 50 + 40) / 4)
    assert metrics.corner_error(None, np.eye(3), (8, 8)) == math.inf
    assert metrics.corner_error(np.full((3, 3), np.nan), np.eye(3), (8, 8)) == math.inf


def test_mha_by_hand():
    got = metrics.mha([1.0, 4.0, 6.0, math.inf])
    assert got == {"mha@3": 0.25, "mha@5": 0.5, "mha@7": 0.75}
    assert math.isnan(metrics.mha([])["mha@3"])


def test_homography_recovered_with_outliers():
    rng = np.random.default_rng(1)
    h = np.array([[0.9, 0.1, 20], [-0.05, 1.1, -10], [1e-4, -2e-4, 1]])
    p0 = rng.uniform(0, 640, (200, 2))
    p1 = cv2.perspectiveTransform(p0.reshape(-1, 1, 2), h).reshape(-1, 2)
    p1[:60] = rng.uniform(0, 640, (60, 2))
    est = metrics.estimate_homography(p0, p1)
    assert metrics.corner_error(est, h, (640, 480)) < 0.01
    assert metrics.estimate_homography(p0[:3], p1[:3]) is None


def test_pose_error_by_hand():
    t_gt = np.eye(4)
    t_gt[:3, 3] = [1.0, 0, 0]
    assert metrics.pose_error(_rot([0, 0, 1], 10), np.array([1.0, 0, 0]), t_gt) == pytest.approx(10.0)
    assert metrics.pose_error(np.eye(3), np.array([-2.0, 0, 0]), t_gt) == pytest.approx(0.0, abs=1e-9)
    assert metrics.pose_error(np.eye(3), np.array([0.0, 1, 0]), t_gt) == pytest.approx(90.0)
    assert metrics.pose_error(np.eye(3), np.zeros(3), t_gt) == math.inf


def test_pose_recovered_from_a_synthetic_scene():
    rng = np.random.default_rng(2)
    k0 = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    k1 = np.array([[520.0, 0, 330], [0, 520, 235], [0, 0, 1]])
    r = _rot([0.2, 1, 0.1], 8)
    t = np.array([-0.5, 0.05, 0.1])
    x0 = np.stack([rng.uniform(-2, 2, 300), rng.uniform(-1.5, 1.5, 300), rng.uniform(4, 8, 300)], axis=1)
    x1 = x0 @ r.T + t
    p0 = (x0 / x0[:, 2:]) @ k0.T
    p1 = (x1 / x1[:, 2:]) @ k1.T
    p1 = p1[:, :2] + rng.normal(0, 0.2, (300, 2))
    p1[:50] = rng.uniform(0, 640, (50, 2))
    r_est, t_est, inliers = metrics.estimate_pose(p0[:, :2], p1, k0, k1)
    t_gt = np.eye(4)
    t_gt[:3, :3], t_gt[:3, 3] = r, t
    assert metrics.pose_error(r_est, t_est, t_gt) < 1.0
    assert inliers >= 200
    assert metrics.estimate_pose(p0[:4, :2], p1[:4], k0, k1) is None


def test_auc_by_hand():
    # recall curve (0,0), (0,0.5), (10,1): area up to 5 is 2.5 -> 0.5
    assert metrics.auc([0.0, 10.0])["auc@5"] == pytest.approx(0.5)
    # one perfect pair and one failure: half the area at every threshold
    assert metrics.auc([0.0, math.inf]) == pytest.approx({"auc@5": 0.5, "auc@10": 0.5, "auc@20": 0.5})
    assert metrics.auc([math.inf, math.inf])["auc@20"] == 0.0
    assert math.isnan(metrics.auc([])["auc@5"])


def test_epipolar_precision_by_hand():
    k = np.array([[400.0, 0, 320], [0, 400, 240], [0, 0, 1]])
    t = np.eye(4)
    t[0, 3] = -0.1  # rectified pair: the epipolar lines are the rows
    p0 = np.array([[100.0, 50], [200, 60], [300, 70], [400, 80]])
    p1 = p0 - [[10, 0], [20, 0.5], [30, 2.0], [-5, -3.0]]
    # rows off by 0, 0.5, 2 and 3 px: two of four within 1 px
    assert metrics.epipolar_precision(p0, p1, k, k, t) == pytest.approx(0.5)
    assert metrics.epipolar_precision(p0, p1, k, k, t, threshold_px=2.5) == pytest.approx(0.75)
    assert metrics.epipolar_precision(p0[:0], p1[:0], k, k, t) == 0.0


def _noisy_homography_points(seed):
    rng = np.random.default_rng(seed)
    h = np.array([[0.9, 0.1, 20], [-0.05, 1.1, -10], [1e-4, -2e-4, 1]])
    # 60 points, two thirds outliers, 2 px noise: the sampler's draws matter
    p0 = rng.uniform(0, 640, (60, 2))
    p1 = cv2.perspectiveTransform(p0.reshape(-1, 1, 2), h).reshape(-1, 2) + rng.normal(0, 2.0, (60, 2))
    p1[:40] = rng.uniform(0, 640, (40, 2))
    return h, p0, p1


def test_homography_seed_zero_is_the_plain_call_and_other_seeds_differ():
    h, p0, p1 = _noisy_homography_points(0)
    plain, _ = cv2.findHomography(p0, p1, cv2.USAC_MAGSAC, metrics.H_THRESHOLD_PX,
                                  maxIters=metrics.MAX_ITERATIONS, confidence=metrics.H_CONFIDENCE)
    np.testing.assert_allclose(metrics.estimate_homography(p0, p1, 0), plain, rtol=0, atol=1e-12)
    errs = [metrics.corner_error(metrics.estimate_homography(p0, p1, s), h, (640, 480)) for s in range(6)]
    assert len(set(errs)) > 1 and max(errs) < 7.0


def test_pose_seed_shuffles_the_sampler_input():
    rng = np.random.default_rng(4)
    k = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    r, t = _rot([0.1, 1, 0], 6), np.array([-0.4, 0.02, 0.1])
    x0 = np.stack([rng.uniform(-2, 2, 200), rng.uniform(-1.5, 1.5, 200), rng.uniform(4, 8, 200)], axis=1)
    x1 = x0 @ r.T + t
    p0 = ((x0 / x0[:, 2:]) @ k.T)[:, :2]
    p1 = ((x1 / x1[:, 2:]) @ k.T)[:, :2] + rng.normal(0, 0.8, (200, 2))
    p1[:80] = rng.uniform(0, 640, (80, 2))
    t_gt = np.eye(4)
    t_gt[:3, :3], t_gt[:3, 3] = r, t
    ests = [metrics.estimate_pose(p0, p1, k, k, s) for s in range(6)]
    errs = [metrics.pose_error(e[0], e[1], t_gt) for e in ests]
    assert len(set(errs)) > 1 and max(errs) < 10.0
    # seed 0 keeps the order, so it is the unseeded call
    np.testing.assert_array_equal(metrics.estimate_pose(p0, p1, k, k)[0], ests[0][0])


def test_pose_estimator_error_is_a_failed_estimate(monkeypatch):
    def raises(*_args, **_kwargs):
        raise cv2.error("solvePoly")

    monkeypatch.setattr(metrics.cv2, "findEssentialMat", raises)
    p = np.random.default_rng(0).uniform(0, 640, (20, 2))
    assert metrics.estimate_pose(p, p + 1.0, np.eye(3), np.eye(3), 3) is None
