"""Why a method's pose on the rectified stereo pairs is what it is.

    python -m tools.eval.pose_diag --checkpoint runtime-std/models/liftfeat.pth \\
        [--seeds 40] [--jitter 0.05] [--draws 3] [--methods ours,raw,xfeat,orb,sift] \\
        [--renders 48] [--render-size 320x240] [--json F]

The evaluation's pose figures (`tools.eval.evaluate`, OAK-D and motorcycle)
come from rectified pairs, where the truth is R = I and t along x. For each
method this prints, with the evaluation's matcher and estimator:

- the plain figures (OAK-D AUC@5/10/20, motorcycle's median error);
- the share of keypoints on whole pixels (ours: all of them);
- the same figures after every matched keypoint of every method is moved
  by uniform noise of +-`--jitter` px (`--draws` noise seeds), far below
  any method's real accuracy: a figure that moves a lot under it depends on
  how the estimator treats exactly quantised coordinates, not on the
  features;
- the figures from the matches that stay on their row (|dy| <= 1.5 px), an
  oracle that uses the truth: what the estimator gives once the off-row
  outliers are gone;
- on motorcycle, how many matches the true model supports within the
  estimator's threshold against how many inliers the estimate kept.

With `--renders N` (validation textures, `tools.eval.validate`; general
motion, no rectification) it also prints how far the matches lie from the
true epipolar lines (share within 0.5 / 1 / 2 px, median of those within
1 px) and the pose AUC@5 from all matches and from only those within 1 px
of the truth (an oracle): whether a gap is outliers or precision.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np
import torch

from tools.liftfeat.model import load_checkpoint

from .estimators import SEEDS
from .extractors import CvExtractor, ForwardCache, OursExtractor, XFeatExtractor, match
from .pose import ESSENTIAL_PX, ROW_TOL_PX, T_GT, estimate_essential, pose_errors, seeded_auc, stereo_pairs
from .real_sets import EVAL_DIR
from .validate import RENDER_SIZE, RENDERED_PAIRS, VAL_DIR, load_validation, parse_size, rendered_pairs

#: Noise (px) of the perturbed run: a tenth of a pixel peak to peak.
JITTER_PX = 0.05
#: Noise seeds of the perturbed run.
DRAWS = 3
#: Every method this tool knows, in print order.
METHODS = ("ours", "raw", "xfeat", "orb", "sift")
#: Epipolar distances (px) of the rendered pairs' precision shares.
EPIPOLAR_BINS_PX = (0.5, 1.0, 2.0)
#: Matches within this epipolar distance (px) of the truth feed the oracle pose.
ORACLE_PX = 1.0
#: Keypoint coordinates closer than this to an integer count as whole pixels.
WHOLE_PIXEL_TOL = 1e-6


def whole_pixel_share(kps: np.ndarray) -> float:
    """Share of keypoints (N x 2) whose x and y are both whole pixels; empty: 0."""
    if len(kps) == 0:
        return 0.0
    return float(np.all(np.abs(kps - np.rint(kps)) < WHOLE_PIXEL_TOL, axis=1).mean())


def jittered(p: np.ndarray, amplitude: float, rng: np.random.Generator) -> np.ndarray:
    """`p` plus uniform noise in [-amplitude, amplitude] on every coordinate."""
    return p + rng.uniform(-amplitude, amplitude, p.shape)


def on_row(p1: np.ndarray, p2: np.ndarray, tol: float = ROW_TOL_PX) -> np.ndarray:
    """Mask of the matches of a rectified pair that stay on their row."""
    return np.abs(p1[:, 1] - p2[:, 1]) <= tol


def sampson_px(e: np.ndarray, n1: np.ndarray, n2: np.ndarray, focal: float) -> np.ndarray:
    """Sampson distance (pixels at `focal`) of normalised matches (N x 2) to E."""
    x1 = np.c_[n1.reshape(-1, 2), np.ones(len(n1))]
    x2 = np.c_[n2.reshape(-1, 2), np.ones(len(n2))]
    ex1, etx2 = x1 @ e.T, x2 @ e
    num = np.sum(x2 * ex1, axis=1) ** 2
    den = ex1[:, 0] ** 2 + ex1[:, 1] ** 2 + etx2[:, 0] ** 2 + etx2[:, 1] ** 2
    return np.sqrt(num / np.maximum(den, 1e-300)) * focal


def true_essential(t_gt: np.ndarray = T_GT, r_gt: np.ndarray | None = None) -> np.ndarray:
    """E = [t]x R of x2 = R x1 + t (R None: the identity of a rectified pair)."""
    tx, ty, tz = np.asarray(t_gt, np.float64).ravel()
    cross = np.array([[0.0, -tz, ty], [tz, 0.0, -tx], [-ty, tx, 0.0]])
    return cross if r_gt is None else cross @ r_gt


def epipolar_px(p1: np.ndarray, p2: np.ndarray, k: np.ndarray, r_gt: np.ndarray, t_gt: np.ndarray) -> np.ndarray:
    """Sampson distance (px) of matched pixels of one camera K to the true pose."""
    n1 = cv2.undistortPoints(p1.reshape(-1, 1, 2).astype(np.float64), k, None)
    n2 = cv2.undistortPoints(p2.reshape(-1, 1, 2).astype(np.float64), k, None)
    return sampson_px(true_essential(t_gt, r_gt), n1, n2, k[0, 0])


def render_diagnosis(ext, renders: list[tuple], seeds: int) -> dict:
    """Epipolar precision of one extractor's matches on rendered pairs
    (img0, img1, K, R, t), and its pose AUC from all matches and from the
    oracle's (within ORACLE_PX of the truth)."""
    shares, within, plain, oracle = [], [], {}, {}
    for i, (a, b, k, r, t) in enumerate(renders):
        ka, da = ext(a)
        kb, db = ext(b)
        pairs = match(da, db)
        p1 = np.asarray(ka, np.float64).reshape(-1, 2)[pairs[:, 0]]
        p2 = np.asarray(kb, np.float64).reshape(-1, 2)[pairs[:, 1]]
        d = epipolar_px(p1, p2, k, r, t)
        if len(d):
            shares.append([float(np.mean(d <= px)) for px in EPIPOLAR_BINS_PX])
        if np.any(d <= ORACLE_PX):
            within.append(float(np.median(d[d <= ORACLE_PX])))
        plain[f"render-{i}"] = pose_errors(p1, p2, k, k, seeds, r, t)
        keep = d <= ORACLE_PX
        oracle[f"render-{i}"] = pose_errors(p1[keep], p2[keep], k, k, seeds, r, t)
    mean = np.mean(shares, axis=0) if shares else [float("nan")] * len(EPIPOLAR_BINS_PX)
    return {"epipolar_share": {str(px): float(m) for px, m in zip(EPIPOLAR_BINS_PX, mean)},
            "median_within_oracle_px": float(np.median(within)) if within else float("nan"),
            "plain": seeded_auc(plain), "oracle": seeded_auc(oracle)}


