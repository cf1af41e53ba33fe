"""OpenCV's USAC_MAGSAC presets with a chosen random state.

`cv2.findHomography(..., cv2.USAC_MAGSAC)` and `cv2.findEssentialMat(...,
cv2.USAC_MAGSAC)` always start from random state 0, so one evaluation is one
draw of the estimator. These `cv2.UsacParams` rebuild the same presets (seed 0
gives exactly the plain calls' results; tests/test_train.py checks it) so that
an evaluation can average over seeds. On the rectified OAK-D pairs one pair's
pose error moved from 1 to 89 degrees between seeds.
"""

from __future__ import annotations

import cv2

#: Estimator seeds of one evaluation (seed 0 = the plain cv2.USAC_MAGSAC call).
SEEDS = 40
#: OpenCV's defaults: findHomography's maxIters / confidence, findEssentialMat's maxIters.
HOMOGRAPHY_MAX_ITERS, HOMOGRAPHY_CONF = 2000, 0.995
ESSENTIAL_MAX_ITERS = 1000
#: Local optimisation of the USAC_MAGSAC preset (sample size, iterations).
HOMOGRAPHY_LO = (75, 15)
ESSENTIAL_LO = (50, 10)


def _magsac(threshold: float, confidence: float, max_iters: int, lo: tuple[int, int],
            seed: int) -> cv2.UsacParams:
    p = cv2.UsacParams()
    p.threshold = threshold
    p.confidence = confidence
    p.maxIterations = max_iters
    p.sampler = cv2.SAMPLING_UNIFORM
    p.score = cv2.SCORE_METHOD_MAGSAC
    p.loMethod = cv2.LOCAL_OPTIM_SIGMA
    p.loSampleSize, p.loIterations = lo
    p.final_polisher = cv2.MAGSAC
    p.randomGeneratorState = seed
    return p


def homography_params(threshold_px: float, seed: int, confidence: float = HOMOGRAPHY_CONF,
                      max_iters: int = HOMOGRAPHY_MAX_ITERS) -> cv2.UsacParams:
    """USAC_MAGSAC for `cv2.findHomography(p1, p2, params)`; the defaults are
    findHomography's own, so seed 0 equals the plain `cv2.USAC_MAGSAC` call
    made with the same confidence and maxIters."""
    return _magsac(threshold_px, confidence, max_iters, HOMOGRAPHY_LO, seed)


def essential_params(threshold: float, confidence: float, seed: int) -> cv2.UsacParams:
    """USAC_MAGSAC for `cv2.findEssentialMat(n1, n2, I, I, None, None, params)`."""
    return _magsac(threshold, confidence, ESSENTIAL_MAX_ITERS, ESSENTIAL_LO, seed)
