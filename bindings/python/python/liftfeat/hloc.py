"""Features and matches in the HDF5 layout of HLoc (hierarchical localisation),
so liftfeat can stand in for an HLoc extractor and matcher.

From the command line (needs ``h5py``: ``pip install "./bindings/python[hloc]"``)::

    python -m liftfeat.hloc features IMAGE_DIR features.h5
    python -m liftfeat.hloc matches pairs.txt features.h5 matches.h5

or from Python, :func:`write_features` and :func:`write_matches`. The files
then go where HLoc takes its own, for example
``hloc.reconstruction.main(sfm_dir, IMAGE_DIR, pairs, features, matches)``
or ``hloc.localize_sfm.main(...)``.

Layout written (the one HLoc reads):

- ``features.h5``: one group per image, named by its path below
  ``IMAGE_DIR`` (``/``-separated, so ``db/a.jpg`` is the group ``a.jpg`` in
  the group ``db``), with ``keypoints`` (N, 2) float32 pixel coordinates
  (the centre of the top-left pixel at 0, 0: HLoc adds 0.5 when it writes a
  COLMAP database), ``scores`` (N,) float32, ``descriptors`` (64, N)
  float32 (one column per keypoint, HLoc's order) and ``image_size``
  (width, height).
- ``matches.h5``: one group per pair, ``NAME0/NAME1`` with each name's
  ``/`` replaced by ``-``, holding ``matches0`` (N0,) int32, the index of
  each keypoint's match in the second image or -1, and
  ``matching_scores0`` (N0,) float32, the descriptor similarity or 0.

Unreadable images are reported on stderr and skipped; a pair naming an image
missing from the features file is an error that names the line.
"""

import argparse
import concurrent.futures
import os
import pathlib
import sys

import numpy as np

from . import Extractor, LiftfeatError, match_descriptors

#: Images queued per extraction thread: bounds the features held in memory.
PENDING_PER_JOB = 4

#: File extensions read as images by :func:`image_names` (lower case).
IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".ppm", ".pgm", ".pnm")


def _h5py():
    """The h5py module, or an ImportError that says how to install it."""
    try:
        import h5py
    except ImportError as e:
        raise ImportError(
            'liftfeat.hloc needs h5py: pip install h5py (or "./bindings/python[hloc]")'
        ) from e
    return h5py


def image_names(image_dir):
    """The image files below ``image_dir`` (subfolders included), as sorted
    ``/``-separated names relative to it."""
    root = pathlib.Path(image_dir)
    if not root.is_dir():
        raise ValueError(f"{image_dir} is not a folder")
    names = [
        p.relative_to(root).as_posix()
        for p in root.rglob("*")
        if p.is_file() and p.suffix.lower() in IMAGE_EXTENSIONS
    ]
    if not names:
        raise ValueError(f"{image_dir} holds no images ({', '.join(IMAGE_EXTENSIONS)})")
    return sorted(names)


def pair_name(name0, name1):
    """The group name of a pair in ``matches.h5``: ``NAME0/NAME1`` with each
    name's ``/`` replaced by ``-`` (HLoc's convention)."""
    return "/".join((name0.replace("/", "-"), name1.replace("/", "-")))


def read_pairs(path):
    """The ``(name0, name1)`` pairs of a pair list: one pair per line, two
    names separated by white space; blank lines and ``#`` comments are
    skipped. Raises ``ValueError`` naming the line of a malformed one."""
    pairs = []
    with open(path, encoding="utf-8") as f:
        for number, line in enumerate(f, 1):
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            words = line.split()
            if len(words) != 2:
                raise ValueError(
                    f"{path}:{number}: expected two image names, found {len(words)} words"
                )
            pairs.append((words[0], words[1]))
    return pairs