def support(p1: np.ndarray, p2: np.ndarray, k1: np.ndarray, k2: np.ndarray, seeds: int) -> dict:
    """Matches within ESSENTIAL_PX of the true model, and the estimate's
    inlier counts under seeds 0..seeds-1 (their median, min and max)."""
    n1 = cv2.undistortPoints(p1.reshape(-1, 1, 2).astype(np.float64), k1, None)
    n2 = cv2.undistortPoints(p2.reshape(-1, 1, 2).astype(np.float64), k2, None)
    truth = int((sampson_px(true_essential(), n1, n2, k1[0, 0]) <= ESSENTIAL_PX).sum())
    kept = []
    for s in range(seeds):
        est = estimate_essential(p1, p2, k1, k2, s)
        kept.append(0 if est is None else int(est[3].sum()))
    return {"true_model_support": truth, "estimate_inliers_median": float(np.median(kept)),
            "estimate_inliers_min": min(kept), "estimate_inliers_max": max(kept)}


def summary(errors: dict[str, list[float]]) -> dict:
    """OAK-D AUC (seeded_auc) and motorcycle's median error of per-pair errors."""
    oak = {n: e for n, e in errors.items() if n.startswith("oak-d")}
    out = {"oak-d": seeded_auc(oak)} if oak else {}
    if "motorcycle" in errors:
        out["motorcycle_deg"] = float(np.median(errors["motorcycle"]))
    return out


