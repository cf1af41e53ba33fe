"""Resumable training checkpoints.

A checkpoint holds the model state_dict in the authors' format (keys of
tools/liftfeat/state_dict.tsv) under ``model``, so ``tools.liftfeat.model.load_checkpoint``
reads it directly; plus the optimizer state, the step, the torch RNG state and
the run arguments. Without ``optimizer`` (a shipped model) resuming restarts
Adam's moments and keeps everything else.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch


def save(path: Path, model: torch.nn.Module, step: int, optimizer=None,
         extra: dict | None = None) -> None:
    """Write a checkpoint atomically (temporary file, then rename)."""
    state = {"model": model.state_dict(), "step": step,
             "torch_rng": torch.get_rng_state(), "extra": extra or {}}
    if optimizer is not None:
        state["optimizer"] = optimizer.state_dict()
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(state, tmp)
    os.replace(tmp, path)


def save_weights(path: Path, model: torch.nn.Module) -> None:
    """Write the plain authors'-format state_dict (no wrapper)."""
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(model.state_dict(), tmp)
    os.replace(tmp, path)


def load(path: Path, model: torch.nn.Module, optimizer=None) -> dict:
    """Restore model (strict), optimizer (if both have it) and RNG; return the dict.

    A plain state_dict is accepted too (step 0).
    """
    state = torch.load(path, map_location="cpu", weights_only=False)
    if "model" not in state:
        state = {"model": state, "step": 0, "extra": {}}
    model.load_state_dict(state["model"], strict=True)
    if optimizer is not None and "optimizer" in state:
        optimizer.load_state_dict(state["optimizer"])
    if "torch_rng" in state:
        torch.set_rng_state(state["torch_rng"])
    return state
