"""Tests of the validation scorer (tools.eval.validate)."""

import json

import cv2
import numpy as np
import pytest

torch = pytest.importorskip("torch")

from tools.render.pair import random_pair  # noqa: E402
from tools.render.textures import make_texture  # noqa: E402
from tools.eval import validate  # noqa: E402
from tools.eval.pose import pose_errors  # noqa: E402

#: Noise (px) put on exact matches for the alignment to remove.
NOISE_PX = 1.5


def _texture(seed, side=320):
    rng = np.random.default_rng(seed)
    noise = cv2.GaussianBlur(rng.uniform(0, 255, (side, side)).astype(np.float32), (0, 0), 2.0)
    return cv2.normalize(noise, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)


def _exact_render():
    """A rendered pair, its (R, t) and 300 exact correspondences (p0, p1)."""
    rng = np.random.default_rng(3)
    pair = random_pair(rng, [make_texture(_texture(s)) for s in range(2)], size=(160, 120))
    r, t = validate.rendered_truth(pair)
    ys, xs = np.nonzero(pair.valid01)
    pick = np.random.default_rng(0).choice(len(xs), size=min(300, len(xs)), replace=False)
    p0 = np.stack([xs[pick], ys[pick]], axis=1).astype(np.float64)
    p1 = pair.xy01[ys[pick], xs[pick]].astype(np.float64)
    return pair, r, t, p0, p1


def test_rendered_truth_agrees_with_the_exact_correspondences():
    pair, r, t, p0, p1 = _exact_render()
    errors = pose_errors(p0, p1, pair.k, pair.k, seeds=2, r_gt=r, t_gt=t)
    assert max(errors) < 1.0
    # This pair turns by about 13 degrees, so the inverse motion or the stereo
    # default is a wrong truth that the check must notice.
    assert min(pose_errors(p0, p1, pair.k, pair.k, seeds=2, r_gt=r.T, t_gt=-r.T @ t)) > 10.0
    assert min(pose_errors(p0, p1, pair.k, pair.k, seeds=2)) > 10.0


def test_main_scores_a_checkpoint_and_writes_json(tmp_path):
    from tools.liftfeat.model import LiftFeat

    val = tmp_path / "val"
    val.mkdir()
    for s in range(3):
        cv2.imwrite(str(val / f"t{s}.png"), _texture(10 + s))
    torch.manual_seed(0)
    ck = tmp_path / "w.pth"
    torch.save(LiftFeat().state_dict(), ck)
    out = tmp_path / "v.json"
    assert validate.main(["--checkpoint", str(ck), "--val-dir", str(val), "--pairs", "2", "--rendered", "1",
                          "--seeds", "1", "--fold", "6,-2", "--min-side", "384", "--render-size", "160x120", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    r = res["methods"][str(ck)]
    assert res["textures"] == 3 and res["fold"] == [6.0, -2.0] and res["min_side"] == 384
    assert res["render_size"] == [160, 120]
    assert 0.0 <= r["homography"]["@3px"] <= r["homography"]["@7px"] <= 1.0
    assert 0.0 <= r["pose"]["auc@5"] <= r["pose"]["auc@20"] <= 1.0
    assert 0.0 <= r["cells"] <= 1.0
    # Renders only: no homography pairs, no cell accuracy.
    assert validate.main(["--checkpoint", str(ck), "--val-dir", str(val), "--pairs", "0", "--rendered", "1",
                          "--seeds", "1", "--render-size", "160x120", "--json", str(out)]) == 0
    r = json.loads(out.read_text())["methods"][str(ck)]
    assert "cells" not in r and 0.0 <= r["pose"]["auc@5"] <= 1.0


def test_missing_textures_are_a_clear_error(tmp_path, capsys):
    assert validate.main(["--checkpoint", str(tmp_path / "w.pth"), "--val-dir", str(tmp_path / "none")]) == 1
    assert "tools.data.fetch --val" in capsys.readouterr().out


def test_size_parsing():
    assert validate.parse_size("640x480") == (640, 480)
    for bad in ("640", "0x480", "axb"):
        with pytest.raises(validate.argparse.ArgumentTypeError):
            validate.parse_size(bad)


def test_fold_parsing():
    assert validate.parse_fold("6,-2") == (6.0, -2.0)
    with pytest.raises(Exception):
        validate.parse_fold("6")


def test_no_homography_pairs_is_not_an_error():
    r = validate.score(lambda img: None, [], [], 1)
    assert r["homography"]["@3px"] == 0.0 and np.isnan(r["homography"]["corner_error_median"])
    assert "pose" not in r


def test_align_moves_noisy_matches_back_to_the_true_pose():
    pair, r, t, p0, p1 = _exact_render()
    p1 = p1 + np.random.default_rng(1).uniform(-NOISE_PX, NOISE_PX, p1.shape)
    kps = {id(pair.image0): p0, id(pair.image1): p1}
    eye = np.eye(len(p0), dtype=np.float32)
    renders = [(pair.image0, pair.image1, pair.k, r, t)]
    plain = validate.score(lambda img: (kps[id(img)], eye), [], renders, 2)
    aligned = validate.score(lambda img: (kps[id(img)], eye), [], renders, 2, align=True)
    assert aligned["pose"]["median_deg"] < plain["pose"]["median_deg"]
