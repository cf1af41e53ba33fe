"""Static int8 post-training quantisation to QDQ (standard ONNX ops only).

    python -m tools.liftfeat.quantize --model model.onnx --out model_int8.onnx

Weights: int8, symmetric, per output channel. Activations: uint8, asymmetric,
per tensor, MinMax calibration on real photos (the even-indexed fetched
training photos, centre-cropped and resized to the model input size; never
random noise). By default only Conv nodes are quantised: the feature-lifting
part (MatMul, Softmax over all cells, the residual Adds) stays float, because
a per-tensor uint8 grid cannot represent the soft-maxed keys of a whole image
(most are ~1/N). ``--ops Conv,MatMul`` quantises the Linear layers too, for
comparison (see DRIFT.md).

``--format qoperator`` writes QLinearConv nodes instead of QDQ pairs and
``--per-tensor`` one weight scale per tensor; both exist to measure how tract
runs those graph forms (BENCHMARKS.md, "tract's int8 kernel on AVX2"). The
shipped int8 model is QDQ, per channel.
"""

import argparse
import pathlib
import sys
import tempfile

import onnx

from .export import INPUT_NAME
from .photos import PHOTO_DIR, calibration_photos, fit, gray_input

#: Operators quantised by default.
DEFAULT_OPS = ("Conv",)
#: Calibration methods offered (name -> onnxruntime CalibrationMethod member).
CALIBRATION_METHODS = {"minmax": "MinMax", "entropy": "Entropy", "percentile": "Percentile"}
#: Default calibration method.
DEFAULT_METHOD = "minmax"
#: Graph forms offered (name -> onnxruntime QuantFormat member).
QUANT_FORMATS = {"qdq": "QDQ", "qoperator": "QOperator"}
#: Default graph form.
DEFAULT_FORMAT = "qdq"
#: Calibration input (H, W) of a dynamic export: the VGA frames most
#: users run.
CALIBRATION_SIZE = (480, 640)
#: The network's input sides are multiples of this (its total stride).
SIZE_MULTIPLE = 32
#: Number of calibration photos used at most.
DEFAULT_CALIBRATION = 12
#: Node-name substrings kept in float by default: the first convolution,
#: 1 -> 24 channels on the full-resolution image (0.8 % of the FLOPs). Its
#: quantised input and output decide most of the keypoint drift: on 6 photos
#: at 480x640 (n1 weights, ``tools.liftfeat.drift``) keypoint IoU goes from
#: 0.454 (everything quantised) to 0.561, match precision from 0.755 to 0.793
#: (fp32 0.809). The model card lists the other choices measured.
DEFAULT_EXCLUDE = ("/conv1a/",)


def excluded_nodes(model_path, patterns):
    """Names of the nodes whose name contains one of ``patterns``."""
    if not patterns:
        return []
    nodes = onnx.load(str(model_path)).graph.node
    return [n.name for n in nodes if any(p in n.name for p in patterns)]


class PhotoReader:
    """onnxruntime CalibrationDataReader over real photos."""

    def __init__(self, paths, height: int, width: int):
        self.inputs = [gray_input(fit(p, height, width)) for p in paths]
        self.pos = 0

    def get_next(self):
        """Next feed dict, or None at the end."""
        if self.pos >= len(self.inputs):
            return None
        self.pos += 1
        return {INPUT_NAME: self.inputs[self.pos - 1]}

    def rewind(self):
        """Restart from the first photo."""
        self.pos = 0


def input_size(model_path):
    """(H, W) of a fixed-size exported model, or None for a dynamic one."""
    dims = onnx.load(str(model_path)).graph.input[0].type.tensor_type.shape.dim
    if not (dims[2].dim_value and dims[3].dim_value):
        return None
    return dims[2].dim_value, dims[3].dim_value


def calibration_size(model_path, size=None):
    """(H, W) the calibration photos are resized to: the size of a
    fixed-size export (``size``, when given, must equal it), else ``size``,
    else CALIBRATION_SIZE. A dynamic export stays dynamic when quantised:
    the scales are per tensor or per channel, not per pixel, so the int8
    model runs at any size."""
    fixed = input_size(model_path)
    if fixed is not None and size is not None and tuple(size) != fixed:
        raise ValueError(f"--calibration-size {size[0]}x{size[1]}: the model is fixed at {fixed[0]}x{fixed[1]}")
    return fixed or tuple(size or CALIBRATION_SIZE)


