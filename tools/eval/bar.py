"""The bar (better than ORB and SIFT on homography and pose), read from one evaluation's results.

    python -m tools.eval.bar RESULTS.json [--diag POSE_DIAG.json] [--ours "ours (lifted R)"] [--json bar.json]

`tools.eval.evaluate` writes the results (and calls `bar_summary` itself). The
bar is "better than ORB and SIFT on homography accuracy and on pose". This
module pools every pair of a run, as HPatches' MHA pools its sequences and a
pose AUC pools its pairs:

- homography accuracy at 3/5/7 px over every homography pair of the run
  (the synthetic ones and graf, Suzanne, vismatch), each pair counted once,
  per estimator seed, then the mean, min and max over the seeds; the same
  over the real pairs alone;
- pose AUC@5/10/20 over every pose pair (the OAK-D pairs and motorcycle),
  per seed, then the mean, min and max.

Seed ranges measure the estimator, not the choice of pairs. So each
comparison also resamples the pairs (`RESAMPLES` bootstrap draws with
replacement, the same draw for ours and the peer) and gives the share of
draws in which ours is ahead.

A pooled figure says little about one pair, so the summary also lists every
per-set figure where a peer is ahead of ours (`exceptions`): the verdict
never hides them. Given a `tools.eval.pose_diag` JSON (`--diag`), the
motorcycle line also gives each method's error with its keypoints jittered
(a diagnosis of the estimator on whole pixels; the verdict stays on the
plain figures).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from .pose import AUC_DEG, auc, seeded_auc

#: The method the bar is about, as `tools.eval.evaluate` names it.
OURS = "ours (lifted R)"
#: The peers ours must beat ("better than ORB and SIFT").
BAR_PEERS = ("orb", "sift")
#: Homography thresholds (pixels), as `tools.eval.evaluate.THRESHOLDS`.
H_THRESHOLDS = (3, 5, 7)
#: Prefix of the synthetic homography sets' names in the results.
SYNTHETIC_PREFIX = "synthetic"
#: Name of the single-pair pose set outside OAK-D.
MOTORCYCLE = "motorcycle"
#: Bootstrap draws of the pairs, and their seed.
RESAMPLES, RESAMPLE_SEED = 1000, 0
#: `tools.eval.pose_diag`'s method names, as `tools.eval.evaluate` names them.
DIAG_NAMES = {"ours": OURS, "raw": "ours (raw M)", "xfeat": "xfeat", "orb": "orb", "sift": "sift"}


def _span(values) -> dict:
    """Mean, min and max of per-seed values."""
    v = np.asarray(values, np.float64)
    return {"mean": float(v.mean()), "min": float(v.min()), "max": float(v.max())}


def _per_seed(r: dict, t: int):
    """Per-seed accuracies of one set's result at `t` px, or None for results
    without per-seed lists."""
    return r.get(f"@{t}px_per_seed")


def _pair_count(name: str, r: dict, synthetic_pairs: int | None) -> int | None:
    """Pairs of one set: its `pairs`; for results written before that field,
    1 for a real pair and `synthetic_pairs` (None: unknown) for a synthetic set."""
    if "pairs" in r:
        return r["pairs"]
    return synthetic_pairs if name.startswith(SYNTHETIC_PREFIX) else 1


def pooled_homography(homography: dict, method: str, real_only: bool = False,
                      synthetic_pairs: int | None = None) -> dict | None:
    """Accuracy at each threshold over the pairs of every set, per seed.

    Each set weighs by its pair count (`_pair_count`). Results without
    per-seed lists give the weighted mean alone, with `approximate` set.
    None when the method has no set or a set's pair count is unknown.
    """
    sets = [(name, ms[method]) for name, ms in homography.items()
            if method in ms and not (real_only and name.startswith(SYNTHETIC_PREFIX))]
    counts = [_pair_count(name, r, synthetic_pairs) for name, r in sets]
    if not sets or any(c is None for c in counts):
        return None
    weights = np.array(counts, np.float64)
    out = {"pairs": int(weights.sum()), "approximate": False}
    for t in H_THRESHOLDS:
        seeds = [_per_seed(r, t) for _, r in sets]
        if all(s is not None for s in seeds):
            per_seed = (weights[:, None] * np.array(seeds, np.float64)).sum(axis=0) / weights.sum()
            out[f"@{t}px"] = _span(per_seed)
        else:
            mean = float((weights * [r[f"@{t}px"] for _, r in sets]).sum() / weights.sum())
            out[f"@{t}px"] = {"mean": mean, "min": float("nan"), "max": float("nan")}
            out["approximate"] = True
    return out


def pooled_pose(pose: dict, method: str) -> dict | None:
    """AUC at each pose threshold over every pose pair of the method, per seed."""
    per_pair = pose.get(method, {}).get("per_pair")
    if not per_pair:
        return None
    s = seeded_auc(per_pair)
    out = {"pairs": len(per_pair)}
    for t in AUC_DEG:
        k = f"auc@{t}"
        out[k] = {"mean": s[k], "min": s[f"{k}_min"], "max": s[f"{k}_max"]}
    return out


def _homography_per_pair(homography: dict, method: str, t: int):
    """Every pair's accuracy at `t` px (mean over seeds), sets in order, or None
    for results without per-pair lists."""
    lists = [ms[method].get(f"@{t}px_per_pair") for ms in homography.values() if method in ms]
    if not lists or any(v is None for v in lists):
        return None
    return np.concatenate([np.asarray(v, np.float64) for v in lists])


def bootstrap_homography(homography: dict, ours: str, peer: str,
                         resamples: int = RESAMPLES, seed: int = RESAMPLE_SEED) -> dict:
    """Share of pair resamples in which ours' pooled accuracy beats the peer's,
    per threshold (None where the lists are missing or differ in length)."""
    rng = np.random.default_rng(seed)
    out = {}
    for t in H_THRESHOLDS:
        a, b = _homography_per_pair(homography, ours, t), _homography_per_pair(homography, peer, t)
        if a is None or b is None or len(a) != len(b) or not len(a):
            out[f"@{t}px"] = None
            continue
        idx = rng.integers(0, len(a), (resamples, len(a)))
        out[f"@{t}px"] = float((a[idx].mean(axis=1) > b[idx].mean(axis=1)).mean())
    return out


def bootstrap_pose(pose: dict, ours: str, peer: str,
                   resamples: int = RESAMPLES, seed: int = RESAMPLE_SEED) -> dict:
    """Share of pose-pair resamples in which ours' AUC (mean over seeds) beats
    the peer's, per threshold (None without the same pairs for both)."""
    a, b = pose.get(ours, {}).get("per_pair"), pose.get(peer, {}).get("per_pair")
    if not a or not b or set(a) != set(b):
        return {f"auc@{t}": None for t in AUC_DEG}
    names = sorted(a)
    ea = np.array([a[n] for n in names], np.float64)
    eb = np.array([b[n] for n in names], np.float64)
    rng = np.random.default_rng(seed)
    wins = {t: 0 for t in AUC_DEG}
    for _ in range(resamples):
        idx = rng.integers(0, len(names), len(names))
        ma = [auc(ea[idx, s]) for s in range(ea.shape[1])]
        mb = [auc(eb[idx, s]) for s in range(eb.shape[1])]
        for t in AUC_DEG:
            k = f"auc@{t}"
            wins[t] += np.mean([m[k] for m in ma]) > np.mean([m[k] for m in mb])
    return {f"auc@{t}": wins[t] / resamples for t in AUC_DEG}


