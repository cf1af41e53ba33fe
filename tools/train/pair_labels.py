"""Pair-consistent keypoint labels: homographic adaptation over a training pair.

The teacher's heatmap of each view is averaged with the other view's heatmap
warped into it (SuperPoint's homographic adaptation, with the pair's own exact
homography as the one warp). A teacher keypoint that the other view does not
repeat loses half its mass and can fall under the label threshold, so the
keypoint NLL learns repeatable points rather than the teacher's noise.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

#: Weight of a view's own heatmap in the average (the partner gets the rest).
OWN_WEIGHT = 0.5


def warp_heatmap(hm: torch.Tensor, h_dst_to_src: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Sample B x 1 x S x S heatmaps at H p for every pixel p of the destination view.

    Pixel centres are integer coordinates, as in `homography.warp` (OpenCV).
    Returns the warped maps and where H p falls inside the source (B x 1 x S x S).
    """
    b, _, hh, ww = hm.shape
    ys, xs = torch.meshgrid(torch.arange(hh, dtype=hm.dtype), torch.arange(ww, dtype=hm.dtype),
                            indexing="ij")
    p = torch.stack([xs, ys, torch.ones_like(xs)], dim=-1).reshape(1, -1, 3)
    q = p @ h_dst_to_src.to(hm.dtype).transpose(1, 2)
    w = q[..., 2:]
    ok_w = w.abs() > torch.finfo(hm.dtype).eps
    q = q[..., :2] / torch.where(ok_w, w, torch.ones_like(w))
    inside = ok_w[..., 0] & (q[..., 0] >= 0) & (q[..., 0] <= ww - 1) & (q[..., 1] >= 0) & (q[..., 1] <= hh - 1)
    grid = torch.stack([2 * q[..., 0] / (ww - 1) - 1, 2 * q[..., 1] / (hh - 1) - 1], dim=-1)
    grid = torch.where(inside[..., None], grid, torch.zeros_like(grid)).reshape(b, hh, ww, 2)
    warped = F.grid_sample(hm, grid, mode="bilinear", padding_mode="zeros", align_corners=True)
    inside = inside.reshape(b, 1, hh, ww)
    return torch.where(inside, warped, torch.zeros_like(warped)), inside


def adapt_pairs(hm: torch.Tensor, h_1to2: torch.Tensor, total_pairs: int) -> torch.Tensor:
    """Pair-averaged heatmaps in model order (all first views, then all second).

    `hm` is 2N x 1 x S x S for N = `total_pairs`; the first `len(h_1to2)` pairs
    have the homographies `h_1to2` (K x 3 x 3). The other pairs, and pixels
    that the partner view does not see, keep their own heatmap.
    """
    k = h_1to2.shape[0]
    if k == 0:
        return hm
    out = hm.clone()
    first, second = hm[:k], hm[total_pairs:total_pairs + k]
    h = h_1to2.to(hm.dtype)
    into1, ok1 = warp_heatmap(second, h)
    into2, ok2 = warp_heatmap(first, torch.linalg.inv(h))
    out[:k] = torch.where(ok1, OWN_WEIGHT * first + (1 - OWN_WEIGHT) * into1, first)
    out[total_pairs:total_pairs + k] = torch.where(ok2, OWN_WEIGHT * second + (1 - OWN_WEIGHT) * into2, second)
    return out
