"""The Python package as a user calls it: numpy in, numpy out, exceptions
with the library's messages, the GIL released during the work."""

import pathlib
import threading

import pytest

np = pytest.importorskip("numpy", reason="numpy is not installed")
liftfeat = pytest.importorskip(
    "liftfeat",
    reason="the liftfeat package is not installed (pip install ./bindings/python)",
)

DEMO = pathlib.Path(__file__).resolve().parents[3] / "tests" / "data" / "images"
#: Size of the synthetic test images (the network pads it to multiples of 32).
WIDTH, HEIGHT = 160, 120
#: Pixels the second synthetic view is shifted by.
SHIFT = (5, 3)


def texture(width, height, dx=0, dy=0):
    """A deterministic blocky gray texture, shifted by (dx, dy) pixels."""
    y, x = np.mgrid[0:height, 0:width]
    x = (x + dx + 8) // 4
    y = (y + dy + 8) // 4
    v = (x * 73856093) ^ (y * 19349663)
    return ((v * 2654435761) >> 24 & 0xFF).astype(np.uint8)


@pytest.fixture(scope="module")
def extractor():
    return liftfeat.Extractor()


def test_extract_returns_arrays_of_the_documented_shapes(extractor):
    f = extractor.extract(texture(WIDTH, HEIGHT))
    n = len(f)
    assert n > 0
    assert f.keypoints.shape == (n, 2) and f.keypoints.dtype == np.float32
    assert f.scores.shape == (n,)
    assert f.descriptors.shape == (n, liftfeat.DESCRIPTOR_DIM)
    assert f.normals.shape == (n, 3)
    np.testing.assert_allclose(np.linalg.norm(f.descriptors, axis=1), 1.0, atol=1e-4)
    margin = liftfeat.USER_BORDER - 0.5
    assert (f.keypoints >= margin).all()
    assert (f.keypoints[:, 0] <= WIDTH - 1 - margin).all()


def test_gray_and_rgb_give_the_same_features(extractor):
    gray = texture(WIDTH, HEIGHT)
    rgb = np.repeat(gray[:, :, None], 3, axis=2)
    a, b = extractor.extract(gray), extractor.extract(rgb)
    np.testing.assert_array_equal(a.keypoints, b.keypoints)


def test_a_shifted_view_matches_and_its_homography_is_the_shift(extractor):
    a = extractor.extract(texture(WIDTH, HEIGHT))
    b = extractor.extract(texture(WIDTH, HEIGHT, *SHIFT))
    m = liftfeat.match(a, b)
    assert m.ndim == 2 and m.shape[1] == 2 and len(m) > 20
    h, inliers = liftfeat.estimate_homography(a.keypoints[m[:, 0]], b.keypoints[m[:, 1]])
    assert inliers.sum() > 20
    # x_b = x_a - shift: the image centre maps to the centre minus the shift.
    centre = np.array([WIDTH / 2, HEIGHT / 2, 1.0])
    mapped = h @ centre
    np.testing.assert_allclose(
        mapped[:2] / mapped[2], centre[:2] - np.array(SHIFT), atol=0.5
    )


def test_the_reference_pipeline_keeps_whole_pixels(extractor):
    ref = liftfeat.Extractor(top_k=0)
    f = ref.extract(texture(WIDTH, HEIGHT))
    assert np.all(f.keypoints == np.round(f.keypoints))


def test_files_decode_and_truncated_files_are_errors(extractor, tmp_path):
    f = extractor.extract_file(DEMO / "oakd_bedroom_chair_left_160x120.png")
    assert len(f) > 0
    cut = tmp_path / "cut.png"
    cut.write_bytes((DEMO / "oakd_bedroom_chair_left_160x120.png").read_bytes()[:500])
    with pytest.raises(liftfeat.LiftfeatError, match="truncated"):
        extractor.extract_file(cut)


def test_bad_arguments_raise_value_errors_with_the_reason(extractor):
    with pytest.raises(ValueError, match="H x W"):
        extractor.extract(np.zeros((4, 4, 2), dtype=np.uint8))
    with pytest.raises(ValueError, match="threshold"):
        liftfeat.Extractor(threshold=float("nan"))
    with pytest.raises(ValueError, match="fp32"):
        liftfeat.Extractor(precision="int4")
    with pytest.raises(ValueError, match="built-in models"):
        liftfeat.Extractor(model="any.onnx", precision="int8")
    with pytest.raises(ValueError, match="N x 2"):
        liftfeat.estimate_homography(np.zeros((5, 3)), np.zeros((5, 3)))
    with pytest.raises(liftfeat.LiftfeatError):
        liftfeat.Extractor(model="/nonexistent/model.onnx")


def test_the_int8_model_runs_at_any_size_and_agrees_with_fp32():
    int8 = liftfeat.Extractor(precision="int8")
    fp32 = liftfeat.Extractor()
    for width, height in ((WIDTH, HEIGHT), (WIDTH + 64, HEIGHT + 32)):
        q = int8.extract(texture(width, height))
        f = fp32.extract(texture(width, height))
        assert len(q) > 0 and q.image_size == (width, height)
        # Most int8 keypoints sit where fp32 has one (drift: MODEL.md).
        d = np.linalg.norm(q.keypoints[:, None, :] - f.keypoints[None, :, :], axis=2).min(axis=1)
        assert (d <= 1.5).mean() > 0.5


def test_the_gil_is_released_while_extracting(extractor):
    image = texture(WIDTH, HEIGHT)
    extractor.extract(image)  # load the network for this size first
    ticks = 0
    stop = threading.Event()

    def count():
        nonlocal ticks
        while not stop.is_set():
            ticks += 1

    t = threading.Thread(target=count)
    t.start()
    try:
        before = ticks
        extractor.extract(image)
        during = ticks - before
    finally:
        stop.set()
        t.join()
    # With the GIL held for the whole extraction the counter would barely move.
    assert during > 10_000, during
