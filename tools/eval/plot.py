"""Accuracy curves of a peers run drawn with OpenCV (no plotting dependency).

Panels: homography accuracy vs corner-error threshold (illumination,
viewpoint) and pose recall vs error threshold; one colour per method.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

#: Panel size and margins (pixels).
PANEL_W, PANEL_H, MARGIN_L, MARGIN_R, MARGIN_T, MARGIN_B = 420, 320, 50, 15, 30, 40
#: Curve thresholds: homography 1..10 px, pose 0..20 degrees.
H_MAX_PX, POSE_MAX_DEG = 10, 20
#: Samples per curve.
SAMPLES = 101
#: BGR colours per method, in order.
COLOURS = ((0, 140, 255), (60, 160, 60), (200, 80, 40), (40, 40, 220), (150, 60, 150), (90, 90, 90))
#: Font settings.
FONT, FONT_SCALE, TICKS = cv2.FONT_HERSHEY_SIMPLEX, 0.4, 5
#: Legend box width, row height and padding.
LEGEND_W, LEGEND_ROW, LEGEND_PAD = 130, 15, 6
WHITE, BLACK, GRID = (255, 255, 255), (0, 0, 0), (225, 225, 225)


def recall_curve(errors, max_t: float) -> tuple[np.ndarray, np.ndarray]:
    """Thresholds 0..max_t and the fraction of errors at or below each."""
    t = np.linspace(0, max_t, SAMPLES)
    e = np.asarray(list(errors), np.float64)
    return t, (e[None, :] <= t[:, None]).mean(axis=1) if e.size else np.zeros_like(t)


def _panel(title: str, xlabel: str, max_t: float, curves: dict) -> np.ndarray:
    img = np.full((PANEL_H, PANEL_W, 3), WHITE, np.uint8)
    x0, x1, y0, y1 = MARGIN_L, PANEL_W - MARGIN_R, PANEL_H - MARGIN_B, MARGIN_T

    def px(t, v):
        return int(round(x0 + (x1 - x0) * t / max_t)), int(round(y0 + (y1 - y0) * v))

    for i in range(TICKS + 1):
        gx, gy = px(max_t * i / TICKS, 0)[0], px(0, i / TICKS)[1]
        cv2.line(img, (gx, y0), (gx, y1), GRID, 1)
        cv2.line(img, (x0, gy), (x1, gy), GRID, 1)
        cv2.putText(img, f"{max_t * i / TICKS:g}", (gx - 8, y0 + 15), FONT, FONT_SCALE, BLACK, 1, cv2.LINE_AA)
        cv2.putText(img, f"{i / TICKS:.1f}", (x0 - 30, gy + 4), FONT, FONT_SCALE, BLACK, 1, cv2.LINE_AA)
    cv2.rectangle(img, (x0, y1), (x1, y0), BLACK, 1)
    cv2.putText(img, title, (x0, MARGIN_T - 10), FONT, FONT_SCALE * 1.2, BLACK, 1, cv2.LINE_AA)
    cv2.putText(img, xlabel, ((x0 + x1) // 2 - 40, PANEL_H - 8), FONT, FONT_SCALE, BLACK, 1, cv2.LINE_AA)
    for n, (name, errors) in enumerate(curves.items()):
        t, v = recall_curve(errors, max_t)
        pts = np.array([px(a, b) for a, b in zip(t, v)], np.int32)
        cv2.polylines(img, [pts], False, COLOURS[n % len(COLOURS)], 2, cv2.LINE_AA)
    # legend in a white box at the lower right
    top = y0 - LEGEND_ROW * len(curves) - LEGEND_PAD
    cv2.rectangle(img, (x1 - LEGEND_W, top), (x1 - LEGEND_PAD, y0 - LEGEND_PAD), WHITE, -1)
    cv2.rectangle(img, (x1 - LEGEND_W, top), (x1 - LEGEND_PAD, y0 - LEGEND_PAD), GRID, 1)
    for n, name in enumerate(curves):
        y = top + LEGEND_ROW * (n + 1)
        colour = COLOURS[n % len(COLOURS)]
        cv2.line(img, (x1 - LEGEND_W + 6, y - 4), (x1 - LEGEND_W + 22, y - 4), colour, 2, cv2.LINE_AA)
        cv2.putText(img, name, (x1 - LEGEND_W + 28, y), FONT, FONT_SCALE, BLACK, 1, cv2.LINE_AA)
    return img


def plot(results: dict, path: Path) -> Path:
    """Write the curves of results (runner records) to a PNG."""
    panels = []
    if "hpatches" in results:
        recs = results["hpatches"]["pairs"]
        for kind in ("illumination", "viewpoint"):
            curves = {m: [r["corner_error"] for r in rs if r["kind"] == kind] for m, rs in recs.items()}
            if any(curves.values()):
                panels.append(_panel(f"HPatches layout: {kind}", "corner error threshold (px)", H_MAX_PX, curves))
    if "pose" in results:
        curves = {m: [r["pose_error_deg"] for r in rs] for m, rs in results["pose"]["pairs"].items()}
        panels.append(_panel("pose pairs: recall", "pose error threshold (deg)", POSE_MAX_DEG, curves))
    if not panels:
        raise ValueError("nothing to plot")
    path = Path(path)
    if not cv2.imwrite(str(path), np.hstack(panels)):
        raise OSError(f"could not write {path}")
    return path


def main(argv=None) -> int:
    """Redraw the curves of a results.json: ``python -m tools.eval.plot RESULTS_JSON OUT_PNG``."""
    import argparse
    import json
    p = argparse.ArgumentParser(description=main.__doc__)
    p.add_argument("results", type=Path)
    p.add_argument("png", type=Path)
    args = p.parse_args(argv)
    plot(json.loads(args.results.read_text()), args.png)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
