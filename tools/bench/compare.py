"""Side-by-side CPU speed of PyTorch, onnxruntime and the liftfeat runtime.

    python -m tools.bench.compare --image tests/data/images/oakd_bedroom_chair_left_160x120.png \\
        --size 640x480 --threads 2

One run measures, on the same input and thread count, in interleaved rounds
(each round times every engine once, ``--runs`` calls each, so a change of
machine load hits all of them alike):

- PyTorch: the network forward and the full reference extract
  (``tools/liftfeat/reference.py``, parity mode: every keypoint above the
  threshold);
- onnxruntime: the fp32 and the int8 graph;
- the liftfeat runtime, fp32 and int8 graph: ``liftfeat bench --json``
  (network, whole extract in parity mode ``--top-k 0``, load + optimise,
  MNN 4096 x 4096 f32 / int8 on synthetic descriptors), built in release
  beforehand (``cargo build --release -p liftfeat``).

``--compiled`` adds our fp32 graph compiled for ``--size`` by ``liftfeat
compile`` (faster to load), in the same rounds.

``--tract-only`` adds our fp32 graph three times more, in the same rounds:
with ``--no-native-heads`` (tract runs the keypoint and descriptor heads
and the lifting), with ``--no-native-normals`` (the native stem only; tract
runs everything after it) and with ``--no-native-stem --no-native-normals``
(tract runs the whole graph): the gain of each native part, side by side.

``--tract-knob KEY=VALUE`` (repeatable) adds our runtime once more per
graph with that tract setting in its environment, e.g. ``TRACT_AMX_BF16=1``
(tract's opt-in AMX bf16 kernels for f32 matmul), in the same rounds.

The binary also reports its peak memory (``VmHWM``, max RSS) right after
its first extract of the image, model loaded. Ratios are medians over rounds of
(ours / reference) per round. The image is centre-cropped and resized to
``--size`` and written as PNG, so every engine reads the same pixels.
"""

import argparse
import json
import pathlib
import sys
import tempfile
import time


from . import stats

#: Repository root.
ROOT = pathlib.Path(__file__).resolve().parents[2]
#: Shipped models.
MODELS = ROOT / "runtime-std" / "models"
#: Defaults: checkpoint, fp32 graph, int8 graph, release binary.
DEFAULT_CHECKPOINT = MODELS / "liftfeat.pth"
DEFAULT_ONNX = MODELS / "liftfeat.onnx"
DEFAULT_INT8 = MODELS / "liftfeat-int8.onnx"
DEFAULT_BINARY = ROOT / "target" / "release" / "liftfeat"
#: Default rounds and calls per engine per round.
DEFAULT_ROUNDS = 5
DEFAULT_RUNS = 3
#: Untimed calls per engine before the first round.
WARMUP = 1
#: Milliseconds per second.
MS = 1000.0
#: Speed goals: (key, description, limit, "ratio" or "ms").
GOALS = (
    ("extract_ratio", "extract <= 0.4x PyTorch extract", 0.4),
    ("network_ratio", "network <= 0.8x PyTorch forward", 0.8),
    ("load_ms", "load + optimise <= 100 ms", 100.0),
    ("mnn_i8_ms", "int8 MNN 4096 x 4096 <= 10 ms", 10.0),
)


def parse_size(text):
    """'640x480' -> (width, height)."""
    try:
        w, h = (int(v) for v in text.split("x"))
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, got {text}") from err
    if w <= 0 or h <= 0:
        raise argparse.ArgumentTypeError(f"sides must be positive: {text}")
    return w, h


def prepare_image(path, width, height, folder):
    """The image fitted to ``width x height`` (8-bit RGB) and its PNG path."""
    from PIL import Image

    from tools.liftfeat.photos import fit

    rgb = fit(path, height, width)
    out = pathlib.Path(folder) / f"input_{width}x{height}.png"
    Image.fromarray(rgb).save(out)
    return rgb, out


def timed_calls(fn, runs):
    """Wall times (ms) of ``runs`` calls of ``fn``."""
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append((time.perf_counter() - start) * MS)
    return times


class PythonEngines:
    """PyTorch and onnxruntime callables over one input."""

    def __init__(self, args, rgb):
        import torch

        from tools.liftfeat import reference as ref
        from tools.liftfeat.bench import ort_model
        from tools.liftfeat.export import INPUT_NAME, OUTPUT_NAMES
        from tools.liftfeat.model import load_checkpoint

        torch.set_num_threads(args.threads)
        self.torch = torch
        model = load_checkpoint(args.checkpoint).eval()
        x = ref.preprocess(rgb)
        feed = {INPUT_NAME: x.numpy()}
        names = list(OUTPUT_NAMES)
        self.calls = {
            "pytorch network": lambda: model(x),
            "pytorch extract": lambda: ref.extract(model, rgb),
        }
        for label, path in (("onnxruntime fp32", args.onnx), ("onnxruntime int8", args.int8)):
            if path is not None:
                sess = ort_model(path, args.threads)
                self.calls[label] = lambda s=sess: s.run(names, feed)

    def round(self, runs):
        """{engine: [ms, ...]} for one round."""
        out = {}
        with self.torch.no_grad():
            for name, fn in self.calls.items():
                out[name] = timed_calls(fn, runs)
        return out


