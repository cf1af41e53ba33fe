"""Training losses: distillation from XFeat, keypoint NLL, dual-softmax.

All functions return a scalar tensor; inputs are batched B x C x h x w maps
unless stated otherwise.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

#: Logit scale of the dual-softmax: S = (X Y^T) * 0.2 (MODEL.md section 6).
DUAL_SOFTMAX_SCALE = 0.2
#: Negatives kept per positive in the keypoint NLL (1 per 32, MODEL.md section 6).
NEGATIVES_PER_POSITIVE = 1.0 / 32.0
#: Label of the "no keypoint" channel.
NO_KEYPOINT = 64


def _centred_unit(d: torch.Tensor) -> torch.Tensor:
    """Unit vectors minus their per-image mean over the cells."""
    u = F.normalize(d, dim=1)
    return u - u.mean(dim=(2, 3), keepdim=True)


def descriptor_distillation(student: torch.Tensor, teacher: torch.Tensor,
                            centred: bool = True) -> torch.Tensor:
    """Mean (1 - cosine) between student and teacher descriptors of every cell.

    With `centred` both are compared after removing their per-image mean unit
    vector: XFeat's cells share a large common component (mean pairwise cosine
    0.53 measured on the held-out pairs), and a plain cosine can be lowered by
    copying it alone without learning what tells cells apart.
    """
    if centred:
        student, teacher = _centred_unit(student), _centred_unit(teacher)
    return (1.0 - F.cosine_similarity(student, teacher, dim=1)).mean()


def keypoint_distillation(student_logits: torch.Tensor, teacher_logits: torch.Tensor) -> torch.Tensor:
    """Mean per-cell KL(teacher || student) of the 65-way distributions."""
    log_s = F.log_softmax(student_logits, dim=1)
    log_t = F.log_softmax(teacher_logits, dim=1)
    return (log_t.exp() * (log_t - log_s)).sum(dim=1).mean()


def keypoint_shape(student_logits: torch.Tensor, target: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
    """Mean KL(target || student) of the within-cell pixel distributions, over labelled cells.

    `target` is B x 64 x h x w (kpt_labels.shape_targets); the student's 64
    pixel logits are renormalised without the "no keypoint" channel, so this
    term says where in the cell, never whether.
    """
    pos = labels != NO_KEYPOINT
    if not bool(pos.any()):
        return student_logits.sum() * 0.0
    log_s = F.log_softmax(student_logits[:, :NO_KEYPOINT], dim=1)
    kl = (target * (target.clamp_min(torch.finfo(target.dtype).tiny).log() - log_s)).sum(dim=1)
    return kl[pos].mean()


def keypoint_nll(logits: torch.Tensor, labels: torch.Tensor, generator: torch.Generator,
                 neg_ratio: float = NEGATIVES_PER_POSITIVE) -> torch.Tensor:
    """NLL of 65-way cell labels: all positive cells plus a random subset of negatives.

    `labels` is B x h x w (0..63 = keypoint offset, 64 = none). At least one
    negative is kept when there is any.
    """
    log_p = F.log_softmax(logits, dim=1).permute(0, 2, 3, 1).reshape(-1, logits.shape[1])
    lab = labels.reshape(-1)
    pos = torch.nonzero(lab != NO_KEYPOINT).squeeze(1)
    neg = torch.nonzero(lab == NO_KEYPOINT).squeeze(1)
    if len(neg) > 0:
        keep = max(1, int(round(len(pos) * neg_ratio)))
        neg = neg[torch.randperm(len(neg), generator=generator)[:keep]]
    sel = torch.cat([pos, neg])
    if len(sel) == 0:
        return logits.sum() * 0.0
    return F.nll_loss(log_p[sel], lab[sel])


def dual_softmax(x: torch.Tensor, y: torch.Tensor, scale: float = DUAL_SOFTMAX_SCALE) -> torch.Tensor:
    """Dual-softmax NLL of matched rows: x[i] matches y[i] (both N x C).

    S = (x y^T) * scale; the loss is the mean NLL of the diagonal in the row and
    in the column log-softmax (their sum, as the reference).
    """
    if len(x) == 0:
        return x.sum() * 0.0
    s = (x @ y.t()) * scale
    target = torch.arange(len(x), device=x.device)
    return F.cross_entropy(s, target) + F.cross_entropy(s.t(), target)


def cells(desc_map: torch.Tensor) -> torch.Tensor:
    """B x C x h x w -> B x (h*w) x C, row-major cells."""
    b, c, h, w = desc_map.shape
    return desc_map.reshape(b, c, h * w).transpose(1, 2)


def pair_descriptor_loss(cells1: torch.Tensor, cells2: torch.Tensor,
                         idx1: list[torch.Tensor], idx2: list[torch.Tensor]) -> torch.Tensor:
    """Mean dual-softmax loss over the pairs of a batch (B x N x C cells each)."""
    losses = [dual_softmax(cells1[b, i1], cells2[b, i2])
              for b, (i1, i2) in enumerate(zip(idx1, idx2))]
    return torch.stack(losses).mean()


def normal_angular_loss(pred: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Mean angle (radians) between predicted and target normals over valid pixels.

    pred, target: B x 3 x H x W; valid: B x H x W bool.
    """
    cos = F.cosine_similarity(pred, target, dim=1)
    cos = cos.clamp(-1.0 + 1e-6, 1.0 - 1e-6)
    if not bool(valid.any()):
        return pred.sum() * 0.0
    return torch.acos(cos[valid]).mean()