def _compare(ours: dict, peer: dict) -> dict:
    """Ours against one peer on one pooled figure: ahead on the mean, and
    whether the seed ranges are apart (None when a range is unknown)."""
    known = not any(np.isnan(x) for x in (ours["min"], ours["max"], peer["min"], peer["max"]))
    apart = bool(ours["min"] > peer["max"] or ours["max"] < peer["min"]) if known else None
    return {"ours": ours["mean"], "peer": peer["mean"], "ahead": bool(ours["mean"] > peer["mean"]),
            "ranges_apart": apart}


def jittered_pose(diag: dict) -> dict:
    """Per method (eval's names), from a pose_diag JSON: motorcycle's median
    error and OAK-D's AUC@5 with every keypoint jittered, mean over the noise
    draws (None where absent)."""
    out = {}
    for name, r in diag.get("methods", {}).items():
        draws = r.get("stereo", {}).get("jittered") or []
        moto = [d["motorcycle_deg"] for d in draws if "motorcycle_deg" in d]
        oak = [d["oak-d"]["auc@5"] for d in draws if "oak-d" in d]
        out[DIAG_NAMES.get(name, name)] = {"motorcycle_deg": float(np.mean(moto)) if moto else None,
                                           "oak-d_auc@5": float(np.mean(oak)) if oak else None,
                                           "draws": len(draws)}
    return out


