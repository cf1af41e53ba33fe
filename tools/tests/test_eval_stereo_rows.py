"""Tests of the stereo row check (tools.eval.stereo_rows) and the pose truth it corrects."""

import pytest

pytest.importorskip("torch")
cv2 = pytest.importorskip("cv2")
np = pytest.importorskip("numpy")

from tools.eval import real_sets, stereo_rows  # noqa: E402
from tools.eval import pose  # noqa: E402

#: Test image size and principal point.
H, W, CY, F = 240, 320, 118.0, 300.0
#: Disparity of the test scene (pixels) and the range given to the search.
DISP, DISP_RANGE = 12.0, (6.0, 20.0)
#: Row model put into the right test image.
OFFSET, SCALE = -0.3, 0.004


def _texture(seed=0):
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur(rng.uniform(0, 255, (H, W)).astype(np.float32), (0, 0), 1.5)


def _right(left, offset, scale):
    """The right view of a fronto-parallel plane at DISP, rows mapped by the model."""
    xs, ys = np.meshgrid(np.arange(W, dtype=np.float32), np.arange(H, dtype=np.float32))
    map_x = xs + DISP
    map_y = (ys - CY - offset) / (1.0 + scale) + CY
    return cv2.remap(left, map_x, map_y.astype(np.float32), cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)


def test_row_model_is_recovered():
    left = _texture()
    samples = stereo_rows.row_shifts(left, _right(left, OFFSET, SCALE), DISP_RANGE)
    assert len(samples) > 50
    assert np.median(np.abs(samples[:, 3] - DISP)) < 0.2
    fit = stereo_rows.fit_rows(samples, CY)
    assert fit.offset_px == pytest.approx(OFFSET, abs=0.05)
    assert fit.scale == pytest.approx(SCALE, abs=0.0005)


def test_rectified_pair_gives_a_zero_model():
    left = _texture(1)
    fit = stereo_rows.fit_rows(stereo_rows.row_shifts(left, _right(left, 0.0, 0.0), DISP_RANGE), CY)
    assert abs(fit.offset_px) < 0.05 and abs(fit.scale) < 0.0005


def test_flat_or_tiny_images_give_no_samples():
    flat = np.full((H, W), 128, np.uint8)
    assert stereo_rows.row_shifts(flat, flat, DISP_RANGE).shape == (0, 4)
    tiny = _texture()[:8, :8]
    assert stereo_rows.row_shifts(tiny, tiny, DISP_RANGE).shape == (0, 4)


def test_corrected_intrinsics_remove_the_pose_bias():
    """Perfect matches of a rig with a row scale: about 3 degrees off under the
    nominal right camera, none under the corrected one."""
    rng = np.random.default_rng(0)
    k = pose.intrinsics(F, W / 2, CY)
    x, y, z = rng.uniform(5, W - 5, 400), rng.uniform(5, H - 5, 400), rng.uniform(1.0, 5.0, 400)
    baseline = 0.075
    x2 = x - F * baseline / z
    y2 = CY + OFFSET + (1 + SCALE) * (y - CY)
    p1, p2 = np.c_[x, y], np.c_[x2, y2]
    k_fixed = real_sets.corrected_right_k(k, OFFSET, SCALE)
    assert k_fixed[1, 1] == pytest.approx(F * (1 + SCALE)) and k_fixed[1, 2] == pytest.approx(CY + OFFSET)
    assert k_fixed[0, 0] == F and k[1, 1] == F
    assert pose.pose_error(p1, p2, k, k, 0) > 2.0
    assert pose.pose_error(p1, p2, k, k_fixed, 0) < 0.1
