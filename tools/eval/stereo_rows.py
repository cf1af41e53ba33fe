"""Row check of a rectified stereo pair, independent of any evaluated method.

    python -m tools.eval.stereo_rows [--eval-dir data/eval]

In a perfectly rectified pair a scene point lies on the same row in both
images. This module measures how the right image's rows actually sit
against the left's: on a grid of textured left-image points, each 11 x 11
patch is searched in the right image over the pair's disparity range and a
few rows up and down by zero-mean normalised cross-correlation, with a
parabola for the sub-pixel row. A robust line fit of the row shift against
the left row gives the right camera's vertical scale and offset:

    y_right - y_left = offset + scale * (y_left - cy)

which is the same as the right camera having fy' = fy * (1 + scale) and
cy' = cy + offset. The OAK-D rig of the pose evaluation measures a scale
of 0.22 % (`tools.eval.real_sets.OAKD_ROW_SCALE`), the same at every depth: with perfect
matches that alone puts the nominal-calibration pose about 3 degrees off
(the essential matrix explains it by a forward translation), so the pose
evaluation uses the corrected right camera by default
(`tools.eval.pose.stereo_pairs`, `tools.eval.real_sets.stereo_sources`).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from .align import parabola_vertex
from .pose import stereo_pairs
from .real_sets import EVAL_DIR

#: Half side of the correlated patch (pixels).
PATCH_RADIUS = 5
#: Spacing of the left-image sample grid (pixels).
GRID_STEP = 12
#: Rows searched above and below the same row (pixels).
ROW_SEARCH = 3
#: Extra disparity searched beyond the pair's range on either side (pixels).
DISPARITY_MARGIN = 4
#: Smallest accepted correlation.
MIN_NCC = 0.9
#: The second-best disparity peak must be at most this fraction of the best.
MAX_SECOND_PEAK = 0.9
#: Columns around the best disparity that count as the same peak.
PEAK_HALF_WIDTH = 2
#: Quantile of the left image's Shi-Tomasi score a grid point must reach.
CORNER_QUANTILE = 0.5
#: Residual cut of the robust fit, in median absolute deviations.
TRIM_MADS = 3.0
#: Rounds of the trimmed fit.
TRIM_ROUNDS = 5

@dataclass
class RowFit:
    """Row model of a pair (or several pairs of one rig)."""

    offset_px: float
    scale: float
    residual_mad_px: float
    points: int


def _gray(img: np.ndarray) -> np.ndarray:
    g = img if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    return g.astype(np.float32)


def row_shifts(left: np.ndarray, right: np.ndarray, disparity: tuple[float, float]) -> np.ndarray:
    """(x_left, y_left, y_right - y_left, x_left - x_right) of the grid
    points that correlate reliably.

    `disparity` is the (min, max) of x_left - x_right over the scene.
    """
    a, b = _gray(left), _gray(right)
    h, w = a.shape
    d_lo = max(0, int(np.floor(disparity[0])) - DISPARITY_MARGIN)
    d_hi = int(np.ceil(disparity[1])) + DISPARITY_MARGIN
    r, s = PATCH_RADIUS, ROW_SEARCH
    corner = cv2.cornerMinEigenVal(a, 2 * r + 1)
    ys = np.arange(r + s + 1, h - r - s - 1, GRID_STEP)
    xs = np.arange(r + d_hi + 1, w - r - 1, GRID_STEP)
    if len(ys) == 0 or len(xs) == 0:
        return np.zeros((0, 4))
    grid_scores = corner[np.ix_(ys, xs)]
    cut = np.quantile(grid_scores, CORNER_QUANTILE)
    out = []
    for y in ys:
        for x in xs:
            if corner[y, x] <= cut:
                continue
            tpl = a[y - r:y + r + 1, x - r:x + r + 1]
            win = b[y - s - r:y + s + r + 1, x - d_hi - r:x - d_lo + r + 1]
            score = cv2.matchTemplate(win, tpl, cv2.TM_CCOEFF_NORMED)
            iy, ix = np.unravel_index(int(np.argmax(score)), score.shape)
            best = float(score[iy, ix])
            if best < MIN_NCC or iy in (0, score.shape[0] - 1) or ix in (0, score.shape[1] - 1):
                continue
            cols = score.max(axis=0).copy()
            cols[max(0, ix - PEAK_HALF_WIDTH):ix + PEAK_HALF_WIDTH + 1] = -1.0
            if cols.max() > MAX_SECOND_PEAK * best:
                continue
            dy = iy - s + parabola_vertex(score[iy - 1, ix], best, score[iy + 1, ix])
            disp = d_hi - ix + parabola_vertex(score[iy, ix + 1], best, score[iy, ix - 1])
            out.append((float(x), float(y), dy, disp))
    return np.array(out, np.float64).reshape(-1, 4)


def fit_rows(samples: np.ndarray, cy: float) -> RowFit:
    """Trimmed least-squares fit of dy = offset + scale * (y - cy) to `row_shifts` samples."""
    y, dy = samples[:, 1] - cy, samples[:, 2]
    keep = np.ones(len(y), bool)
    coef, mad = np.zeros(2), float("nan")
    for _ in range(TRIM_ROUNDS):
        if keep.sum() < 2:
            break
        coef, *_ = np.linalg.lstsq(np.c_[np.ones(keep.sum()), y[keep]], dy[keep], rcond=None)
        res = dy - (coef[0] + coef[1] * y)
        mad = float(np.median(np.abs(res[keep])))
        keep = np.abs(res) <= TRIM_MADS * max(mad, 1e-6)
    return RowFit(float(coef[0]), float(coef[1]), mad, int(keep.sum()))


def main(argv=None) -> None:
    """Measure the row model of the OAK-D rig (all pairs together) and of motorcycle."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--eval-dir", type=Path, default=EVAL_DIR)
    p.add_argument("--json", type=Path, help="write the fits here")
    args = p.parse_args(argv)
    res, oak = {}, []
    for name, a, b, k1, _k2, truth in stereo_pairs(args.eval_dir, row_corrected=False):
        rng = truth.get("disp_range")
        if rng is None:
            d = truth["disp_map"]
            d = d[np.isfinite(d)]
            rng = (float(d.min()), float(d.max()))
        samples = row_shifts(a, b, rng)
        fit = fit_rows(samples, k1[1, 2])
        res[name] = vars(fit)
        if name.startswith("oak-d"):
            oak.append(samples)
        print(f"{name:24s} offset {fit.offset_px:+.3f} px  scale {fit.scale:+.5f}  "
              f"MAD {fit.residual_mad_px:.3f} px  points {fit.points}", flush=True)
    if oak:
        k_cy = next(k1 for n, _, _, k1, _, _ in stereo_pairs(args.eval_dir, row_corrected=False)
                    if n.startswith("oak-d"))[1, 2]
        fit = fit_rows(np.concatenate(oak), k_cy)
        res["oak-d (all pairs)"] = vars(fit)
        print(f"{'oak-d (all pairs)':24s} offset {fit.offset_px:+.3f} px  scale {fit.scale:+.5f}  "
              f"MAD {fit.residual_mad_px:.3f} px  points {fit.points}")
    if args.json:
        args.json.write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
