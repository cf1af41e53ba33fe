"""The bar, pooled over pairs (tools/eval/bar.py), on hand-made results."""

import json

import numpy as np
import pytest

pytest.importorskip("cv2")

from tools.eval import bar  # noqa: E402

#: Estimator seeds of the hand-made results.
SEEDS = 4
#: Pairs of the hand-made synthetic set.
SYNTHETIC = 10


def h_result(per_seed: dict, pairs: int) -> dict:
    """One set's result for one method, as tools.eval.evaluate writes it."""
    out = {"pairs": pairs, "seeds": SEEDS}
    for t in bar.H_THRESHOLDS:
        s = per_seed[t]
        out[f"@{t}px"], out[f"@{t}px_min"], out[f"@{t}px_max"] = float(np.mean(s)), min(s), max(s)
        out[f"@{t}px_per_seed"] = list(s)
        out[f"@{t}px_per_pair"] = [float(np.mean(s))] * pairs
    return out


def flat(value: float) -> dict:
    """The same accuracy at every threshold and seed."""
    return {t: [value] * SEEDS for t in bar.H_THRESHOLDS}


def pose_result(errors: dict) -> dict:
    """One method's pose result: OAK-D AUCs and motorcycle from per-pair errors."""
    oak = {n: e for n, e in errors.items() if n.startswith("oak-d")}
    return {"oak-d": bar.seeded_auc(oak), "motorcycle_deg": float(np.median(errors["motorcycle"])),
            "per_pair": errors}


def results(ours_real: float = 1.0, sift_moto: float = 3.0) -> dict:
    """Ours ahead on the synthetic set and on OAK-D; SIFT's real-pair and
    motorcycle figures as given."""
    hom = {"synthetic (held-out)": {bar.OURS: h_result(flat(0.8), SYNTHETIC),
                                     "orb": h_result(flat(0.5), SYNTHETIC),
                                     "sift": h_result(flat(0.6), SYNTHETIC)},
           "suzanne": {bar.OURS: h_result(flat(ours_real), 1), "orb": h_result(flat(0.0), 1),
                       "sift": h_result(flat(1.0), 1)}}
    good = {"oak-d/a": [1.0] * SEEDS, "oak-d/b": [2.0] * SEEDS, "motorcycle": [2.0] * SEEDS}
    bad = {"oak-d/a": [4.0] * SEEDS, "oak-d/b": [8.0] * SEEDS, "motorcycle": [3.0] * SEEDS}
    return {"homography": hom,
            "pose": {bar.OURS: pose_result(good), "orb": pose_result(bad),
                     "sift": pose_result({**bad, "motorcycle": [sift_moto] * SEEDS})}}


def test_pooled_homography_weighs_sets_by_their_pairs():
    res = results(ours_real=0.0)
    pooled = bar.pooled_homography(res["homography"], bar.OURS)
    assert pooled["pairs"] == SYNTHETIC + 1
    assert pooled["@3px"]["mean"] == pytest.approx(0.8 * SYNTHETIC / (SYNTHETIC + 1))
    real = bar.pooled_homography(res["homography"], bar.OURS, real_only=True)
    assert real["pairs"] == 1 and real["@3px"]["mean"] == 0.0


def test_pooled_homography_per_seed_range():
    hom = {"synthetic": {"m": h_result({3: [0.0, 1.0, 0.5, 0.5], 5: [1.0] * SEEDS, 7: [1.0] * SEEDS}, 2)},
           "graf": {"m": h_result({3: [1.0, 0.0, 0.5, 0.5], 5: [1.0] * SEEDS, 7: [1.0] * SEEDS}, 2)}}
    p = bar.pooled_homography(hom, "m")["@3px"]
    # Per seed the two sets average to 0.5 every time: no spread is left.
    assert p == {"mean": 0.5, "min": 0.5, "max": 0.5}


def test_old_results_need_the_synthetic_pair_count():
    res = results()
    for ms in res["homography"].values():
        for r in ms.values():
            del r["pairs"]
    assert bar.pooled_homography(res["homography"], bar.OURS) is None
    assert bar.pooled_homography(res["homography"], bar.OURS, synthetic_pairs=SYNTHETIC)["pairs"] == SYNTHETIC + 1
    assert bar.bar_summary(res)["met"] is None


def test_bar_met_when_pooled_ahead_and_exceptions_listed():
    s = bar.bar_summary(results(ours_real=0.0, sift_moto=1.0))
    assert s["met"] is True
    assert s["comparison"]["sift"]["homography @3px"]["ahead"]
    joined = "\n".join(s["exceptions"])
    assert "suzanne @3px: sift 1.0000 > ours 0.0000" in joined
    assert "motorcycle median error: sift 1.00 deg < ours 2.00 deg" in joined
    assert "orb" not in joined


