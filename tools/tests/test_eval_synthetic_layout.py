"""Tests of tools.eval.synthetic_layout (the held-out pairs for the Rust CLI)."""

import pytest

pytest.importorskip("torch")
cv2 = pytest.importorskip("cv2")
np = pytest.importorskip("numpy")

from tools.eval.layouts import read_hpatches  # noqa: E402
from tools.eval import synthetic_layout  # noqa: E402
from tools.eval.evaluate import synthetic_pairs  # noqa: E402

#: Pairs and crop of the test (small, for speed).
PAIRS, CROP = 3, 64


def _photos(root):
    rng = np.random.default_rng(0)
    root.mkdir()
    # "china.jpg" is a held-out name (tools.data.images.HELDOUT_NAMES).
    for name in ("a.png", "china.jpg"):
        img = cv2.GaussianBlur(rng.random((200, 200)).astype(np.float32), (0, 0), 3.0)
        cv2.imwrite(str(root / name), np.uint8(255 * (img - img.min()) / (img.max() - img.min())))
    return root


def test_the_layout_holds_the_evaluation_pairs(tmp_path):
    photos = _photos(tmp_path / "photos")
    out = tmp_path / "hp"
    assert synthetic_layout.main(["--out", str(out), "--images", str(photos), "--pairs", str(PAIRS),
                                  "--crop", str(CROP)]) == 0
    assert len(read_hpatches(out)) == PAIRS
    _, _, expected = synthetic_pairs(photos, PAIRS, CROP)
    # Each sequence: the same images (3 equal channels) and H as the evaluation's.
    for i, (_, a, b, h) in enumerate(expected):
        seq = out / f"v_synth_{i:03d}"
        np.testing.assert_array_equal(cv2.imread(str(seq / "1.ppm"))[:, :, 0], a)
        np.testing.assert_array_equal(cv2.imread(str(seq / "2.ppm"))[:, :, 1], b)
        np.testing.assert_allclose(np.loadtxt(seq / "H_1_2"), h, rtol=1e-6)
