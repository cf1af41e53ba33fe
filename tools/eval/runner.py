"""Run feature methods over the HPatches layout and a pose-pairs file.

Every method maps an 8-bit BGR image to (keypoints N x 2, descriptors) and is
matched with mutual nearest neighbours (tools/eval/extractors.match); each image
is extracted once per method (features cached by path).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from . import align as guided
from . import metrics
from .extractors import match
from .layouts import HPair, PosePair

#: Marker of synthetic sequences in their names.
SYNTHETIC_TAG = "synth"
#: Decoded images kept so that methods share one array (and one network forward).
IMAGE_CACHE = 4
#: Group of pose pairs whose first image has no folder.
ROOT_GROUP = "."


def read_image(path: Path) -> np.ndarray:
    """8-bit BGR image (gray files are expanded to 3 channels)."""
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise FileNotFoundError(f"cannot read image {path}")
    return img


@dataclass
class FeatureStore:
    """Features of each (method, image path), extracted once, with extraction times."""

    extractors: dict
    cache: dict = field(default_factory=dict)
    seconds: dict = field(default_factory=dict)
    images: dict = field(default_factory=dict)

    def image(self, path: Path) -> np.ndarray:
        """The decoded image, the same array for every method while it is recent."""
        key = str(path)
        if key not in self.images:
            self.images[key] = read_image(path)
            while len(self.images) > IMAGE_CACHE:
                self.images.pop(next(iter(self.images)))
        return self.images[key]

    def get(self, method: str, path: Path):
        """(keypoints, descriptors, image (w, h)) of one image."""
        key = (method, str(path))
        if key not in self.cache:
            img = self.image(path)
            t0 = time.perf_counter()
            kps, desc = self.extractors[method](img)
            self.seconds.setdefault(method, []).append(time.perf_counter() - t0)
            self.cache[key] = (np.asarray(kps, np.float64).reshape(-1, 2), desc, (img.shape[1], img.shape[0]))
        return self.cache[key]

    def matched(self, method: str, path0: Path, path1: Path):
        """Matched pixel coordinates (p0, p1) and the size of image 0."""
        k0, d0, wh0 = self.get(method, path0)
        k1, d1, _ = self.get(method, path1)
        pairs = match(d0, d1)
        return k0[pairs[:, 0]], k1[pairs[:, 1]], wh0

    def drop(self, path: Path) -> None:
        """Forget the features of one image (all methods)."""
        self.cache = {k: v for k, v in self.cache.items() if k[1] != str(path)}


def aligned_homography(store: FeatureStore, pair: HPair, p0: np.ndarray, p1: np.ndarray,
                       h: np.ndarray | None, seed: int) -> np.ndarray | None:
    """`h` refined by guided patch alignment (tools.eval.align, as the Rust
    `eval hpatches --align`), re-estimated with the same estimator; `h` where
    too few points align."""
    if h is None:
        return None
    gray = [cv2.cvtColor(store.image(x), cv2.COLOR_BGR2GRAY) for x in (pair.image1, pair.image_k)]
    q, ok = guided.refine_guided(gray[0], gray[1], p0, p1, h)
    if ok.sum() < guided.MIN_POINTS:
        return h
    h_new = metrics.estimate_homography(p0[ok], q[ok], seed)
    return h if h_new is None else h_new


def run_hpatches(store: FeatureStore, pairs: list[HPair], seeds: int = 1, align: bool = False) -> dict:
    """{method: [record per pair]} with the corner error under each sampler seed
    0..seeds-1 (inf = failure), that of seed 0, and the match count; with
    `align`, each homography refined by `aligned_homography`."""
    out = {m: [] for m in store.extractors}
    for p in tqdm(pairs, desc="hpatches pairs", unit="pair"):
        for m in store.extractors:
            p0, p1, wh = store.matched(m, p.image1, p.image_k)
            hs = [metrics.estimate_homography(p0, p1, s) for s in range(seeds)]
            if align:
                hs = [aligned_homography(store, p, p0, p1, h, s) for s, h in enumerate(hs)]
            errs = [metrics.corner_error(h, p.h_1k, wh) for h in hs]
            out[m].append({"sequence": p.sequence, "kind": p.kind, "index": p.index, "matches": len(p0),
                           "corner_error": errs[0], "corner_errors": errs})
        store.drop(p.image_k)
    return out


def run_pose(store: FeatureStore, pairs: list[PosePair], seeds: int = 1) -> dict:
    """{method: [record per pair]} with the pose error under each sampler seed
    0..seeds-1 (inf = failure), that of seed 0, matches and seed 0's inliers."""
    out = {m: [] for m in store.extractors}
    for p in tqdm(pairs, desc="pose pairs", unit="pair"):
        for m in store.extractors:
            p0, p1, _ = store.matched(m, p.image0, p.image1)
            ests = [metrics.estimate_pose(p0, p1, p.k0, p.k1, s) for s in range(seeds)]
            errs = [metrics.FAILED if e is None else metrics.pose_error(e[0], e[1], p.t_0to1) for e in ests]
            out[m].append({"pair": p.name, "group": Path(p.name).parent.name or ROOT_GROUP, "matches": len(p0),
                           "inliers": 0 if ests[0] is None else ests[0][2], "pose_error_deg": errs[0],
                           "pose_errors_deg": errs,
                           "epipolar_precision": metrics.epipolar_precision(p0, p1, p.k0, p.k1, p.t_0to1)})
        store.drop(p.image0)
        store.drop(p.image1)
    return out