def _moto_note(jitter: dict | None, jitter_px, ours: str, peer: str) -> str:
    """' (jittered ...)' for the motorcycle line, or '' without both methods."""
    if not jitter:
        return ""
    a, b = jitter.get(ours, {}).get("motorcycle_deg"), jitter.get(peer, {}).get("motorcycle_deg")
    if a is None or b is None:
        return ""
    return f" (keypoints jittered by +-{jitter_px} px, pose_diag: {peer} {b:.2f}, ours {a:.2f})"


def _exceptions(res: dict, ours: str, peers, jitter: dict | None = None, jitter_px=None) -> list[str]:
    """Per-set figures where a peer is ahead of ours (a line each)."""
    lines = []
    for name, ms in res.get("homography", {}).items():
        if ours not in ms:
            continue
        for peer in peers:
            if peer not in ms:
                continue
            for t in H_THRESHOLDS:
                a, b = ms[ours][f"@{t}px"], ms[peer][f"@{t}px"]
                if b > a:
                    lines.append(f"homography {name} @{t}px: {peer} {b:.4f} > ours {a:.4f}")
    pose = res.get("pose", {})
    for peer in peers:
        if ours not in pose or peer not in pose:
            continue
        for t in AUC_DEG:
            a, b = pose[ours]["oak-d"][f"auc@{t}"], pose[peer]["oak-d"][f"auc@{t}"]
            if b > a:
                lines.append(f"pose oak-d AUC@{t}: {peer} {b:.3f} > ours {a:.3f}")
        a, b = pose[ours].get("motorcycle_deg"), pose[peer].get("motorcycle_deg")
        if a is not None and b is not None and b < a:
            lines.append(f"pose {MOTORCYCLE} median error: {peer} {b:.2f} deg < ours {a:.2f} deg"
                         + _moto_note(jitter, jitter_px, ours, peer))
    return lines


def bar_summary(res: dict, ours: str = OURS, peers=BAR_PEERS, synthetic_pairs: int | None = None,
                diag: dict | None = None) -> dict:
    """The pooled figures of every method, ours against each bar peer, the
    verdict and the per-set exceptions. Parts missing from `res` are left out;
    the verdict is None unless both homography and pose are present.
    `synthetic_pairs` sizes synthetic sets of results that do not record it;
    `diag`, a pose_diag JSON, adds its jittered figures (`jittered`)."""
    methods = sorted({m for ms in res.get("homography", {}).values() for m in ms} | set(res.get("pose", {})))
    out = {"ours": ours, "peers": list(peers), "pooled": {}, "comparison": {}}
    for m in methods:
        out["pooled"][m] = {"homography_all": pooled_homography(res.get("homography", {}), m,
                                                                synthetic_pairs=synthetic_pairs),
                            "homography_real": pooled_homography(res.get("homography", {}), m, real_only=True),
                            "pose_all": pooled_pose(res.get("pose", {}), m)}
    mine = out["pooled"].get(ours)
    ahead = []
    for peer in peers:
        theirs = out["pooled"].get(peer)
        if mine is None or theirs is None:
            continue
        cmp = {}
        if mine["homography_all"] and theirs["homography_all"]:
            boot = bootstrap_homography(res["homography"], ours, peer)
            for t in H_THRESHOLDS:
                cmp[f"homography @{t}px"] = {**_compare(mine["homography_all"][f"@{t}px"],
                                                        theirs["homography_all"][f"@{t}px"]),
                                             "resamples_ahead": boot[f"@{t}px"]}
        if mine["pose_all"] and theirs["pose_all"]:
            boot = bootstrap_pose(res["pose"], ours, peer)
            for t in AUC_DEG:
                cmp[f"pose AUC@{t}"] = {**_compare(mine["pose_all"][f"auc@{t}"], theirs["pose_all"][f"auc@{t}"]),
                                        "resamples_ahead": boot[f"auc@{t}"]}
        out["comparison"][peer] = cmp
        ahead.extend(c["ahead"] for c in cmp.values())
    figures = len(H_THRESHOLDS) + len(AUC_DEG)
    complete = all(len(out["comparison"].get(p, {})) == figures for p in peers)
    out["met"] = all(ahead) if complete else None
    jitter = jittered_pose(diag) if diag else None
    if jitter:
        out["jittered"] = {"jitter_px": diag.get("jitter_px"), "methods": jitter}
    out["exceptions"] = _exceptions(res, ours, peers, jitter, diag.get("jitter_px") if diag else None)
    return out


