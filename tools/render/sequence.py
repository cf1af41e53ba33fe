"""Rendered visual-odometry sequence: a camera moving down a textured corridor.

    python -m tools.render.sequence --out tests/data/vo/rendered --frames 12 --size 320x240 --seed 0

Writes the VO layout (frames 000000.png ..., poses.txt = KITTI 3x4 T_w_cam
with frame 0 = identity, intrinsics.txt = `fx fy cx cy`, README.md). The
textures are the CC0 / public-domain photos of scikit-image listed in
`FIXTURE_TEXTURES` (fetched by tools/data/fetch into data/train_images/).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from .camera import centred_intrinsics, look_at
from .raycast import render
from .scenes import Quad, Scene, box_quads, make_quad, rotation, texture_rect
from .textures import Texture, load_textures

#: Folder of the scikit-image photos inside the fetched training images.
SKIMAGE_DIR = Path("data/train_images/scikit-image/skimage/data")
#: Textures of the fixture with their source and licence (scikit-image 0.26.0 docstrings).
FIXTURE_TEXTURES = (
    ("brick.png", "CC0Textures Bricks25, CC0 1.0"),
    ("gravel.png", "CC0Textures Gravel04, CC0 1.0"),
    ("grass.png", "linolafett, Grass 01 (DeviantArt), CC0 1.0"),
    ("coffee.png", "Rachel Michetti, CC0 1.0"),
    ("chelsea.png", "Stefan van der Walt, CC0 1.0"),
    ("astronaut.png", "NASA, public domain"),
)
#: Corridor half width, height and length (metres); the camera starts at z = 0.
HALF_WIDTH = 1.6
HEIGHT = 2.8
LENGTH = 16.0
#: Length of one wall / ceiling panel and of one floor tile along the corridor.
PANEL = 2.0
#: Texture density of the corridor surfaces (texels per metre).
TEXELS_PER_M = 220.0
#: Camera height, forward step per frame (metres), yaw and pitch amplitudes (degrees).
EYE_HEIGHT = 1.4
STEP = 0.3
YAW_DEG = 7.0
PITCH_DEG = 2.0
LATERAL = 0.25
#: Horizontal field of view of the camera (degrees).
HFOV_DEG = 62.0
#: Sub-pixels per side for anti-aliasing.
SUPERSAMPLE = 3
#: Boxes along the walls: first position and spacing along the corridor, jitter,
#: edge length range, distance of their centre from the wall and largest yaw (metres, radians).
BOX_START = 2.0
BOX_SPACING = 2.5
BOX_JITTER = 0.5
BOX_SIDE = (0.5, 1.0)
BOX_WALL_GAP = 0.6
BOX_MAX_YAW = 0.6
#: Texture size of a box face (metres), and the background gray value.
BOX_FACE_M = 1.0
BACKGROUND = 0.5
#: Light direction (towards the light) and ambient share.
LIGHT = np.array([0.35, 0.85, -0.4])
AMBIENT = 0.5


def corridor(rng: np.random.Generator, textures: list[Texture]) -> Scene:
    """Floor, ceiling, walls (panels of random texture crops), an end wall and boxes."""
    quads: list[Quad] = []

    def rect(k: int, w: float, h: float):
        return texture_rect(rng, textures[k], (w, h), TEXELS_PER_M)

    def pick() -> int:
        return int(rng.integers(len(textures)))

    z0 = -PANEL
    for i in range(int(np.ceil((LENGTH - z0) / PANEL))):
        z = z0 + i * PANEL
        for side in (-1.0, 1.0):
            k = pick()
            # Wall panel (texture upright as seen from inside), floor and ceiling halves.
            quads.append(make_quad([side * HALF_WIDTH, HEIGHT, z + (PANEL if side > 0 else 0)],
                                   [0, 0, -side * PANEL], [0, -HEIGHT, 0], k,
                                   rect(k, PANEL, HEIGHT)))
            k = pick()
            quads.append(make_quad([min(side, 0.0) * HALF_WIDTH, 0.0, z],
                                   [HALF_WIDTH, 0, 0], [0, 0, PANEL], k,
                                   rect(k, HALF_WIDTH, PANEL)))
            k = pick()
            quads.append(make_quad([min(side, 0.0) * HALF_WIDTH, HEIGHT, z],
                                   [HALF_WIDTH, 0, 0], [0, 0, PANEL], k,
                                   rect(k, HALF_WIDTH, PANEL)))
    k = pick()
    quads.append(make_quad([HALF_WIDTH, HEIGHT, LENGTH], [-2 * HALF_WIDTH, 0, 0],
                           [0, -HEIGHT, 0], k, rect(k, 2 * HALF_WIDTH, HEIGHT)))
    for z in np.arange(BOX_START, LENGTH - BOX_START / 2, BOX_SPACING):
        side = 1.0 if rng.integers(2) else -1.0
        size = rng.uniform(*BOX_SIDE, size=3)
        centre = [side * (HALF_WIDTH - BOX_WALL_GAP), size[1] / 2,
                  z + rng.uniform(-BOX_JITTER, BOX_JITTER)]
        ks = [pick() for _ in range(6)]
        quads += box_quads(centre, size, rotation(rng.uniform(-BOX_MAX_YAW, BOX_MAX_YAW)), ks,
                           [rect(kk, BOX_FACE_M, BOX_FACE_M) for kk in ks])
    light = LIGHT / np.linalg.norm(LIGHT)
    return Scene(quads, textures, light, AMBIENT, BACKGROUND)


def trajectory(frames: int) -> list[np.ndarray]:
    """World -> camera poses: forward along +z with a slow yaw / pitch / sideways sway."""
    poses = []
    for i in range(frames):
        phase = 2 * np.pi * i / max(frames - 1, 1)
        yaw = np.deg2rad(YAW_DEG) * np.sin(phase)
        pitch = np.deg2rad(PITCH_DEG) * np.sin(2 * phase)
        eye = np.array([LATERAL * np.sin(phase / 2), EYE_HEIGHT, STEP * i])
        view = np.array([np.sin(yaw) * np.cos(pitch), np.sin(pitch), np.cos(yaw) * np.cos(pitch)])
        poses.append(look_at(eye, eye + view))
    return poses


def kitti_line(t_w_cam: np.ndarray) -> str:
    """One KITTI pose line: the 3x4 row-major camera-to-world matrix."""
    return " ".join(f"{v:.9f}" for v in t_w_cam[:3, :4].ravel())


def write_sequence(out: Path, frames: int, size: tuple[int, int], seed: int,
                   texture_dir: Path, command: str) -> None:
    """Render the sequence into `out` (VO layout).

    Raises:
        FileNotFoundError: a fixture texture is missing (run tools/data/fetch).
        ValueError: frames < 2 or a bad size.
    """
    if frames < 2:
        raise ValueError("a VO sequence needs at least 2 frames")
    textures = load_textures([texture_dir / name for name, _ in FIXTURE_TEXTURES])
    scene = corridor(np.random.default_rng(seed), textures)
    k = centred_intrinsics(size, HFOV_DEG)
    poses = trajectory(frames)
    out.mkdir(parents=True, exist_ok=True)
    lines = []
    for i, t in enumerate(poses):
        image, _ = render(scene, k, t, size, SUPERSAMPLE)
        cv2.imwrite(str(out / f"{i:06d}.png"), image, [cv2.IMWRITE_PNG_COMPRESSION, 9])
        lines.append(kitti_line(poses[0] @ np.linalg.inv(t)))
    (out / "poses.txt").write_text("\n".join(lines) + "\n")
    (out / "intrinsics.txt").write_text(
        f"{k[0, 0]:.6f} {k[1, 1]:.6f} {k[0, 2]:.6f} {k[1, 2]:.6f}\n")
    (out / "README.md").write_text(_readme(frames, size, seed, command))


def _readme(frames: int, size: tuple[int, int], seed: int, command: str) -> str:
    sources = "\n".join(f"- `skimage/data/{n}` (scikit-image 0.26.0): {lic}"
                        for n, lic in FIXTURE_TEXTURES)
    return f"""# Rendered VO sequence

