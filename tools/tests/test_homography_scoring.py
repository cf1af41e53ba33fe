"""The homography scoring study's estimator pieces on an exact scene."""

import numpy as np
import pytest

from tools.eval import homography_scoring as hs


def scene(outliers=0, seed=0):
    rng = np.random.default_rng(seed)
    h = np.array([[1.1, 0.05, 12.0], [-0.03, 0.95, -7.0], [2e-4, -1e-4, 1.0]])
    p = rng.uniform(0, 400, (60, 2))
    x = (h @ np.c_[p, np.ones(len(p))].T).T
    q = x[:, :2] / x[:, 2:]
    q[:outliers] = rng.uniform(0, 400, (outliers, 2))
    return h, p, q


def test_dlt_recovers_an_exact_homography():
    h, p, q = scene()
    assert np.allclose(hs.dlt(p, q), h, atol=1e-8)
    assert np.allclose(hs.residuals(h, p, q), 0, atol=1e-8)


def test_magsac_loss_grows_with_the_residual_and_saturates_at_the_threshold():
    r = np.array([0.0, 0.5, 1.0, 2.0, 2.99, 3.0, 50.0])
    loss = [hs.magsac_cost(np.array([v]), 3.0) for v in r]
    assert loss[0] == pytest.approx(0.0, abs=1e-12)
    assert all(a < b for a, b in zip(loss[:5], loss[1:5]))
    assert loss[4] == pytest.approx(loss[5], rel=1e-3) and loss[5] == loss[6]
    w = hs.magsac_weights(r, 3.0)
    assert all(a > b for a, b in zip(w[:5], w[1:5])) and w[5] == 0 and w[6] == 0


def test_iteration_count_follows_the_formula():
    # 50 % inliers, 4-point samples, 0.999: log(0.001) / log(1 - 1/16) = 107.0 -> 108.
    assert hs.needed_iterations(0.5) == 108
    assert hs.needed_iterations(0.0) == hs.MAX_ITERATIONS
    assert hs.needed_iterations(1.0) == 0


@pytest.mark.parametrize("label,score,refit,threshold", hs.VARIANTS)
def test_every_variant_finds_the_model_through_outliers(label, score, refit, threshold):
    h, p, q = scene(outliers=20)
    est = hs.consensus(p, q, threshold, score, refit, seed=1, min_iterations=0)
    assert hs.residuals(est, p[20:], q[20:]).max() < 1e-6, label
