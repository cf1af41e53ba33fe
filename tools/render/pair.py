"""One-call rendered training pairs: images, depth, correspondences, normal labels, cell matches.

Normal labels come from the rendered depth through
`tools.render.normals.normals_from_depth` (MODEL.md section 6), the same
function a user applies to their own depth maps. This formula mixes depth
units and pixels, so its normals depend on the scale of the depth: on metric
depth it makes most surfaces look fronto-parallel. `label_input="log"` feeds
it (f / 2) log Z instead, whose finite differences equal those of the true
normal at the principal point (Z ~ f / 2 locally); `surface.geometric_normals`
gives the exact normals of the rendered rectangles for comparison.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import DEFAULT_SIZE, PoseConfig, random_pose_pair
from .correspond import correspondences
from .raycast import render_layers, to_uint8
from .scenes import Scene, SceneConfig, random_scene
from .textures import Texture

#: Side of a descriptor / keypoint cell in pixels (1/8 resolution).
CELL = 8
#: Default smallest share of view-0 pixels that must be visible in view 1.
MIN_OVERLAP = 0.25
#: Draws of a scene + poses before the best pair so far is returned.
MAX_TRIES = 10


@dataclass
class RenderedPair:
    """Two rendered views and their exact geometry.

    image0/1: uint8 H x W; depth0/1: float32 camera z (inf = background);
    k: 3x3; t0/t1: world -> camera; xy01 / valid01: view 0 -> view 1 (and
    xy10 / valid10 back); normals0/1: 3 x H x W labels with masks nvalid0/1;
    quad0/1: visible-rectangle maps of `scene` (for `surface.geometric_normals`).
    """

    image0: np.ndarray
    image1: np.ndarray
    depth0: np.ndarray
    depth1: np.ndarray
    k: np.ndarray
    t0: np.ndarray
    t1: np.ndarray
    xy01: np.ndarray
    valid01: np.ndarray
    xy10: np.ndarray
    valid10: np.ndarray
    normals0: np.ndarray
    nvalid0: np.ndarray
    normals1: np.ndarray
    nvalid1: np.ndarray
    quad0: np.ndarray
    quad1: np.ndarray
    scene: Scene

    @property
    def overlap(self) -> float:
        """Share of view-0 pixels visible in view 1."""
        return float(self.valid01.mean())


#: Inputs of the finite-difference normal labels (`normal_labels`).
LABEL_INPUTS = ("depth", "log")


def normal_labels(depth: np.ndarray, depth_scale: float = 1.0, label_input: str = "depth",
                  focal: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals 3 x H x W and mask from `tools.render.normals.normals_from_depth`.

    label_input "depth": of `depth * depth_scale`; "log": of
    `(focal / 2) * log(depth)` (non-positive / non-finite depth stays invalid).

    Raises:
        ValueError: unknown `label_input`.
    """
    from tools.render.normals import normals_from_depth

    if label_input not in LABEL_INPUTS:
        raise ValueError(f"label_input must be one of {LABEL_INPUTS}, got {label_input!r}")
    z = np.asarray(depth, np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        if label_input == "log":
            z = np.where(np.isfinite(z) & (z > 0), 0.5 * focal * np.log(z), np.nan)
            # normals_from_depth needs values > 0: shift (differences are unchanged).
            finite = np.isfinite(z)
            if finite.any():
                z = z - z[finite].min() + 1.0
        else:
            z = z * depth_scale
        return normals_from_depth(z)


def random_pair(rng: np.random.Generator, textures: list[Texture],
                size: tuple[int, int] = DEFAULT_SIZE, min_overlap: float = MIN_OVERLAP,
                supersample: int = 1, depth_scale: float = 1.0, label_input: str = "depth",
                scene_cfg: SceneConfig = SceneConfig(),
                pose_cfg: PoseConfig = PoseConfig()) -> RenderedPair:
    """Render a random scene from a random pose pair with at least `min_overlap`.

    After `MAX_TRIES` draws the pair with the largest overlap is returned.
    Normal labels: `normal_labels(depth, depth_scale, label_input, fx)`.

    Raises:
        ValueError: no textures, a bad size / supersample, or unknown label_input.
    """
    if label_input not in LABEL_INPUTS:
        raise ValueError(f"label_input must be one of {LABEL_INPUTS}, got {label_input!r}")
    best = None
    for _ in range(MAX_TRIES):
        scene = random_scene(rng, textures, scene_cfg)
        k, t0, t1 = random_pose_pair(rng, scene, size, pose_cfg)
        l0 = render_layers(scene, k, t0, size, supersample)
        l1 = render_layers(scene, k, t1, size, supersample)
        xy01, v01 = correspondences(l0.depth, k, t0, t1, l1.depth)
        cand = (scene, l0, l1, k, t0, t1, xy01, v01)
        if best is None or v01.mean() > best[-1].mean():
            best = cand
        if v01.mean() >= min_overlap:
            break
    scene, l0, l1, k, t0, t1, xy01, v01 = best
    d0, d1 = l0.depth, l1.depth
    xy10, v10 = correspondences(d1, k, t1, t0, d0)
    n0, m0 = normal_labels(d0, depth_scale, label_input, k[0, 0])
    n1, m1 = normal_labels(d1, depth_scale, label_input, k[0, 0])
    return RenderedPair(to_uint8(l0.image), to_uint8(l1.image), d0, d1, k, t0, t1,
                        xy01, v01, xy10, v10, n0, m0, n1, m1, l0.quad, l1.quad, scene)


def _cells_of(xy: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Row-major 1/8 cell index of pixel positions, and whether they are inside."""
    nh, nw = shape[0] // CELL, shape[1] // CELL
    with np.errstate(invalid="ignore"):
        cx = np.floor((xy[..., 0] + 0.5) / CELL)
        cy = np.floor((xy[..., 1] + 0.5) / CELL)
        ok = np.isfinite(cx) & np.isfinite(cy) & (cx >= 0) & (cy >= 0) & (cx < nw) & (cy < nh)
    return np.where(ok, cy * nw + cx, -1).astype(np.int64), ok


def cell_matches(pair: RenderedPair) -> tuple[np.ndarray, np.ndarray]:
    """Mutual 1/8-cell correspondences (idx0, idx1), row-major cell indices.

    The pixel at the centre of a cell of view 0 (8c + 3) maps into cell j of
    view 1, and the centre pixel of j maps back into the same cell of view 0.
    """
    h0, w0 = pair.depth0.shape
    h1, w1 = pair.depth1.shape
    mid = (CELL - 1) // 2
    c0 = pair.xy01[mid::CELL, mid::CELL][: h0 // CELL, : w0 // CELL]
    v0 = pair.valid01[mid::CELL, mid::CELL][: h0 // CELL, : w0 // CELL]
    c1 = pair.xy10[mid::CELL, mid::CELL][: h1 // CELL, : w1 // CELL]
    v1 = pair.valid10[mid::CELL, mid::CELL][: h1 // CELL, : w1 // CELL]
    fwd, ok_f = _cells_of(c0, (h1, w1))
    back, ok_b = _cells_of(c1, (h0, w0))
    fwd, ok_f = fwd.ravel(), (ok_f & v0).ravel()
    back, ok_b = back.ravel(), (ok_b & v1).ravel()
    idx0 = np.nonzero(ok_f)[0]
    idx1 = fwd[idx0]
    mutual = ok_b[idx1] & (back[idx1] == idx0)
    return idx0[mutual], idx1[mutual]
