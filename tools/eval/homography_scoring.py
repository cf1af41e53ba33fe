"""Which consensus scoring makes a homography accurate on our own matches.

    cargo build --release -p liftfeat
    python -m tools.eval.homography_scoring [--seeds 4] [--min-iterations 300]

A study for the Rust estimator (`runtime-std/src/geometry/`), in numpy so
that a scoring can be tried before it is ported. It matches the real
homography pairs of tools/eval/evaluate.py (graf, Suzanne, vismatch) with the
release CLI (`liftfeat match --json`: the shipped model, MNN), then runs one
consensus loop (uniform 4-point samples, normalised DLT, adaptive iteration
count at confidence 0.999) with different scores and local optimisations:

- ``msac+ls``: our Rust estimator's scheme, MSAC (truncated quadratic) with
  least-squares refits on the inliers;
- ``magsac++``: the MAGSAC++ loss (Barath et al., CVPR 2020; 4 degrees of
  freedom, k = 3.64, sigma_max = threshold / k) with refits weighted by
  MAGSAC++'s marginalised weights (sigma-consensus++), or by least squares;

and prints the corner error per seed next to OpenCV's USAC_MAGSAC (3 px)
on the same matches. Needs opencv and numpy, not torch.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import subprocess
import tempfile

import cv2
import numpy as np

from .evaluate import corner_error, real_pairs
from .real_sets import EVAL_DIR

#: The release binary.
BINARY = pathlib.Path(__file__).resolve().parents[2] / "target" / "release" / "liftfeat"
#: 0.99 quantile of the chi distribution with 4 degrees of freedom (MAGSAC++).
CHI_K = 3.64
#: Points of a minimal homography sample; fewest points for a refit.
SAMPLE, MIN_REFIT = 4, 8
#: Iteration cap, confidence and local-optimisation steps of the loop.
MAX_ITERATIONS, CONFIDENCE, LO_STEPS = 10_000, 0.999, 10
#: Residual given to points that map to infinity.
FAR = 1e9


def matched_points(a_path, b_path, folder):
    """Keypoint pairs of the CLI's matches between two image files."""
    out = pathlib.Path(folder) / "m.json"
    subprocess.run([BINARY, "match", a_path, b_path, "--json", out, "--threads", "1"],
                   check=True, capture_output=True)
    j = json.loads(out.read_text())
    ka = np.array([k[:2] for k in j["a"]["keypoints"]], np.float64)
    kb = np.array([k[:2] for k in j["b"]["keypoints"]], np.float64)
    m = np.array([[int(x[0]), int(x[1])] for x in j["matches"]], int).reshape(-1, 2)
    return ka[m[:, 0]], kb[m[:, 1]]


def normaliser(p):
    """Hartley normalisation: centroid to 0, mean distance sqrt(2)."""
    c = p.mean(axis=0)
    s = math.sqrt(2) / max(float(np.sqrt(((p - c) ** 2).sum(axis=1)).mean()), 1e-12)
    return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1]])


def dlt(p, q, w=None):
    """(Weighted) normalised DLT homography p -> q, or None."""
    t1, t2 = normaliser(p), normaliser(q)
    ph = (t1 @ np.c_[p, np.ones(len(p))].T).T
    qh = (t2 @ np.c_[q, np.ones(len(q))].T).T
    rows = []
    for (x, y, _), (u, v, _) in zip(ph, qh):
        rows.append([-x, -y, -1, 0, 0, 0, u * x, u * y, u])
        rows.append([0, 0, 0, -x, -y, -1, v * x, v * y, v])
    a = np.array(rows)
    if w is not None:
        a = a * np.repeat(np.sqrt(w), 2)[:, None]
    h = np.linalg.svd(a)[2][-1].reshape(3, 3)
    h = np.linalg.inv(t2) @ h @ t1
    return h / h[2, 2] if abs(h[2, 2]) > 1e-12 else None


def residuals(h, p, q):
    """Forward transfer error of every pair (pixels)."""
    x = (h @ np.c_[p, np.ones(len(p))].T).T
    with np.errstate(all="ignore"):
        r = np.linalg.norm(x[:, :2] / x[:, 2:] - q, axis=1)
    r[~np.isfinite(r)] = FAR
    return r


def upper_gamma_1_5(x):
    """Upper incomplete gamma function Gamma(3/2, x)."""
    erfc = np.vectorize(math.erfc, otypes=[float])
    return 0.5 * math.sqrt(math.pi) * erfc(np.sqrt(x)) + np.sqrt(x) * np.exp(-x)


def lower_gamma_2_5(x):
    """Lower incomplete gamma function gamma(5/2, x)."""
    return 0.75 * math.sqrt(math.pi) - (1.5 * upper_gamma_1_5(x) + x ** 1.5 * np.exp(-x))


#: Gamma(3/2, k^2 / 2) and gamma(5/2, k^2 / 2).
GAMMA_K = float(upper_gamma_1_5(np.array(CHI_K ** 2 / 2)))
LOWER_K = float(lower_gamma_2_5(np.array(CHI_K ** 2 / 2)))


