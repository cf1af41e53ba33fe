"""Exact camera-frame surface normals of a render, from its visible-rectangle map.

Orientation follows the finite-difference labels of MODEL.md section 6
(n = (-dZ/du, -dZ/dv, 1) / ||.||): the normal points away from the camera
(n_z > 0 for a surface facing it), OpenCV camera axes.
"""

from __future__ import annotations

import numpy as np

from .scenes import Scene


def geometric_normals(scene: Scene, t: np.ndarray, quad: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """(normals 3 x H x W float32, valid H x W): normal of the rectangle seen at each pixel.

    `t` is the world -> camera pose of the render and `quad` its
    `Layers.quad` map (-1 = background, invalid, normal 0).

    Raises:
        ValueError: `quad` is not 2-D or holds an index outside the scene.
    """
    q = np.asarray(quad)
    if q.ndim != 2:
        raise ValueError(f"quad map must be H x W, got {q.shape}")
    if q.size and (q.max() >= len(scene.quads) or q.min() < -1):
        raise ValueError("quad map holds indices outside the scene")
    r = np.asarray(t, np.float64)[:3, :3]
    table = np.zeros((len(scene.quads) + 1, 3))
    for i, qd in enumerate(scene.quads):
        n = r @ qd.normal
        # A visible face has the camera on its front side: flip to point away.
        o = r @ qd.origin + np.asarray(t, np.float64)[:3, 3]
        table[i + 1] = n if n @ o > 0 else -n
    normals = table[q + 1].transpose(2, 0, 1).astype(np.float32)
    return normals, q >= 0
