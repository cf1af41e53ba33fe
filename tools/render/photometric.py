"""Strong photometric augmentation of a gray crop (float32 in [0, 1])."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class PhotoConfig:
    """Ranges and probabilities of the photometric augmentation."""

    brightness: float = 0.2          # additive, +- range
    contrast_min: float = 0.6        # multiplicative around the mean
    contrast_max: float = 1.5
    gamma_min: float = 0.5
    gamma_max: float = 2.0
    p_low_light: float = 0.2         # probability of a dark, noisy view
    low_light_min: float = 0.08      # remaining fraction of the light
    low_light_max: float = 0.35
    shot_noise_photons: float = 200.0  # photons at full white in low light
    noise_max: float = 0.04          # Gaussian read noise sigma, max
    p_blur: float = 0.3
    blur_sigma_max: float = 1.5
    p_motion_blur: float = 0.1
    motion_blur_max_len: int = 7


def _motion_kernel(rng: np.random.Generator, max_len: int) -> np.ndarray:
    length = int(rng.integers(3, max_len + 1))
    k = np.zeros((length, length), np.float32)
    k[length // 2, :] = 1.0
    rot = cv2.getRotationMatrix2D(((length - 1) / 2, (length - 1) / 2),
                                  float(rng.uniform(0, 180)), 1.0)
    k = cv2.warpAffine(k, rot, (length, length))
    return k / max(float(k.sum()), 1e-6)


def augment(img: np.ndarray, rng: np.random.Generator,
            cfg: PhotoConfig = PhotoConfig()) -> np.ndarray:
    """Return an augmented copy of `img` (float32 H x W in [0, 1])."""
    x = img.astype(np.float32)
    if rng.random() < cfg.p_blur:
        x = cv2.GaussianBlur(x, (0, 0), float(rng.uniform(0.3, cfg.blur_sigma_max)))
    if rng.random() < cfg.p_motion_blur:
        x = cv2.filter2D(x, -1, _motion_kernel(rng, cfg.motion_blur_max_len))
    x = np.clip(x, 0.0, 1.0) ** float(np.exp(rng.uniform(np.log(cfg.gamma_min),
                                                          np.log(cfg.gamma_max))))
    mean = float(x.mean())
    x = (x - mean) * rng.uniform(cfg.contrast_min, cfg.contrast_max) + mean
    x = x + rng.uniform(-cfg.brightness, cfg.brightness)
    x = np.clip(x, 0.0, 1.0)
    if rng.random() < cfg.p_low_light:
        x = x * rng.uniform(cfg.low_light_min, cfg.low_light_max)
        photons = cfg.shot_noise_photons
        x = rng.poisson(x * photons).astype(np.float32) / photons
    sigma = rng.uniform(0.0, cfg.noise_max)
    x = x + rng.normal(0.0, sigma, size=x.shape).astype(np.float32)
    return np.clip(x, 0.0, 1.0).astype(np.float32)
