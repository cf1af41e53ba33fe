"""Pair-consistent keypoint labels: homographic adaptation over a training pair.

The teacher's heatmap of each view is averaged with the other view's heatmap
warped into it (SuperPoint's homographic adaptation, with the pair's own exact
homography as the one warp). A teacher keypoint that the other view does not
repeat loses half its mass and can fall under the label threshold, so the
keypoint NLL learns repeatable points rather than the teacher's noise.

`repeatability_loss` asks the same of the student's own keypoint maps: each
view's cells are pulled towards the other view's map warped into it.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

#: Cell side and the "no keypoint" channel of the 65-way logits.
CELL = 8
NO_KEYPOINT = 64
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


def _cells_to_pixels(p64: torch.Tensor) -> torch.Tensor:
    """B x 64 x h x w cell probabilities -> B x 1 x 8h x 8w map (channel dy * 8 + dx)."""
    b, _, h, w = p64.shape
    return p64.reshape(b, CELL, CELL, h, w).permute(0, 3, 1, 4, 2).reshape(b, 1, h * CELL, w * CELL)


def _pixels_to_cells(m: torch.Tensor) -> torch.Tensor:
    """Inverse of `_cells_to_pixels`."""
    b, _, hh, ww = m.shape
    h, w = hh // CELL, ww // CELL
    return m.reshape(b, h, CELL, w, CELL).permute(0, 2, 4, 1, 3).reshape(b, CELL * CELL, h, w)


def repeatability_loss(logits: torch.Tensor, h_1to2: torch.Tensor, total_pairs: int) -> torch.Tensor:
    """Cross-entropy of each view's 65-way cells against the other view's warped keypoint map.

    The target of a cell is the partner's per-pixel keypoint probabilities
    sampled at the cell's 64 pixels, the rest of its mass on "no keypoint";
    targets are detached and only cells that the partner fully sees count.
    Both directions of the first `len(h_1to2)` pairs; 0 without any.
    """
    k = h_1to2.shape[0]
    if k == 0:
        return logits.sum() * 0.0
    log_p = F.log_softmax(logits, dim=1)
    pix = _cells_to_pixels(log_p[:, :NO_KEYPOINT].exp()).detach()
    h = h_1to2.to(logits.dtype)
    terms = []
    for own, other, hom in ((slice(0, k), slice(total_pairs, total_pairs + k), h),
                            (slice(total_pairs, total_pairs + k), slice(0, k), torch.linalg.inv(h))):
        warped, inside = warp_heatmap(pix[other], hom)
        t64 = _pixels_to_cells(warped)
        seen = _pixels_to_cells(inside.to(logits.dtype)).amin(dim=1)
        dust = (1 - t64.sum(dim=1, keepdim=True)).clamp(min=0)
        target = torch.cat([t64, dust], dim=1)
        target = target / target.sum(dim=1, keepdim=True).clamp(min=torch.finfo(logits.dtype).eps)
        ce = -(target * log_p[own]).sum(dim=1)
        terms.append((ce * seen).sum() / seen.sum().clamp(min=1))
    return sum(terms) / len(terms)