def hpatches_groups(records: list[dict]) -> dict[str, list[dict]]:
    """Records by group: i / v overall, synthetic vs real splits, and each real sequence."""
    groups: dict[str, list[dict]] = {}
    for r in records:
        synth = SYNTHETIC_TAG in r["sequence"]
        for g in (r["kind"], f"{r['kind']} ({'synthetic' if synth else 'real'})"):
            groups.setdefault(g, []).append(r)
        if not synth:
            groups.setdefault(f"seq {r['sequence']}", []).append(r)
    return groups


def over_seeds(metric, per_pair: list[list[float]]) -> dict:
    """`metric` (errors -> {name: value}) under each seed: the mean over the
    seeds, and NAME_min / NAME_max when there are several."""
    e = np.array(per_pair, np.float64).reshape(len(per_pair), -1)
    per_seed = [metric(e[:, s]) for s in range(e.shape[1])]
    out = {k: float(np.mean([d[k] for d in per_seed])) for k in per_seed[0]}
    if len(per_seed) > 1:
        for k in per_seed[0]:
            out[f"{k}_min"] = float(min(d[k] for d in per_seed))
            out[f"{k}_max"] = float(max(d[k] for d in per_seed))
    return out


def _seed_errors(r: dict, one: str, every: str) -> list[float]:
    """A record's errors under every seed (a record without them: its one error)."""
    return r.get(every, [r[one]])


def summarise_hpatches(records: list[dict]) -> dict:
    """MHA@3/5/7 (mean over the seeds, with min / max), median corner error
    (over pairs and seeds) and mean matches per group."""
    out = {}
    for g, rs in hpatches_groups(records).items():
        errs = [_seed_errors(r, "corner_error", "corner_errors") for r in rs]
        out[g] = {"pairs": len(rs), "seeds": len(errs[0]), **over_seeds(metrics.mha, errs),
                  "median_corner_error": float(np.median(errs)),
                  "mean_matches": float(np.mean([r["matches"] for r in rs]))}
    return out


def summarise_pose(records: list[dict]) -> dict:
    """AUC@5/10/20 (mean over the seeds, with min / max), median error (over
    pairs and seeds) and mean matches, over all pairs and per group."""
    groups = {"all": records}
    for r in records:
        groups.setdefault(f"group {r['group']}", []).append(r)
    out = {}
    for g, rs in groups.items():
        errs = [_seed_errors(r, "pose_error_deg", "pose_errors_deg") for r in rs]
        out[g] = {"pairs": len(rs), "seeds": len(errs[0]), **over_seeds(metrics.auc, errs),
                  "median_error_deg": float(np.median(errs)),
                  "mean_matches": float(np.mean([r["matches"] for r in rs])),
                  "mean_inliers": float(np.mean([r["inliers"] for r in rs])),
                  "epipolar_precision": float(np.mean([r["epipolar_precision"] for r in rs]))}
    return out