def magsac_cost(r, threshold):
    """MAGSAC++ loss summed over pairs (lower is better; constant factors dropped)."""
    s = threshold / CHI_K
    x = r ** 2 / (2 * s * s)
    inl = r < threshold
    loss = np.full_like(r, s * s / 2 * LOWER_K)
    loss[inl] = s * s / 2 * lower_gamma_2_5(x[inl]) + r[inl] ** 2 / 4 * (upper_gamma_1_5(x[inl]) - GAMMA_K)
    return float(loss.sum())


def magsac_weights(r, threshold):
    """sigma-consensus++ weights (0 beyond the threshold)."""
    s = threshold / CHI_K
    w = np.zeros_like(r)
    inl = r < threshold
    w[inl] = upper_gamma_1_5(r[inl] ** 2 / (2 * s * s)) - GAMMA_K
    return w


def msac_cost(r, threshold):
    """MSAC truncated quadratic."""
    return float(np.minimum(r ** 2, threshold ** 2).sum())


def refit_least_squares(h, p, q, threshold):
    """Least squares on the inliers."""
    inl = residuals(h, p, q) < threshold
    return dlt(p[inl], q[inl]) if inl.sum() >= MIN_REFIT else None


def refit_weighted(h, p, q, threshold):
    """Weighted least squares with the MAGSAC++ weights."""
    w = magsac_weights(residuals(h, p, q), threshold)
    keep = w > 0
    return dlt(p[keep], q[keep], w[keep]) if keep.sum() >= MIN_REFIT else None


def local_optimise(h, cost, p, q, threshold, score, refit):
    """Refits while the score falls."""
    for _ in range(LO_STEPS):
        h2 = refit(h, p, q, threshold)
        if h2 is None:
            break
        c2 = score(residuals(h2, p, q), threshold)
        if c2 >= cost:
            break
        h, cost = h2, c2
    return h, cost


def needed_iterations(inlier_share):
    """Samples for one all-inlier sample at CONFIDENCE (the cap when hopeless)."""
    all_inliers = inlier_share ** SAMPLE
    if all_inliers >= 1.0:
        return 0
    if all_inliers <= 0.0:
        return MAX_ITERATIONS
    return min(MAX_ITERATIONS, math.ceil(math.log(1 - CONFIDENCE) / math.log(1 - all_inliers)))


def consensus(p, q, threshold, score, refit, seed, min_iterations):
    """Best homography of the loop under `score`."""
    rng = np.random.default_rng(seed)
    best, best_cost, needed, it = None, math.inf, MAX_ITERATIONS, 0
    while it < min(needed, MAX_ITERATIONS):
        it += 1
        sample = rng.choice(len(p), SAMPLE, replace=False)
        h = dlt(p[sample], q[sample])
        if h is None:
            continue
        cost = score(residuals(h, p, q), threshold)
        if cost < best_cost:
            best, best_cost = local_optimise(h, cost, p, q, threshold, score, refit)
            share = float((residuals(best, p, q) < threshold).mean())
            needed = max(min_iterations, needed_iterations(share))
    return best


#: (label, score, refit, threshold px) of the variants compared.
VARIANTS = (
    ("msac+ls 3px (ours)", msac_cost, refit_least_squares, 3.0),
    ("magsac++ score, ls refit 3px", magsac_cost, refit_least_squares, 3.0),
    ("magsac++ weighted refit 3px", magsac_cost, refit_weighted, 3.0),
    ("magsac++ weighted refit 6px", magsac_cost, refit_weighted, 6.0),
    ("magsac++ weighted refit 10px", magsac_cost, refit_weighted, 10.0),
)


def main(argv=None) -> None:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--eval-dir", type=pathlib.Path, default=EVAL_DIR)
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--min-iterations", type=int, default=0)
    ap.add_argument("--only", help="comma-separated name parts of the pairs to run (default: all), "
                                   "e.g. graf,suzanne; vismatch (14 %% inliers) runs the full 10,000 "
                                   "iterations and takes minutes per variant")
    args = ap.parse_args(argv)
    if not BINARY.is_file():
        ap.error(f"{BINARY} missing: cargo build --release -p liftfeat")
    with tempfile.TemporaryDirectory() as tmp:
        wanted = None if args.only is None else args.only.split(",")
        for name, img_a, img_b, h_true in real_pairs(args.eval_dir):
            if wanted is not None and not any(w in name for w in wanted):
                continue
            pa, pb = pathlib.Path(tmp) / "a.png", pathlib.Path(tmp) / "b.png"
            cv2.imwrite(str(pa), img_a)
            cv2.imwrite(str(pb), img_b)
            p, q = matched_points(pa, pb, tmp)
            hw = img_a.shape[:2]
            share = float((residuals(h_true, p, q) < 3.0).mean())
            h_cv, _ = cv2.findHomography(p, q, cv2.USAC_MAGSAC, 3.0, maxIters=MAX_ITERATIONS, confidence=CONFIDENCE)
            print(f"{name}: {len(p)} matches, {share:.2f} within 3 px of the true H; "
                  f"OpenCV USAC_MAGSAC 3px: {corner_error(h_cv, h_true, hw):.1f} px", flush=True)
            for label, score, refit, thr in VARIANTS:
                errs = [corner_error(consensus(p, q, thr, score, refit, s, args.min_iterations), h_true, hw)
                        for s in range(args.seeds)]
                print(f"  {label}: corner error per seed {[round(e, 1) for e in errs]}", flush=True)


if __name__ == "__main__":
    main()