def liftfeat_bench(args, model, png, runs, env=None, flags=()):
    """One ``liftfeat bench --json`` run (``env`` added, extra ``flags``):
    its report dict."""
    cmd = [args.binary, "bench", "--json", "--mnn", "--image", png, "--model", model,
           "--threads", args.threads, "--iters", runs, "--top-k", "0", *flags]
    return json.loads(stats.run_checked(cmd, env))


def parse_knob(text):
    """'TRACT_X=1' -> ('TRACT_X', '1')."""
    key, sep, value = text.partition("=")
    if not sep or not key.startswith("TRACT_"):
        raise argparse.ArgumentTypeError(f"expected TRACT_NAME=VALUE, got {text}")
    return key, value


#: The ``liftfeat`` flag that leaves the normal head (and all after it) to tract.
NO_NATIVE_NORMALS = "--no-native-normals"
#: The ``liftfeat`` flag that leaves the keypoint and descriptor heads and
#: the lifting to tract.
NO_NATIVE_HEADS = "--no-native-heads"
#: The ``liftfeat`` flags that leave the whole graph to tract.
TRACT_ONLY_FLAGS = ("--no-native-stem", NO_NATIVE_NORMALS)


def our_variants(args, compiled=None):
    """{label: (graph, env, flags)}: each graph (and ``compiled``, the fp32
    graph compiled by ``liftfeat compile``, if given) plain and with each
    ``--tract-knob``; with ``--tract-only``, the fp32 graph with the heads
    and lifting in tract, with the native stem only, and on tract alone."""
    graphs = {"liftfeat fp32": (args.onnx, ())}
    if getattr(args, "tract_only", False):
        graphs["liftfeat fp32 heads and lifting in tract"] = (args.onnx, (NO_NATIVE_HEADS,))
        graphs["liftfeat fp32 native stem only"] = (args.onnx, (NO_NATIVE_NORMALS,))
        graphs["liftfeat fp32 tract only"] = (args.onnx, TRACT_ONLY_FLAGS)
    if compiled is not None:
        graphs["liftfeat fp32 compiled"] = (compiled, ())
    if args.int8 is not None:
        graphs["liftfeat int8"] = (args.int8, ())
    out = {}
    for label, (graph, flags) in graphs.items():
        out[label] = (graph, None, flags)
        for key, value in args.tract_knob:
            out[f"{label} {key}={value}"] = (graph, {key: value}, flags)
    return out


def int8_fits(path, width, height):
    """Whether the int8 graph has this fixed input size (or is dynamic)."""
    import onnx

    dims = onnx.load(str(path)).graph.input[0].type.tensor_type.shape.dim
    fixed = [d.dim_value for d in dims[2:]]
    return not all(fixed) or fixed == [height, width]


def measure(args):
    """All rounds: {'python': {engine: [per-round medians]}, 'ours': {...}, ...}."""
    width, height = args.size
    with tempfile.TemporaryDirectory() as tmp:
        rgb, png = prepare_image(args.image, width, height, tmp)
        if args.int8 is not None and not int8_fits(args.int8, width, height):
            print(f"note: {args.int8} is not {height}x{width}; int8 rows skipped", file=sys.stderr)
            args.int8 = None
        compiled = None
        if args.compiled:
            compiled = pathlib.Path(tmp) / "fp32.lfc"
            stats.run_checked([args.binary, "compile", "--size", f"{width}x{height}",
                               "--model", args.onnx, "--out", compiled])
        ours_models = our_variants(args, compiled)
        py = PythonEngines(args, rgb)
        py.round(WARMUP)
        per_round = {"python": {}, "ours": {}}
        load_before = stats.load_average()
        for r in range(args.rounds):
            for name, samples in py.round(args.runs).items():
                per_round["python"].setdefault(name, []).append(stats.median_ms(samples))
            for name, (model, env, flags) in ours_models.items():
                report = liftfeat_bench(args, model, png, args.runs, env, flags)
                per_round["ours"].setdefault(name, []).append(report)
            print(f"round {r + 1}/{args.rounds} done (load {stats.load_average()})", file=sys.stderr)
        load_after = stats.load_average()
    return per_round, (load_before, load_after)


