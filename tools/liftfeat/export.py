"""Export LiftFeat to ONNX and check it against PyTorch with onnxruntime.

    python -m tools.liftfeat.export --checkpoint X.pth --height 480 --width 640 --out model.onnx
    python -m tools.liftfeat.export --seed 20250101 --height 128 --width 160 --out seeded.onnx --dynamic

Graph contract: input ``image`` float32 [1, 1, H, W] (gray in [0, 1]; the
instance norm is inside), outputs ``descriptors`` [1, 64, H/8, W/8] (R),
``logits`` [1, 65, H/8, W/8] (K), ``normals`` [1, 3, H, W] (D), in that
order. The fine matcher is not exported; BatchNorm is in eval mode and folded
into the convolutions; the per-cell regrouping is reshape/transpose.
"""

import argparse
import contextlib
import copy
import pathlib
import types
import sys
import warnings

import numpy as np
import torch

from . import export_direct, heads, layers
from .heads import DESCRIPTOR_DIM, KEYPOINT_CHANNELS, NORMAL_DIM, DepthHead
from .lifting import AftAttention
from .model import SIZE_MULTIPLE, LiftFeat, load_checkpoint
from .seeded import seeded_model

#: ONNX opset of the export.
OPSET = 17
#: Graph input name.
INPUT_NAME = "image"
#: Graph output names, in order (R, K, D).
OUTPUT_NAMES = ("descriptors", "logits", "normals")
#: Channels of the outputs, in order.
OUTPUT_CHANNELS = (DESCRIPTOR_DIM, KEYPOINT_CHANNELS, NORMAL_DIM)
#: Symbolic dimension names of a dynamic export.
DYNAMIC_H, DYNAMIC_W = "height", "width"
#: Second size checked for a dynamic export (added to H and W).
DYNAMIC_STEP = 2 * SIZE_MULTIPLE
#: Seed of the random check input.
CHECK_SEED = 0


def build_model(checkpoint=None, seed=None) -> LiftFeat:
    """Model from a checkpoint (strict) or seeded weights, in eval mode."""
    if checkpoint is not None:
        return load_checkpoint(checkpoint)
    if seed is not None:
        return seeded_model(seed)
    raise ValueError("give a checkpoint or a seed")


def check_size(height: int, width: int):
    """Raise ValueError unless both sides are positive multiples of 32."""
    for name, v in (("height", height), ("width", width)):
        if v <= 0 or v % SIZE_MULTIPLE:
            raise ValueError(f"{name} must be a positive multiple of {SIZE_MULTIPLE}, got {v}")


def _aft_forward_explicit(self, d):
    """AftAttention.forward with the cell softmax written out.

    ``sum_N softmax_N(k) * v = sum_N e * v / sum_N e`` with
    ``e = exp(k - max_N k)``: the same arithmetic up to rounding, as
    ReduceMax / Exp / ReduceSum / Div. tract's Softmax over the N cells
    (a leading axis of ``(N, C)``, whatever the ONNX layout: its axis
    propagation moves transposes away) took about 300 ms per layer at VGA
    on one thread; its reductions take a few.
    """
    q = self.query(d)
    k = self.key(d)
    e = torch.exp(k - k.amax(dim=1, keepdim=True))
    g = (e * self.value(d)).sum(dim=1, keepdim=True) / e.sum(dim=1, keepdim=True)
    return d + self.proj(q * g)


def export_form(model: LiftFeat) -> LiftFeat:
    """A copy of ``model`` whose graph exports in the fast form (same outputs).

    The cell softmax is written out (``_aft_forward_explicit``) and the normal
    head's full-resolution step uses direct convolutions (:mod:`export_direct`).
    """
    fast = copy.deepcopy(model).eval()
    for module in fast.modules():
        if isinstance(module, AftAttention):
            module.forward = types.MethodType(_aft_forward_explicit, module)
        elif isinstance(module, DepthHead):
            module.forward = types.MethodType(export_direct.depth_head_forward, module)
    return fast


@contextlib.contextmanager
def separable_upsampling():
    """Trace the x2 upsamplings as :func:`layers.upsample2x_separable`.

    The modules call the module-level ``upsample2x`` of ``layers`` and
    ``heads``; both names point at the separable form inside the block.
    """
    saved = (layers.upsample2x, heads.upsample2x)
    layers.upsample2x = heads.upsample2x = layers.upsample2x_separable
    try:
        yield
    finally:
        layers.upsample2x, heads.upsample2x = saved


