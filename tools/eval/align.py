"""Homography-guided patch alignment of matches (the Python twin of the Rust
`liftfeat::geometry::refine_homography_by_alignment`).

Each match's view-1 point is looked for in view 2 near where a first
homography puts it: view 1 is warped by that homography and its patch
around the prediction is slid over view 2, scored by zero-mean normalised
cross-correlation, with a parabola per axis for the sub-pixel position. The
homography is then estimated again from the points that aligned.
`align` alone is the translation-only form (no homography, any pair);
`aligned_matches` keeps the matches it aligns (the Rust
`geometry::align_matches` + `aligned_pairs`, as `vo --align` uses them).
"""

from __future__ import annotations

import cv2
import numpy as np

from tools.render.homography import apply_h

from .estimators import homography_params

#: Half side of the aligned patch (pixels): an 11 x 11 patch.
RADIUS = 5
#: Whole-pixel search range around the start position (pixels).
SEARCH = 3
#: Matches whose best correlation is below this keep their position.
MIN_NCC = 0.6
#: Fewest aligned points that give a homography.
MIN_POINTS = 4
#: Fewest aligned matches used for a pose instead of all (the Rust
#: `vo::MIN_ALIGNED_MATCHES`, the essential matrix's minimal sample).
MIN_ALIGNED_MATCHES = 5


def parabola_vertex(lo: float, mid: float, hi: float) -> float:
    """Offset of the vertex of the parabola through (-1, lo), (0, mid), (1, hi), in [-0.5, 0.5]."""
    den = lo - 2.0 * mid + hi
    if den >= 0.0:
        return 0.0
    return float(np.clip(0.5 * (lo - hi) / den, -0.5, 0.5))


def align(template_img: np.ndarray, centre_t: np.ndarray, search_img: np.ndarray, centre_s: np.ndarray,
          **kw) -> np.ndarray:
    """`find`, or `centre_s` unchanged where it finds nothing."""
    found = find(template_img, centre_t, search_img, centre_s, **kw)
    return centre_s if found is None else found


def find(template_img: np.ndarray, centre_t: np.ndarray, search_img: np.ndarray, centre_s: np.ndarray,
         radius: int = RADIUS, search: int = SEARCH, min_ncc: float = MIN_NCC) -> np.ndarray | None:
    """Where the patch of `template_img` around `centre_t` lies in `search_img`, near `centre_s`.

    Returns the sub-pixel position in `search_img`, or None when a window
    leaves an image, the correlation is flat or below `min_ncc`, or the best
    offset is at the edge of the search.
    """
    xt, yt = np.rint(centre_t).astype(int)
    xs, ys = np.rint(centre_s).astype(int)
    h_t, w_t = template_img.shape[:2]
    h_s, w_s = search_img.shape[:2]
    reach = radius + search
    if not (radius <= xt < w_t - radius and radius <= yt < h_t - radius
            and reach <= xs < w_s - reach and reach <= ys < h_s - reach):
        return None
    tpl = template_img[yt - radius:yt + radius + 1, xt - radius:xt + radius + 1]
    if tpl.std() < 1e-3:
        return None
    win = search_img[ys - reach:ys + reach + 1, xs - reach:xs + reach + 1]
    score = cv2.matchTemplate(win, tpl, cv2.TM_CCOEFF_NORMED)
    dy, dx = np.unravel_index(int(np.argmax(score)), score.shape)
    best = score[dy, dx]
    if best < min_ncc or dy in (0, score.shape[0] - 1) or dx in (0, score.shape[1] - 1):
        return None
    sx = parabola_vertex(score[dy, dx - 1], best, score[dy, dx + 1])
    sy = parabola_vertex(score[dy - 1, dx], best, score[dy + 1, dx])
    # The template's own sub-pixel offset from its whole-pixel centre carries over.
    offset = np.asarray(centre_t, np.float64) - np.array([xt, yt], np.float64)
    return np.array([xs + dx - search + sx, ys + dy - search + sy], np.float64) + offset


def refine_ncc(img1: np.ndarray, img2: np.ndarray, p1: np.ndarray, p2: np.ndarray, **kw) -> np.ndarray:
    """Each p2 moved to where img1's patch around its p1 fits best (translation only)."""
    a, b = img1.astype(np.float32), img2.astype(np.float32)
    return np.array([align(a, u, b, v, **kw) for u, v in zip(p1, p2)]).reshape(-1, 2)


def _gray_f32(img: np.ndarray) -> np.ndarray:
    g = img if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    return g.astype(np.float32)


def aligned_matches(img1: np.ndarray, img2: np.ndarray, p1: np.ndarray, p2: np.ndarray,
                    **kw) -> tuple[np.ndarray, np.ndarray]:
    """The matches whose p2 aligned (translation only), at their aligned
    positions; all matches, unchanged, when fewer than MIN_ALIGNED_MATCHES align."""
    p1, p2 = np.asarray(p1, np.float64).reshape(-1, 2), np.asarray(p2, np.float64).reshape(-1, 2)
    a, b = _gray_f32(img1), _gray_f32(img2)
    found = [find(a, u, b, v, **kw) for u, v in zip(p1, p2)]
    ok = np.array([f is not None for f in found], bool)
    if ok.sum() < MIN_ALIGNED_MATCHES:
        return p1, p2
    return p1[ok], np.array([f for f in found if f is not None]).reshape(-1, 2)


def refine_guided(img1: np.ndarray, img2: np.ndarray, p1: np.ndarray, p2: np.ndarray,
                  h_est: np.ndarray, **kw) -> tuple[np.ndarray, np.ndarray]:
    """Each p2 re-aligned at H_est p1 in view 1 warped into view 2 by `h_est`.

    Returns the positions and which of them aligned: a point that did not
    stays at its prediction, which would only vote for `h_est` again.
    """
    h, w = img2.shape[:2]
    warped = cv2.warpPerspective(img1.astype(np.float32), h_est, (w, h), flags=cv2.INTER_LINEAR)
    pred = apply_h(h_est, p1)
    b = img2.astype(np.float32)
    q = np.array([align(warped, c, b, c, **kw) for c in pred]).reshape(-1, 2)
    return q, ~np.all(q == pred, axis=1)


def guided_homography(img1, img2, p1, p2, h_est, seed: int, threshold_px: float, **kw):
    """Refined matches and the homography re-estimated (USAC_MAGSAC at
    `threshold_px`, estimator seed `seed`) from those that aligned; `h_est`
    where fewer than MIN_POINTS align."""
    q, ok = refine_guided(img1, img2, p1, p2, h_est, **kw)
    if ok.sum() < MIN_POINTS:
        return q, h_est
    h_new = cv2.findHomography(p1[ok], q[ok], homography_params(threshold_px, seed))[0]
    return q, h_est if h_new is None else h_new
