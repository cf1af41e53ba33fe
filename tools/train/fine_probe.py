"""Can the fine matcher move matched keypoints onto the true pixel?

    python -m tools.train.fine_probe --checkpoint runtime-std/models/liftfeat.pth \\
        [--train-pairs 2000] [--epochs 12] [--pairs 128] [--threads 2] [--out fine.pth]

A probe for the 3 px gap (runtime-std/models/MODEL.md): the network stays
frozen and only `fine_matcher` (the paper's auxiliary 8x8 offset classifier,
Linear 128->512 ... ->64) is trained. Its input is the pair of lifted
descriptors that the reference pipeline samples at a view-1 keypoint p and a
view-2 position q near the true image H p; its label is the whole-pixel
offset H p - q, one of 8 x 8 in [-4, 3]. Training samples come from synthetic
pairs of the training photos: every view-1 keypoint with q = round(H p) plus
a random offset, and every MNN match whose offset is in range. On the
held-out pairs of `tools.train.eval`, each MNN match's view-2 keypoint moves
by the expected offset (softmax-weighted mean over the 8 x 8 grid), and the
script prints the share of matches within 1 / 2 / 3 / 8 px of the truth and
the homography accuracy (USAC_MAGSAC 3 px, estimator seeds 0..4) before and
after.
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np
import torch
import torch.nn.functional as F

from tools.liftfeat import reference
from tools.liftfeat.model import FINE_CLASSES, fine_matcher, load_checkpoint

from .estimators import homography_params
from .eval import MIN_MATCHES, RANSAC_PX, THRESHOLDS, corner_error, synthetic_pairs
from .homography import apply_h
from .images import DEFAULT_IMAGE_DIR, load_photos
from .pairs import make_pair, pair_rng
from .peers import ForwardCache, OursExtractor, match
from .train import HELDOUT_CROP

#: Side of the offset grid and its most negative offset (offsets -4..3).
GRID = 8
HALF = GRID // 2
#: Seed of the training pairs (not the held-out seed of tools.train.eval).
PAIR_SEED = 777
#: Adam learning rate, its value for the last third of the epochs, and the batch.
LR, LR_LATE, BATCH = 1e-3, 3e-4, 1024
#: Share of the samples kept aside to report the offset accuracy.
VAL_SHARE = 0.05
#: Estimator seeds of the held-out homographies.
SEEDS = 5
#: Distances (pixels) at which the share of matches is reported.
RADII = (1, 2, 3, 8)


def to_u8(img: np.ndarray) -> np.ndarray:
    """A [0, 1] float image as 8-bit."""
    return np.clip(np.rint(img * 255), 0, 255).astype(np.uint8)


def offset_class(off: np.ndarray) -> np.ndarray:
    """(dx, dy) integer offsets in [-4, 3] -> class dy * 8 + dx (both shifted by 4)."""
    return (off[:, 1] + HALF) * GRID + off[:, 0] + HALF


def in_grid(off: np.ndarray) -> np.ndarray:
    """Rows whose offset lies on the 8 x 8 grid."""
    return ((off >= -HALF) & (off < HALF)).all(1)


def expected_offset(logits: torch.Tensor) -> torch.Tensor:
    """(dx, dy) in pixels: the softmax-weighted mean of the grid offsets."""
    dy, dx = torch.meshgrid(torch.arange(GRID), torch.arange(GRID), indexing="ij")
    grid = torch.stack([dx.reshape(-1), dy.reshape(-1)], 1).float() - HALF
    return logits.softmax(1) @ grid


def pair_samples(ours: OursExtractor, forward: ForwardCache, img1, img2, h, rng):
    """(inputs N x 128, labels N) of one pair; None when it has none."""
    k1, d1 = ours(img1)
    k2, d2 = ours(img2)
    x2, out2 = forward(img2)
    hgt, wid = img2.shape[:2]
    q = apply_h(h, k1.astype(np.float64))
    inside = (q[:, 0] >= 0) & (q[:, 0] <= wid - 1) & (q[:, 1] >= 0) & (q[:, 1] <= hgt - 1)
    xs, ys = [], []
    if inside.any():
        qi = q[inside]
        shift = rng.integers(-HALF + 1, HALF + 1, size=qi.shape)
        near = np.clip(np.rint(qi) + shift, 0, [wid - 1, hgt - 1])
        off = np.rint(qi - near).astype(np.int64)
        ok = in_grid(off)
        sampled = reference.sample_descriptors(out2.lifted, torch.from_numpy(near[ok]).float(), x2.shape[2:])
        rows = torch.from_numpy(np.nonzero(inside)[0][ok])
        xs.append(torch.cat([d1[rows], sampled], 1))
        ys.append(torch.from_numpy(offset_class(off[ok])))
    m = match(d1, d2)
    if len(m):
        off = np.rint(q[m[:, 0]] - k2[m[:, 1]]).astype(np.int64)
        ok = in_grid(off) & inside[m[:, 0]]
        xs.append(torch.cat([d1[m[ok, 0]], d2[m[ok, 1]]], 1))
        ys.append(torch.from_numpy(offset_class(off[ok])))
    if not xs:
        return None
    return torch.cat(xs), torch.cat(ys)


def training_set(ours, forward, count: int):
    """Samples of `count` synthetic pairs of the training photos."""
    photos = load_photos(DEFAULT_IMAGE_DIR).train
    xs, ys = [], []
    for i in range(count):
        rng = pair_rng(PAIR_SEED, i)
        p = make_pair(photos[int(rng.integers(len(photos)))], rng, HELDOUT_CROP)
        s = pair_samples(ours, forward, to_u8(p.img1), to_u8(p.img2), p.h_1to2, rng)
        if s is not None:
            xs.append(s[0])
            ys.append(s[1])
    return torch.cat(xs), torch.cat(ys)


def train(x: torch.Tensor, y: torch.Tensor, epochs: int) -> torch.nn.Module:
    """The fine matcher trained by cross-entropy; prints the held-aside offset error per epoch."""
    torch.manual_seed(0)
    net = fine_matcher()
    opt = torch.optim.Adam(net.parameters(), LR)
    perm = torch.randperm(len(y))
    n_val = int(len(y) * VAL_SHARE)
    val, tr = perm[:n_val], perm[n_val:]
    truth = torch.stack([(y[val] % GRID).float() - HALF, (y[val] // GRID).float() - HALF], 1)
    t0 = time.perf_counter()
    for ep in range(epochs):
        if ep == (2 * epochs) // 3:
            for g in opt.param_groups:
                g["lr"] = LR_LATE
        net.train()
        order = tr[torch.randperm(len(tr))]
        for b in range(0, len(order), BATCH):
            j = order[b:b + BATCH]
            loss = F.cross_entropy(net(x[j]), y[j])
            opt.zero_grad()
            loss.backward()
            opt.step()
        net.eval()
        with torch.no_grad():
            err = (expected_offset(net(x[val])) - truth).norm(dim=1)
        print(f"epoch {ep}: offset error within 1 px {(err <= 1).float().mean():.3f}, "
              f"median {err.median():.2f} px ({time.perf_counter() - t0:.0f} s)", flush=True)
    return net


def heldout(net, ours, pairs) -> dict:
    """Shares within RADII and accuracy at THRESHOLDS, before and after refinement."""
    res = {"before": [], "after": []}
    errs = {"before": [], "after": []}
    for _, a, b, h in pairs:
        k1, d1 = ours(a)
        k2, d2 = ours(b)
        m = match(d1, d2)
        if len(m) < MIN_MATCHES:
            for k in errs:
                errs[k].append([float("inf")] * SEEDS)
            continue
        p = k1[m[:, 0]].astype(np.float64)
        with torch.no_grad():
            shift = expected_offset(net(torch.cat([d1[m[:, 0]], d2[m[:, 1]]], 1))).numpy()
        for name, q in (("before", k2[m[:, 1]].astype(np.float64)), ("after", k2[m[:, 1]] + shift)):
            res[name].append(np.linalg.norm(apply_h(h, p) - q, axis=1))
            hs = [cv2.findHomography(p.astype(np.float32), q.astype(np.float32), homography_params(RANSAC_PX, s))[0]
                  for s in range(SEEDS)]
            errs[name].append([corner_error(e, h, b.shape[:2]) if e is not None else float("inf") for e in hs])
    out = {}
    for name in res:
        r = np.concatenate(res[name])
        e = np.array(errs[name])
        out[name] = {**{f"within_{t}px": float((r <= t).mean()) for t in RADII},
                     **{f"@{t}px": float((e <= t).mean()) for t in THRESHOLDS}}
    return out


def main(argv=None) -> None:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--train-pairs", type=int, default=2000)
    ap.add_argument("--epochs", type=int, default=12)
    ap.add_argument("--pairs", type=int, default=128, help="held-out pairs")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", help="write the trained fine matcher's state_dict here")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    forward = ForwardCache(load_checkpoint(args.checkpoint), size=4)
    ours = OursExtractor(forward)
    x, y = training_set(ours, forward, args.train_pairs)
    assert x.shape[1] == 2 * FINE_CLASSES
    print(f"{len(y)} samples from {args.train_pairs} pairs", flush=True)
    net = train(x, y, args.epochs)
    if args.out:
        torch.save(net.state_dict(), args.out)
    _, _, pairs = synthetic_pairs(DEFAULT_IMAGE_DIR, args.pairs, HELDOUT_CROP)
    for name, s in heldout(net.eval(), ours, pairs).items():
        print(name, " ".join(f"{k}={v:.3f}" for k, v in s.items()))


if __name__ == "__main__":
    main()
