"""Tests of `tools.eval.extractors.MinSide`, the evaluation's `--min-side`."""

import pytest

pytest.importorskip("torch")
cv2 = pytest.importorskip("cv2")
np = pytest.importorskip("numpy")

from tools.eval.extractors import MinSide, scaled_to_longest_side  # noqa: E402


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


def test_preprocess_fit_scales_in_float_and_pads():
    from tools.liftfeat import reference

    ramp = np.tile(np.arange(0, 250, 10, dtype=np.uint8), (5, 1))  # 5 x 25, left to right
    x = reference.preprocess_fit(np.dstack([ramp] * 3), 50, 10)
    assert tuple(x.shape) == (1, 1, 32, 64)
    body = x[0, 0, :10, :50].numpy()
    assert np.allclose(body, body[0:1])  # rows stay equal
    assert np.all(np.diff(body[0]) >= 0) and body[0, 0] == 0.0
    # Half-pixel centres: output pixel 1 sits at source 0.25, 2.5 gray levels.
    assert body[0, 1] == pytest.approx(2.5 / 255, abs=1e-6)
    assert float(x[0, 0, 10:].abs().max()) == 0.0 and float(x[0, 0, :, 50:].abs().max()) == 0.0
    with pytest.raises(ValueError):
        reference.preprocess_fit(ramp.astype(np.float32), 50, 10)


def test_our_extractor_upscales_small_images_only():
    from tools.liftfeat.model import LiftFeat
    from tools.eval.extractors import ForwardCache, OursExtractor

    torch = pytest.importorskip("torch")
    torch.manual_seed(0)
    fwd = ForwardCache(LiftFeat().eval())
    rng = np.random.default_rng(1)
    img = cv2.GaussianBlur(rng.uniform(0, 255, (48, 64)).astype(np.float32), (0, 0), 1.5).astype(np.uint8)
    native, _ = OursExtractor(fwd, threshold=0.0)(img)
    same, _ = OursExtractor(fwd, threshold=0.0, min_side=64)(img)
    up, _ = OursExtractor(fwd, threshold=0.0, min_side=128)(img)
    np.testing.assert_array_equal(native, same)
    assert len(up) > 0
    assert np.all((up >= -0.5) & (up < [64, 48]))
    # Twice the size: network pixel x lands on x / 2 - 0.25.
    frac = np.mod(up + 0.25, 0.5)
    assert np.all(np.isclose(frac, 0.0, atol=1e-5) | np.isclose(frac, 0.5, atol=1e-5))
