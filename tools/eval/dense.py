"""Held-out accuracy of dense 1/8-cell descriptors."""

from __future__ import annotations

import torch
import torch.nn.functional as F


def mnn_cell_accuracy(d1: torch.Tensor, d2: torch.Tensor, idx1: torch.Tensor,
                      idx2: torch.Tensor) -> float:
    """Fraction of ground-truth cell pairs recovered by mutual nearest neighbours.

    d1, d2: C x h x w descriptor maps (any norm; cosine similarity is used).
    idx1, idx2: ground-truth corresponding cells (row-major). A pair counts as
    correct when cell idx1[k]'s mutual nearest neighbour over all cells of view
    2 is exactly idx2[k].
    """
    if len(idx1) == 0:
        return 0.0
    a = F.normalize(d1.reshape(d1.shape[0], -1).t(), dim=1)
    b = F.normalize(d2.reshape(d2.shape[0], -1).t(), dim=1)
    sim = a @ b.t()
    nn12 = sim.argmax(dim=1)
    nn21 = sim.argmax(dim=0)
    mutual = nn21[nn12] == torch.arange(len(a))
    hit = (nn12[idx1] == idx2) & mutual[idx1]
    return float(hit.float().mean())
