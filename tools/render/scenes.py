"""Scenes of textured rectangles (planes, box faces) and random scene generation.

World frame: metres, right-handed, y up (the camera module converts to the
OpenCV camera frame). A rectangle is `origin + a * edge_u + b * edge_v` for
a, b in [0, 1], with edge_u orthogonal to edge_v; its texture coordinates are
`(s, t) = tex_rect[:2] + (a, b) * tex_rect[2:]` in level-0 texels of its
texture (see textures.py); a negative extent mirrors the texture.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .textures import Texture

#: Largest |cos| between the two edges of a rectangle (they must be orthogonal).
MAX_EDGE_COS = 1e-6
#: Default ambient share of the Lambertian shading.
AMBIENT = 0.45


@dataclass(frozen=True)
class Quad:
    """One textured rectangle."""

    origin: np.ndarray
    edge_u: np.ndarray
    edge_v: np.ndarray
    texture: int
    tex_rect: tuple[float, float, float, float]

    @property
    def normal(self) -> np.ndarray:
        """Unit normal edge_u x edge_v."""
        n = np.cross(self.edge_u, self.edge_v)
        return n / np.linalg.norm(n)

    def corners(self) -> np.ndarray:
        """The 4 corners, 4 x 3."""
        o, u, v = self.origin, self.edge_u, self.edge_v
        return np.stack([o, o + u, o + u + v, o + v])


def make_quad(origin, edge_u, edge_v, texture: int,
              tex_rect: tuple[float, float, float, float]) -> Quad:
    """A validated `Quad` (float64 vectors).

    Raises:
        ValueError: non-finite values, a zero edge, or edges that are not orthogonal.
    """
    o, u, v = (np.asarray(x, np.float64).reshape(3) for x in (origin, edge_u, edge_v))
    if not all(np.all(np.isfinite(x)) for x in (o, u, v)) or \
            not np.all(np.isfinite(tex_rect)):
        raise ValueError("quad has non-finite values")
    nu, nv = np.linalg.norm(u), np.linalg.norm(v)
    if nu == 0 or nv == 0:
        raise ValueError("quad edge has zero length")
    if abs(float(u @ v)) > MAX_EDGE_COS * nu * nv:
        raise ValueError("quad edges must be orthogonal")
    return Quad(o, u, v, int(texture), tuple(float(x) for x in tex_rect))


@dataclass
class Scene:
    """Rectangles, their textures and a directional light.

    `light` is the unit direction towards the light; shading of a face is
    `ambient + (1 - ambient) * |n . light|` (two-sided, view-independent).
    `background` is the gray value in [0, 1] of pixels that hit nothing.
    `focus` is a point the random cameras look at; `camera_box` is
    (min corner, max corner) of the region where cameras may be placed.
    """

    quads: list[Quad]
    textures: list[Texture]
    light: np.ndarray = field(default_factory=lambda: np.array([0.3, 0.9, 0.3]) /
                              np.linalg.norm([0.3, 0.9, 0.3]))
    ambient: float = AMBIENT
    background: float = 0.5
    focus: np.ndarray = field(default_factory=lambda: np.zeros(3))
    camera_box: tuple[np.ndarray, np.ndarray] = field(
        default_factory=lambda: (np.full(3, -1.0), np.full(3, 1.0)))
    solids: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list)

    def contains_solid(self, point: np.ndarray, margin: float = 0.0) -> bool:
        """Whether `point` lies inside (or within `margin` of) one of the boxes."""
        for centre, rot, half in self.solids:
            local = rot.T @ (np.asarray(point, np.float64) - centre)
            if np.all(np.abs(local) <= half + margin):
                return True
        return False


def texture_rect(rng: np.random.Generator, tex: Texture, size_m: tuple[float, float],
                 texels_per_m: float, flip_prob: float = 0.0
                 ) -> tuple[float, float, float, float]:
    """A random crop of `tex` for a rectangle of `size_m` (w, h) metres.

    The crop has `texels_per_m` texels per metre, shrunk (aspect kept) when
    it would not fit in the texture. With `flip_prob` > 0 each axis is
    mirrored with that probability (a negative extent); with 0 no extra
    random numbers are drawn.
    """
    w = size_m[0] * texels_per_m
    h = size_m[1] * texels_per_m
    fit = min(1.0, tex.width / w, tex.height / h)
    w, h = w * fit, h * fit
    x0 = rng.uniform(0.0, max(tex.width - w, 0.0))
    y0 = rng.uniform(0.0, max(tex.height - h, 0.0))
    if flip_prob > 0:
        flip_x, flip_y = rng.random(2) < flip_prob
        if flip_x:
            x0, w = x0 + w, -w
        if flip_y:
            y0, h = y0 + h, -h
    return (x0, y0, w, h)


def rotation(yaw: float, pitch: float = 0.0, roll: float = 0.0) -> np.ndarray:
    """World rotation R = Ry(yaw) Rx(pitch) Rz(roll), angles in radians."""
    cy, sy = np.cos(yaw), np.sin(yaw)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cr, sr = np.cos(roll), np.sin(roll)
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    rz = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    return ry @ rx @ rz


def box_quads(centre, size, rot: np.ndarray, textures: list[int],
              rects: list[tuple[float, float, float, float]]) -> list[Quad]:
    """The 6 outward-facing faces of a box.

    `size` = (sx, sy, sz) full extents along the box axes (columns of `rot`);
    face k uses `textures[k]` and `rects[k]`.
    """
    c = np.asarray(centre, np.float64)
    ax = [rot[:, i] * (size[i] / 2.0) for i in range(3)]
    quads = []
    for k, (i, j, n) in enumerate(_FACES):
        sign = 1.0 if k % 2 == 0 else -1.0
        normal = ax[n] * sign
        u, v = ax[i] * 2.0, ax[j] * 2.0
        if np.dot(np.cross(u, v), normal) < 0:
            u = -u
        origin = c + normal - u / 2.0 - v / 2.0
        quads.append(make_quad(origin, u, v, textures[k], rects[k]))
    return quads


#: Box faces: (edge axis, edge axis, normal axis), each for the + and - side.
_FACES = ((1, 2, 0), (1, 2, 0), (0, 2, 1), (0, 2, 1), (0, 1, 2), (0, 1, 2))


@dataclass(frozen=True)
class SceneConfig:
    """Ranges of `random_scene` (metres unless stated)."""

    #: Half side of the square room (floor, ceiling-less, four walls).
    room_half: tuple[float, float] = (4.0, 9.0)
    #: Wall height.
    wall_height: tuple[float, float] = (2.5, 6.0)
    #: Number of boxes and their edge lengths.
    boxes: tuple[int, int] = (3, 9)
    box_side: tuple[float, float] = (0.3, 2.2)
    #: Number of free-floating textured planes and their edge lengths.
    planes: tuple[int, int] = (1, 5)
    plane_side: tuple[float, float] = (0.5, 2.5)
    #: Largest tilt (pitch / roll, degrees) of boxes and floating planes.
    max_tilt_deg: float = 25.0
    #: Texture density range (texels per metre).
    texels_per_m: tuple[float, float] = (80.0, 400.0)
    #: Wall panels per wall side.
    panels: tuple[int, int] = (2, 4)
    #: Ambient share range of the shading.
    ambient: tuple[float, float] = (0.3, 0.7)
    #: Chance that a texture crop is mirrored, per axis.
    flip_prob: float = 0.5
    #: Objects stand within this fraction of the room half side.
    spread: float = 0.7
    #: Lift of the raised boxes (half of them), as a fraction of the wall height.
    box_lift: tuple[float, float] = (0.0, 0.5)
    #: Height of floating planes as a fraction of the wall height.
    plane_height: tuple[float, float] = (0.3, 0.8)
    #: Cameras stay within this fraction of the room half side, at least
    #: `camera_floor` metres up and at most `camera_top` of the wall height.
    camera_spread: float = 0.8
    camera_floor: float = 0.3
    camera_top: float = 0.8
    #: Height of the look-at focus as a fraction of the wall height.
    focus_height: tuple[float, float] = (0.2, 0.5)
    #: Gray value range of the background (pixels that hit nothing).
    background: tuple[float, float] = (0.2, 0.8)
    #: Smallest upward component of the (unnormalised, Gaussian) light direction.
    light_up: float = 0.5


def random_scene(rng: np.random.Generator, textures: list[Texture],
                 cfg: SceneConfig = SceneConfig()) -> Scene:
    """A random room of textured wall panels and floor tiles with boxes and planes inside.

    Raises:
        ValueError: `textures` is empty.
    """
    if not textures:
        raise ValueError("random_scene needs at least one texture")
    half = rng.uniform(*cfg.room_half)
    height = rng.uniform(*cfg.wall_height)
    density = float(np.exp(rng.uniform(*np.log(cfg.texels_per_m))))
    quads: list[Quad] = []
    solids = []

    def pick() -> int:
        return int(rng.integers(len(textures)))

    def rect(k: int, w: float, h: float):
        return texture_rect(rng, textures[k], (w, h), density, cfg.flip_prob)

    # Floor tiles and wall panels: the room is a closed box open at the top.
    tiles = int(rng.integers(*cfg.panels))
    step = 2 * half / tiles
    for i in range(tiles):
        for j in range(tiles):
            k = pick()
            quads.append(make_quad([-half + i * step, 0.0, -half + j * step],
                                   [0.0, 0.0, step], [step, 0.0, 0.0], k, rect(k, step, step)))
    for w in range(4):
        rot = rotation(w * np.pi / 2)
        n_panels = int(rng.integers(*cfg.panels))
        width = 2 * half / n_panels
        for p in range(n_panels):
            k = pick()
            origin = rot @ np.array([half - p * width, height, half])
            u = rot @ np.array([-width, 0.0, 0.0])
            v = rot @ np.array([0.0, -height, 0.0])
            quads.append(make_quad(origin, u, v, k, rect(k, width, height)))

    tilt = np.deg2rad(cfg.max_tilt_deg)
    for _ in range(int(rng.integers(*cfg.boxes))):
        size = rng.uniform(*cfg.box_side, size=3)
        rot = rotation(rng.uniform(0, 2 * np.pi), rng.uniform(-tilt, tilt) * rng.integers(2),
                       rng.uniform(-tilt, tilt) * rng.integers(2))
        xz = rng.uniform(-cfg.spread * half, cfg.spread * half, size=2)
        lift = size[1] / 2 + rng.uniform(*cfg.box_lift) * height * rng.integers(2)
        centre = np.array([xz[0], lift, xz[1]])
        ks = [pick() for _ in range(6)]
        dims = [(size[1], size[2]), (size[1], size[2]), (size[0], size[2]),
                (size[0], size[2]), (size[0], size[1]), (size[0], size[1])]
        quads += box_quads(centre, size, rot, ks, [rect(k, *d) for k, d in zip(ks, dims)])
        solids.append((centre, rot, size / 2))
    for _ in range(int(rng.integers(*cfg.planes))):
        w, h = rng.uniform(*cfg.plane_side, size=2)
        rot = rotation(rng.uniform(0, 2 * np.pi), rng.uniform(-2 * tilt, 2 * tilt),
                       rng.uniform(-tilt, tilt))
        centre = np.array([*rng.uniform(-cfg.spread * half, cfg.spread * half, size=1),
                           rng.uniform(*cfg.plane_height) * height,
                           *rng.uniform(-cfg.spread * half, cfg.spread * half, size=1)])
        u, v = rot[:, 0] * w, -rot[:, 1] * h
        k = pick()
        quads.append(make_quad(centre - u / 2 - v / 2, u, v, k, rect(k, w, h)))

    light = rng.normal(size=3)
    light[1] = abs(light[1]) + cfg.light_up
    focus = np.array([0.0, rng.uniform(*cfg.focus_height) * height, 0.0])
    margin = cfg.camera_spread * half
    camera_box = (np.array([-margin, cfg.camera_floor, -margin]),
                  np.array([margin, cfg.camera_top * height, margin]))
    return Scene(quads, list(textures), light / np.linalg.norm(light),
                 float(rng.uniform(*cfg.ambient)), float(rng.uniform(*cfg.background)),
                 focus, camera_box, solids)
