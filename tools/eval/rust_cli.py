"""Optional row of the Rust CLI: ``liftfeat eval hpatches DIR --json F`` / ``eval pairs FILE --json F``.

The CLI's JSON layout is its own; the headline numbers are picked from it by
key names (MHA at 3/5/7 split into illumination / viewpoint, AUC at 5/10/20),
and the whole JSON is kept in the results.
"""

from __future__ import annotations

import json
import re
import subprocess
import tempfile
from pathlib import Path

from .metrics import AUC_DEG, MHA_PX

#: Longest a CLI run may take (seconds).
CLI_TIMEOUT_S = 3600
#: Words that mark the illumination and viewpoint halves of the HPatches JSON.
SPLIT_WORDS = {"i": ("illum",), "v": ("view",)}


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _threshold_pairs(value) -> bool:
    """A list of [threshold, value] pairs, as in ``"mha": [[3, 0.5], [5, 0.7]]``."""
    return (isinstance(value, list) and bool(value)
            and all(isinstance(p, list) and len(p) == 2 and all(map(_is_number, p)) for p in value))


def flatten(value, prefix: str = "") -> dict[str, float]:
    """{'a.b.c': number} of every numeric leaf of a JSON value.

    A list of [threshold, value] pairs becomes leaves named by the threshold
    (``mha.3``); other list items are named ``[i]``.
    """
    out = {}
    if isinstance(value, dict):
        for k, v in value.items():
            out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    elif _threshold_pairs(value):
        for t, v in value:
            out[f"{prefix}.{t:g}"] = float(v)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            out.update(flatten(v, f"{prefix}[{i}]"))
    elif _is_number(value):
        out[prefix] = float(value)
    return out


def pick(flat: dict[str, float], words: tuple[str, ...], metric: str, threshold: int) -> float | None:
    """First leaf whose path names the metric, all words, and the threshold as a number, not in a list."""
    num = re.compile(rf"(^|[^0-9.]){threshold}([^0-9]|$)")
    for path, v in flat.items():
        low = path.lower()
        last = low.rsplit(".", 1)[-1]
        if "[" not in low and metric in low and all(w in low for w in words) and num.search(last):
            return v
    return None


def picked_numbers(kind: str, data) -> dict[str, float]:
    """The headline numbers found in the CLI's JSON."""
    flat = flatten(data)
    out = {}
    if kind == "hpatches":
        for split, words in SPLIT_WORDS.items():
            for t in MHA_PX:
                v = pick(flat, words, "mha", t)
                if v is not None:
                    out[f"{split} MHA@{t}"] = v
    else:
        for t in AUC_DEG:
            v = pick(flat, (), "auc", t)
            if v is not None:
                out[f"AUC@{t}"] = v
    return out


def run(binary: Path, kind: str, target: Path, extra: list[str]) -> dict:
    """Run ``binary eval KIND TARGET --json F`` and return {json, picked} or {error}."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "eval.json"
        cmd = [str(binary), "eval", kind, str(target), "--json", str(out), *extra]
        try:
            res = subprocess.run(cmd, capture_output=True, text=True, timeout=CLI_TIMEOUT_S)
        except (OSError, subprocess.TimeoutExpired) as err:
            return {"command": cmd, "error": f"could not run: {err}"}
        if res.returncode != 0 or not out.is_file():
            return {"command": cmd, "error": f"exit {res.returncode}: {res.stderr.strip()[-500:]}"}
        try:
            data = json.loads(out.read_text())
        except json.JSONDecodeError as err:
            return {"command": cmd, "error": f"bad JSON: {err}"}
    return {"command": cmd, "json": data, "picked": picked_numbers(kind, data)}
