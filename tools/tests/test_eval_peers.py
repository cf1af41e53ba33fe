"""peers end to end on a tiny generated set (OpenCV methods), the Rust CLI row, the report."""

import json
import math
import stat

import cv2
import numpy as np
import pytest

from tools.eval import layouts, peers, report, runner, rust_cli, synthetic

#: Size (w, h) of the generated sequences.
SIZE = (160, 120)


def _photo(seed):
    noise = np.random.default_rng(seed).uniform(0, 255, (300, 400, 3)).astype(np.float32)
    return np.clip(cv2.GaussianBlur(noise, (0, 0), 2) * 4 - 384, 0, 255).astype(np.uint8)


@pytest.fixture
def tiny_sets(tmp_path):
    root = tmp_path / "hp"
    imgs, hs = synthetic.viewpoint_sequence(_photo(0), SIZE, np.random.default_rng(1))
    layouts.write_sequence(root, "v_synth_00", imgs[:3], hs[:2])
    imgs, hs = synthetic.illumination_sequence(_photo(1), SIZE, np.random.default_rng(2))
    layouts.write_sequence(root, "i_synth_00", imgs[:3], hs[:2])
    # a "real" sequence whose image 2 is unrelated noise: estimation must fail or be far off
    noise = np.random.default_rng(3).integers(0, 256, (SIZE[1], SIZE[0], 3), dtype=np.uint8)
    layouts.write_sequence(root, "v_wrong", [imgs[0], noise], [np.eye(3)])
    return root


def test_sift_on_tiny_sets_and_failures(tiny_sets, tmp_path):
    out = tmp_path / "out"
    assert peers.main(["--hpatches", str(tiny_sets), "--out", str(out), "--methods", "sift"]) == 0
    res = json.loads((out / peers.RESULTS_JSON).read_text())
    s = res["hpatches"]["summary"]["sift"]
    assert s["viewpoint (synthetic)"]["pairs"] == 2 and s["illumination"]["pairs"] == 2
    assert s["viewpoint (synthetic)"]["mha@5"] == 1.0
    wrong = res["hpatches"]["pairs"]["sift"][-1]
    assert wrong["sequence"] == "v_wrong" and (wrong["corner_error"] == "inf" or float(wrong["corner_error"]) > 7)
    assert s["seq v_wrong"]["mha@7"] == 0.0
    table = (out / peers.TABLE_MD).read_text()
    assert "| seq v_wrong | 1 | sift |" in table and "MHA@3px" in table
    assert cv2.imread(str(out / peers.CURVES_PNG)) is not None


def test_pose_summary_groups_and_failures():
    recs = [{"pair": "images/a/x", "group": "a", "matches": 10, "inliers": 8, "pose_error_deg": 0.0},
            {"pair": "images/b/y", "group": "b", "matches": 2, "inliers": 0, "pose_error_deg": math.inf}]
    s = runner.summarise_pose(recs)
    assert s["all"]["pairs"] == 2 and s["all"]["auc@5"] == pytest.approx(0.5)
    assert s["group a"]["auc@20"] == pytest.approx(1.0) and s["group b"]["auc@5"] == 0.0
    lines = report.pose_table({"m": s})
    assert any(line.startswith("| all | 2 | m | 0.500") for line in lines)


def test_unknown_method_is_an_error(tiny_sets, tmp_path, capsys):
    assert peers.main(["--hpatches", str(tiny_sets), "--out", str(tmp_path / "o"), "--methods", "surf"]) == 1
    assert "unknown methods" in capsys.readouterr().err
    assert peers.main(["--hpatches", str(tiny_sets), "--out", str(tmp_path / "o"),
                       "--methods", "sift@0.1"]) == 1


def test_rust_cli_numbers_are_picked(tmp_path):
    data = {"illumination": {"mha": {"3": 0.5, "5": 0.75, "7": 1.0}},
            "viewpoint": {"mha@3px": 0.25, "median": 13.0}, "pairs": [{"mha@3": 9.0}]}
    picked = rust_cli.picked_numbers("hpatches", data)
    assert picked == {"i MHA@3": 0.5, "i MHA@5": 0.75, "i MHA@7": 1.0, "v MHA@3": 0.25}
    assert rust_cli.picked_numbers("pairs", {"auc": {"auc@5": 0.1, "auc@10": 0.2, "auc@20": 0.3}}) == {
        "AUC@5": 0.1, "AUC@10": 0.2, "AUC@20": 0.3}


def test_rust_cli_is_run_with_json(tmp_path):
    fake = tmp_path / "liftfeat"
    fake.write_text('#!/bin/sh\n[ "$1 $2" = "eval pairs" ] || exit 3\n'
                    'echo \'{"auc@5": 0.4, "auc@10": 0.5, "auc@20": 0.6}\' > "$5"\n')
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    got = rust_cli.run(fake, "pairs", tmp_path / "p.txt", [])
    assert got["picked"] == {"AUC@5": 0.4, "AUC@10": 0.5, "AUC@20": 0.6}
    bad = rust_cli.run(fake, "hpatches", tmp_path, [])
    assert "exit 3" in bad["error"]
    assert "could not run" in rust_cli.run(tmp_path / "missing", "pairs", tmp_path, [])["error"]
