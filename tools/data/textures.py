"""Extract the ufoai-textures photographs for training (``train --extra-images``).

    python -m tools.data.textures              # -> data/train_textures/

DATA.md names ufoai-textures 2.5-2 (apt; about 2,700 tileable textures in
``0textures.pk3``, a zip) as usable for training. This takes every texture of
the archive that is a photograph-like colour map, by a fixed rule, and
leaves out the validation textures of ``val_images.tsv``:

- both sides at least ``MIN_SIDE`` pixels;
- not a normal, height, specular or gloss map (by the name's suffix);
- not near-flat (gray standard deviation at least ``MIN_STD``).

The package is GPL-2+ material: the files are fetched, never committed.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import re
import sys
import zipfile
from pathlib import Path

import cv2
import numpy as np

from . import fetch

#: The package and the archive inside it.
PACKAGE = "ufoai-textures 2.5-2 (apt)"
ARCHIVE = "usr/share/games/ufoai/base/0textures.pk3"
#: sha256 prefix and size of the archive (checked before extraction).
ARCHIVE_SHA256_16 = "5fb8813eeb8e1de4"
#: Default destination.
DEST = fetch.REPO_ROOT / "data" / "train_textures"
#: Smallest accepted side (pixels): the training crops are 256 px.
MIN_SIDE = 256
#: Smallest accepted gray standard deviation (8-bit levels).
MIN_STD = 10.0
#: Name suffixes of maps that are not colour photographs.
NON_COLOUR = re.compile(r"_(nm|gm|sm|bump|spec|gloss|h|norm|n|s|g)\.(png|jpg|jpeg|tga)$", re.IGNORECASE)
#: Image members of the archive.
IMAGE = re.compile(r"\.(png|jpg|jpeg)$", re.IGNORECASE)


def validation_members() -> set[str]:
    """Archive members of the validation list (never extracted here)."""
    out = set()
    for row in fetch.read_list(fetch.VAL_LIST):
        outer, _, inner = row["path_in_package"].partition(fetch.NESTED)
        if outer == ARCHIVE:
            out.add(inner)
    return out


def accepted(name: str, data: bytes) -> bool:
    """Whether one archive member passes the rule of the module doc."""
    if not IMAGE.search(name) or NON_COLOUR.search(name):
        return False
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if img is None or min(img.shape[:2]) < MIN_SIDE:
        return False
    return float(img.astype(np.float32).mean(axis=2).std()) >= MIN_STD


def extract(archive: bytes, dest: Path, exclude: set[str]) -> int:
    """Write the accepted members of the zip `archive` under `dest`; return the count."""
    count = 0
    with zipfile.ZipFile(io.BytesIO(archive)) as zf:
        for name in sorted(zf.namelist()):
            if name in exclude or not IMAGE.search(name):
                continue
            data = zf.read(name)
            if not accepted(name, data):
                continue
            out = dest / name
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_bytes(data)
            count += 1
    return count


def main(argv=None) -> int:
    """Command-line entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=DEST)
    args = p.parse_args(argv)
    name, version, registry = fetch.parse_package(PACKAGE)
    downloads = args.out / fetch.DOWNLOADS
    try:
        deb = fetch.download(name, version, registry, downloads)
        members = fetch.members_of_deb(deb, {ARCHIVE})
    except (fetch.FetchError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    if ARCHIVE not in members:
        print(f"error: {ARCHIVE} is not in {deb.name}", file=sys.stderr)
        return 1
    if not hashlib.sha256(members[ARCHIVE]).hexdigest().startswith(ARCHIVE_SHA256_16):
        print(f"error: {ARCHIVE} fails its sha256 check", file=sys.stderr)
        return 1
    count = extract(members[ARCHIVE], args.out, validation_members())
    for f in downloads.glob("*"):
        f.unlink()
    downloads.rmdir()
    print(f"{count} textures in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