def parse_size(text):
    """``HxW`` as (H, W), both positive multiples of 32."""
    try:
        h, w = (int(v) for v in text.lower().split("x"))
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"expected HxW, found {text!r}") from err
    if h <= 0 or w <= 0 or h % SIZE_MULTIPLE or w % SIZE_MULTIPLE:
        raise argparse.ArgumentTypeError(f"{text}: both sides must be positive multiples of {SIZE_MULTIPLE}")
    return h, w


def quantize(model_path, out_path, ops=DEFAULT_OPS, count=DEFAULT_CALIBRATION, photo_dir=PHOTO_DIR,
             exclude=DEFAULT_EXCLUDE, method=DEFAULT_METHOD, quant_format=DEFAULT_FORMAT, per_channel=True,
             size=None):
    """Write the int8 model; return the calibration photos used.

    ``size``: the calibration (H, W) of a dynamic export (see
    ``calibration_size``); a dynamic export gives a dynamic int8 model.

    ``exclude``: node-name substrings kept in float. ``method``: a key of
    CALIBRATION_METHODS. ``quant_format``: a key of QUANT_FORMATS.
    ``per_channel``: one weight scale per output channel, else per tensor.
    """
    from onnxruntime.quantization import CalibrationMethod, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    height, width = calibration_size(model_path, size)
    photos = calibration_photos(photo_dir)[:count]
    if not photos:
        raise ValueError("no calibration photos")
    with tempfile.TemporaryDirectory() as tmp:
        prepared = pathlib.Path(tmp) / "prepared.onnx"
        quant_pre_process(str(model_path), str(prepared), skip_optimization=True, skip_symbolic_shape=True)
        quantize_static(
            str(prepared), str(out_path), PhotoReader(photos, height, width),
            quant_format=getattr(QuantFormat, QUANT_FORMATS[quant_format]),
            op_types_to_quantize=list(ops), per_channel=per_channel,
            activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8,
            calibrate_method=getattr(CalibrationMethod, CALIBRATION_METHODS[method]),
            nodes_to_exclude=excluded_nodes(prepared, exclude),
        )
    if input_size(model_path) is None:
        drop_intermediate_shapes(out_path)
    return photos


def drop_intermediate_shapes(path):
    """Removes the intermediate shapes (``value_info``) that shape inference
    recorded in the graph at ``path``. They name symbolic sizes the runtime
    does not bind (tract then refuses to unify them with a concrete input),
    and every consumer infers them again from the input."""
    model = onnx.load(str(path))
    del model.graph.value_info[:]
    onnx.save(model, str(path))


def main(argv=None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description="Static int8 quantisation (QDQ by default)")
    parser.add_argument("--model", type=pathlib.Path, required=True,
                        help="f32 ONNX: a dynamic export gives an int8 model for any size")
    parser.add_argument("--calibration-size", type=parse_size, metavar="HxW",
                        help=f"calibration input of a dynamic export (default {CALIBRATION_SIZE[0]}x{CALIBRATION_SIZE[1]})")
    parser.add_argument("--out", type=pathlib.Path, required=True)
    parser.add_argument("--ops", default=",".join(DEFAULT_OPS), help="comma-separated op types")
    parser.add_argument("--count", type=int, default=DEFAULT_CALIBRATION, help="calibration photos")
    parser.add_argument("--photos", type=pathlib.Path, default=PHOTO_DIR)
    parser.add_argument("--exclude", default=",".join(DEFAULT_EXCLUDE),
                        help="comma-separated node-name substrings kept float ('' quantises every op of --ops)")
    parser.add_argument("--method", choices=sorted(CALIBRATION_METHODS), default=DEFAULT_METHOD)
    parser.add_argument("--format", choices=sorted(QUANT_FORMATS), default=DEFAULT_FORMAT,
                        help="qdq (shipped) or qoperator (QLinearConv)")
    parser.add_argument("--per-tensor", action="store_true", help="one weight scale per tensor")
    args = parser.parse_args(argv)
    exclude = tuple(p for p in args.exclude.split(",") if p)
    try:
        photos = quantize(args.model, args.out, tuple(args.ops.split(",")), args.count, args.photos,
                          exclude, args.method, args.format, not args.per_tensor, args.calibration_size)
    except (OSError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    scale = "per tensor" if args.per_tensor else "per channel"
    print(f"wrote {args.out} ({args.format}, {scale}, {args.ops}, {args.method}, excluded {list(exclude)}; "
          f"calibrated on {len(photos)} photos)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