def diagnose(matches: dict, stereo: list[tuple], seeds: int, jitter: float, draws: int) -> dict:
    """Every figure of the module doc for one method; `matches` maps a pair
    name to its matched pixels (p1, p2) and keypoint lists (ka, kb)."""
    plain, rows, noisy = {}, {}, [dict() for _ in range(draws)]
    kps = []
    for name, _, _, k1, k2, _ in stereo:
        p1, p2, ka, kb = matches[name]
        kps += [ka, kb]
        plain[name] = pose_errors(p1, p2, k1, k2, seeds)
        keep = on_row(p1, p2)
        rows[name] = pose_errors(p1[keep], p2[keep], k1, k2, seeds)
        for d in range(draws):
            rng = np.random.default_rng([d, len(p1)])
            noisy[d][name] = pose_errors(jittered(p1, jitter, rng), jittered(p2, jitter, rng), k1, k2, seeds)
    out = {"whole_pixel_share": whole_pixel_share(np.concatenate(kps)),
           "plain": summary(plain), "on_row": summary(rows),
           "jittered": [summary(e) for e in noisy]}
    moto = [s for s in stereo if s[0] == "motorcycle"]
    if moto:
        p1, p2, _, _ = matches["motorcycle"]
        out["motorcycle_support"] = support(p1, p2, moto[0][3], moto[0][4], seeds)
    return out


def extractors(names: list[str], checkpoint: Path | None) -> dict:
    """The evaluation's extractors by short name (ours / raw need a checkpoint)."""
    fwd = ForwardCache(load_checkpoint(checkpoint)) if {"ours", "raw"} & set(names) else None
    make = {"ours": lambda: OursExtractor(fwd), "raw": lambda: OursExtractor(fwd, "raw"),
            "xfeat": XFeatExtractor, "orb": lambda: CvExtractor("orb"), "sift": lambda: CvExtractor("sift")}
    return {n: make[n]() for n in names}


def matched(ext, stereo: list[tuple]) -> dict:
    """name -> (p1, p2, ka, kb) of one extractor with the evaluation's MNN."""
    out = {}
    for name, a, b, *_ in stereo:
        ka, da = ext(a)
        kb, db = ext(b)
        ka, kb = np.asarray(ka, np.float64).reshape(-1, 2), np.asarray(kb, np.float64).reshape(-1, 2)
        pairs = match(da, db)
        out[name] = (ka[pairs[:, 0]], kb[pairs[:, 1]], ka, kb)
    return out


def row_text(name: str, r: dict) -> str:
    """One markdown row: plain, jittered (mean of draws), on-row."""
    def fig(s):
        oak = s.get("oak-d", {})
        return f"{oak.get('auc@5', float('nan')):.3f} / {s.get('motorcycle_deg', float('nan')):.2f}"
    jit = r["jittered"]
    oak_j = [j["oak-d"]["auc@5"] for j in jit if "oak-d" in j]
    moto_j = [j["motorcycle_deg"] for j in jit if "motorcycle_deg" in j]
    jt = (f"{np.mean(oak_j):.3f} ({min(oak_j):.3f}-{max(oak_j):.3f}) / "
          f"{np.mean(moto_j):.2f} ({min(moto_j):.2f}-{max(moto_j):.2f})") if oak_j and moto_j else "-"
    sup = r.get("motorcycle_support", {})
    s_txt = f"{sup.get('true_model_support', '-')} / {sup.get('estimate_inliers_median', '-')}"
    return f"| {name} | {r['whole_pixel_share']:.2f} | {fig(r['plain'])} | {jt} | {fig(r['on_row'])} | {s_txt} |"