{frames} frames of {size[0]}x{size[1]} px, rendered by this project's ray caster
(`tools/render`, seed {seed}): a camera moving {STEP} m per frame down a textured
corridor ({2 * HALF_WIDTH} m wide, {HEIGHT} m high) with boxes along the walls,
swaying up to {YAW_DEG} deg in yaw, {PITCH_DEG} deg in pitch and {LATERAL} m sideways.
Anti-aliased with {SUPERSAMPLE}x{SUPERSAMPLE} supersampling and mip-mapped textures.

Made with (from the repository root, after `python -m tools.data.fetch`):

```
{command}
```

- `000000.png` ...: 8-bit gray frames.
- `poses.txt`: KITTI format, one line per frame, the 3x4 row-major camera-to-world
  matrix T_w_cam, world = camera of frame 0 (first line = identity); OpenCV camera
  axes (x right, y down, z forward); metres.
- `intrinsics.txt`: `fx fy cx cy` in pixels (pixel centres at integer coordinates).

Texture sources (all allow redistribution of derived images):

{sources}
"""


def parse_size(text: str) -> tuple[int, int]:
    """`WxH` -> (width, height)."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"size must be WxH, got {text!r}") from err
    return w, h


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--frames", type=int, default=12)
    ap.add_argument("--size", type=parse_size, default=(320, 240))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--textures", type=Path, default=SKIMAGE_DIR,
                    help="folder holding the scikit-image photos")
    args = ap.parse_args(argv)
    command = (f"python -m tools.render.sequence --out {args.out} --frames {args.frames} "
               f"--size {args.size[0]}x{args.size[1]} --seed {args.seed}")
    write_sequence(args.out, args.frames, args.size, args.seed, args.textures, command)


if __name__ == "__main__":
    main()
