"""Seeded synthetic HPatches-style sequences (labelled synthetic).

``v_synth``: image 1 is a crop of a photo, image k (k = 2..6) the same photo
seen through a random homography H_1_k whose strength grows with k
(rotation, scale, perspective). Both are crops of one larger source, so there
are no empty borders. ``i_synth``: H = identity; image k is image 1 under a
growing photometric change (gamma, low light, shading gradient, colour cast,
sensor noise). Image k satisfies image_k(H_1_k p) = image_1(p).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

#: Images per synthetic sequence (HPatches has 6).
SEQUENCE_IMAGES = 6
#: Source side over output side: room for the warps without empty borders.
SOURCE_MARGIN = 1.6
#: Attempts at drawing a homography whose view stays inside the source.
MAX_TRIES = 50
#: Maximum 8-bit intensity.
PIXEL_MAX = 255.0
#: Sensor noise (8-bit levels) added to every synthetic image.
BASE_NOISE = 1.5


@dataclass(frozen=True)
class ViewpointRanges:
    """Strength of the homography of the last (6th) image; image k gets (k-1)/5 of it."""

    rotation_deg: float = 30.0
    log_scale: float = float(np.log(1.6))
    #: Corner displacement of the perspective part, fraction of the image side.
    perspective: float = 0.18
    #: Translation, fraction of the image side.
    shift: float = 0.08


@dataclass(frozen=True)
class IlluminationRanges:
    """Strength of the photometric change of the last image."""

    log_gamma: float = float(np.log(2.5))
    #: Darkest gain (low light) as log of its inverse.
    log_dark: float = float(np.log(6.0))
    #: Depth of a linear shading gradient across the image.
    shading: float = 0.6
    #: Per-channel gain spread (colour cast).
    colour: float = 0.25
    #: Extra noise standard deviation (8-bit levels).
    noise: float = 6.0


def _translate(tx: float, ty: float) -> np.ndarray:
    return np.array([[1.0, 0.0, tx], [0.0, 1.0, ty], [0.0, 0.0, 1.0]])


def corners(w: int, h: int) -> np.ndarray:
    """The 4 image corners (0,0), (w,0), (w,h), (0,h)."""
    return np.array([[0, 0], [w, 0], [w, h], [0, h]], np.float64)


def map_points(h: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """N x 2 points through a homography."""
    ph = np.concatenate([pts, np.ones((len(pts), 1))], axis=1) @ np.asarray(h, np.float64).T
    return ph[:, :2] / ph[:, 2:3]


def source_crop(photo: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Resize (area) and centre-crop a photo to SOURCE_MARGIN times size (w, h)."""
    w, h = size
    ws, hs = int(np.ceil(w * SOURCE_MARGIN)), int(np.ceil(h * SOURCE_MARGIN))
    scale = max(ws / photo.shape[1], hs / photo.shape[0])
    rw, rh = max(ws, int(np.ceil(photo.shape[1] * scale))), max(hs, int(np.ceil(photo.shape[0] * scale)))
    interp = cv2.INTER_AREA if scale < 1 else cv2.INTER_CUBIC
    big = cv2.resize(photo, (rw, rh), interpolation=interp)
    y0, x0 = (rh - hs) // 2, (rw - ws) // 2
    return big[y0:y0 + hs, x0:x0 + ws]


def random_homography(rng: np.random.Generator, size: tuple[int, int], strength: float,
                      ranges: ViewpointRanges) -> np.ndarray:
    """Homography about the image centre: rotation, scale, shift and perspective."""
    w, h = size
    c = np.array([w / 2.0, h / 2.0])
    ang = np.deg2rad(rng.uniform(-1, 1) * ranges.rotation_deg * strength)
    s = float(np.exp(rng.uniform(-1, 1) * ranges.log_scale * strength))
    rs = np.array([[np.cos(ang) * s, -np.sin(ang) * s, 0], [np.sin(ang) * s, np.cos(ang) * s, 0], [0, 0, 1]])
    src = corners(w, h)
    dst = src + rng.uniform(-1, 1, (4, 2)) * ranges.perspective * strength * np.array([w, h])
    persp = cv2.getPerspectiveTransform(src.astype(np.float32), dst.astype(np.float32))
    shift = rng.uniform(-1, 1, 2) * ranges.shift * strength * np.array([w, h])
    hm = _translate(*(c + shift)) @ rs @ _translate(*-c) @ persp
    return hm / hm[2, 2]


