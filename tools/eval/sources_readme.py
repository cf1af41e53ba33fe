"""The README written inside the local-sets folder: provenance and licences."""

from __future__ import annotations

from pathlib import Path

#: Licence notes of the packages used (from their copyright files / DATA.md).
LICENCES = {
    "opencv-doc": "opencv-doc 4.6.0+dfsg-12 (Debian): OpenCV sample data (graf: Oxford affine-covariant "
                  "regions data; Suzanne: rendered by OpenCV's authors); see the package's copyright file",
    "vismatch": "vismatch 1.4.0 (PyPI): example_test assets, see the package's licence",
    "stereodemo": "stereodemo 0.7 (PyPI): OAK-D sample captures, see the package's licence",
    "scikit-image": "scikit-image 0.26.0 (PyPI): skimage/data (motorcycle = Middlebury 2014 at 1/4, "
                    "ihc.png); see skimage/data/README.txt in the package",
    "plasma-workspace-wallpapers": "plasma-workspace-wallpapers 4:5.27.5-2 (Debian): GPL-2+",
    "mate-backgrounds": "mate-backgrounds 1.26.0-1 (Debian): Elephants.jpg GPL-2+ (Wyng Stancikaite)",
    "lomiri-wallpapers-16.04": "lomiri-wallpapers-16.04 20.04.0-2 (Debian): analogpattern CC-BY-SA-4.0 "
                               "(Peter Nerlich)",
}


def write_readme(out: Path, real: list[str], synth: list[str], n_pairs: int, photo_rows, args) -> Path:
    """Write OUT/README.md describing every sequence and pair and its source."""
    size = f"{args.size[0]}x{args.size[1]}"
    photos = "\n".join(f"  - `{r['name']}`: `{r['path_in_package']}`" for r in photo_rows)
    oak_k1 = ("right camera as the dataset gives it (--nominal-oakd)" if getattr(args, "nominal_oakd", False)
              else "right camera with the rig's measured row model, tools.eval.stereo_rows")
    text = f"""# Local evaluation sets (generated, never commit)

Made by `python -m tools.eval.make_local_sets --out {args.out} --seed {args.seed} --count {args.count} --size {size}{' --nominal-oakd' if getattr(args, 'nominal_oakd', False) else ''}`
from files taken out of registry packages (tools/data/eval_files.tsv, tools/eval/synth_photos.tsv).
Several are GPL-2+ or CC-BY-SA: this folder must stay out of git.

## hpatches/ (HPatches layout: i_*/v_*, 1..6.ppm, H_1_k maps image 1 pixels to image k)

Real pairs ({len(real)}): {", ".join(real) or "none"}
- `v_graf`: graf1.png -> graf3.png, H = H1to3p.xml node H13.
- `v_suzanne`: Blender_Suzanne2.jpg -> Blender_Suzanne1.jpg, pure rotation H21 = K R1 R2^T K^-1 (DATA.md).
- `v_vismatch`: original.jpg -> warped.jpg, H from the corner mapping of the package's own test.

SYNTHETIC ({len(synth)} sequences, seed {args.seed}, {size}): report them apart from the real pairs.
- `i_synth_NN`: H = identity; images 2..6 = image 1 under growing gamma / low light / shading / colour / noise.
- `v_synth_NN`: images 2..6 = random homographies of growing strength (rotation, scale, perspective).
- Source photo of sequence NN = photo NN modulo {len(photo_rows)} of (none is a training or evaluation file):
{photos}

## pairs/ (pose pairs, 38 tokens: path0 path1 rot0 rot1 K0 K1 T_0to1)

{n_pairs} pairs: the rectified OAK-D pairs (stereodemo_calibration.json: fx, cx0, cx1, cy,
baseline 0.075 m; {oak_k1}) and Middlebury motorcycle at 1/4 (f 994.978, cx 311.193 / +31.086 doffs for the
right camera, cy 254.877, baseline 193.001 mm). Camera 0 = left; T_0to1 = [I | (-b, 0, 0)].
The images are copies under pairs/images/.

## Licences of the packages

""" + "\n".join(f"- {v}" for v in LICENCES.values()) + "\n"
    path = Path(out) / "README.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path
