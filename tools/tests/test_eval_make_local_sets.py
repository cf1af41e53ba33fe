"""make_local_sets on a tiny fake evaluation folder (no download, no real data)."""

import json

import cv2
import numpy as np
import pytest

from tools.data import fetch
from tools.eval import layouts, make_local_sets, real_sets


def _tex(seed, h, w):
    noise = np.random.default_rng(seed).uniform(0, 255, (h, w, 3)).astype(np.float32)
    return np.clip(cv2.GaussianBlur(noise, (0, 0), 2) * 4 - 384, 0, 255).astype(np.uint8)


@pytest.fixture
def fake_eval(tmp_path):
    """The evaluation layout of tools/data/fetch --eval with tiny images."""
    root = tmp_path / "eval"
    cv_dir = root / real_sets.OPENCV_DATA
    cv_dir.mkdir(parents=True)
    for name in ("graf1.png", "graf3.png", "Blender_Suzanne1.jpg", "Blender_Suzanne2.jpg"):
        cv2.imwrite(str(cv_dir / name), _tex(len(name), 48, 64))
    h13 = np.array([[1.1, 0.02, 3.0], [0.01, 0.95, -2.0], [1e-4, 2e-4, 1.0]])
    fs = cv2.FileStorage(str(cv_dir / "H1to3p.xml"), cv2.FILE_STORAGE_WRITE)
    fs.write("H13", h13)
    fs.release()
    vm = root / real_sets.VISMATCH_DATA
    vm.mkdir(parents=True)
    cv2.imwrite(str(vm / "original.jpg"), _tex(1, 50, 100))
    cv2.imwrite(str(vm / "warped.jpg"), _tex(2, 40, 80))
    oak = root / real_sets.OAKD_DATA
    oak.mkdir(parents=True)
    calib = {"fx": 450.0, "fy": 450.0, "cx0": 300.0, "cx1": 301.0, "cy": 250.0, "baseline_meters": 0.075,
             "depth_range": [1.0, 5.0]}
    (oak / "stereodemo_calibration.json").write_text(json.dumps(calib))
    for n, scene in enumerate(("desk", "toy")):
        for m, side in enumerate(("left", "right")):
            cv2.imwrite(str(oak / f"{scene}_{side}.png"), _tex(10 + 2 * n + m, 48, 64)[:, :, 0])
    moto = root / real_sets.MOTORCYCLE_DATA
    moto.mkdir(parents=True)
    for side in ("left", "right"):
        cv2.imwrite(str(moto / f"motorcycle_{side}.png"), _tex(7, 50, 74))
    return root, h13


def _fake_photos(tmp_path):
    photos = tmp_path / "photos"
    for n, row in enumerate(fetch.read_list(make_local_sets.SYNTH_LIST)):
        p = photos / row["name"] / row["path_in_package"]
        p.parent.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(p), _tex(100 + n, 120, 160))
    return photos


def test_writes_both_layouts(tmp_path, fake_eval):
    root, h13 = fake_eval
    out = tmp_path / "sets"
    args = ["--out", str(out), "--eval-dir", str(root), "--photos-dir", str(_fake_photos(tmp_path)),
            "--count", "2", "--size", "64x48", "--seed", "5", "--no-fetch"]
    assert make_local_sets.main(args) == 0
    pairs = layouts.read_hpatches(out / "hpatches")
    seqs = sorted({p.sequence for p in pairs})
    assert seqs == ["i_synth_00", "i_synth_01", "v_graf", "v_suzanne", "v_synth_00", "v_synth_01", "v_vismatch"]
    by_seq = {p.sequence: p for p in pairs if p.index == 2}
    np.testing.assert_allclose(by_seq["v_graf"].h_1k, h13, rtol=1e-10)
    np.testing.assert_allclose(by_seq["v_suzanne"].h_1k, real_sets.suzanne_h21(), rtol=1e-10)
    # vismatch: warped.jpg's corners land on the listed fractions of original.jpg
    h_vm = by_seq["v_vismatch"].h_1k
    src = real_sets.VISMATCH_CORNERS * [100, 50]
    np.testing.assert_allclose(cv2.perspectiveTransform(src.reshape(-1, 1, 2), h_vm).reshape(-1, 2),
                               [[0, 0], [80, 0], [80, 40], [0, 40]], atol=1e-6)
    assert sum(p.sequence == "v_synth_01" for p in pairs) == 5
    assert cv2.imread(str(out / "hpatches/v_synth_00/6.ppm")).shape == (48, 64, 3)

    poses = layouts.read_pairs(out / "pairs" / make_local_sets.PAIRS_FILE)
    assert [p.name for p in poses] == ["images/oak-d/desk_left", "images/oak-d/toy_left",
                                       "images/motorcycle/motorcycle_left"]
    oak, moto = poses[0], poses[2]
    assert oak.image0.is_file() and oak.image1.is_file() and moto.image1.is_file()
    np.testing.assert_allclose(oak.t_0to1[:3, 3], [-0.075, 0, 0])
    np.testing.assert_allclose(oak.t_0to1[:3, :3], np.eye(3))
    assert oak.k0[0, 2] == 300.0 and oak.k1[0, 2] == 301.0
    assert moto.k1[0, 2] - moto.k0[0, 2] == pytest.approx(real_sets.MOTO_DOFFS)
    np.testing.assert_allclose(moto.t_0to1[:3, 3], [-real_sets.MOTO_BASELINE / 1000, 0, 0])
    readme = (out / "README.md").read_text()
    assert "SYNTHETIC" in readme and "--seed 5" in readme and "never commit" in readme


def test_same_seed_same_files(tmp_path, fake_eval):
    root, _ = fake_eval
    photos = _fake_photos(tmp_path)
    outs = []
    for name, seed in (("a", 1), ("b", 1), ("c", 2)):
        out = tmp_path / name
        args = ["--out", str(out), "--eval-dir", str(root), "--photos-dir", str(photos), "--count", "1",
                "--size", "64x48", "--seed", str(seed), "--no-fetch"]
        assert make_local_sets.main(args) == 0
        outs.append((out / "hpatches/v_synth_00/H_1_4").read_text())
    assert outs[0] == outs[1] != outs[2]


def test_synthetic_photos_are_outside_training_and_evaluation():
    rows = make_local_sets.synth_rows()
    train = {(r["name"], r["path_in_package"]) for r in fetch.read_list(fetch.TRAIN_LIST)}
    evaluation = {(r["name"], r["path_in_package"]) for r in fetch.read_list(fetch.EVAL_LIST)}
    got = {(r["name"], r["path_in_package"]) for r in rows}
    assert len(got) == len(rows) > 0 and not got & train and not got & evaluation
    assert all(r["sha256_16"] != fetch.UNKNOWN and r["bytes"] != fetch.UNKNOWN for r in rows)


@pytest.mark.parametrize("count", ["0", "1"])
def test_missing_files_give_an_error(tmp_path, count, capsys):
    args = ["--out", str(tmp_path / "o"), "--eval-dir", str(tmp_path / "none"),
            "--photos-dir", str(tmp_path / "none"), "--no-fetch", "--count", count]
    assert make_local_sets.main(args) == 1
    assert "error:" in capsys.readouterr().err
