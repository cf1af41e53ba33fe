"""liftfeat.hloc: features and matches in the HDF5 layout HLoc reads."""

import io
import pathlib
import shutil

import pytest

np = pytest.importorskip("numpy", reason="numpy is not installed")
liftfeat = pytest.importorskip(
    "liftfeat",
    reason="the liftfeat package is not installed (pip install ./bindings/python)",
)
h5py = pytest.importorskip("h5py", reason="h5py is not installed (pip install h5py): liftfeat.hloc needs it")

from liftfeat import hloc  # noqa: E402  (after the skips)

FRAMES = pathlib.Path(__file__).resolve().parents[3] / "tests" / "data" / "vo" / "rendered"
#: Size of the rendered frames.
WIDTH, HEIGHT = 320, 240


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    """A folder with two frames (one in a subfolder) and a truncated PNG."""
    root = tmp_path_factory.mktemp("images")
    shutil.copy(FRAMES / "000000.png", root / "a.png")
    (root / "sub").mkdir()
    shutil.copy(FRAMES / "000001.png", root / "sub" / "b.png")
    whole = (FRAMES / "000002.png").read_bytes()
    (root / "broken.png").write_bytes(whole[: len(whole) // 2])
    return root


@pytest.fixture(scope="module")
def features(images, tmp_path_factory):
    """features.h5 of the folder, and what was reported."""
    path = tmp_path_factory.mktemp("h5") / "features.h5"
    log = io.StringIO()
    names = hloc.write_features(images, path, jobs=2, log=log)
    return path, names, log.getvalue()


def test_features_have_hlocs_layout_and_the_extractors_values(images, features):
    path, names, log = features
    assert names == ["a.png", "sub/b.png"]
    assert "skipping broken.png" in log and "truncated" in log
    ex = liftfeat.Extractor()
    with h5py.File(path, "r") as h5:
        assert set(h5.keys()) == {"a.png", "sub"}
        for name in names:
            g = h5[name]
            want = ex.extract_file(images / name)
            n = len(want)
            assert g["keypoints"].shape == (n, 2) and g["keypoints"].dtype == np.float32
            assert g["scores"].shape == (n,)
            assert g["descriptors"].shape == (liftfeat.DESCRIPTOR_DIM, n)
            assert tuple(g["image_size"][()]) == (WIDTH, HEIGHT)
            np.testing.assert_array_equal(g["keypoints"][()], want.keypoints)
            np.testing.assert_array_equal(g["descriptors"][()], want.descriptors.T)


def test_matches_are_the_libraries_mutual_nearest_neighbours(images, features, tmp_path):
    path, _, _ = features
    pairs = tmp_path / "pairs.txt"
    pairs.write_text("# two frames\na.png sub/b.png\n\n")
    out = tmp_path / "matches.h5"
    assert hloc.write_matches(pairs, path, out) == 1
    ex = liftfeat.Extractor()
    a, b = ex.extract_file(images / "a.png"), ex.extract_file(images / "sub/b.png")
    want = liftfeat.match(a, b)
    with h5py.File(out, "r") as h5:
        g = h5["a.png/sub-b.png"]
        matches0 = g["matches0"][()]
        scores0 = g["matching_scores0"][()]
    assert matches0.shape == (len(a),)
    got = np.stack([np.flatnonzero(matches0 >= 0), matches0[matches0 >= 0]], axis=1)
    np.testing.assert_array_equal(got, want)
    assert len(want) > 50
    sims = np.einsum("ij,ij->i", a.descriptors[want[:, 0]], b.descriptors[want[:, 1]])
    np.testing.assert_allclose(scores0[want[:, 0]], sims, rtol=1e-5)
    assert (scores0[matches0 < 0] == 0).all()


def test_match_descriptors_equals_match_on_features(images):
    ex = liftfeat.Extractor()
    a, b = ex.extract_file(images / "a.png"), ex.extract_file(images / "sub/b.png")
    for int8 in (False, True):
        np.testing.assert_array_equal(
            liftfeat.match_descriptors(a.descriptors, b.descriptors, int8=int8),
            liftfeat.match(a, b, int8=int8),
        )
    with pytest.raises(ValueError, match="N x 64"):
        liftfeat.match_descriptors(a.descriptors[:, :32], b.descriptors)


def test_a_pair_with_an_unknown_image_names_its_line(features, tmp_path):
    path, _, _ = features
    pairs = tmp_path / "pairs.txt"
    pairs.write_text("a.png sub/b.png\na.png missing.png\n")
    with pytest.raises(ValueError, match=r"pair 2: missing.png is not in the features file"):
        hloc.write_matches(pairs, path, tmp_path / "m.h5")
    pairs.write_text("a.png\n")
    with pytest.raises(ValueError, match=r"pairs.txt:1: expected two image names"):
        hloc.read_pairs(pairs)


def test_the_command_line_writes_both_files(images, tmp_path, capsys):
    feats, matches = tmp_path / "f.h5", tmp_path / "m.h5"
    assert hloc.main(["features", str(images), str(feats)]) == 0
    pairs = tmp_path / "pairs.txt"
    pairs.write_text("a.png sub/b.png\n")
    assert hloc.main(["matches", str(pairs), str(feats), str(matches)]) == 0
    out = capsys.readouterr()
    assert "wrote the features of 2 images" in out.out
    assert "wrote the matches of 1 pairs" in out.out
    assert hloc.main(["features", str(tmp_path / "nowhere"), str(feats)]) == 1
    assert "is not a folder" in capsys.readouterr().err
