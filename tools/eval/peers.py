"""Compare ORB, SIFT, XFeat and LiftFeat on the HPatches layout and a pose-pairs file.

    python -m tools.eval.peers --hpatches data/local_sets/hpatches \\
        --pairs data/local_sets/pairs/local_pairs.txt --out eval_results \\
        [--methods orb,sift,xfeat,liftfeat] [--checkpoint runtime-std/models/liftfeat.pth] \\
        [--liftfeat-bin target/release/liftfeat]

Every method keeps at most 4096 features and is matched by mutual nearest
neighbours; the estimators are the shared ones of tools/eval/metrics.py.
Writes OUT/results.json (settings, per-pair records, summaries),
OUT/comparison.md (the tables) and OUT/curves.png.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from pathlib import Path

import cv2

from . import layouts, metrics, plot, report, runner, rust_cli
from .extractors import DEFAULT_CHECKPOINT, METHODS, make_extractors
from .extractors import TOP_K

#: Sampler seeds of each estimate: one seed is one draw of the estimator.
DEFAULT_SEEDS = 10
#: Output file names.
RESULTS_JSON, TABLE_MD, CURVES_PNG = "results.json", "comparison.md", "curves.png"


def settings_text(args) -> str:
    """One line stating the shared settings."""
    return (f"top-{TOP_K} features, mutual nearest neighbours; homography cv2.findHomography USAC_MAGSAC "
            f"{metrics.H_THRESHOLD_PX} px, confidence {metrics.H_CONFIDENCE}, {metrics.MAX_ITERATIONS} iterations; "
            f"essential cv2.findEssentialMat RANSAC on normalised points, {metrics.E_THRESHOLD_PX} px / mean focal, "
            f"prob {metrics.E_CONFIDENCE}, then cv2.recoverPose; failures count as error = inf; "
            f"each estimate with {args.seeds} sampler seeds (mean, min-max over the seeds); "
            f"{'homographies refined by guided patch alignment; ' if getattr(args, 'align', False) else ''}"
            f"LiftFeat weights {args.checkpoint}, detection threshold "
            f"{'0.1 (reference)' if args.threshold is None else args.threshold}")


def _json_safe(value):
    """inf / NaN -> strings so the JSON stays standard."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    return value


def evaluate(args) -> dict:
    """Run every method on the given layouts; the results dict."""
    names = [m.strip() for m in args.methods.split(",") if m.strip()]
    store = runner.FeatureStore(make_extractors(names, args.checkpoint, args.threshold))
    res = {"settings_text": settings_text(args), "methods": names,
           "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                       "python": platform.python_version(), "opencv": cv2.__version__}}
    t0 = time.perf_counter()
    if args.hpatches:
        recs = runner.run_hpatches(store, layouts.read_hpatches(args.hpatches), args.seeds, args.align)
        res["hpatches"] = {"dir": str(args.hpatches), "pairs": recs,
                           "summary": {m: runner.summarise_hpatches(r) for m, r in recs.items()}}
    if args.pairs:
        recs = runner.run_pose(store, layouts.read_pairs(args.pairs, args.root), args.seeds)
        res["pose"] = {"file": str(args.pairs), "pairs": recs,
                       "summary": {m: runner.summarise_pose(r) for m, r in recs.items()}}
    res["seconds"] = store.seconds
    res["wall_seconds"] = time.perf_counter() - t0
    if args.liftfeat_bin:
        extra = args.liftfeat_args.split() if args.liftfeat_args else []
        if not any(a.startswith("--seeds") for a in extra):
            extra += ["--seeds", str(args.seeds)]
        res["rust_cli"] = {}
        if args.hpatches:
            res["rust_cli"]["hpatches"] = rust_cli.run(args.liftfeat_bin, "hpatches", args.hpatches, extra)
        if args.pairs:
            res["rust_cli"]["pairs"] = rust_cli.run(args.liftfeat_bin, "pairs", args.pairs, extra)
    return res


def main(argv=None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--hpatches", type=Path, help="HPatches-layout folder")
    p.add_argument("--pairs", type=Path, help="pose-pairs file (38 tokens a line)")
    p.add_argument("--root", type=Path, help="image root of the pairs file (default: its folder)")
    p.add_argument("--out", type=Path, required=True, help="folder for results.json, comparison.md, curves.png")
    p.add_argument("--methods", default=",".join(METHODS), help=f"comma list of {','.join(METHODS)}")
    p.add_argument("--checkpoint", type=Path, default=DEFAULT_CHECKPOINT, help="LiftFeat weights")
    p.add_argument("--threshold", type=float, help="LiftFeat detection threshold (default: reference 0.1)")
    p.add_argument("--threads", type=int, default=1, help="torch / OpenCV threads")
    p.add_argument("--align", action="store_true",
                   help="refine every method's homographies by guided patch alignment "
                        "(tools.eval.align; the Rust CLI's `eval hpatches --align`)")
    p.add_argument("--seeds", type=int, default=DEFAULT_SEEDS,
                   help="estimate each H / pose with sampler seeds 0..N-1 and report the mean and range")
    p.add_argument("--liftfeat-bin", type=Path, help="also run this liftfeat binary's `eval` commands")
    p.add_argument("--liftfeat-args", help="extra arguments for the binary (one string)")
    args = p.parse_args(argv)
    if not args.hpatches and not args.pairs:
        p.error("give --hpatches and/or --pairs")
    if args.seeds < 1:
        p.error("--seeds must be at least 1")
    cv2.setNumThreads(args.threads)
    try:
        import torch
        torch.set_num_threads(args.threads)
    except ImportError:
        pass
    try:
        res = evaluate(args)
    except (layouts.LayoutError, OSError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / RESULTS_JSON).write_text(json.dumps(_json_safe(res), indent=1))
    table = report.markdown(res)
    (args.out / TABLE_MD).write_text(table)
    plot.plot(res, args.out / CURVES_PNG)
    print(table)
    print(f"wrote {args.out / RESULTS_JSON}, {args.out / TABLE_MD}, {args.out / CURVES_PNG}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
