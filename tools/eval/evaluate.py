"""Evaluate a checkpoint against XFeat, ORB and SIFT.

    python -m tools.eval.evaluate --checkpoint runtime-std/models/liftfeat.pth [--json out.json]

Reports (1) MNN accuracy of the dense 1/8 cells on the held-out synthetic
pairs (photos never used for training crops), for our lifted and raw
descriptors and for XFeat's dense descriptors; (2) homography accuracy at
3/5/7 px (mean corner error, cv2.findHomography with USAC_MAGSAC, 3 px;
the mean over --seeds estimator seeds, with its min and max),
with the match precision (matches within 3 px of the true H), on
the held-out synthetic pairs (labelled synthetic) and, if data/eval/ exists,
on graf1->graf3, Suzanne2->Suzanne1 and vismatch original->warped; (3)
relative pose (essential matrix, USAC_MAGSAC) on the 12 OAK-D pairs (AUC
5/10/20 deg, the mean over the seeds, with its min and max) and motorcycle (median over the seeds), with the match precision of these rectified pairs
(row kept within 1.5 px, disparity inside the OAK-D depth range or within 3 px
of motorcycle's ground truth; pose on rectified pairs alone rewards any
row-aligned matches); (4) the mean angle between our normal head and
the finite-difference normals of motorcycle's ground-truth depth; (5)
frame-to-frame VO on the rendered corridor of the Rust VO test
(:mod:`tools.eval.vo`: rotation, translation and ATE errors); (6)
the bar, every pair pooled (:mod:`tools.eval.bar`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np
import torch

from tools.data.images import DEFAULT_IMAGE_DIR, load_photos
from tools.liftfeat.model import load_checkpoint
from tools.render.homography_pairs import HELDOUT_CROP, HELDOUT_PAIRS, heldout_pairs
from tools.render.normals import normals_from_depth

from . import vo
from .align import aligned_matches, guided_homography
from .bar import bar_summary, print_bar
from .dense import XFeatDense, heldout_accuracy, student_fn, xfeat_fn
from .estimators import SEEDS, homography_params
from .extractors import CvExtractor, ForwardCache, MinSide, OursExtractor, XFeatExtractor, match
from .pose import match_precision, pose_errors, seeded_auc, stereo_pairs
from .real_sets import (EVAL_DIR, MOTO_BASELINE, MOTO_DOFFS, MOTO_F, MOTORCYCLE_DATA, OPENCV_DATA, SUZANNE_K, SUZANNE_R1,
                        SUZANNE_R2, VISMATCH_CORNERS, VISMATCH_DATA)

#: Corner-error thresholds (pixels) of the homography accuracy.
THRESHOLDS = (3, 5, 7)
#: Reprojection threshold of the robust estimator (pixels).
RANSAC_PX = 3.0
#: Distance (pixels) under the true H within which a homography match is correct.
MATCH_PX = 3.0
#: Minimum matches for a homography.
MIN_MATCHES = 4

#: The parts of one evaluation (--parts).
PARTS = ("homography", "pose", "vo", "normal")


def parse_parts(text: str) -> tuple[str, ...]:
    """Parts from "a,b", checked against PARTS."""
    parts = tuple(t.strip() for t in text.split(",") if t.strip())
    unknown = sorted(set(parts) - set(PARTS))
    if unknown:
        raise argparse.ArgumentTypeError(f"unknown parts {unknown}; parts: {', '.join(PARTS)}")
    return parts



def corner_error(h_est, h_gt, hw) -> float:
    """Mean distance of the 4 image corners mapped by the estimated and true H."""
    if h_est is None:
        return float("inf")
    h, w = hw
    c = np.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], np.float64).reshape(-1, 1, 2)
    a = cv2.perspectiveTransform(c, h_est)
    b = cv2.perspectiveTransform(c, h_gt)
    return float(np.linalg.norm(a - b, axis=2).mean())


def homography_precision(p1: np.ndarray, p2: np.ndarray, h_gt: np.ndarray) -> float:
    """Fraction of matches p1 -> p2 within MATCH_PX of p1 mapped by the true H (0 for none).

    Unlike the corner error it involves no robust estimator, so it moves
    only with the matches themselves.
    """
    if len(p1) == 0:
        return 0.0
    mapped = cv2.perspectiveTransform(p1.reshape(-1, 1, 2).astype(np.float64), h_gt).reshape(-1, 2)
    return float((np.linalg.norm(mapped - p2, axis=1) <= MATCH_PX).mean())


def estimate(extractor, img1, img2, h_gt=None, seeds: int = 1, align: bool = False):
    """Robust homographies img1 -> img2 under estimator seeds 0..seeds-1 (None
    where it fails), the match count and, given the true `h_gt`, the match
    precision (else NaN). With `align` each homography is refined by guided
    patch alignment (`tools.eval.align.guided_homography`, the Rust
    `refine_homography_by_alignment`)."""
    k1, d1 = extractor(img1)
    k2, d2 = extractor(img2)
    pairs = match(d1, d2)
    p1, p2 = k1[pairs[:, 0]].astype(np.float64), k2[pairs[:, 1]].astype(np.float64)
    prec = homography_precision(p1, p2, h_gt) if h_gt is not None else float("nan")
    if len(pairs) < MIN_MATCHES:
        return [None] * seeds, len(pairs), prec
    hs = [cv2.findHomography(p1, p2, homography_params(RANSAC_PX, s))[0] for s in range(seeds)]
    if align:
        hs = [h if h is None else guided_homography(img1, img2, p1, p2, h, s, RANSAC_PX)[1] for s, h in enumerate(hs)]
    return hs, len(pairs), prec


def real_pairs(root: Path) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
    """(name, img1, img2, H 1->2) of the public homography pairs that are present."""
    out = []
    cv_dir = root / OPENCV_DATA
    if (cv_dir / "graf1.png").exists():
        fs = cv2.FileStorage(str(cv_dir / "H1to3p.xml"), cv2.FILE_STORAGE_READ)
        h13 = fs.getNode("H13").mat()
        fs.release()
        out.append(("graf1->graf3", cv2.imread(str(cv_dir / "graf1.png")),
                    cv2.imread(str(cv_dir / "graf3.png")), h13))
    if (cv_dir / "Blender_Suzanne1.jpg").exists():
        k = SUZANNE_K
        h21 = k @ SUZANNE_R1 @ SUZANNE_R2.T @ np.linalg.inv(k)
        out.append(("suzanne2->suzanne1", cv2.imread(str(cv_dir / "Blender_Suzanne2.jpg")),
                    cv2.imread(str(cv_dir / "Blender_Suzanne1.jpg")), h21))
    vm = root / VISMATCH_DATA
    if (vm / "original.jpg").exists():
        orig = cv2.imread(str(vm / "original.jpg"))
        warped = cv2.imread(str(vm / "warped.jpg"))
        hw, ww = warped.shape[:2]
        ho, wo = orig.shape[:2]
        src = np.array([[0, 0], [ww, 0], [ww, hw], [0, hw]], np.float32)
        dst = (VISMATCH_CORNERS * [wo, ho]).astype(np.float32)
        h_w2o = cv2.getPerspectiveTransform(src, dst)
        out.append(("vismatch original->warped", orig, warped, np.linalg.inv(h_w2o)))
    return out


def synthetic_pairs(photos_dir: Path, count: int, crop: int):
    """The held-out synthetic pairs as 8-bit images with their H (labelled synthetic)."""
    photos = load_photos(photos_dir)
    pairs = heldout_pairs(photos.heldout, count, crop)
    to8 = lambda im: np.clip(np.rint(im * 255), 0, 255).astype(np.uint8)  # noqa: E731
    return photos, pairs, [(f"synthetic-{i}", to8(p.img1), to8(p.img2), p.h_1to2)
                           for i, p in enumerate(pairs)]


def accuracy(errors: list[list[float]]) -> dict:
    """Fraction of pairs under each corner-error threshold.

    `errors` holds each pair's errors under seeds 0..S-1: the fraction is
    taken per seed, then its mean, min and max over the seeds; the per-seed
    and per-pair lists are what `tools.eval.bar` pools and resamples.
    """
    e = np.array(errors, np.float64).reshape(len(errors), -1) if errors else np.zeros((0, 1))
    out = {}
    for t in THRESHOLDS:
        per_seed = (e <= t).mean(axis=0) if len(e) else np.zeros(1)
        out[f"@{t}px"] = float(per_seed.mean())
        out[f"@{t}px_min"], out[f"@{t}px_max"] = float(per_seed.min()), float(per_seed.max())
        out[f"@{t}px_per_seed"] = [float(v) for v in per_seed]
        out[f"@{t}px_per_pair"] = [float(v) for v in (e <= t).mean(axis=1)] if len(e) else []
    return out


def main(argv=None) -> None:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", type=Path, required=True)
    p.add_argument("--images", type=Path, default=DEFAULT_IMAGE_DIR)
    p.add_argument("--eval-dir", type=Path, default=EVAL_DIR)
    p.add_argument("--pairs", type=int, default=HELDOUT_PAIRS, help="held-out synthetic pairs")
    p.add_argument("--crop", type=int, default=HELDOUT_CROP)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--threshold", type=float, default=None,
                   help="detection threshold of our model (default: the reference 0.1)")
    p.add_argument("--extra-threshold", type=float, default=None,
                   help="also report our model at this detection threshold (labelled)")
    p.add_argument("--skip-peers", action="store_true",
                   help="evaluate only our model (no XFeat / ORB / SIFT rows; faster)")
    p.add_argument("--seeds", type=int, default=SEEDS,
                   help="estimator seeds of each homography and pose (1 = the plain cv2.USAC_MAGSAC of earlier runs)")
    p.add_argument("--parts", type=parse_parts, default=PARTS,
                   help=f"comma-separated parts to run, of {','.join(PARTS)} (default: all)")
    p.add_argument("--vo-dir", type=Path, default=vo.VO_DIR, help="rendered VO sequence")
    p.add_argument("--vo-seeds", type=int, default=0,
                   help="also run the VO with estimator seeds 0..N-1 (vo.evaluate_seeds; "
                        "the plain VO rows use one unseeded run)")
    p.add_argument("--align", action="store_true",
                   help="refine every method's homographies by guided patch alignment "
                        "(tools.eval.align; the Rust `eval hpatches --align`), and "
                        "estimate its poses and VO steps from the matches that align "
                        "(translation only; the Rust `eval pairs --align`, `vo --align`)")
    p.add_argument("--oakd-calibration", choices=("row-corrected", "nominal"), default="row-corrected",
                   help="OAK-D right camera: with the rig's measured row model (tools.eval.stereo_rows) "
                        "or as the dataset gives it")
    p.add_argument("--min-side", type=int, metavar="N",
                   help="run every method on images scaled up so their longest side is at least N px "
                        "(ours in float as the CLI's --min-side, the peers on 8 bits: extractors.MinSide); "
                        "larger images are unchanged")
    p.add_argument("--json", type=Path, help="write the results here")
    args = p.parse_args(argv)
    if args.min_side is not None and args.min_side < 1:
        p.error("--min-side must be at least 1")
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(1)

    model = load_checkpoint(args.checkpoint)
    _, held, synth = synthetic_pairs(args.images, args.pairs, args.crop)
    res = {"checkpoint": str(args.checkpoint), "align": args.align, "heldout_mnn_cell_accuracy": {}}
    acc = heldout_accuracy(student_fn(model), held)
    res["heldout_mnn_cell_accuracy"] = {"ours_lifted": acc["lifted"], "ours_raw": acc["raw"],
                                        "xfeat_dense": heldout_accuracy(xfeat_fn(XFeatDense()), held)["raw"]}
    thr = {} if args.threshold is None else {"threshold": args.threshold}
    res["ours_threshold"] = args.threshold if args.threshold is not None else 0.1
    fwd = ForwardCache(model)
    ms = {"min_side": args.min_side}
    peer = (lambda ext: ext) if args.min_side is None else (lambda ext: MinSide(ext, args.min_side))
    extra = args.extra_threshold
    methods = {"ours (lifted R)": OursExtractor(fwd, **thr, **ms),
               "ours (raw M)": OursExtractor(fwd, "raw", **thr, **ms),
               **({} if extra is None else {
                   f"ours (lifted R, thr {extra})": OursExtractor(fwd, threshold=extra, **ms),
                   f"ours (raw M, thr {extra})": OursExtractor(fwd, "raw", threshold=extra, **ms)}),
               **({} if args.skip_peers else {
                   "xfeat": peer(XFeatExtractor()), "orb": peer(CvExtractor("orb")),
                   "sift": peer(CvExtractor("sift"))})}
    res["min_side"] = args.min_side
    sets = {}
    if "homography" in args.parts:
        sets["synthetic (held-out)"] = synth
        for name, a, b, h in real_pairs(args.eval_dir):
            sets[name] = [(name, a, b, h)]
    res["homography"] = {}
    for set_name, items in sets.items():
        res["homography"][set_name] = {}
        for m_name, ext in methods.items():
            errs, nm, prec = [], [], []
            for _, a, b, h in items:
                h_est, n, q = estimate(ext, a, b, h, args.seeds, args.align)
                errs.append([corner_error(e, h, a.shape[:2]) for e in h_est])
                nm.append(n)
                prec.append(q)
            res["homography"][set_name][m_name] = {"corner_error_median": float(np.median(errs)),
                                                   "seeds": args.seeds, "pairs": len(items),
                                                   "matches_mean": float(np.mean(nm)),
                                                   "match_precision": float(np.mean(prec)), **accuracy(errs)}
    res["oakd_calibration"] = args.oakd_calibration
    stereo = (stereo_pairs(args.eval_dir, row_corrected=args.oakd_calibration == "row-corrected")
              if "pose" in args.parts else [])
    if stereo:
        res["pose"] = {m_name: pose_results(ext, stereo, args.seeds, args.align) for m_name, ext in methods.items()}
    sequence = vo.load_sequence(args.vo_dir) if "vo" in args.parts else None
    if sequence is not None:
        res["vo"] = {m_name: vo.evaluate(ext, sequence, args.align) for m_name, ext in methods.items()}
        if args.vo_seeds > 0:
            res["vo_seeded"] = {m_name: vo.evaluate_seeds(ext, sequence, args.vo_seeds, args.align)
                                for m_name, ext in methods.items()}
    normal = motorcycle_normal_error(model, args.eval_dir) if "normal" in args.parts else None
    if normal is not None:
        res["motorcycle_normal_angle_deg"] = normal
    res["bar"] = bar_summary(res)
    print(json.dumps(res, indent=1))
    print_table(res)
    print_bar(res["bar"])
    if args.json:
        args.json.write_text(json.dumps(res, indent=1))


def pose_results(ext, stereo: list[tuple], seeds: int, align: bool = False) -> dict:
    """Pose errors and match precision of one method on the stereo pairs;
    with `align` the poses use the matches that align to sub-pixel
    (`tools.eval.align.aligned_matches`, the Rust `eval pairs --align`)."""
    errs, prec = {}, {}
    for name, a, b, k1, k2, truth in stereo:
        ka, da = ext(a)
        kb, db = ext(b)
        pairs = match(da, db)
        p1, p2 = ka[pairs[:, 0]], kb[pairs[:, 1]]
        prec[name] = match_precision(p1, p2, **truth)
        if align:
            p1, p2 = aligned_matches(a, b, p1, p2)
        errs[name] = pose_errors(p1, p2, k1, k2, seeds)
    oak = {n: e for n, e in errs.items() if n.startswith("oak-d")}
    oak_p = [e for n, e in prec.items() if n.startswith("oak-d")]
    moto = errs.get("motorcycle")
    return {"oak-d": {**seeded_auc(oak), "match_precision": float(np.mean(oak_p))},
            "motorcycle_deg": None if moto is None else float(np.median(moto)),
            "motorcycle_match_precision": prec.get("motorcycle"),
            "per_pair": errs, "per_pair_precision": prec}


@torch.no_grad()
def motorcycle_normal_error(model, root: Path) -> float | None:
    """Mean angle (degrees) between predicted normals D and the finite-difference
    normals of motorcycle's ground-truth depth (f * baseline / (d + doffs))."""
    d_path = Path(root) / MOTORCYCLE_DATA / "motorcycle_disp.npz"
    if not d_path.exists():
        return None
    disp = np.load(d_path)["arr_0"].astype(np.float64)
    depth = MOTO_F * MOTO_BASELINE / (disp + MOTO_DOFFS)
    gt, valid = normals_from_depth(depth)
    img = cv2.imread(str(d_path.with_name("motorcycle_left.png")))
    from tools.liftfeat.reference import preprocess
    normals = model.forward_train(preprocess(img)).normals[0, :, :img.shape[0], :img.shape[1]].numpy()
    cos = np.clip((normals * gt).sum(axis=0)[valid], -1.0, 1.0)
    return float(np.degrees(np.arccos(cos)).mean())


