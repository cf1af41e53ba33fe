"""How well the keypoint head fits its ALIKED pair labels, at the pixel.

    python -m tools.train.label_fit --checkpoint tools/train/resume/k18.pth [--pairs 16]
    python -m tools.train.label_fit --checkpoint tools/train/resume/k18.pth --overfit-steps 40

For every cell that the pair-averaged ALIKED map labels (the training labels
of `--kpt-labels aliked --pair-labels`), it reports how often the student's
pixel argmax (its 64 pixel logits, "no keypoint" left out) is the labelled
pixel, and how often it lies within one pixel of it (Chebyshev distance).
Without `--overfit-steps` it measures the held-out synthetic pairs of
`tools.train.eval`. With it, the network is trained on one fixed training
batch with the keypoint NLL alone, and the fit on that batch is printed every
`--report-every` steps: a capacity probe (can the head place keypoints at
the labelled pixels at all?).
"""

from __future__ import annotations

import argparse
import time

import torch

from tools.liftfeat.model import LiftFeat

from . import checkpoint, losses
from .images import DEFAULT_IMAGE_DIR, load_photos
from .kpt_labels import ALIKED_LABEL_THRESHOLD
from .pair_labels import adapt_pairs
from .pairs import PairBatch, heldout_pairs, make_batch, stack
from .teacher import CELL, NO_KEYPOINT, heatmap_labels
from .train import GRAD_CLIP, HELDOUT_CROP

#: Seed and index of the fixed training batch of the overfit probe.
OVERFIT_SEED, OVERFIT_INDEX = 7, 3
#: Pairs of that batch.
OVERFIT_PAIRS = 6


def label_fit(logits: torch.Tensor, labels: torch.Tensor) -> tuple[float, float]:
    """(exact, within one pixel) share of the labelled cells; B x 65 x h x w logits, B x h x w labels."""
    pos = labels != NO_KEYPOINT
    if not bool(pos.any()):
        return 0.0, 0.0
    best = logits[:, :NO_KEYPOINT].argmax(dim=1)
    dy = (best // CELL - labels // CELL).abs()
    dx = (best % CELL - labels % CELL).abs()
    near = (dy <= 1) & (dx <= 1)
    return float((best == labels)[pos].float().mean()), float(near[pos].float().mean())


def pair_labels(aliked, batch: PairBatch, threshold: float) -> tuple[torch.Tensor, torch.Tensor]:
    """The two views of `batch` stacked, and their pair-averaged ALIKED labels."""
    x = torch.cat([batch.img1, batch.img2])
    hm = adapt_pairs(aliked.heatmap(x), batch.h_1to2, batch.img1.shape[0])
    return x, heatmap_labels(hm, threshold)


@torch.no_grad()
def measure(model: LiftFeat, x: torch.Tensor, labels: torch.Tensor) -> tuple[float, float]:
    """`label_fit` of `model` (in eval mode) on `x`."""
    was_training = model.training
    model.eval()
    fit = label_fit(model.forward_train(x).logits, labels)
    model.train(was_training)
    return fit


def overfit(model: LiftFeat, x: torch.Tensor, labels: torch.Tensor, steps: int, lr: float,
            report_every: int) -> list[tuple[int, float, float]]:
    """Train on one batch with the keypoint NLL only; (step, exact, within 1 px) every `report_every`."""
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    gen = torch.Generator().manual_seed(0)
    model.train()
    out = []
    t0 = time.time()
    for step in range(steps + 1):
        if step % report_every == 0 or step == steps:
            exact, near = measure(model, x, labels)
            out.append((step, exact, near))
            print(f"step {step}: exact {exact:.3f}, within 1 px {near:.3f} ({time.time() - t0:.0f} s)",
                  flush=True)
        if step == steps:
            break
        loss = losses.keypoint_nll(model.forward_train(x).logits, labels, gen)
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), GRAD_CLIP)
        opt.step()
    return out


def main(argv=None) -> None:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", required=True, help="weights (state_dict or training checkpoint)")
    ap.add_argument("--pairs", type=int, default=16, help="held-out synthetic pairs")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--aliked-threshold", type=float, default=ALIKED_LABEL_THRESHOLD)
    ap.add_argument("--overfit-steps", type=int, default=0, help="run the one-batch capacity probe")
    ap.add_argument("--lr", type=float, default=1e-3, help="learning rate of the probe")
    ap.add_argument("--report-every", type=int, default=20)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    from .aliked import AlikedTeacher
    aliked = AlikedTeacher()
    photos = load_photos(DEFAULT_IMAGE_DIR)
    model = LiftFeat()
    checkpoint.load(args.checkpoint, model)
    if args.overfit_steps:
        batch = make_batch(photos.train, OVERFIT_SEED, OVERFIT_INDEX, OVERFIT_PAIRS, HELDOUT_CROP)
        x, labels = pair_labels(aliked, batch, args.aliked_threshold)
        overfit(model, x, labels, args.overfit_steps, args.lr, args.report_every)
        return
    x, labels = pair_labels(aliked, stack(heldout_pairs(photos.heldout, args.pairs, HELDOUT_CROP)),
                            args.aliked_threshold)
    exact, near = measure(model, x, labels)
    print(f"{args.checkpoint}: {int((labels != NO_KEYPOINT).sum())} labelled cells, "
          f"exact {exact:.3f}, within 1 px {near:.3f}")


if __name__ == "__main__":
    main()
