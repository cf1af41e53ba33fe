"""Tests of `tools.train.peers.MinSide`, the evaluation's `--min-side`."""

import pytest

pytest.importorskip("torch")
cv2 = pytest.importorskip("cv2")
np = pytest.importorskip("numpy")

from tools.train.peers import MinSide, scaled_to_longest_side  # noqa: E402


def test_scaled_sizes_round_as_the_rust_function():
    # The same cases as runtime-std/src/preprocess.rs.
    assert scaled_to_longest_side(256, 256, 512) == (512, 512)
    assert scaled_to_longest_side(320, 240, 512) == (512, 384)
    assert scaled_to_longest_side(300, 200, 512) == (512, 341)
    assert scaled_to_longest_side(1000, 562, 500) == (500, 281)
    assert scaled_to_longest_side(1000, 1, 10) == (10, 1)


class _Brightest:
    """Keypoint = the brightest pixel of the image it is given."""

    def __init__(self):
        self.shapes = []

    def __call__(self, img):
        self.shapes.append(img.shape)
        y, x = np.unravel_index(np.argmax(img), img.shape)
        return np.array([[x, y]], np.float32), np.zeros((1, 4), np.float32)


def _blob(w, h, x, y):
    """A smooth bright blob centred on (x, y), so its peak moves with scaling."""
    yy, xx = np.mgrid[0:h, 0:w]
    return (255 * np.exp(-((xx - x) ** 2 + (yy - y) ** 2) / 8.0)).astype(np.uint8)


def test_small_images_are_upscaled_and_keypoints_come_back_in_original_pixels():
    inner = _Brightest()
    img = _blob(64, 48, 20.0, 30.0)
    kps, desc = MinSide(inner, 128)(img)
    assert inner.shapes == [(96, 128)]
    assert desc.shape == (1, 4)
    # Peak at about (40.5, 60.5) upscaled (half-pixel centres): back at 20 +- 0.25.
    assert np.abs(kps[0] - [20.0, 30.0]).max() <= 0.25 + 1e-6


def test_large_enough_images_pass_through():
    inner = _Brightest()
    img = _blob(64, 48, 20.0, 30.0)
    kps, _ = MinSide(inner, 64)(img)
    assert inner.shapes == [(48, 64)]
    np.testing.assert_array_equal(kps, [[20.0, 30.0]])
