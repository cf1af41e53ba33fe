"""Reference post-processing of the authors' extractor (MODEL.md section 5).

This is the behaviour the Rust pipeline must reproduce exactly ("parity
mode"). Everything works on one image; coordinates are integer pixels of the
padded image, which equal pixels of the original image (padding is bottom /
right only).
"""

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from .heads import KEYPOINT_CHANNELS, NORM_EPS
from .lifting import CELL
from .model import SIZE_MULTIPLE

#: Detection threshold of the reference extractor (strictly greater).
DETECTION_THRESHOLD = 0.1
#: NMS window side (5x5, radius 2).
NMS_WINDOW = 5
#: Maximum 8-bit intensity.
PIXEL_MAX = 255.0
#: Top-k the reference declares (and never applies); the paper's evaluations use it.
PAPER_TOP_K = 4096
#: min_cossim at or below this disables the similarity filter.
MIN_COSSIM_OFF = 0.0


@dataclass
class Features:
    """Keypoints and their descriptors for one image.

    Attributes:
        keypoints: (N, 2) int64 pixel (x, y), row-major order unless top-k sorted
        scores: (N,) float32 heatmap value at each keypoint pixel (used for
            top-k; the authors' extractor returns ``sampled_scores`` instead)
        descriptors: (N, 64) float32, unit norm
        normals: (N, 3) float32, D read at each keypoint pixel
    """

    keypoints: torch.Tensor
    scores: torch.Tensor
    descriptors: torch.Tensor
    normals: torch.Tensor


