"""CPU timings: PyTorch network, full reference extraction, onnxruntime.

    python -m tools.liftfeat.bench --height 480 --width 640 --threads 2 [--checkpoint X.pth] [--int8 m.onnx]

Median of ``--runs`` (>= 10) timed runs after ``--warmup`` runs. The ONNX
model is exported at the requested size into a temporary folder. Timings on
a shared machine are indicative only.
"""

import argparse
import pathlib
import statistics
import sys
import tempfile
import time

import numpy as np
import torch

from . import reference as ref
from .export import INPUT_NAME, OUTPUT_NAMES, build_model, export
from .seeded import FIXTURE_SEED

#: Default thread count.
DEFAULT_THREADS = 2
#: Minimum and default number of timed runs.
MIN_RUNS = 10
#: Default warm-up runs.
DEFAULT_WARMUP = 3
#: Milliseconds per second.
MS = 1000.0


def timed(fn, runs: int, warmup: int):
    """Median and min wall time of ``fn()`` in ms."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append((time.perf_counter() - start) * MS)
    return statistics.median(times), min(times)


def bench_image(height: int, width: int) -> np.ndarray:
    """A deterministic textured 8-bit RGB image (timings do not depend on content much)."""
    rng = np.random.default_rng(0)
    y, x = np.mgrid[0:height, 0:width]
    base = 128 + 60 * np.sin(x / 7.0) * np.cos(y / 11.0) + rng.normal(0, 20, (height, width))
    return np.repeat(np.clip(base, 0, 255).astype(np.uint8)[:, :, None], 3, axis=2)


def ort_model(path, threads: int):
    """The ONNX model loaded in onnxruntime on CPU with the given intra-op threads."""
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])


def run(height, width, threads, runs, warmup, checkpoint=None, int8=None):
    """Rows (name, median ms, min ms)."""
    torch.set_num_threads(threads)
    model = build_model(checkpoint, None if checkpoint else FIXTURE_SEED)
    image = bench_image(height, width)
    x = ref.preprocess(image)
    rows = []
    with torch.no_grad():
        rows.append(("pytorch network", *timed(lambda: model(x), runs, warmup)))
        rows.append(("pytorch full extract", *timed(lambda: ref.extract(model, image), runs, warmup)))
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / "m.onnx"
        export(model, path, x.shape[2], x.shape[3])
        sess = ort_model(path, threads)
        feed = {INPUT_NAME: x.numpy()}
        rows.append(("onnxruntime f32 network", *timed(lambda: sess.run(list(OUTPUT_NAMES), feed), runs, warmup)))
    if int8 is not None:
        sess8 = ort_model(int8, threads)
        rows.append(("onnxruntime int8 network", *timed(lambda: sess8.run(list(OUTPUT_NAMES), feed), runs, warmup)))
    return rows


def main(argv=None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description="CPU timings of LiftFeat")
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--threads", type=int, default=DEFAULT_THREADS)
    parser.add_argument("--runs", type=int, default=MIN_RUNS)
    parser.add_argument("--warmup", type=int, default=DEFAULT_WARMUP)
    parser.add_argument("--checkpoint", type=pathlib.Path, help="default: seeded weights")
    parser.add_argument("--int8", type=pathlib.Path, help="also time this int8 ONNX (same size)")
    args = parser.parse_args(argv)
    if args.runs < MIN_RUNS:
        parser.error(f"--runs must be >= {MIN_RUNS}")
    try:
        rows = run(args.height, args.width, args.threads, args.runs, args.warmup, args.checkpoint, args.int8)
    except (OSError, ValueError, RuntimeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(f"{args.height}x{args.width}, {args.threads} threads, median of {args.runs} runs after {args.warmup} warm-up")
    print(f"| {'what':<26} | median ms | min ms |")
    print(f"|{'-' * 28}|-----------|--------|")
    for name, med, best in rows:
        print(f"| {name:<26} | {med:9.1f} | {best:6.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