def export(model: LiftFeat, path, height: int, width: int, dynamic: bool = False):
    """Write the ONNX graph of ``model`` at the given input size.

    The graph is that of :func:`export_form` (explicit cell softmax), traced
    with :func:`separable_upsampling`; :func:`compare` checks it against the
    unmodified ``model``.
    """
    check_size(height, width)
    model = export_form(model)
    dummy = torch.zeros(1, 1, height, width)
    axes = None
    if dynamic:
        cells = {2: f"{DYNAMIC_H}_cells", 3: f"{DYNAMIC_W}_cells"}
        axes = {INPUT_NAME: {2: DYNAMIC_H, 3: DYNAMIC_W}, OUTPUT_NAMES[2]: {2: DYNAMIC_H, 3: DYNAMIC_W}}
        axes.update({name: dict(cells) for name in OUTPUT_NAMES[:2]})
    with torch.no_grad(), warnings.catch_warnings(), separable_upsampling():
        # The legacy exporter warns that it is legacy and that the instance
        # norm uses input statistics; both are intended here.
        warnings.simplefilter("ignore")
        torch.onnx.export(
            model, (dummy,), str(path), dynamo=False, opset_version=OPSET,
            input_names=[INPUT_NAME], output_names=list(OUTPUT_NAMES),
            dynamic_axes=axes, do_constant_folding=True,
        )
    pin_output_shapes(path)


def pin_output_shapes(path):
    """Write the fixed batch and channel sizes into the output shapes.

    The exporter leaves them symbolic when reshapes take their shape from a
    tensor; spatial sizes are left as they are (symbolic in a dynamic export).
    """
    import onnx

    graph_model = onnx.load(str(path))
    for output, channels in zip(graph_model.graph.output, OUTPUT_CHANNELS):
        dims = output.type.tensor_type.shape.dim
        for dim, value in zip(dims[:2], (1, channels)):
            dim.Clear()
            dim.dim_value = value
    onnx.checker.check_model(graph_model)
    onnx.save(graph_model, str(path))


def compare(model: LiftFeat, path, image: torch.Tensor, threads: int = 1):
    """Max abs difference per output between onnxruntime and PyTorch."""
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    sess = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    got = sess.run(list(OUTPUT_NAMES), {INPUT_NAME: image.numpy()})
    with torch.no_grad():
        want = [t.numpy() for t in model(image)]
    return {name: float(np.abs(g - w).max()) for name, g, w in zip(OUTPUT_NAMES, got, want)}


def check_image(height: int, width: int) -> torch.Tensor:
    """A smooth-plus-noise test image in [0, 1] (not a photo; only for the diff)."""
    gen = torch.Generator().manual_seed(CHECK_SEED)
    y = torch.linspace(0, 1, height)[:, None]
    x = torch.linspace(0, 1, width)[None, :]
    base = 0.5 + 0.25 * torch.sin(12 * x) * torch.cos(9 * y)
    return (base + 0.1 * torch.rand(height, width, generator=gen)).clamp(0, 1)[None, None]


def main(argv=None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description="Export LiftFeat to ONNX")
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--checkpoint", type=pathlib.Path, help="authors'-format state_dict (.pth)")
    src.add_argument("--seed", type=int, help="use seeded random weights (see seeded.py)")
    parser.add_argument("--height", type=int, required=True)
    parser.add_argument("--width", type=int, required=True)
    parser.add_argument("--out", type=pathlib.Path, required=True)
    parser.add_argument("--dynamic", action="store_true", help="symbolic H/W")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    try:
        model = build_model(args.checkpoint, args.seed)
        export(model, args.out, args.height, args.width, args.dynamic)
    except (ValueError, RuntimeError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    sizes = [(args.height, args.width)]
    if args.dynamic:
        sizes.append((args.height + DYNAMIC_STEP, args.width + DYNAMIC_STEP))
    for h, w in sizes:
        diffs = compare(model, args.out, check_image(h, w))
        text = ", ".join(f"{k} {v:.2e}" for k, v in diffs.items())
        print(f"{args.out} {h}x{w}: max abs diff onnxruntime vs PyTorch: {text}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
