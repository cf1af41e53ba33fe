"""Synthetic sequences: the written H explains the images, and the seed decides everything."""

import cv2
import numpy as np

from tools.eval import synthetic

#: Output size (w, h) of the test sequences.
SIZE = (96, 64)


def _photo(seed=0):
    """A smooth random texture (blurred noise), 200 x 300."""
    noise = np.random.default_rng(seed).uniform(0, 255, (200, 300, 3)).astype(np.float32)
    return np.clip(cv2.GaussianBlur(noise, (0, 0), 3) * 4 - 384, 0, 255).astype(np.uint8)


def _interior_diff(a, b, h):
    """Mean |warp(a, h) - b| over pixels whose source lies well inside a."""
    w_, h_ = SIZE
    warped = cv2.warpPerspective(a.astype(np.float32), h, (w_, h_))
    inside = cv2.warpPerspective(np.ones((h_, w_), np.float32), h, (w_, h_), borderValue=0)
    inside = cv2.erode(inside, np.ones((5, 5))) > 0.5
    return np.abs(warped - b.astype(np.float32))[inside].mean(), inside.mean()


def test_viewpoint_homographies_explain_the_images():
    images, hs = synthetic.viewpoint_sequence(_photo(), SIZE, np.random.default_rng(3))
    assert len(images) == synthetic.SEQUENCE_IMAGES and len(hs) == synthetic.SEQUENCE_IMAGES - 1
    assert all(i.shape == (SIZE[1], SIZE[0], 3) and i.dtype == np.uint8 for i in images)
    for k, h in enumerate(hs, start=2):
        diff, cover = _interior_diff(images[0], images[k - 1], h)
        wrong, _ = _interior_diff(images[0], images[k - 1], np.eye(3))
        assert cover > 0.3
        assert diff < 6.0, f"image {k}: H does not explain it ({diff:.1f})"
        assert wrong > 2 * diff, f"image {k}: identity explains it as well ({wrong:.1f})"
    # the strength grows: the last view moves the corners more than the first
    c = synthetic.corners(*SIZE)
    moves = [np.linalg.norm(synthetic.map_points(h, c) - c, axis=1).mean() for h in hs]
    assert moves[-1] > moves[0]


def _detail_corr(a, b):
    def detail(x):
        g = x.astype(np.float32).mean(axis=2)
        return (g - cv2.GaussianBlur(g, (0, 0), 4)).ravel()
    return np.corrcoef(detail(a), detail(b))[0, 1]


def test_illumination_keeps_geometry_and_changes_light():
    images, hs = synthetic.illumination_sequence(_photo(), SIZE, np.random.default_rng(4))
    assert all(np.array_equal(h, np.eye(3)) for h in hs)
    base = images[0].astype(np.float32)
    diffs = [np.abs(i.astype(np.float32) - base).mean() for i in images[1:]]
    assert min(diffs) > 1.0
    # same structure: the detail (high-pass) of every image stays correlated with image 1's,
    # far more than that of another photo
    other, _ = synthetic.illumination_sequence(_photo(1), SIZE, np.random.default_rng(4))
    assert abs(_detail_corr(images[0], other[0])) < 0.1
    for img in images[1:]:
        assert _detail_corr(images[0], img) > 0.2


def test_seed_decides_the_sequence():
    a, ha = synthetic.viewpoint_sequence(_photo(), SIZE, np.random.default_rng([7, 1, 0]))
    b, hb = synthetic.viewpoint_sequence(_photo(), SIZE, np.random.default_rng([7, 1, 0]))
    c, hc = synthetic.viewpoint_sequence(_photo(), SIZE, np.random.default_rng([8, 1, 0]))
    assert all(np.array_equal(x, y) for x, y in zip(a, b)) and all(np.array_equal(x, y) for x, y in zip(ha, hb))
    assert not np.allclose(ha[0], hc[0])


def test_source_crop_covers_the_margin_for_small_photos():
    small = _photo()[:40, :50]
    src = synthetic.source_crop(small, SIZE)
    assert src.shape[:2] == (int(np.ceil(SIZE[1] * synthetic.SOURCE_MARGIN)),
                             int(np.ceil(SIZE[0] * synthetic.SOURCE_MARGIN)))
