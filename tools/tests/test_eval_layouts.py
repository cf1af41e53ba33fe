"""HPatches and pose-pairs layouts: round trips and clear errors."""

import numpy as np
import pytest

from tools.eval import layouts


def _img(seed, h=24, w=32):
    return np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)


def test_sequence_round_trip_and_partial_sequences(tmp_path):
    hs = [np.array([[1.0, 0.01 * k, 2.0 * k], [0.0, 1.0, -k], [1e-4 * k, 0.0, 1.0]]) for k in range(2, 5)]
    layouts.write_sequence(tmp_path, "v_test", [_img(k) for k in range(4)], hs)
    layouts.write_sequence(tmp_path, "i_light", [_img(9), _img(10)], [np.eye(3)])
    # image 3 of v_test removed: its pair must be skipped, the others kept
    (tmp_path / "v_test" / "3.ppm").unlink()
    # a png with the same stem is accepted
    (tmp_path / "i_light" / "2.ppm").rename(tmp_path / "i_light" / "2.png")
    (tmp_path / "notes").mkdir()
    pairs = layouts.read_hpatches(tmp_path)
    got = [(p.sequence, p.kind, p.index) for p in pairs]
    assert got == [("i_light", "illumination", 2), ("v_test", "viewpoint", 2), ("v_test", "viewpoint", 4)]
    np.testing.assert_allclose(pairs[1].h_1k, hs[0], rtol=1e-11)
    np.testing.assert_allclose(pairs[2].h_1k, hs[2], rtol=1e-11)
    assert pairs[0].image_k.suffix == ".png"


def test_sequence_errors(tmp_path):
    with pytest.raises(layouts.LayoutError, match="must start"):
        layouts.write_sequence(tmp_path, "x_bad", [_img(0), _img(1)], [np.eye(3)])
    with pytest.raises(layouts.LayoutError, match="no i_"):
        layouts.read_hpatches(tmp_path)
    seq = tmp_path / "v_x"
    layouts.write_sequence(tmp_path, "v_x", [_img(0), _img(1)], [np.eye(3)])
    (seq / "H_1_2").write_text("1 2 3\n4 5 nan\n7 8 9\n")
    with pytest.raises(layouts.LayoutError, match="9 finite"):
        layouts.read_hpatches(tmp_path)


def test_pairs_round_trip_comments_and_root(tmp_path):
    k0 = np.array([[500.0, 0, 320], [0, 501, 240], [0, 0, 1]])
    k1 = k0 + np.array([[0, 0, 31.5], [0, 0, 0], [0, 0, 0]])
    t = np.eye(4)
    t[0, 3] = -0.075
    text = "# header\n\n" + layouts.pair_line("a/l.png", "a/r.png", k0, k1, t) + "  # trailing\n"
    f = tmp_path / "pairs.txt"
    f.write_text(text)
    (p,) = layouts.read_pairs(f)
    assert p.image0 == tmp_path / "a/l.png" and p.name == "a/l"
    np.testing.assert_allclose(p.k1, k1)
    np.testing.assert_allclose(p.t_0to1, t)
    (q,) = layouts.read_pairs(f, root=tmp_path / "elsewhere")
    assert q.image1 == tmp_path / "elsewhere" / "a/r.png"


@pytest.mark.parametrize("line, message", [
    ("a b 0 0 1 2 3", "38 tokens"),
    ("a b 1 0 " + " ".join(["1"] * 34), "rotations"),
    ("a b 0 0 " + " ".join(["1"] * 33 + ["inf"]), "non-finite"),
    ("a b 0 x " + " ".join(["1"] * 34), "invalid literal"),
])
def test_pairs_errors(tmp_path, line, message):
    f = tmp_path / "p.txt"
    f.write_text(line + "\n")
    with pytest.raises(layouts.LayoutError, match=message):
        layouts.read_pairs(f)


def test_empty_pairs_file_is_an_error(tmp_path):
    f = tmp_path / "p.txt"
    f.write_text("# nothing\n")
    with pytest.raises(layouts.LayoutError, match="no pairs"):
        layouts.read_pairs(f)