def padded_size(height: int, width: int):
    """Next multiples of 32 of (height, width)."""

    def up(v):
        return -(-v // SIZE_MULTIPLE) * SIZE_MULTIPLE

    return up(height), up(width)


def preprocess(image: np.ndarray) -> torch.Tensor:
    """8-bit image (H, W, 3) or (H, W) -> (1, 1, Hp, Wp) float in [0, 1].

    Zero padding at the bottom/right to multiples of 32, /255, plain mean of
    the 3 channels. The instance norm is applied inside the network.
    """
    if image.dtype != np.uint8:
        raise ValueError(f"expected an 8-bit image, got {image.dtype}")
    if image.ndim == 2:
        image = image[:, :, None]
    if image.ndim != 3 or image.shape[0] == 0 or image.shape[1] == 0:
        raise ValueError(f"expected (H, W) or (H, W, C), got shape {image.shape}")
    h, w = image.shape[:2]
    hp, wp = padded_size(h, w)
    x = torch.from_numpy(np.ascontiguousarray(image)).float().permute(2, 0, 1)[None]
    x = F.pad(x, (0, wp - w, 0, hp - h))
    return (x / PIXEL_MAX).mean(dim=1, keepdim=True)


def preprocess_fit(image: np.ndarray, width: int, height: int) -> torch.Tensor:
    """8-bit image -> (1, 1, Hp, Wp) input of the image scaled to `width` x
    `height`, as the Rust `ResizeMode::Fit` does it (not part of the authors'
    pipeline): the gray mean in [0, 1] first, then bilinear scaling with
    half-pixel centres in float (no 8-bit rounding), then zero padding.
    """
    import cv2  # only this helper needs OpenCV

    if image.dtype != np.uint8:
        raise ValueError(f"expected an 8-bit image, got {image.dtype}")
    gray = image.astype(np.float32) / PIXEL_MAX
    if gray.ndim == 3:
        gray = gray.mean(axis=2)
    scaled = cv2.resize(gray, (width, height), interpolation=cv2.INTER_LINEAR)
    hp, wp = padded_size(height, width)
    x = torch.from_numpy(np.ascontiguousarray(scaled))[None, None]
    return F.pad(x, (0, wp - width, 0, hp - height))


def heatmap(logits: torch.Tensor) -> torch.Tensor:
    """Keypoint logits (1, 65, h, w) -> score map (H, W) = (8h, 8w).

    Softmax over the 65 channels, drop the "no keypoint" bin, channel c of
    cell (cy, cx) goes to pixel (8 cy + c // 8, 8 cx + c % 8).
    """
    probs = torch.softmax(logits, dim=1)[:, : KEYPOINT_CHANNELS - 1]
    return F.pixel_shuffle(probs, CELL)[0, 0]


def nms_mask(scores: torch.Tensor, threshold: float = DETECTION_THRESHOLD) -> torch.Tensor:
    """Pixels equal to their 5x5 maximum and strictly above threshold.

    max_pool2d pads with -inf, which is exactly "window clipped at the image
    border". Equal neighbours both survive.
    """
    pooled = F.max_pool2d(scores[None, None], NMS_WINDOW, stride=1, padding=NMS_WINDOW // 2)[0, 0]
    return (scores == pooled) & (scores > threshold)


def detect(logits, original_hw, threshold=DETECTION_THRESHOLD, top_k=None):
    """Keypoints (N, 2) as (x, y) and their scores.

    Row-major (y, then x) order; keypoints in the padding dropped. With
    ``top_k`` the k highest scores are kept (ties resolved in row-major
    order) and returned sorted by descending score.
    """
    scores = heatmap(logits)
    ys, xs = torch.nonzero(nms_mask(scores, threshold), as_tuple=True)
    h0, w0 = original_hw
    inside = (xs < w0) & (ys < h0)
    xs, ys = xs[inside], ys[inside]
    kp_scores = scores[ys, xs]
    keypoints = torch.stack([xs, ys], dim=1)
    if top_k is not None and top_k < len(kp_scores):
        order = torch.sort(kp_scores, descending=True, stable=True).indices[:top_k]
        keypoints, kp_scores = keypoints[order], kp_scores[order]
    return keypoints, kp_scores


def grid_sample_at(feature_map: torch.Tensor, keypoints: torch.Tensor, padded_hw) -> torch.Tensor:
    """Bicubic grid_sample of (1, C, h, w) at pixel keypoints -> (N, C), no norm.

    Grid g = 2 * (x / (W - 1), y / (H - 1)) - 1 with the padded full-image
    W, H, align_corners=False, zero padding, as the reference does.
    """
    hp, wp = padded_hw
    if len(keypoints) == 0:
        return torch.zeros(0, feature_map.shape[1])
    scale = torch.tensor([wp - 1, hp - 1], dtype=torch.float32)
    grid = 2.0 * keypoints.float() / scale - 1.0
    sampled = F.grid_sample(
        feature_map, grid.view(1, 1, -1, 2), mode="bicubic", padding_mode="zeros", align_corners=False
    )
    return sampled[0, :, 0].t()


def sampled_scores(logits: torch.Tensor, keypoints: torch.Tensor) -> torch.Tensor:
    """The scores the authors' extractor returns: the full-resolution heatmap
    bicubic-sampled at the keypoints with the same grid as the descriptors
    (so slightly off the pixel value). Not used for detection or top-k.
    """
    scores = heatmap(logits)
    return grid_sample_at(scores[None, None], keypoints, scores.shape)[:, 0]


def sample_descriptors(lifted: torch.Tensor, keypoints: torch.Tensor, padded_hw) -> torch.Tensor:
    """Bicubic grid_sample of R (1, 64, h, w) at pixel keypoints, then L2 norm."""
    sampled = grid_sample_at(lifted, keypoints, padded_hw)
    return F.normalize(sampled, p=2, dim=1, eps=NORM_EPS)


def extract_from_outputs(lifted, logits, normals, original_hw, threshold=DETECTION_THRESHOLD, top_k=None):
    """Post-process network outputs (R, K, D) into Features."""
    keypoints, scores = detect(logits, original_hw, threshold, top_k)
    padded_hw = normals.shape[2:]
    desc = sample_descriptors(lifted, keypoints, padded_hw)
    kp_normals = normals[0, :, keypoints[:, 1], keypoints[:, 0]].t()
    return Features(keypoints, scores, desc, kp_normals)


@torch.no_grad()
def extract(model, image: np.ndarray, threshold=DETECTION_THRESHOLD, top_k=None) -> Features:
    """Full reference extractor on an 8-bit image."""
    x = preprocess(image)
    lifted, logits, normals = model(x)
    return extract_from_outputs(lifted, logits, normals, image.shape[:2], threshold, top_k)


def match_mnn(desc1: torch.Tensor, desc2: torch.Tensor, min_cossim: float = MIN_COSSIM_OFF):
    """Mutual nearest neighbours on cosine similarity.

    Returns (pairs (M, 2) int64 [i1, i2] ordered by i1, similarity (M,)).
    A pair is kept only if its similarity is strictly greater than
    ``min_cossim``; the filter is off when min_cossim <= 0.
    """
    if len(desc1) == 0 or len(desc2) == 0:
        return torch.zeros(0, 2, dtype=torch.int64), torch.zeros(0)
    sim = desc1 @ desc2.t()
    best12 = sim.argmax(dim=1)
    best21 = sim.argmax(dim=0)
    idx1 = torch.arange(len(desc1))
    keep = best21[best12] == idx1
    pairs = torch.stack([idx1[keep], best12[keep]], dim=1)
    sims = sim[pairs[:, 0], pairs[:, 1]]
    if min_cossim > MIN_COSSIM_OFF:
        strong = sims > min_cossim
        pairs, sims = pairs[strong], sims[strong]
    return pairs, sims
