"""Analytic ray casting of a scene: exact z-depth, mip-mapped textures, Lambertian shading.

Every (sub)pixel ray is intersected in closed form with the plane of each
rectangle, restricted to the rectangle's projected bounding box; a z-buffer
keeps the nearest hit. Depth is the camera z coordinate of the hit (not the
ray length), exact at pixel centres. Texture lookups are trilinear with the
level of detail from the analytic texel footprint of one (sub)pixel step;
`supersample` (odd) additionally averages s x s sub-pixels to smooth edges,
while the depth stays the one of the centre sub-pixel = the pixel centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scenes import Scene
from .textures import PIXEL_MAX, sample

#: Hits closer than this (metres, camera z) are ignored.
NEAR = 1e-3
#: A rectangle whose plane passes closer than this to the camera centre is edge-on.
EDGE_ON = 1e-9
#: Largest image side accepted (pixels, before supersampling).
MAX_SIDE = 8192
#: Largest number of (sub)pixel rays of one render.
MAX_RAYS = 1 << 24


@dataclass
class Layers:
    """Per-pixel render outputs at the requested size.

    image: float32 H x W in [0, 1]; depth: float32 H x W camera z (inf where
    nothing is hit); quad: int32 H x W index of the visible rectangle (-1 =
    background), both taken at the pixel centres.
    """

    image: np.ndarray
    depth: np.ndarray
    quad: np.ndarray


def _check(k: np.ndarray, t: np.ndarray, size: tuple[int, int], supersample: int) -> None:
    if k.shape != (3, 3) or t.shape != (4, 4):
        raise ValueError(f"K must be 3x3 and T 4x4, got {k.shape} and {t.shape}")
    if not (np.all(np.isfinite(k)) and np.all(np.isfinite(t))):
        raise ValueError("K and T must be finite")
    if k[0, 0] <= 0 or k[1, 1] <= 0 or k[0, 1] != 0 or np.any(k[2] != [0, 0, 1]):
        raise ValueError("K must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0")
    w, h = size
    if not (0 < w <= MAX_SIDE and 0 < h <= MAX_SIDE):
        raise ValueError(f"size must be (width, height) in 1..{MAX_SIDE}, got {size}")
    if supersample < 1 or supersample % 2 == 0:
        raise ValueError(f"supersample must be odd and >= 1, got {supersample}")
    if w * h * supersample ** 2 > MAX_RAYS:
        raise ValueError(f"{w}x{h} with supersample {supersample} exceeds {MAX_RAYS} rays")


def _check_scene(scene: Scene) -> None:
    if any(not 0 <= q.texture < len(scene.textures) for q in scene.quads):
        raise ValueError("a rectangle refers to a texture the scene does not have")
    values = np.array([*np.ravel(scene.light), scene.ambient, scene.background], np.float64)
    if not np.all(np.isfinite(values)) or not 0 <= scene.ambient <= 1:
        raise ValueError("scene light, ambient (0..1) and background must be finite")


def _rays(k: np.ndarray, n: int, axis: int, s: int) -> np.ndarray:
    """Normalised ray coordinate (x/z or y/z) of the n * s sub-pixel centres along an axis."""
    offs = (np.arange(s) - (s - 1) / 2.0) / s
    px = (np.arange(n)[:, None] + offs[None, :]).ravel()
    return (px - k[axis, 2]) / k[axis, axis]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (np.cross is slow for single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _plane_coords(o, eu, ev, x, y):
    """Camera z and rectangle coordinates (a, b) of the rays (x, y, 1) hitting a plane."""
    n = _cross(eu, ev)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = (n @ o) / (n[0] * x + n[1] * y + n[2])
        a = (z * (eu[0] * x + eu[1] * y + eu[2]) - o @ eu) / (eu @ eu)
        b = (z * (ev[0] * x + ev[1] * y + ev[2]) - o @ ev) / (ev @ ev)
    return z, a, b


def _visit(o, eu, ev, x, y, zw, iw, qi) -> None:
    """Z-buffer one rectangle into the window views `zw` / `iw` (rays x: cols, y: rows).

    The per-ray terms are split into a column part and a row part so that
    each full-window array costs one broadcast add.
    """
    n = _cross(eu, ev)
    inv_u, inv_v = 1.0 / (eu @ eu), 1.0 / (ev @ ev)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = (n @ o) / ((n[0] * x + n[2])[None, :] + (n[1] * y)[:, None])
        a = z * ((eu[0] * inv_u * x + eu[2] * inv_u)[None, :] + (eu[1] * inv_u * y)[:, None])
        a -= (o @ eu) * inv_u
        hit = (z > NEAR) & (z < zw) & (a >= 0) & (a <= 1)
        b = z * ((ev[0] * inv_v * x + ev[2] * inv_v)[None, :] + (ev[1] * inv_v * y)[:, None])
        b -= (o @ ev) * inv_v
    hit &= (b >= 0) & (b <= 1)
    zw[hit] = z[hit]
    iw[hit] = qi


def _window(corners: np.ndarray, xs: np.ndarray, ys: np.ndarray):
    """Index ranges (r0, r1, c0, c1) covering the projection of the corners, or None."""
    z = corners[:, 2]
    if np.all(z <= NEAR):
        return None
    if np.any(z <= NEAR):
        return 0, len(ys), 0, len(xs)
    px, py = corners[:, 0] / z, corners[:, 1] / z
    c0 = max(int(np.searchsorted(xs, px.min())) - 1, 0)
    c1 = min(int(np.searchsorted(xs, px.max())) + 1, len(xs))
    r0 = max(int(np.searchsorted(ys, py.min())) - 1, 0)
    r1 = min(int(np.searchsorted(ys, py.max())) + 1, len(ys))
    if c0 >= c1 or r0 >= r1:
        return None
    return r0, r1, c0, c1


def _camera_quads(scene: Scene, t: np.ndarray):
    r, tr = t[:3, :3], t[:3, 3]
    for q in scene.quads:
        yield r @ q.origin + tr, r @ q.edge_u, r @ q.edge_v


def render_layers(scene: Scene, k: np.ndarray, t: np.ndarray, size: tuple[int, int],
                  supersample: int = 1) -> Layers:
    """Image, depth and visible-rectangle index of `scene` seen by (K, T) at `size` = (w, h).

    Raises:
        ValueError: malformed K / T / size / supersample (see `render`), or a
            scene with a missing texture or non-finite light / ambient / background.
    """
    k = np.asarray(k, np.float64)
    t = np.asarray(t, np.float64)
    _check(k, t, size, supersample)
    _check_scene(scene)
    w, h = int(size[0]), int(size[1])
    s = int(supersample)
    xs, ys = _rays(k, w, 0, s), _rays(k, h, 1, s)
    zbuf = np.full((h * s, w * s), np.inf)
    ids = np.full((h * s, w * s), -1, np.int32)
    cams = list(_camera_quads(scene, t))
    for qi, (o, eu, ev) in enumerate(cams):
        if abs(_cross(eu, ev) @ o) < EDGE_ON:
            continue
        win = _window(np.stack([o, o + eu, o + eu + ev, o + ev]), xs, ys)
        if win is None:
            continue
        r0, r1, c0, c1 = win
        _visit(o, eu, ev, xs[c0:c1], ys[r0:r1], zbuf[r0:r1, c0:c1], ids[r0:r1, c0:c1], qi)
    img = _shade(scene, t, cams, ids, xs, ys, k, s)
    mid = s // 2
    image = img.reshape(h, s, w, s).mean(axis=(1, 3))
    depth = zbuf.reshape(h, s, w, s)[:, mid, :, mid].astype(np.float32)
    quad = ids.reshape(h, s, w, s)[:, mid, :, mid]
    return Layers(image.astype(np.float32), depth, quad)


def _shade(scene, t, cams, ids, xs, ys, k, s) -> np.ndarray:
    """Gray value of every sub-pixel: texture x shading, background where nothing is hit."""
    hs, ws = ids.shape
    flat = ids.ravel()
    img = np.full(flat.shape, scene.background, np.float32)
    order = np.argsort(flat, kind="stable")
    counts = np.bincount(flat + 1, minlength=len(cams) + 1)
    starts = np.concatenate([[0], np.cumsum(counts)])
    dx, dy = 1.0 / (k[0, 0] * s), 1.0 / (k[1, 1] * s)
    for qi, (o, eu, ev) in enumerate(cams):
        pix = order[starts[qi + 1]:starts[qi + 2]]
        if len(pix) == 0:
            continue
        x, y = xs[pix % ws], ys[pix // ws]
        quad = scene.quads[qi]
        x0, y0, tw, th = quad.tex_rect
        _, a, b = _plane_coords(o, eu, ev, x, y)
        _, au, bu = _plane_coords(o, eu, ev, x + dx, y)
        _, av, bv = _plane_coords(o, eu, ev, x, y + dy)
        foot = np.maximum(np.hypot((au - a) * tw, (bu - b) * th),
                          np.hypot((av - a) * tw, (bv - b) * th))
        tex = scene.textures[quad.texture]
        shade = scene.ambient + (1.0 - scene.ambient) * abs(float(quad.normal @ scene.light))
        img[pix] = sample(tex, x0 + a * tw, y0 + b * th, foot) * shade
    return img.reshape(hs, ws)


def render(scene: Scene, k: np.ndarray, t: np.ndarray, size: tuple[int, int],
           supersample: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(image, depth) of `scene` from the camera (K, T) at `size` = (width, height).

    image: uint8 H x W gray; depth: float32 H x W camera z in scene units,
    inf for background. T is the world -> camera pose (camera.py).

    Raises:
        ValueError: K not [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0,
            T not a finite 4x4, size outside 1..MAX_SIDE, supersample even or < 1,
            more than MAX_RAYS rays, or a malformed scene (see `render_layers`).
    """
    layers = render_layers(scene, k, t, size, supersample)
    return to_uint8(layers.image), layers.depth


def to_uint8(image: np.ndarray) -> np.ndarray:
    """A [0, 1] float image as rounded uint8."""
    return np.clip(np.rint(image * PIXEL_MAX), 0, PIXEL_MAX).astype(np.uint8)
