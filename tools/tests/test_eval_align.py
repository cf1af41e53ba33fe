"""Tests of the guided patch alignment (tools.eval.align)."""

import pytest

pytest.importorskip("torch")
cv2 = pytest.importorskip("cv2")
np = pytest.importorskip("numpy")

from tools.eval import align  # noqa: E402

#: Side of the test images.
SIDE = 96


def _texture(seed=0):
    """A smooth random texture (blurred noise), so sub-pixel shifts are well defined."""
    rng = np.random.default_rng(seed)
    img = rng.uniform(0, 255, (SIDE, SIDE)).astype(np.float32)
    return cv2.GaussianBlur(img, (0, 0), 2.0)


def _shifted(img, dx, dy):
    """`img` moved by (dx, dy) pixels (content at x appears at x + dx)."""
    m = np.float32([[1, 0, dx], [0, 1, dy]])
    return cv2.warpAffine(img, m, (SIDE, SIDE), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)


def test_parabola_vertex():
    assert align.parabola_vertex(0.0, 1.0, 0.0) == 0.0
    assert align.parabola_vertex(0.5, 1.0, 0.9) > 0.0
    assert align.parabola_vertex(0.9, 1.0, 0.5) < 0.0
    # Not a maximum: no offset.
    assert align.parabola_vertex(1.0, 0.0, 1.0) == 0.0


@pytest.mark.parametrize("dx,dy", [(1.3, -0.6), (-2.4, 2.2), (0.0, 0.0)])
def test_align_recovers_a_sub_pixel_shift(dx, dy):
    a = _texture()
    b = _shifted(a, dx, dy)
    start = np.array([48.0, 48.0])
    found = align.align(a, start, b, start)
    assert np.allclose(found, start + [dx, dy], atol=0.25), found


def test_align_keeps_the_start_off_the_image_or_on_a_flat_patch():
    a = _texture()
    start = np.array([2.0, 48.0])
    assert np.array_equal(align.align(a, start, a, start), start)
    flat = np.full((SIDE, SIDE), 128, np.float32)
    mid = np.array([48.0, 48.0])
    assert np.array_equal(align.align(flat, mid, flat, mid), mid)


def test_guided_refinement_moves_points_onto_the_true_homography():
    a = _texture(1)
    h_true = np.array([[1.0, 0.02, 1.7], [-0.01, 1.0, -1.2], [0.0, 0.0, 1.0]])
    b = cv2.warpPerspective(a, h_true, (SIDE, SIDE), flags=cv2.INTER_CUBIC)
    rng = np.random.default_rng(2)
    p1 = rng.uniform(30, 66, (20, 2))
    # A start estimate off by about a pixel and a half.
    h_est = h_true.copy()
    h_est[0, 2] += 1.5
    q, ok = align.refine_guided(a, b, p1, p1, h_est)
    assert ok.all()
    truth = align.apply_h(h_true, p1)
    start_err = np.linalg.norm(align.apply_h(h_est, p1) - truth, axis=1)
    err = np.linalg.norm(q - truth, axis=1)
    assert np.median(err) < 0.3 < np.median(start_err)


def test_peers_runner_refines_a_homography_off_by_a_pixel_and_a_half(tmp_path):
    from tools.eval import layouts, metrics, runner

    a = np.clip(_texture(3), 0, 255).astype(np.uint8)
    h_true = np.array([[1.01, 0.02, 2.3], [-0.02, 0.99, -1.4], [1e-4, 0.0, 1.0]])
    b = cv2.warpPerspective(a, h_true, (SIDE, SIDE), flags=cv2.INTER_CUBIC)
    paths = [tmp_path / "1.png", tmp_path / "2.png"]
    for p, img in zip(paths, (a, b)):
        cv2.imwrite(str(p), img)
    pair = layouts.HPair("v_test", "v", 2, paths[0], paths[1], h_true)
    store = runner.FeatureStore({})
    p0 = np.random.default_rng(4).uniform(24, 72, (30, 2))
    first = h_true.copy()
    first[0, 2] += 1.5
    h = runner.aligned_homography(store, pair, p0, align.apply_h(first, p0), first, 0)
    err = lambda m: metrics.corner_error(m, h_true, (SIDE, SIDE))  # noqa: E731
    assert err(first) > 1.0 > 0.5 > err(h)
    assert runner.aligned_homography(store, pair, p0, p0, None, 0) is None


def test_aligned_matches_keeps_the_aligned_ones_at_sub_pixel():
    dx, dy = 1.4, -0.7
    a = _texture(3)
    b = _shifted(a, dx, dy)
    grid = np.array([[x, y] for x in range(24, 73, 8) for y in range(24, 73, 8)], np.float64)
    # Matches off by whole pixels, as detections are; one far off the image.
    p2 = np.rint(grid + [dx, dy]) + np.array([[(k % 3) - 1, k % 2] for k in range(len(grid))])
    p1 = np.vstack([grid, [[2.0, 2.0]]])
    p2 = np.vstack([p2, [[2.0, 2.0]]])
    k1, k2 = align.aligned_matches(a, b, p1, p2)
    assert len(k1) == len(k2) and len(grid) * 3 // 4 <= len(k1) <= len(grid)
    err = np.linalg.norm(k2 - k1 - [dx, dy], axis=1)
    assert np.median(err) < 0.2 and err.max() < 0.5, err


def test_aligned_matches_falls_back_to_all_when_too_few_align():
    flat = np.full((SIDE, SIDE), 128, np.uint8)
    p = np.array([[40.0, 40.0], [50.0, 50.0], [60.0, 45.0]])
    k1, k2 = align.aligned_matches(flat, flat, p, p + 1)
    assert np.array_equal(k1, p) and np.array_equal(k2, p + 1)
    empty = np.zeros((0, 2))
    k1, k2 = align.aligned_matches(flat, flat, empty, empty)
    assert k1.shape == (0, 2) and k2.shape == (0, 2)
