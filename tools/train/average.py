"""Uniform average of checkpoints of the same network (snapshot averaging).

    python -m tools.train.average --out runs/avg.pth A.pth B.pth [C.pth ...]

Each input is a plain state_dict or a training checkpoint (its ``model``).
Every floating-point tensor is the mean of the inputs; other tensors (e.g.
BatchNorm's ``num_batches_tracked``) are taken from the first. The inputs
must have the same keys and shapes. The output is a plain state_dict in the
authors' format, which ``tools.train.calibrate`` and ``tools.train.ship``
take.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch


def state_dict_of(path: Path) -> dict:
    """The model state_dict held in ``path``."""
    state = torch.load(path, map_location="cpu", weights_only=False)
    return state["model"] if "model" in state else state


def average(states: list[dict]) -> dict:
    """Mean of the floating-point tensors of ``states`` (same keys, shapes)."""
    if not states:
        raise ValueError("nothing to average")
    first = states[0]
    for i, s in enumerate(states[1:], start=1):
        if s.keys() != first.keys():
            raise ValueError(f"input {i} has other tensors than input 0")
        for k, v in s.items():
            if v.shape != first[k].shape:
                raise ValueError(f"input {i}: {k} is {tuple(v.shape)}, input 0 {tuple(first[k].shape)}")
    out = {}
    for k, v in first.items():
        if v.is_floating_point():
            out[k] = torch.stack([s[k] for s in states]).mean(dim=0)
        else:
            out[k] = v.clone()
    return out


def main(argv=None) -> int:
    """Entry point; returns the process status."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("inputs", type=Path, nargs="+")
    args = p.parse_args(argv)
    try:
        avg = average([state_dict_of(x) for x in args.inputs])
    except (OSError, ValueError, KeyError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    torch.save(avg, args.out)
    print(f"wrote {args.out}: mean of {len(args.inputs)} checkpoints")
    return 0


if __name__ == "__main__":
    sys.exit(main())