def parse_methods(text: str) -> list[str]:
    """Comma-separated method names, each one of METHODS."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in METHODS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"methods must be among {','.join(METHODS)}")
    return names


def render_row(name: str, r: dict) -> str:
    """One markdown row of the rendered pairs' diagnosis."""
    shares = " / ".join(f"{v:.3f}" for v in r["epipolar_share"].values())
    return (f"| {name} | {shares} | {r['median_within_oracle_px']:.3f} | {r['plain']['auc@5']:.3f} | "
            f"{r['oracle']['auc@5']:.3f} |")


def load_renders(val_dir: Path, count: int, size: tuple[int, int]) -> list[tuple]:
    """The validation's rendered pairs, or none (with a note) without its textures."""
    if count == 0:
        return []
    try:
        images, _ = load_validation(val_dir)
    except FileNotFoundError as err:
        print(f"note: no rendered pairs: {err}")
        return []
    return rendered_pairs(images, count, size=size)


def print_tables(res: dict, jitter: float) -> None:
    """The stereo table and, when measured, the rendered pairs' table."""
    stereo = {n: r["stereo"] for n, r in res["methods"].items() if "stereo" in r}
    if stereo:
        print(f"| method | whole-pixel keypoints | plain OAK-D AUC@5 / motorcycle deg | jittered +-{jitter} px "
              "(mean, range over draws) | on-row matches only | motorcycle: true-model support / estimate inliers |")
        print("|---|---|---|---|---|---|")
        for name, r in stereo.items():
            print(row_text(name, r))
    renders = {n: r["renders"] for n, r in res["methods"].items() if "renders" in r}
    if renders:
        bins = " / ".join(str(px) for px in EPIPOLAR_BINS_PX)
        print(f"\n| method | matches within {bins} px of the true epipolar line | median of those within "
              f"{ORACLE_PX} px | pose AUC@5 | oracle AUC@5 (within {ORACLE_PX} px) |")
        print("|---|---|---|---|---|")
        for name, r in renders.items():
            print(render_row(name, r))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", type=Path, help="our weights (.pth), needed for ours / raw")
    p.add_argument("--eval-dir", type=Path, default=EVAL_DIR)
    p.add_argument("--val-dir", type=Path, default=VAL_DIR)
    p.add_argument("--seeds", type=int, default=SEEDS, help="estimator seeds")
    p.add_argument("--jitter", type=float, default=JITTER_PX, help="noise amplitude (px) of the perturbed run")
    p.add_argument("--draws", type=int, default=DRAWS, help="noise seeds of the perturbed run")
    p.add_argument("--renders", type=int, default=RENDERED_PAIRS, help="rendered validation pairs (0: none)")
    p.add_argument("--render-size", type=parse_size, default=RENDER_SIZE, metavar="WxH")
    p.add_argument("--methods", type=parse_methods, default=list(METHODS))
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json", type=Path, help="write the results here")
    args = p.parse_args(argv)
    if {"ours", "raw"} & set(args.methods) and args.checkpoint is None:
        p.error("ours / raw need --checkpoint")
    if args.seeds < 1 or args.draws < 1 or args.renders < 0 or not args.jitter > 0:
        p.error("--seeds and --draws must be at least 1, --renders at least 0, --jitter above 0")
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(1)
    stereo = stereo_pairs(args.eval_dir)
    renders = load_renders(args.val_dir, args.renders, args.render_size)
    if not stereo and not renders:
        print(f"error: no stereo pairs under {args.eval_dir} (python -m tools.data.fetch --eval) "
              "and no rendered pairs")
        return 1
    res = {"checkpoint": None if args.checkpoint is None else str(args.checkpoint), "seeds": args.seeds,
           "jitter_px": args.jitter, "draws": args.draws, "renders": len(renders),
           "render_size": list(args.render_size), "methods": {}}
    with torch.no_grad():
        for name, ext in extractors(args.methods, args.checkpoint).items():
            r = res["methods"][name] = {}
            if stereo:
                r["stereo"] = diagnose(matched(ext, stereo), stereo, args.seeds, args.jitter, args.draws)
            if renders:
                r["renders"] = render_diagnosis(ext, renders, args.seeds)
    print_tables(res, args.jitter)
    if args.json:
        args.json.write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