def summarise(per_round):
    """Rows (engine, stage, median ms over rounds) and the goal values."""
    rows = []
    for name, medians in per_round["python"].items():
        rows.append((name, stats.median_ms(medians)))
    for name, reports in per_round["ours"].items():
        for key in ("network_ms", "extract_ms", "decode_ms", "sampling_ms", "load_parse_ms",
                    "load_optimise_ms", "mnn_f32_4096_ms", "mnn_i8_4096_ms"):
            rows.append((f"{name}: {key[:-3]}", stats.median_ms([rep[key] for rep in reports])))
        rows.append((f"{name}: peak RSS after one extract (MiB)",
                     max(rep["peak_rss_mib"] for rep in reports)))
    torch_net = per_round["python"]["pytorch network"]
    torch_ext = per_round["python"]["pytorch extract"]
    goals = {}
    for name, reports in per_round["ours"].items():
        goals[name] = {
            "extract_ratio": stats.ratio_per_round([r["extract_ms"] for r in reports], torch_ext),
            "network_ratio": stats.ratio_per_round([r["network_ms"] for r in reports], torch_net),
            "load_ms": stats.median_ms([r["load_parse_ms"] + r["load_optimise_ms"] for r in reports]),
            "mnn_i8_ms": stats.median_ms([r["mnn_i8_4096_ms"] for r in reports]),
        }
        for other in ("onnxruntime fp32", "onnxruntime int8"):
            if other in per_round["python"]:
                goals[name][f"network / {other}"] = stats.ratio_per_round(
                    [r["network_ms"] for r in reports], per_round["python"][other])
    return rows, goals


def report(args, rows, goals, loads):
    """Prints the tables."""
    width, height = args.size
    print(f"{width}x{height}, {args.threads} threads, {args.rounds} rounds x {args.runs} calls, "
          f"CPU {stats.cpu_name()}, load average before {loads[0]}, after {loads[1]}")
    print("| what | median over rounds |")
    print("|---|---|")
    for name, value in rows:
        print(f"| {name} | {value:.1f} |")
    print()
    print("| goal | " + " | ".join(goals) + " |")
    print("|---|" + "---|" * len(goals))
    for key, text, limit in GOALS:
        cells = []
        for values in goals.values():
            v = values[key]
            cells.append(f"{v:.2f} ({'met' if v <= limit else 'missed'})")
        print(f"| {text} | " + " | ".join(cells) + " |")
    extra = sorted({k for v in goals.values() for k in v if k not in {g[0] for g in GOALS}})
    for key in extra:
        print(f"| {key} (ratio) | " + " | ".join(f"{v.get(key, float('nan')):.2f}" for v in goals.values()) + " |")


def main(argv=None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description="PyTorch vs onnxruntime vs liftfeat, side by side")
    parser.add_argument("--image", type=pathlib.Path, required=True)
    parser.add_argument("--size", type=parse_size, default=(640, 480), help="WIDTHxHEIGHT")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=DEFAULT_ROUNDS)
    parser.add_argument("--runs", type=int, default=DEFAULT_RUNS, help="calls per engine per round")
    parser.add_argument("--checkpoint", type=pathlib.Path, default=DEFAULT_CHECKPOINT)
    parser.add_argument("--onnx", type=pathlib.Path, default=DEFAULT_ONNX, help="fp32 graph (ours and onnxruntime)")
    parser.add_argument("--int8", type=pathlib.Path, default=DEFAULT_INT8, help="int8 graph; 'none' to skip")
    parser.add_argument("--binary", type=pathlib.Path, default=DEFAULT_BINARY, help="release liftfeat binary")
    parser.add_argument("--tract-knob", type=parse_knob, action="append", default=[],
                        metavar="TRACT_NAME=VALUE", help="also run ours with this tract setting (repeatable)")
    parser.add_argument("--tract-only", action="store_true",
                        help="also our fp32 graph with the heads and lifting in tract, with the native stem only, and on tract alone")
    parser.add_argument("--compiled", action="store_true",
                        help="also run the fp32 graph compiled for --size (liftfeat compile)")
    parser.add_argument("--json-out", type=pathlib.Path, help="also write every measurement here")
    args = parser.parse_args(argv)
    if str(args.int8).lower() == "none":
        args.int8 = None
    if args.rounds < 1 or args.runs < 1 or args.threads < 1:
        parser.error("--rounds, --runs and --threads must be at least 1")
    if not args.binary.is_file():
        parser.error(f"{args.binary} missing: cargo build --release -p liftfeat")
    try:
        per_round, loads = measure(args)
        rows, goals = summarise(per_round)
    except (OSError, ValueError, RuntimeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    report(args, rows, goals, loads)
    if args.json_out is not None:
        args.json_out.write_text(json.dumps({"per_round": per_round, "goals": goals, "load": loads}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
