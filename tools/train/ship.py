"""Ship a trained checkpoint into runtime-std/models/.

    python -m tools.train.ship --checkpoint runs/NAME/best.pth [--out runtime-std/models]

Writes liftfeat.pth (plain authors'-format state_dict, checked to load
strictly into tools.liftfeat.model.LiftFeat; it doubles as the resume point:
`python -m tools.train.train --init runtime-std/models/liftfeat.pth ...`),
liftfeat.onnx (dynamic H/W export, checked in onnxruntime at two sizes by the
exporter) and liftfeat-int8.onnx (static int8 QDQ of that dynamic export,
calibrated at 480x640; it runs at any size).
Ship a checkpoint after `python -m tools.train.calibrate` (the keypoint
softmax calibrated for the runtime's 0.1 threshold), then regenerate
SHA256SUMS: `cd runtime-std/models && sha256sum liftfeat.onnx liftfeat-int8.onnx liftfeat.pth > SHA256SUMS`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from tools.liftfeat import export, quantize
from tools.liftfeat.model import load_checkpoint

from . import checkpoint

#: Default destination.
MODELS_DIR = Path("runtime-std/models")
#: Size of the export checked by the exporter and of the int8 calibration (VGA).
QUANT_HEIGHT, QUANT_WIDTH = 480, 640


def main(argv=None) -> int:
    """Entry point; returns the process status."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", type=Path, required=True)
    p.add_argument("--out", type=Path, default=MODELS_DIR)
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    model = load_checkpoint(args.checkpoint)
    pth = args.out / "liftfeat.pth"
    checkpoint.save_weights(pth, model)
    load_checkpoint(pth)  # strict round trip
    size = ["--height", str(QUANT_HEIGHT), "--width", str(QUANT_WIDTH)]
    dynamic = args.out / "liftfeat.onnx"
    status = export.main(["--checkpoint", str(pth), *size, "--out", str(dynamic), "--dynamic"])
    if status:
        return status
    calibration = f"{QUANT_HEIGHT}x{QUANT_WIDTH}"
    return quantize.main(["--model", str(dynamic), "--calibration-size", calibration,
                          "--out", str(args.out / "liftfeat-int8.onnx")])

if __name__ == "__main__":
    sys.exit(main())