def _fmt(span: dict | None, key: str) -> str:
    """'mean (min-max)' of one pooled figure, or '-'."""
    if span is None:
        return "-"
    s = span[key]
    if np.isnan(s["min"]):
        return f"{s['mean']:.3f}"
    return f"{s['mean']:.3f} ({s['min']:.2f}-{s['max']:.2f})"


def print_bar(summary: dict) -> None:
    """Markdown tables of the pooled figures, the comparisons and the exceptions."""
    print("\n| method (pooled over pairs, mean (min-max) over seeds) | H@3 all | H@5 all | H@7 all "
          "| H@3 real | H@5 real | H@7 real | pose AUC@5 | AUC@10 | AUC@20 |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for m, p in summary["pooled"].items():
        cells = [_fmt(p["homography_all"], f"@{t}px") for t in H_THRESHOLDS]
        cells += [_fmt(p["homography_real"], f"@{t}px") for t in H_THRESHOLDS]
        cells += [_fmt(p["pose_all"], f"auc@{t}") for t in AUC_DEG]
        print(f"| {m} | " + " | ".join(cells) + " |")
    for peer, cmp in summary["comparison"].items():
        for k, c in cmp.items():
            word = "ahead" if c["ahead"] else "NOT ahead"
            apart = {True: ", seed ranges apart", False: ", seed ranges overlap",
                     None: ", seed ranges unknown"}[c["ranges_apart"]]
            boot = "" if c["resamples_ahead"] is None else f"; ahead in {100 * c['resamples_ahead']:.1f} % of pair resamples"
            print(f"- {summary['ours']} vs {peer}, {k}: {c['ours']:.3f} vs {c['peer']:.3f}: {word}{apart}{boot}")
    met = summary["met"]
    print(f"\nbar (pooled, ours ahead of {' and '.join(summary['peers'])} on every figure): "
          + ("n/a (needs the homography and pose parts of ours and every peer)" if met is None else ("met" if met else "NOT met")))
    if summary["exceptions"]:
        print("per-set figures where a peer is ahead:")
        for line in summary["exceptions"]:
            print(f"  - {line}")


def main(argv=None) -> None:
    """Entry point: the bar of a saved evaluation."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("results", type=Path, help="JSON written by tools.eval.evaluate --json")
    p.add_argument("--ours", default=OURS, help="the method the bar is about")
    p.add_argument("--synthetic-pairs", type=int, metavar="N",
                   help="pairs of the synthetic set, for results that do not record it")
    p.add_argument("--diag", type=Path, help="a tools.eval.pose_diag JSON: its jittered motorcycle figures")
    p.add_argument("--json", type=Path, help="write the summary here")
    args = p.parse_args(argv)
    diag = json.loads(args.diag.read_text()) if args.diag else None
    summary = bar_summary(json.loads(args.results.read_text()), args.ours, synthetic_pairs=args.synthetic_pairs,
                          diag=diag)
    print_bar(summary)
    if args.json:
        args.json.write_text(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
