"""Small statistics and system probes for the comparison harness (no torch)."""

import os
import pathlib
import statistics
import subprocess

def median_ms(samples):
    """Median of a non-empty list of milliseconds."""
    if not samples:
        raise ValueError("no samples")
    return statistics.median(samples)


def ratio_per_round(ours, theirs):
    """Median over rounds of ours[r] / theirs[r] (each a per-round median)."""
    pairs = [(o, t) for o, t in zip(ours, theirs) if t > 0]
    if not pairs:
        raise ValueError("no rounds to compare")
    return statistics.median(o / t for o, t in pairs)


def load_average():
    """The three load averages as a string (``uptime``'s numbers)."""
    one, five, fifteen = os.getloadavg()
    return f"{one:.2f} {five:.2f} {fifteen:.2f}"


def cpu_name():
    """The CPU model from /proc/cpuinfo, or 'unknown'."""
    info = pathlib.Path("/proc/cpuinfo")
    if info.is_file():
        for line in info.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return "unknown"


def run_checked(cmd, env=None):
    """Run ``cmd`` (with ``env`` added to the environment) and return its
    stdout; RuntimeError with its stderr if it fails.

    (Peak memory is not taken from ``wait4`` here: on Linux a child's
    ``ru_maxrss`` starts from the forking parent's resident set, which for a
    process holding PyTorch is hundreds of MiB. The binary reports its own.)
    """
    full_env = None if not env else {**os.environ, **env}
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, check=False, env=full_env)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} failed ({proc.returncode}): {proc.stderr.strip()}")
    return proc.stdout
