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
    recs = [{"pair": "images/a/x", "group": "a", "matches": 10, "inliers": 8, "pose_error_deg": 0.0,
             "epipolar_precision": 0.75},
            {"pair": "images/b/y", "group": "b", "matches": 2, "inliers": 0, "pose_error_deg": math.inf,
             "epipolar_precision": 0.25}]
    s = runner.summarise_pose(recs)
    assert s["all"]["pairs"] == 2 and s["all"]["auc@5"] == pytest.approx(0.5)
    assert s["all"]["epipolar_precision"] == pytest.approx(0.5)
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
    # [threshold, value] lists; curves under other keys are not taken for the headline
    listed = {"illumination": {"mha": [[3.0, 0.1], [5.0, 0.2], [7.0, 0.3]], "curve": [[3.0, 0.9]]},
              "viewpoint": {"curve": [[3.0, 0.8]], "mha": [[3.0, 0.4], [5.0, 0.5], [7.0, 0.6]]},
              "pairs": [{"sequence": "v_x", "corner_error": None}]}
    assert rust_cli.picked_numbers("hpatches", listed) == {
        "i MHA@3": 0.1, "i MHA@5": 0.2, "i MHA@7": 0.3, "v MHA@3": 0.4, "v MHA@5": 0.5, "v MHA@7": 0.6}
    auc = {"auc": [[5.0, 0.1], [10.0, 0.2], [20.0, 0.3]], "recall": [[5.0, 0.9]]}
    assert rust_cli.picked_numbers("pairs", auc) == {"AUC@5": 0.1, "AUC@10": 0.2, "AUC@20": 0.3}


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


def _two_plane_pair(tmp_path):
    """Image 0: a texture on two fronto-parallel planes (left half at 4 m, right half at 8 m);
    image 1: the view after a known motion, rendered by the plane-induced homographies."""
    w, h = 320, 240
    k = np.array([[300.0, 0, w / 2], [0, 300, h / 2], [0, 0, 1]])
    rot, _ = cv2.Rodrigues(np.array([0.0, np.deg2rad(4), 0.0]))
    t = np.array([-1.0, 0.1, 0.0])
    img0 = _photo(5)[:h, :w]
    img1 = np.zeros_like(img0)
    for depth, cols in ((8.0, slice(w // 2, w)), (4.0, slice(0, w // 2))):
        hom = k @ (rot + np.outer(t, [0, 0, 1.0]) / depth) @ np.linalg.inv(k)
        part = np.zeros_like(img0)
        part[:, cols] = img0[:, cols]
        mask = np.zeros((h, w), np.uint8)
        mask[:, cols] = 255
        warped, wmask = cv2.warpPerspective(part, hom, (w, h)), cv2.warpPerspective(mask, hom, (w, h))
        img1[wmask > 128] = warped[wmask > 128]
    cv2.imwrite(str(tmp_path / "a0.png"), img0)
    cv2.imwrite(str(tmp_path / "a1.png"), img1)
    t_0to1 = np.eye(4)
    t_0to1[:3, :3], t_0to1[:3, 3] = rot, t
    (tmp_path / "pairs.txt").write_text(layouts.pair_line("a0.png", "a1.png", k, k, t_0to1) + "\n")
    return tmp_path / "pairs.txt"


def test_sift_pose_on_a_two_plane_scene(tmp_path):
    pairs = _two_plane_pair(tmp_path)
    out = tmp_path / "out"
    assert peers.main(["--pairs", str(pairs), "--out", str(out), "--methods", "sift"]) == 0
    res = json.loads((out / peers.RESULTS_JSON).read_text())
    (rec,) = res["pose"]["pairs"]["sift"]
    assert float(rec["pose_error_deg"]) < 2.0 and rec["inliers"] > 50
    assert rec["epipolar_precision"] > 0.5
    assert res["pose"]["summary"]["sift"]["all"]["auc@20"] > 0.9


def test_summaries_average_over_the_seeds():
    recs = [{"sequence": "v_a", "kind": "v", "index": 2, "matches": 10, "corner_error": 2.0,
             "corner_errors": [2.0, 6.0]},
            {"sequence": "v_a", "kind": "v", "index": 3, "matches": 12, "corner_error": 4.0,
             "corner_errors": [4.0, math.inf]}]
    s = runner.summarise_hpatches(recs)["v"]
    # seed 0: 1/2 and 2/2 pairs within 3 and 5 px; seed 1: 0/2 and 0/2
    assert s["seeds"] == 2 and s["mha@3"] == pytest.approx(0.25) and s["mha@5"] == pytest.approx(0.5)
    assert (s["mha@5_min"], s["mha@5_max"]) == (0.0, 1.0)
    assert "(0.00-1.00)" in "\n".join(report.hpatches_table({"m": {"v": s}}))
    # a record from before seeds counts as one seed
    one = runner.summarise_hpatches([{k: v for k, v in recs[0].items() if k != "corner_errors"}])["v"]
    assert one["seeds"] == 1 and "mha@3_min" not in one


def test_seeds_reach_the_records(tiny_sets, tmp_path):
    out = tmp_path / "out"
    assert peers.main(["--hpatches", str(tiny_sets), "--out", str(out), "--methods", "sift", "--seeds", "3"]) == 0
    res = json.loads((out / peers.RESULTS_JSON).read_text())
    rec = res["hpatches"]["pairs"]["sift"][0]
    assert len(rec["corner_errors"]) == 3 and rec["corner_errors"][0] == rec["corner_error"]
    assert "mha@3_min" in res["hpatches"]["summary"]["sift"]["illumination"]
    with pytest.raises(SystemExit):
        peers.main(["--hpatches", str(tiny_sets), "--out", str(out), "--seeds", "0"])
