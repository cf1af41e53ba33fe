"""Random crop homographies and the exact 1/8-cell correspondence they induce.

Conventions: integer pixel coordinates are pixel centres (OpenCV). A crop is
defined by a homography H that maps crop pixels to source pixels, so
crop(p) = source(H p) (`cv2.warpPerspective` with `WARP_INVERSE_MAP`).
Cell (cy, cx) of the 1/8 grid covers pixels 8*cy .. 8*cy+7; its centre is
8*c + 3.5.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

#: Side of a descriptor / keypoint cell in pixels (1/8 resolution).
CELL = 8
#: Centre offset of a cell in pixel coordinates.
CELL_CENTRE = (CELL - 1) / 2.0
#: Attempts at drawing a crop window that lies inside the source image.
MAX_TRIES = 20


@dataclass(frozen=True)
class WarpConfig:
    """Ranges of the random geometric augmentation of a pair."""

    #: Max in-plane rotation of the first crop (degrees).
    rot1_deg: float = 10.0
    #: Max relative rotation between the two views (degrees).
    rot_deg: float = 25.0
    #: Relative scale range (log-uniform), second view vs first.
    scale_min: float = 0.7
    scale_max: float = 1.4
    #: Max corner displacement of the perspective part, fraction of the crop side.
    perspective: float = 0.15
    #: Max relative translation, fraction of the crop side.
    shift: float = 0.1
    #: Largest source pixels per crop pixel of the first view (downscaling).
    zoom_out_max: float = 3.0


def _translate(tx: float, ty: float) -> np.ndarray:
    return np.array([[1.0, 0.0, tx], [0.0, 1.0, ty], [0.0, 0.0, 1.0]])


def _rot_scale(angle_rad: float, scale: float) -> np.ndarray:
    c, s = np.cos(angle_rad) * scale, np.sin(angle_rad) * scale
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def apply_h(h: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Map N x 2 points (x, y) through a 3x3 homography."""
    ph = np.concatenate([pts, np.ones((len(pts), 1))], axis=1) @ h.T
    return ph[:, :2] / ph[:, 2:3]


def _corners(side: int) -> np.ndarray:
    m = -0.5
    e = side - 0.5
    return np.array([[m, m], [e, m], [e, e], [m, e]])


def sample_crop(rng: np.random.Generator, src_hw: tuple[int, int], crop: int,
                cfg: WarpConfig) -> np.ndarray:
    """Homography crop -> source for the first view: rotation, scale, position.

    The whole crop lies inside the source (zoomed in if the source is small).
    """
    h, w = src_hw
    fit = min(h, w) / (crop * 1.05)
    c = (crop - 1) / 2.0
    for _ in range(MAX_TRIES):
        angle = np.deg2rad(rng.uniform(-cfg.rot1_deg, cfg.rot1_deg))
        hi = min(cfg.zoom_out_max, fit / (abs(np.cos(angle)) + abs(np.sin(angle))))
        lo = min(1.0, hi)
        s = float(np.exp(rng.uniform(np.log(lo), np.log(hi)))) if hi > lo else hi
        a = _rot_scale(angle, s) @ _translate(-c, -c)
        box = apply_h(a, _corners(crop))
        span_x = (w - 0.5) - (box[:, 0].max() - box[:, 0].min()) - (-0.5)
        span_y = (h - 0.5) - (box[:, 1].max() - box[:, 1].min()) - (-0.5)
        if span_x < 0 or span_y < 0:
            continue
        tx = -0.5 - box[:, 0].min() + rng.uniform(0, span_x)
        ty = -0.5 - box[:, 1].min() + rng.uniform(0, span_y)
        return _translate(tx, ty) @ a
    # Source too small for any rotation: scale the plain crop onto it.
    s = min(h, w) / crop
    return np.diag([s, s, 1.0])


def sample_relative(rng: np.random.Generator, crop: int, cfg: WarpConfig) -> np.ndarray:
    """Homography view-2 pixels -> view-1 pixels: rotation, scale, shift, perspective."""
    c = (crop - 1) / 2.0
    angle = np.deg2rad(rng.uniform(-cfg.rot_deg, cfg.rot_deg))
    scale = float(np.exp(rng.uniform(np.log(cfg.scale_min), np.log(cfg.scale_max))))
    src = _corners(crop).astype(np.float32)
    jitter = rng.uniform(-cfg.perspective, cfg.perspective, size=(4, 2)) * crop
    persp = cv2.getPerspectiveTransform(src, (src + jitter).astype(np.float32))
    shift = rng.uniform(-cfg.shift, cfg.shift, size=2) * crop
    return (_translate(c + shift[0], c + shift[1]) @ _rot_scale(angle, scale)
            @ _translate(-c, -c) @ persp)


def warp(src: np.ndarray, h_crop_to_src: np.ndarray, crop: int) -> np.ndarray:
    """Render the crop: crop(p) = src(H p), bilinear, zeros outside the source."""
    return cv2.warpPerspective(src, h_crop_to_src, (crop, crop),
                               flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def cell_centres(side: int) -> np.ndarray:
    """Pixel centres of all cells of a side x side image, row-major, N x 2 (x, y)."""
    n = side // CELL
    ys, xs = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    return np.stack([xs.ravel(), ys.ravel()], axis=1) * CELL + CELL_CENTRE


def _cell_index(pts: np.ndarray, side: int) -> tuple[np.ndarray, np.ndarray]:
    """Row-major cell index of points and whether they lie in the image."""
    n = side // CELL
    cx = np.floor((pts[:, 0] + 0.5) / CELL)
    cy = np.floor((pts[:, 1] + 0.5) / CELL)
    ok = np.isfinite(cx) & np.isfinite(cy) & (cx >= 0) & (cy >= 0) & (cx < n) & (cy < n)
    idx = np.where(ok, cy * n + cx, -1).astype(np.int64)
    return idx, ok


def cell_correspondence(h_1to2: np.ndarray, side: int) -> tuple[np.ndarray, np.ndarray]:
    """Mutually consistent cell pairs of two side x side views.

    Cell i of view 1 corresponds to cell j of view 2 when the centre of i maps
    (through h_1to2) into j and the centre of j maps back into i. This makes the
    pairs one-to-one. Returns (idx1, idx2), row-major cell indices.
    """
    centres = cell_centres(side)
    fwd, ok_f = _cell_index(apply_h(h_1to2, centres), side)
    back, ok_b = _cell_index(apply_h(np.linalg.inv(h_1to2), centres), side)
    idx1 = np.nonzero(ok_f)[0]
    idx2 = fwd[idx1]
    mutual = ok_b[idx2] & (back[idx2] == idx1)
    return idx1[mutual], idx2[mutual]
