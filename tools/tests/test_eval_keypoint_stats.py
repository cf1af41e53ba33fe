"""Tests of the keypoint statistics: border shares, top-score ties, the lowest kept score."""

import pytest

np = pytest.importorskip("numpy")

from tools.eval import keypoint_stats as ks  # noqa: E402


def test_border_distance_is_to_the_nearest_edge_pixel():
    kps = np.array([[0, 5], [9, 5], [5, 0], [5, 7], [1.5, 4], [4, 4]], dtype=np.float32)
    assert ks.border_distance(kps, 10, 8).tolist() == [0, 0, 0, 0, 1.5, 3]


def test_image_stats_count_ties_and_the_band():
    kps = np.array([[0, 3], [1, 3], [2, 3], [5, 5]], dtype=np.float32)
    scores = np.array([1.0, 1.0, 0.5, 0.2], dtype=np.float32)
    s = ks.image_stats("a", kps, scores, 10, 10)
    assert s.count == 4 and s.near_border == {"1": 2, "2": 3}
    assert s.ties_at_top == 2 and s.top_score == 1.0 and s.lowest_score == pytest.approx(0.2)
    empty = ks.image_stats("b", np.zeros((0, 2)), np.zeros(0), 10, 10)
    p = ks.pooled([s, empty])
    assert p["keypoints"] == 4 and p["images"] == 2
    assert p["border_share_1px"] == 0.5 and p["border_share_2px"] == 0.75
    assert p["tie_share_at_top"] == 0.5 and p["lowest_kept_score"] == pytest.approx(0.2)


def test_find_images_takes_folders_and_files(tmp_path):
    (tmp_path / "d").mkdir()
    for name in ("d/a.png", "d/b.txt", "c.jpg"):
        (tmp_path / name).write_bytes(b"")
    found = ks.find_images([tmp_path / "d", tmp_path / "c.jpg", tmp_path / "d"])
    assert [p.relative_to(tmp_path).as_posix() for p in found] == ["c.jpg", "d/a.png"]
