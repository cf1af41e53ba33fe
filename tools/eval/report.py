"""Markdown comparison tables of a peers run."""

from __future__ import annotations

import math

from .metrics import AUC_DEG, MHA_PX


def _f(v: float, digits: int = 2) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "fail"
    return f"{v:.{digits}f}"


def _ranged(r: dict, key: str, digits: int = 2) -> str:
    """r[key], with its min-max over the seeds when the summary has them."""
    if f"{key}_min" not in r:
        return _f(r[key], digits)
    return f"{_f(r[key], digits)} ({_f(r[f'{key}_min'], digits)}-{_f(r[f'{key}_max'], digits)})"


def _group_order(name: str) -> tuple:
    """Overall i / v first, then the real / synthetic splits, then single sequences."""
    return (name.startswith("seq "), "(" in name, name)


def hpatches_table(summary: dict) -> list[str]:
    """Rows (group, method): MHA@3/5/7 (min-max over the seeds in brackets), median corner error, mean matches."""
    lines = ["| pairs (HPatches layout) | n | method | " + " | ".join(f"MHA@{t}px" for t in MHA_PX)
             + " | median corner err (px) | mean matches |",
             "|---|---|---|" + "---|" * len(MHA_PX) + "---|---|"]
    groups = sorted({g for s in summary.values() for g in s}, key=_group_order)
    for g in groups:
        for m, s in summary.items():
            if g in s:
                r = s[g]
                lines.append(f"| {g} | {r['pairs']} | {m} | "
                             + " | ".join(_ranged(r, f"mha@{t}") for t in MHA_PX)
                             + f" | {_f(r['median_corner_error'], 1)} | {r['mean_matches']:.0f} |")
    return lines


def pose_table(summary: dict) -> list[str]:
    """Rows (group, method): AUC@5/10/20 (min-max over the seeds in brackets), median pose error, matches,
    inliers, epipolar precision."""
    lines = ["| pairs (pose) | n | method | " + " | ".join(f"AUC@{t}°" for t in AUC_DEG)
             + " | median err (°) | mean matches | mean inliers | epipolar precision @1px |",
             "|---|---|---|" + "---|" * len(AUC_DEG) + "---|---|---|---|"]
    groups = sorted({g for s in summary.values() for g in s}, key=lambda g: (g != "all", g))
    for g in groups:
        for m, s in summary.items():
            if g in s:
                r = s[g]
                lines.append(f"| {g} | {r['pairs']} | {m} | "
                             + " | ".join(_ranged(r, f"auc@{t}", 3) for t in AUC_DEG)
                             + f" | {_f(r['median_error_deg'])} | {r['mean_matches']:.0f} "
                             f"| {r['mean_inliers']:.0f} | {_f(r['epipolar_precision'])} |")
    return lines


def timing_table(seconds: dict) -> list[str]:
    """Mean extraction time per image and method."""
    lines = ["| method | images | mean extraction time (s) |", "|---|---|---|"]
    for m, ts in seconds.items():
        lines.append(f"| {m} | {len(ts)} | {sum(ts) / max(len(ts), 1):.2f} |")
    return lines


def markdown(results: dict) -> str:
    """The whole comparison as markdown."""
    out = [f"Settings: {results['settings_text']}", ""]
    if "hpatches" in results:
        out += ["### Homography (MHA)", "", *hpatches_table(results["hpatches"]["summary"]), ""]
    if "pose" in results:
        out += ["### Relative pose (AUC)", "", *pose_table(results["pose"]["summary"]), ""]
    if results.get("rust_cli"):
        out += ["### Rust CLI (`liftfeat eval`)", ""]
        for kind, r in results["rust_cli"].items():
            vals = ", ".join(f"{k} = {_f(v, 3)}" for k, v in r.get("picked", {}).items()) or r.get("error", "")
            out.append(f"- {kind}: {vals}")
        out.append("")
    out += ["### Extraction time (this machine, 1 thread)", "",
            "LiftFeat variants share one network forward per image: the first listed carries its cost.", "",
            *timing_table(results["seconds"]), ""]
    return "\n".join(out)
