"""The drift measures of tools/bench/knob_drift on hand-made features."""

import numpy as np
import pytest

from tools.bench.knob_drift import compare_image, match_keys, mnn, shared


def features(xy, desc, normals=None):
    xy = np.asarray(xy, np.float32)
    desc = np.asarray(desc, np.float32)
    if normals is None:
        normals = np.tile([0.0, 0.0, 1.0], (len(xy), 1)).astype(np.float32)
    return {"keypoints": xy, "descriptors": desc, "normals": np.asarray(normals, np.float32)}


def test_shared_keypoints_are_those_at_the_same_pixel():
    a = np.array([[0, 0], [10, 10], [20, 20]], np.float32)
    b = np.array([[10.2, 10], [30, 30]], np.float32)
    assert shared(a, b).tolist() == [[1, 0]]
    assert shared(a, b[:0]).shape == (0, 2)


def test_mnn_keeps_only_mutual_bests():
    d1 = np.eye(3, dtype=np.float32)
    d2 = np.array([[0, 1, 0], [1, 0, 0], [0.9, 0.1, 0]], np.float32)
    # Row 2 scores 0 against every column; its pick (column 0) prefers row 1.
    assert mnn(d1, d2).tolist() == [[0, 1], [1, 0]]


def test_identical_features_have_no_drift():
    f = features([[1, 1], [5, 5]], [[1, 0], [0, 1]])
    assert compare_image(f, f) == (1.0, pytest.approx(1.0), 0.0)


def test_a_lost_keypoint_and_a_turned_descriptor_are_measured():
    base = features([[1, 1], [5, 5]], [[1, 0], [0, 1]])
    knob = features([[1, 1]], [[1, 1]], [[0.0, 0.5, 1.0]])
    iou, cos, normal = compare_image(base, knob)
    assert iou == pytest.approx(0.5)
    assert cos == pytest.approx(np.sqrt(0.5))
    assert normal == pytest.approx(0.5)


def test_matches_are_compared_by_their_coordinates():
    f1 = features([[1, 1], [5, 5]], [[1, 0], [0, 1]])
    f2 = features([[2, 2], [6, 6]], [[0, 1], [1, 0]])
    assert match_keys(f1, f2) == {(1.0, 1.0, 6.0, 6.0), (5.0, 5.0, 2.0, 2.0)}