def write_features(image_dir, features_path, names=None, extractor=None, jobs=1, log=sys.stderr):
    """Extracts every image of ``image_dir`` (or only ``names``, relative to
    it) into ``features_path`` in HLoc's layout, replacing the groups of
    images already there. ``extractor`` defaults to ``Extractor()``; with
    ``jobs`` > 1, that many threads extract at once, each with its own
    extractor of the same settings (the work runs without the GIL).

    Returns the names written; unreadable images are reported to ``log``
    and skipped."""
    h5py = _h5py()
    root = pathlib.Path(image_dir)
    names = image_names(root) if names is None else list(names)
    jobs = max(1, min(int(jobs), os.cpu_count() or 1, len(names) or 1))
    first = extractor if extractor is not None else Extractor()
    workers = [first] + [first.clone() for _ in range(jobs - 1)]
    free = list(workers)

    def extract(name):
        ex = free.pop()
        try:
            return ex.extract_file(root / name)
        finally:
            free.append(ex)

    written = []
    with h5py.File(features_path, "a") as out, concurrent.futures.ThreadPoolExecutor(jobs) as pool:
        # A bounded window of images in flight, so memory does not grow with the folder.
        window = PENDING_PER_JOB * jobs
        for start in range(0, len(names), window):
            batch = names[start : start + window]
            for name, future in [(n, pool.submit(extract, n)) for n in batch]:
                try:
                    f = future.result()
                except (LiftfeatError, ValueError, OSError) as e:
                    print(f"skipping {name}: {e}", file=log)
                    continue
                if name in out:
                    del out[name]
                group = out.create_group(name)
                group.create_dataset("keypoints", data=f.keypoints)
                group.create_dataset("scores", data=f.scores)
                group.create_dataset("descriptors", data=np.ascontiguousarray(f.descriptors.T))
                group.create_dataset("image_size", data=np.array(f.image_size, dtype=np.int64))
                written.append(name)
    return written


def _descriptors(h5, name, where):
    """The (N, 64) float32 descriptors of ``name`` in ``h5`` (stored 64 x N)."""
    if name not in h5 or "descriptors" not in h5[name]:
        raise ValueError(f"{where}: {name} is not in the features file")
    return np.ascontiguousarray(np.asarray(h5[name]["descriptors"], dtype=np.float32).T)


def write_matches(pairs, features_path, matches_path, ratio=None, min_similarity=None, int8=False):
    """Matches each pair of ``pairs`` (a pair-list path, or ``(name0,
    name1)`` tuples) with liftfeat's mutual nearest neighbours over the
    descriptors in ``features_path`` and writes them to ``matches_path`` in
    HLoc's layout. Returns the number of pairs written."""
    h5py = _h5py()
    if isinstance(pairs, (str, os.PathLike)):
        source = str(pairs)
        pairs = read_pairs(pairs)
    else:
        source = "pairs"
    done = 0
    with h5py.File(features_path, "r") as feats, h5py.File(matches_path, "a") as out:
        for number, (name0, name1) in enumerate(pairs, 1):
            where = f"{source}, pair {number}"
            d0 = _descriptors(feats, name0, where)
            d1 = _descriptors(feats, name1, where)
            m = match_descriptors(d0, d1, ratio=ratio, min_similarity=min_similarity, int8=int8)
            matches0 = np.full(len(d0), -1, dtype=np.int32)
            scores0 = np.zeros(len(d0), dtype=np.float32)
            matches0[m[:, 0]] = m[:, 1]
            if len(m):
                scores0[m[:, 0]] = np.einsum("ij,ij->i", d0[m[:, 0]], d1[m[:, 1]])
            key = pair_name(name0, name1)
            if key in out:
                del out[key]
            group = out.create_group(key)
            group.create_dataset("matches0", data=matches0)
            group.create_dataset("matching_scores0", data=scores0)
            done += 1
    return done


def main(argv=None):
    """``python -m liftfeat.hloc features|matches ...``."""
    ap = argparse.ArgumentParser(prog="python -m liftfeat.hloc", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    fe = sub.add_parser("features", help="extract a folder of images into features.h5")
    fe.add_argument("image_dir")
    fe.add_argument("features")
    fe.add_argument("--top-k", type=int, default=4096, help="keypoints per image (0: the authors' pipeline)")
    fe.add_argument("--model", help="ONNX model instead of the built-in one")
    fe.add_argument("--jobs", type=int, default=1, help="images extracted at once")
    ma = sub.add_parser("matches", help="match the pairs of a pair list into matches.h5")
    ma.add_argument("pairs")
    ma.add_argument("features")
    ma.add_argument("matches")
    ma.add_argument("--ratio", type=float, help="Lowe's ratio test on similarities")
    ma.add_argument("--min-similarity", type=float, help="least descriptor similarity kept")
    ma.add_argument("--int8", action="store_true", help="match int8 descriptors")
    args = ap.parse_args(argv)
    try:
        if args.command == "features":
            ex = Extractor(model=args.model, top_k=args.top_k)
            names = write_features(args.image_dir, args.features, extractor=ex, jobs=args.jobs)
            print(f"wrote the features of {len(names)} images to {args.features}")
        else:
            n = write_matches(args.pairs, args.features, args.matches, args.ratio, args.min_similarity, args.int8)
            print(f"wrote the matches of {n} pairs to {args.matches}")
    except (ValueError, LiftfeatError, ImportError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
