"""Train LiftFeat on synthetic homography pairs, distilled from XFeat.

    python -m tools.train.train --out runs/NAME [--resume] [--steps N]
        [--crop 256] [--batch 8] [--threads 1] [--images data/train_images]
        [--rendered-pairs 2] [--depth-dir DIR --depth-pairs 2]
        [--border-band 4 --pad-share 0.25 --weights "...,kpt_border=1"]

Every step draws a seeded batch of pairs (a pure function of seed and step),
runs the student on both views, the frozen teacher on both views, and
minimises the weighted sum of the losses in tools.train.losses. With
--rendered-pairs / --depth-dir each step adds pairs with normal labels
(tools.train.depth_pairs) and the normal angular loss on them. With
--border-band / --pad-share the image borders carry no keypoint
(tools.train.border): no label within the band or in the padding that some
views get, and the `kpt_border` term on the keypoint mass there. Writes
runs/NAME/last.pth (resume point), best.pth (plain state_dict with the best
held-out accuracy) and log.jsonl.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import torch
from tqdm import tqdm

from tools.data.images import DEFAULT_IMAGE_DIR, MAX_SIDE, load_extra, load_photos
from tools.eval.dense import XFeatDense, heldout_accuracy, student_fn, xfeat_fn
from tools.liftfeat.model import LiftFeat, TrainOutputs
from tools.render.homography_pairs import HELDOUT_CROP, HELDOUT_PAIRS, PairBatch, heldout_pairs, make_batch

from . import checkpoint, losses
from .border import BORDER_BAND, allowed_mask, border_loss, pad_rng, pad_views
from .depth_pairs import append, load_depth_dir, normal_pairs
from .kpt_labels import ALIKED_LABEL_THRESHOLD, SOURCES, KeypointLabeler
from .pair_labels import repeatability_loss
from .teacher import TEACHER_THRESHOLD

#: Distance between the step seeds of two run seeds.
SEED_STRIDE = 1_000_003
#: Gradient clipping norm (MODEL.md section 6).
GRAD_CLIP = 1.0
#: /proc/cpuinfo flags of native bf16 arithmetic, where bf16 autocast pays off.
BF16_CPU_FLAGS = ("amx_bf16", "avx512_bf16")


@dataclass(frozen=True)
class LossWeights:
    """Weights of the loss terms.

    Chosen so that distillation leads: measured at step ~230 of a run with all
    weights 1 (desc_distill 4), the backbone gradient norms were 0.2 (per unit
    weight) for descriptor distillation against 4.3 / 6.7 for the lifted / raw
    dual-softmax, and the keypoint head stayed near uniform. The keypoint
    terms were raised again (from 0.5 / 2) when the heatmap stayed flat.
    """

    kpt_nll: float = 1.0
    kpt_distill: float = 4.0
    desc_distill: float = 10.0
    desc_lifted: float = 0.25
    desc_raw: float = 0.25
    #: Normal angular loss (MODEL.md section 6), on the labelled pixels only.
    normal: float = 2.0
    #: The student's keypoint maps across each homography pair (pair_labels.repeatability_loss).
    kpt_repeat: float = 0.0
    #: Where in each ALIKED-labelled cell (losses.keypoint_shape); needs ALIKED labels.
    kpt_shape: float = 0.0
    #: Keypoint mass within --border-band of the border or in the padding (border.border_loss).
    kpt_border: float = 0.0


def parse_weights(text: str) -> LossWeights:
    """LossWeights from "name=value,name=value" (unnamed terms keep their default)."""
    if not text:
        return LossWeights()
    values = {}
    for item in text.split(","):
        name, _, value = item.partition("=")
        if name.strip() not in LossWeights.__dataclass_fields__:
            raise argparse.ArgumentTypeError(f"unknown loss term {name!r}")
        values[name.strip()] = float(value)
    return LossWeights(**values)


def parse_modules(text: str) -> tuple[str, ...]:
    """Top-level module names from "a,b" (checked against the model in `freeze_others`)."""
    return tuple(n.strip() for n in text.split(",") if n.strip())


def freeze_others(model: torch.nn.Module, names: tuple[str, ...]) -> list[torch.nn.Module]:
    """Freezes every top-level module not in `names` (all train when empty).

    Returns the frozen modules, which the caller keeps in eval mode so that
    their BatchNorm running statistics stay as loaded.
    """
    if not names:
        return []
    children = dict(model.named_children())
    unknown = sorted(set(names) - set(children))
    if unknown:
        raise SystemExit(f"--train-only: no module {unknown}; modules: {sorted(children)}")
    frozen = [m for n, m in children.items() if n not in names]
    for m in frozen:
        m.requires_grad_(False)
    return frozen


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line arguments."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True, help="run directory")
    p.add_argument("--resume", action="store_true", help="continue from OUT/last.pth")
    p.add_argument("--init", type=Path, help="start from these weights (state_dict or checkpoint)")
    p.add_argument("--steps", type=int, default=100_000, help="total steps (stop at this step)")
    p.add_argument("--crop", type=int, default=256, help="crop side, multiple of 32")
    p.add_argument("--batch", type=int, default=8, help="pairs per step")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--fp32", action="store_true",
                   help="train in float32 (default: bfloat16 autocast where the CPU has native bf16 "
                        "(AMX or AVX-512 BF16), about 5x faster there; float32 elsewhere, where "
                        "bf16 autocast was measured 9x slower)")
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--lr-decay-steps", type=int, default=4000, help="halve lr every N steps")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--images", type=Path, default=DEFAULT_IMAGE_DIR)
    p.add_argument("--ckpt-every", type=int, default=50, help="checkpoint interval (steps)")
    p.add_argument("--eval-every", type=int, default=100, help="held-out evaluation interval")
    p.add_argument("--snapshot-every", type=int, default=0,
                   help="also keep the plain weights of every N-th step as OUT/snap_N.pth, "
                        "for tools.eval.validate (0: off)")
    p.add_argument("--weights", type=parse_weights, default=LossWeights(),
                   help="loss weights, e.g. desc_distill=10,desc_lifted=0.25")
    p.add_argument("--label-threshold", type=float, default=TEACHER_THRESHOLD,
                   help="teacher heatmap threshold of the keypoint NLL labels")
    p.add_argument("--pair-labels", action="store_true",
                   help="keypoint NLL labels from the teacher heatmaps averaged over each homography "
                        "pair (homographic adaptation), which favours repeatable keypoints")
    p.add_argument("--kpt-labels", choices=SOURCES, default="xfeat",
                   help="teacher of the keypoint NLL labels (tools/train/kpt_labels.py)")
    p.add_argument("--aliked-threshold", type=float, default=ALIKED_LABEL_THRESHOLD,
                   help="ALIKED score threshold of the keypoint NLL labels")
    p.add_argument("--extra-images", type=Path,
                   help="more training images (e.g. data/train_textures from tools.data.textures), "
                        "for homography pairs and rendered scenes")
    p.add_argument("--extra-share", type=float, default=0.5,
                   help="probability that a homography pair comes from --extra-images")
    p.add_argument("--rendered-pairs", type=int, default=0,
                   help="rendered 3D pairs (tools.render) added to each batch, with normal labels")
    p.add_argument("--depth-dir", type=Path,
                   help="images with .npy depth maps (layout: tools/train/depth_pairs.py)")
    p.add_argument("--depth-pairs", type=int, default=2, help="pairs from --depth-dir per batch")
    p.add_argument("--train-only", type=parse_modules, default=(),
                   help="train only these top-level modules, e.g. depth_head,feature_boost; the rest "
                        "is frozen, its BatchNorm statistics included (default: everything)")
    p.add_argument("--heldout-dir", type=Path,
                   help="draw the held-out monitoring pairs (and best.pth) from these images, e.g. "
                        "data/val_images, instead of the held-out photos that tools.eval.evaluate uses")
    p.add_argument("--border-band", type=int, default=0,
                   help=f"no keypoint label, and the kpt_border term, within this many px of each "
                        f"image's border (the runtime's margin: {BORDER_BAND}; 0: off)")
    p.add_argument("--pad-share", type=float, default=0.0,
                   help="probability that a view gets 0-31 zero rows / columns at the bottom / right, "
                        "as the pipeline pads to multiples of 32; no keypoint there either (0: off)")
    p.add_argument("--heldout-pairs", type=int, default=HELDOUT_PAIRS)
    p.add_argument("--heldout-crop", type=int, default=HELDOUT_CROP)
    args = p.parse_args(argv)
    if args.crop % 32 != 0 or args.crop <= 0:
        p.error("--crop must be a positive multiple of 32")
    if args.rendered_pairs < 0 or args.depth_pairs < 0:
        p.error("--rendered-pairs and --depth-pairs must be >= 0")
    if args.border_band < 0 or not 0.0 <= args.pad_share <= 1.0:
        p.error("--border-band must be >= 0 and --pad-share in [0, 1]")
    if args.weights.kpt_border != 0.0 and not (args.border_band or args.pad_share):
        p.error("kpt_border needs --border-band or --pad-share")
    return args


def step_seed(seed: int, step: int) -> int:
    """Seed of the torch generator of one step (negative subsampling)."""
    return seed * SEED_STRIDE + step


def learning_rate(base: float, step: int, decay_steps: int) -> float:
    """Step decay: base * 0.5^(step // decay_steps)."""
    return base * math.pow(0.5, step // max(1, decay_steps))


def batch_losses(model: LiftFeat, teacher: XFeatDense, batch: PairBatch,
                 gen: torch.Generator, w: LossWeights, bf16: bool = True,
                 labeler: KeypointLabeler | None = None,
                 allowed: torch.Tensor | None = None) -> tuple[torch.Tensor, dict]:
    """Total loss and its named parts for one batch (student under bf16 autocast if `bf16`).

    The keypoint NLL labels come from `labeler` (tools.train.kpt_labels;
    default: XFeat's keypoints). `allowed` (2B x 1 x S x S bool,
    tools.train.border.allowed_mask) clears the labels outside it and adds
    the `kpt_border` term.
    """
    b = batch.img1.shape[0]
    x = torch.cat([batch.img1, batch.img2])
    t_desc, t_logits = teacher(x)
    labeler = labeler or KeypointLabeler()
    labels = labeler(x, t_logits, batch.h_1to2, b, allowed)
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
        out = model.forward_train(x.contiguous(memory_format=torch.channels_last))
    out = TrainOutputs(*(t.float() for t in (out.raw, out.logits, out.normals, out.lifted, out.lifted_cells)))
    parts = {
        "kpt_nll": losses.keypoint_nll(out.logits, labels, gen),
        "kpt_distill": losses.keypoint_distillation(out.logits, t_logits),
        "desc_distill": losses.descriptor_distillation(out.raw, t_desc),
    }
    if batch.h_1to2 is not None and w.kpt_repeat != 0.0:
        parts["kpt_repeat"] = repeatability_loss(out.logits, batch.h_1to2, b)
    if w.kpt_shape != 0.0:
        if labeler.shape is None:
            raise ValueError("kpt_shape needs --kpt-labels aliked or hybrid")
        parts["kpt_shape"] = losses.keypoint_shape(out.logits, labeler.shape, labeler.shape_labels)
    lifted = out.lifted_cells
    parts["desc_lifted"] = losses.pair_descriptor_loss(lifted[:b], lifted[b:], batch.idx1, batch.idx2)
    raw = losses.cells(out.raw)
    parts["desc_raw"] = losses.pair_descriptor_loss(raw[:b], raw[b:], batch.idx1, batch.idx2)
    if allowed is not None:
        parts["kpt_border"] = border_loss(out.logits, allowed)
    if batch.normals is not None:
        parts["normal"] = losses.normal_angular_loss(out.normals, batch.normals, batch.normal_valid)
    # Zero-weight terms stay in the log but out of the graph, so that backward
    # skips the heads only they reach (the normal head under desc_lifted=0,normal=0).
    total = sum(getattr(w, k) * v for k, v in parts.items() if getattr(w, k) != 0.0)
    return total, {k: float(v.detach()) for k, v in parts.items()}


def cpu_has_fast_bf16(cpuinfo: str | None = None) -> bool:
    """Whether the CPU multiplies bf16 natively (AMX-BF16 or AVX-512 BF16).

    On an AVX2-only CPU (an AMD EPYC here) PyTorch runs bf16 convolutions
    through its generic GEMM: one 24-channel conv step took 2.2 s under
    autocast against 0.26 s in float32.
    """
    if cpuinfo is None:
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text()
        except OSError:
            return False
    flags = next((line.split(":", 1)[1].split() for line in cpuinfo.splitlines()
                  if line.startswith("flags")), [])
    return any(f in flags for f in BF16_CPU_FLAGS)


def main(argv=None) -> None:
    """Entry point."""
    args = parse_args(argv)
    bf16 = not args.fp32 and cpu_has_fast_bf16()
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(1)
    torch.manual_seed(args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    log_path = args.out / "log.jsonl"

    photos = load_photos(args.images)
    extra, extra_names = load_extra(args.extra_images) if args.extra_images else ([], [])
    monitor = load_extra(args.heldout_dir, MAX_SIDE)[0] if args.heldout_dir else photos.heldout
    held = heldout_pairs(monitor, args.heldout_pairs, args.heldout_crop)
    teacher = XFeatDense()
    model = LiftFeat().to(memory_format=torch.channels_last)
    frozen = freeze_others(model, args.train_only)
    trainable = [q for q in model.parameters() if q.requires_grad]
    opt = torch.optim.Adam(trainable, lr=args.lr)
    step, best = 0, -1.0
    last = args.out / "last.pth"
    if args.resume and last.exists():
        state = checkpoint.load(last, model, opt)
        step, best = state["step"], state["extra"].get("best", -1.0)
    elif args.init is not None:
        checkpoint.load(args.init, model)
    weights = args.weights
    labeler = KeypointLabeler(args.kpt_labels, args.label_threshold, args.aliked_threshold, args.pair_labels)
    gen = torch.Generator()
    textures = None
    if args.rendered_pairs:
        from tools.render.textures import training_textures
        textures = training_textures(args.images)
        if extra:
            from tools.render.textures import make_texture
            textures += [make_texture(img, name) for img, name in zip(extra, extra_names)]
    depth_items = load_depth_dir(args.depth_dir, args.crop) if args.depth_dir else None
    depth_count = args.depth_pairs if depth_items else 0

    def log(rec: dict) -> None:
        with open(log_path, "a") as f:
            f.write(json.dumps(rec) + "\n")

    if step == 0:
        t_acc = heldout_accuracy(xfeat_fn(teacher), held)
        log({"step": 0, "event": "start", "train_photos": photos.train_names, "extra_images": len(extra),
             "heldout_photos": photos.heldout_names, "teacher_heldout_acc": t_acc["raw"],
             "bf16_autocast": bf16, "args": {k: str(v) for k, v in vars(args).items()}})
    t0 = time.time()
    start = step
    bar = tqdm(total=args.steps, initial=step, mininterval=30, dynamic_ncols=False)
    while step < args.steps:
        for g in opt.param_groups:
            g["lr"] = learning_rate(args.lr, step, args.lr_decay_steps)
        model.train()
        for m in frozen:
            m.eval()
        gen.manual_seed(step_seed(args.seed, step))
        batch = make_batch(photos.train, args.seed, step, args.batch, args.crop, extra, args.extra_share)
        if args.rendered_pairs or depth_count:
            batch = append(batch, normal_pairs(args.seed, step, args.crop, textures, args.rendered_pairs,
                                               depth_items, depth_count))
        allowed = None
        if args.border_band or args.pad_share:
            batch, content = pad_views(batch, pad_rng(args.seed, step), args.pad_share)
            allowed = allowed_mask(content, (args.crop, args.crop), args.border_band)
        total, parts = batch_losses(model, teacher, batch, gen, weights, bf16, labeler, allowed)
        opt.zero_grad(set_to_none=True)
        total.backward()
        gnorm = float(torch.nn.utils.clip_grad_norm_(trainable, GRAD_CLIP))
        opt.step()
        step += 1
        bar.update(1)
        bar.set_postfix(loss=f"{float(total.detach()):.3f}")
        rec = {"step": step, "loss": float(total.detach()), "gnorm": gnorm,
               "lr": opt.param_groups[0]["lr"], **parts,
               "sps": (step - start) / max(time.time() - t0, 1e-9)}
        if step % args.eval_every == 0 or step == args.steps:
            model.eval()
            acc = heldout_accuracy(student_fn(model), held)
            rec.update({"heldout_lifted": acc["lifted"], "heldout_raw": acc["raw"]})
            if acc["lifted"] > best:
                best = acc["lifted"]
                checkpoint.save_weights(args.out / "best.pth", model)
                rec["best"] = True
            tqdm.write(json.dumps({k: rec[k] for k in ("step", "loss", "heldout_lifted", "heldout_raw")}))
        log(rec)
        if step % args.ckpt_every == 0 or step == args.steps:
            checkpoint.save(last, model, step, opt, {"best": best, "seed": args.seed})
        if args.snapshot_every and step % args.snapshot_every == 0:
            checkpoint.save_weights(args.out / f"snap_{step}.pth", model)
    bar.close()


if __name__ == "__main__":
    main()
