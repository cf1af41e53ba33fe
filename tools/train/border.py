"""Image borders carry no keypoints: where a keypoint may be, padded views, the border loss.

A training crop is cut from the inside of a photo, so its edge is an
arbitrary cut through content, and the teachers' score maps fire along it
(ALIKED puts 7-9 % of its labels within 1 px of a 256 px crop's edge, whose
2 px band is 3 % of the crop). The student learnt the same, and at
inference a chain of 5 x 5 NMS maxima runs along the image border.
Training crops also never show the zero padding that the pipeline adds at
the bottom and right to reach multiples of 32 (MODEL.md section 1).

- `allowed_mask`: the pixels where a keypoint may be, per image: inside its
  content (not in the padding) and at least `band` px from the content's edge;
- `pad_views`: zero rows at the bottom and columns at the right of some
  views, as the pipeline's padding, and drop the cell correspondences and
  normal labels that the padding touches;
- `border_loss`: the keypoint probability mass outside the allowed pixels,
  pushed to the rest of each cell or to "no keypoint" (binary cross-entropy
  per cell). The teacher maps are also cleared there before labelling
  (`tools.train.kpt_labels.KeypointLabeler`), so no label asks for a border
  keypoint.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from tools.liftfeat.model import SIZE_MULTIPLE
from tools.render.homography_pairs import PairBatch

#: Cell side and the "no keypoint" channel of the 65-way logits.
CELL = 8
NO_KEYPOINT = 64
#: Default band (px) without keypoints along the border: the runtime's own border margin.
BORDER_BAND = 4
#: Most zero rows or columns the pipeline pads an image with.
MAX_PAD = SIZE_MULTIPLE - 1
#: Stream of the padding draws in the per-step generator (apart from the pair draws).
PAD_STREAM = 7919


def pad_rng(seed: int, step: int) -> np.random.Generator:
    """Generator of the padding draws of one step: a pure function of (seed, step)."""
    return np.random.default_rng([seed, step, PAD_STREAM])


def allowed_mask(content_hw: list[tuple[int, int]], side_hw: tuple[int, int], band: int) -> torch.Tensor:
    """N x 1 x H x W bool: pixels inside each image's content and `band` px or more from its edge.

    `content_hw[i]` is the (height, width) of image i's content at the top
    left of the H x W input (the rest is padding). A pixel (x, y) is allowed
    when min(x, y, w - 1 - x, h - 1 - y) >= band.

    Raises:
        ValueError: `band` is negative or a content size exceeds the input.
    """
    if band < 0:
        raise ValueError(f"band must be >= 0, got {band}")
    hh, ww = side_hw
    ys = torch.arange(hh)[:, None]
    xs = torch.arange(ww)[None, :]
    masks = []
    for h, w in content_hw:
        if not (0 < h <= hh and 0 < w <= ww):
            raise ValueError(f"content {h}x{w} does not fit the {hh}x{ww} input")
        masks.append((ys >= band) & (xs >= band) & (ys <= h - 1 - band) & (xs <= w - 1 - band))
    return torch.stack(masks)[:, None]


def _pixels_to_cells(m: torch.Tensor) -> torch.Tensor:
    """B x 1 x 8h x 8w -> B x 64 x h x w (channel dy * 8 + dx, as the logits)."""
    return F.pixel_unshuffle(m, CELL)


def border_loss(logits: torch.Tensor, allowed: torch.Tensor) -> torch.Tensor:
    """Mean -log(1 - m) over the cells with a forbidden pixel, m = their probability mass there.

    `logits` is B x 65 x h x w, `allowed` B x 1 x 8h x 8w (`allowed_mask`).
    1 - m is the mass on the cell's allowed pixels and on "no keypoint",
    computed as a log-sum-exp of the log-softmax for stability. 0 when every
    pixel is allowed.
    """
    ok = _pixels_to_cells(allowed.to(torch.bool))
    banned_cell = ~ok.all(dim=1)
    if not bool(banned_cell.any()):
        return logits.sum() * 0.0
    log_p = F.log_softmax(logits, dim=1)
    keep = torch.cat([ok, torch.ones_like(ok[:, :1])], dim=1)
    log_rest = torch.logsumexp(log_p.masked_fill(~keep, float("-inf")), dim=1)
    return -log_rest[banned_cell].mean()


def _cells_inside(h: int, w: int, side_hw: tuple[int, int]) -> torch.Tensor:
    """Row-major bool over the cells of the input: the cell lies wholly inside h x w content."""
    n_y, n_x = side_hw[0] // CELL, side_hw[1] // CELL
    cy = torch.arange(n_y)[:, None]
    cx = torch.arange(n_x)[None, :]
    return ((cy + 1) * CELL <= h) & ((cx + 1) * CELL <= w)


def pad_views(batch: PairBatch, rng: np.random.Generator, share: float,
              max_pad: int = MAX_PAD) -> tuple[PairBatch, list[tuple[int, int]]]:
    """Zero-pad some views as the pipeline pads an image; returns the batch and every image's content size.

    Each view (all first views, then all second, the model's order) is
    padded with probability `share`: 0..`max_pad` zero rows at the bottom and
    0..`max_pad` zero columns at the right of its S x S input. Cell pairs with
    a cell not wholly inside its view's content are dropped, and normal
    labels in the padding become invalid. `share` 0 returns the batch as it
    is, with full content sizes.
    """
    b, _, hh, ww = batch.img1.shape
    content = [(hh, ww)] * (2 * b)
    if share <= 0.0:
        return batch, content
    img = torch.cat([batch.img1, batch.img2]).clone()
    valid = batch.normal_valid.clone() if batch.normal_valid is not None else None
    for i in range(2 * b):
        if rng.random() >= share:
            continue
        ph, pw = (int(v) for v in rng.integers(0, max_pad + 1, size=2))
        h, w = hh - ph, ww - pw
        content[i] = (h, w)
        img[i, :, h:, :] = 0.0
        img[i, :, :, w:] = 0.0
        if valid is not None:
            valid[i, h:, :] = False
            valid[i, :, w:] = False
    idx1, idx2 = [], []
    for k, (i1, i2) in enumerate(zip(batch.idx1, batch.idx2)):
        in1 = _cells_inside(*content[k], (hh, ww)).reshape(-1)
        in2 = _cells_inside(*content[b + k], (hh, ww)).reshape(-1)
        keep = in1[i1] & in2[i2]
        idx1.append(i1[keep])
        idx2.append(i2[keep])
    out = PairBatch(img[:b], img[b:], idx1, idx2, batch.normals, valid, batch.h_1to2)
    return out, content
