"""The stereo pose diagnosis (tools/eval/pose_diag.py) on exact synthetic pairs."""

import numpy as np
import pytest

pytest.importorskip("torch")
cv2 = pytest.importorskip("cv2")

from tools.eval import pose_diag  # noqa: E402
from tools.eval.pose import intrinsics  # noqa: E402

#: Points of the synthetic scene, its seed, baseline (scene units) and focal (px).
POINTS, SEED, BASELINE, FOCAL = 300, 5, 0.2, 500.0
#: Image size of the synthetic camera.
WIDTH, HEIGHT = 640, 480
#: Errors below this count as exact (degrees).
EXACT_DEG = 0.05
#: Estimator seeds of the tests.
SEEDS = 3


def rectified_matches(outliers: int = 0):
    """(p1, p2, K) of a rectified pair: exact projections, plus `outliers`
    matches moved 6 px off their row."""
    rng = np.random.default_rng(SEED)
    k = intrinsics(FOCAL, WIDTH / 2, HEIGHT / 2)
    xyz = np.c_[rng.uniform(-2, 2, POINTS), rng.uniform(-1.5, 1.5, POINTS), rng.uniform(4, 9, POINTS)]
    p1 = (xyz[:, :2] / xyz[:, 2:]) * FOCAL + k[:2, 2]
    right = xyz - [BASELINE, 0, 0]
    p2 = (right[:, :2] / right[:, 2:]) * FOCAL + k[:2, 2]
    p2[:outliers, 1] += 6.0
    return p1, p2, k


def stereo_list(k):
    """The evaluation's stereo tuples for one OAK-D-like pair and motorcycle."""
    return [("oak-d/synthetic", None, None, k, k, {}), ("motorcycle", None, None, k, k, {})]


def test_whole_pixel_share():
    assert pose_diag.whole_pixel_share(np.array([[1.0, 2.0], [3.0, 4.0]])) == 1.0
    assert pose_diag.whole_pixel_share(np.array([[1.0, 2.0], [3.5, 4.0]])) == 0.5
    assert pose_diag.whole_pixel_share(np.zeros((0, 2))) == 0.0


def test_jitter_is_bounded_and_seeded():
    p = np.zeros((1000, 2))
    a = pose_diag.jittered(p, 0.05, np.random.default_rng(1))
    b = pose_diag.jittered(p, 0.05, np.random.default_rng(1))
    assert np.abs(a).max() <= 0.05 and np.abs(a).max() > 0.04
    np.testing.assert_array_equal(a, b)


def test_on_row_keeps_matches_within_the_tolerance():
    p1 = np.array([[0.0, 10.0], [0.0, 10.0], [0.0, 10.0]])
    p2 = np.array([[5.0, 10.0], [5.0, 11.5], [5.0, 12.0]])
    np.testing.assert_array_equal(pose_diag.on_row(p1, p2), [True, True, False])


def test_sampson_distance_of_a_row_offset():
    k = intrinsics(FOCAL, 0.0, 0.0)
    n1 = cv2.undistortPoints(np.array([[[10.0, 20.0]]]), k, None)
    n2 = cv2.undistortPoints(np.array([[[4.0, 21.0]]]), k, None)
    d = pose_diag.sampson_px(pose_diag.true_essential(), n1, n2, FOCAL)
    # A pure row offset dy is shared by both epipolar lines: dy / sqrt(2).
    assert d[0] == pytest.approx(1.0 / np.sqrt(2.0), rel=1e-6)
    assert pose_diag.sampson_px(pose_diag.true_essential(), n1, n1, FOCAL)[0] == pytest.approx(0.0, abs=1e-9)


def test_support_counts_the_true_model_and_the_estimate():
    p1, p2, k = rectified_matches(outliers=30)
    s = pose_diag.support(p1, p2, k, k, SEEDS)
    assert s["true_model_support"] == POINTS - 30
    assert POINTS - 30 <= s["estimate_inliers_median"] <= POINTS


def test_diagnose_reports_every_figure_and_the_on_row_oracle_is_exact():
    p1, p2, k = rectified_matches(outliers=60)
    matches = {n: (p1, p2, p1, p2) for n in ("oak-d/synthetic", "motorcycle")}
    r = pose_diag.diagnose(matches, stereo_list(k), SEEDS, jitter=0.05, draws=2)
    assert set(r) == {"whole_pixel_share", "plain", "on_row", "jittered", "motorcycle_support"}
    assert len(r["jittered"]) == 2
    assert r["on_row"]["motorcycle_deg"] < EXACT_DEG
    assert r["on_row"]["oak-d"]["auc@5"] > 0.99
    assert r["whole_pixel_share"] == 0.0
    assert "|" in pose_diag.row_text("synthetic", r)


def test_bad_arguments_are_refused():
    with pytest.raises(SystemExit):
        pose_diag.main(["--methods", "ours,nope", "--checkpoint", "x.pth"])
    with pytest.raises(SystemExit):
        pose_diag.main(["--methods", "ours"])
    with pytest.raises(SystemExit):
        pose_diag.main(["--methods", "sift", "--jitter", "0"])


def test_missing_data_is_an_error(tmp_path):
    assert pose_diag.main(["--methods", "sift", "--eval-dir", str(tmp_path), "--val-dir", str(tmp_path)]) == 1


def test_true_essential_of_a_general_motion():
    rng = np.random.default_rng(SEED)
    r = cv2.Rodrigues(np.array([0.05, -0.1, 0.02]))[0]
    t = np.array([0.3, -0.1, 0.05])
    x1 = np.c_[rng.uniform(-1, 1, (20, 2)), np.ones(20)] * rng.uniform(2, 6, (20, 1))
    x2 = x1 @ r.T + t
    n1, n2 = x1[:, :2] / x1[:, 2:], x2[:, :2] / x2[:, 2:]
    d = pose_diag.sampson_px(pose_diag.true_essential(t, r), n1, n2, FOCAL)
    assert np.abs(d).max() < 1e-9


def test_render_diagnosis_separates_outliers_from_precision():
    p1, p2, k = rectified_matches(outliers=60)
    a, b = np.zeros((2, 2)), np.ones((2, 2))
    kps = {id(a): p1, id(b): p2}
    eye = np.eye(POINTS, dtype=np.float32)

    def extract(img):
        return kps[id(img)], eye
    renders = [(a, b, k, np.eye(3), np.array([-BASELINE, 0.0, 0.0]))]
    r = pose_diag.render_diagnosis(extract, renders, SEEDS)
    assert r["epipolar_share"]["1.0"] == pytest.approx((POINTS - 60) / POINTS)
    assert r["median_within_oracle_px"] < 1e-6
    assert r["oracle"]["auc@5"] > 0.99
    assert "|" in pose_diag.render_row("synthetic", r)