def print_table(res: dict) -> None:
    """Markdown table of the homography results."""
    print("\n| pairs | method | acc@3 | acc@5 | acc@7 | median corner err (px) | matches | match prec. |")
    print("|---|---|---|---|---|---|---|---|")
    for s, ms in res["homography"].items():
        for m, r in ms.items():
            print(f"| {s} | {m} | {r['@3px']:.2f} | {r['@5px']:.2f} | {r['@7px']:.2f} | "
                  f"{r['corner_error_median']:.1f} | {r['matches_mean']:.0f} | {r['match_precision']:.3f} |")
    if "pose" in res:
        print("\n| method | OAK-D AUC@5 (min-max over seeds) | AUC@10 | AUC@20 | OAK-D median err (deg) "
              "| OAK-D match prec. | motorcycle err (deg) | motorcycle match prec. |")
        print("|---|---|---|---|---|---|---|---|")
        for m, r in res["pose"].items():
            o = r["oak-d"]
            span = " | ".join(f"{o[k]:.3f} ({o[k + '_min']:.2f}-{o[k + '_max']:.2f})" for k in ("auc@5", "auc@10", "auc@20"))
            print(f"| {m} | {span} | "
                  f"{o['median_deg']:.2f} | {o['match_precision']:.3f} | {r['motorcycle_deg']:.2f} | "
                  f"{r['motorcycle_match_precision']:.3f} |")
    if "vo" in res:
        print("\n| method | VO rotation err (deg/step, fraction) | translation err (m/step, fraction) "
              "| ATE (m, fraction of path) | failed steps |")
        print("|---|---|---|---|---|")
        for m, r in res["vo"].items():
            print(f"| {m} | {r['rotation_mean_deg']:.2f}, {r['rotation_fraction']:.2f} | "
                  f"{r['translation_mean']:.3f}, {r['translation_fraction']:.2f} | "
                  f"{r['ate_rmse']:.3f}, {r['ate_fraction']:.3f} | {r['failed_steps']} |")
    if "vo_seeded" in res:
        print("\n| method | VO ATE (m), mean over seeds (min-max) | median | rotation err (deg/step), mean |")
        print("|---|---|---|---|")
        for m, r in res["vo_seeded"].items():
            a, rot = r["ate_rmse"], r["rotation_mean_deg"]
            print(f"| {m} | {a['mean']:.4f} ({a['min']:.4f}-{a['max']:.4f}) | {a['median']:.4f} | {rot['mean']:.3f} |")


if __name__ == "__main__":
    main()