def viewpoint_sequence(photo: np.ndarray, size: tuple[int, int], rng: np.random.Generator,
                       ranges: ViewpointRanges = ViewpointRanges()):
    """(images, H_1_k list) of one v_synth sequence at size (w, h)."""
    w, h = size
    src = source_crop(photo, size)
    y0, x0 = (src.shape[0] - h) // 2, (src.shape[1] - w) // 2
    off = _translate(x0, y0)
    images = [_noisy(src[y0:y0 + h, x0:x0 + w], rng, BASE_NOISE)]
    hs = []
    for k in range(2, SEQUENCE_IMAGES + 1):
        strength = (k - 1) / (SEQUENCE_IMAGES - 1)
        for _ in range(MAX_TRIES):
            hk = random_homography(rng, size, strength, ranges)
            view_to_src = off @ np.linalg.inv(hk)
            pts = map_points(view_to_src, corners(w, h))
            if pts.min() >= 0 and np.all(pts.max(axis=0) <= [src.shape[1] - 1, src.shape[0] - 1]):
                break
            strength *= 0.9
        else:
            raise ValueError("no homography keeps the view inside the source; enlarge SOURCE_MARGIN")
        img = cv2.warpPerspective(src, view_to_src, (w, h), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                  borderMode=cv2.BORDER_REFLECT)
        images.append(_noisy(img, rng, BASE_NOISE))
        hs.append(hk)
    return images, hs


def _noisy(img: np.ndarray, rng: np.random.Generator, sigma: float) -> np.ndarray:
    out = img.astype(np.float64) + rng.normal(0.0, sigma, img.shape)
    return np.clip(np.rint(out), 0, PIXEL_MAX).astype(np.uint8)


def photometric(img: np.ndarray, rng: np.random.Generator, strength: float,
                ranges: IlluminationRanges = IlluminationRanges()) -> np.ndarray:
    """Gamma, low-light gain, shading gradient, colour cast and noise, all scaled by strength."""
    x = img.astype(np.float64) / PIXEL_MAX
    x = x ** float(np.exp(rng.uniform(-1, 1) * ranges.log_gamma * strength))
    x = x * float(np.exp(-rng.uniform(0, 1) * ranges.log_dark * strength))
    h, w = img.shape[:2]
    ang = rng.uniform(0, 2 * np.pi)
    ys, xs = np.mgrid[0:h, 0:w]
    ramp = (np.cos(ang) * (xs / max(w - 1, 1) - 0.5) + np.sin(ang) * (ys / max(h - 1, 1) - 0.5)) + 0.5
    shade = 1.0 - ranges.shading * strength * np.clip(ramp, 0, 1)
    x = x * (shade[..., None] if x.ndim == 3 else shade)
    if x.ndim == 3:
        x = x * (1.0 + rng.uniform(-1, 1, x.shape[2]) * ranges.colour * strength)
    sigma = BASE_NOISE + ranges.noise * strength
    return _noisy(np.clip(x, 0, 1) * PIXEL_MAX, rng, sigma)


def illumination_sequence(photo: np.ndarray, size: tuple[int, int], rng: np.random.Generator,
                          ranges: IlluminationRanges = IlluminationRanges()):
    """(images, H_1_k list = identity) of one i_synth sequence at size (w, h)."""
    w, h = size
    src = source_crop(photo, size)
    y0, x0 = (src.shape[0] - h) // 2, (src.shape[1] - w) // 2
    base = src[y0:y0 + h, x0:x0 + w]
    images = [_noisy(base, rng, BASE_NOISE)]
    for k in range(2, SEQUENCE_IMAGES + 1):
        images.append(photometric(base, rng, (k - 1) / (SEQUENCE_IMAGES - 1), ranges))
    return images, [np.eye(3) for _ in range(SEQUENCE_IMAGES - 1)]