def test_bar_not_met_when_a_peer_leads_a_pooled_figure():
    res = results()
    res["homography"]["synthetic (held-out)"]["sift"] = h_result(flat(0.9), SYNTHETIC)
    s = bar.bar_summary(res)
    assert s["met"] is False
    assert not s["comparison"]["sift"]["homography @3px"]["ahead"]
    assert s["comparison"]["orb"]["homography @3px"]["ahead"]


def test_bar_needs_both_parts():
    res = results()
    del res["pose"]
    s = bar.bar_summary(res)
    assert s["met"] is None
    assert s["pooled"][bar.OURS]["pose_all"] is None


def test_pooled_pose_counts_motorcycle():
    res = results()
    p = bar.pooled_pose(res["pose"], bar.OURS)
    assert p["pairs"] == 3
    assert p["auc@5"]["mean"] == pytest.approx(bar.seeded_auc(res["pose"][bar.OURS]["per_pair"])["auc@5"])
    assert p["auc@5"]["mean"] > bar.pooled_pose(res["pose"], "sift")["auc@5"]["mean"]


def test_cli_reads_saved_results(tmp_path, capsys):
    path = tmp_path / "r.json"
    path.write_text(json.dumps(results()))
    out = tmp_path / "bar.json"
    bar.main([str(path), "--json", str(out)])
    printed = capsys.readouterr().out
    assert "bar (pooled" in printed and ": met" in printed
    assert json.loads(out.read_text())["met"] is True


def test_bootstrap_counts_resamples_where_ours_leads():
    res = results()
    boot = bar.bootstrap_homography(res["homography"], bar.OURS, "sift", resamples=50)
    # Ours leads on every synthetic pair (0.8 vs 0.6) and ties on the real one.
    assert boot["@3px"] == 1.0
    assert bar.bootstrap_homography(res["homography"], "sift", bar.OURS, resamples=50)["@3px"] == 0.0
    pose = bar.bootstrap_pose(res["pose"], bar.OURS, "sift", resamples=50)
    assert pose == {f"auc@{t}": 1.0 for t in bar.AUC_DEG}


def test_bootstrap_splits_when_pairs_disagree():
    # Ours wins pair 0 by 1.0, the peer pair 1 by 0.9: ours leads unless both
    # draws are pair 1, so in about 3 resamples of 4.
    hom = {"synthetic": {"a": h_result(flat(0.0), 2), "b": h_result(flat(0.0), 2)}}
    hom["synthetic"]["a"]["@3px_per_pair"] = [1.0, 0.0]
    hom["synthetic"]["b"]["@3px_per_pair"] = [0.0, 0.9]
    share = bar.bootstrap_homography(hom, "a", "b", resamples=400)["@3px"]
    assert 0.65 < share < 0.85


def test_bootstrap_needs_per_pair_lists():
    res = results()
    for ms in res["homography"].values():
        for r in ms.values():
            del r["@3px_per_pair"]
    assert bar.bootstrap_homography(res["homography"], bar.OURS, "sift")["@3px"] is None
    s = bar.bar_summary(res)
    assert s["comparison"]["sift"]["homography @3px"]["resamples_ahead"] is None


def test_thresholds_match_the_evaluation():
    pytest.importorskip("torch")
    from tools.eval import evaluate
    assert bar.H_THRESHOLDS == evaluate.THRESHOLDS


def test_diag_adds_jittered_motorcycle_figures():
    draws = [{"motorcycle_deg": 0.3, "oak-d": {"auc@5": 0.5}}, {"motorcycle_deg": 0.5, "oak-d": {"auc@5": 0.4}}]
    diag = {"jitter_px": 0.05, "methods": {
        "ours": {"stereo": {"jittered": draws}},
        "sift": {"stereo": {"jittered": [{"motorcycle_deg": 1.1, "oak-d": {"auc@5": 0.2}}]}}}}
    s = bar.bar_summary(results(sift_moto=1.0), diag=diag)
    ours = s["jittered"]["methods"][bar.OURS]
    assert ours["motorcycle_deg"] == pytest.approx(0.4) and ours["oak-d_auc@5"] == pytest.approx(0.45)
    assert ours["draws"] == 2
    moto = [line for line in s["exceptions"] if "motorcycle" in line]
    assert moto == ["pose motorcycle median error: sift 1.00 deg < ours 2.00 deg "
                    "(keypoints jittered by +-0.05 px, pose_diag: sift 1.10, ours 0.40)"]
    # The verdict stays on the plain figures.
    assert s["met"] == bar.bar_summary(results(sift_moto=1.0))["met"]
