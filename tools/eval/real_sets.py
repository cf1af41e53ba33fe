"""The public evaluation files of DATA.md with their ground truth (numpy/OpenCV only).

Homography pairs: graf1 -> graf3 (H1to3p.xml), Blender Suzanne 2 -> 1 (pure
rotation, H21 = K R1 R2^T K^-1), vismatch original -> warped (corner mapping).
Stereo pairs (for the pose list): the 12 rectified OAK-D pairs and
Middlebury motorcycle, left camera = camera 0.

Free of torch, so the set writer needs only numpy and OpenCV; the checkpoint
evaluation (`tools.eval.evaluate`) and the pose pairs (`tools.eval.pose`) use
the same constants.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

#: Folder of the evaluation files (`python -m tools.data.fetch --eval`).
EVAL_DIR = Path("data/eval")
#: Folder of the OAK-D pairs inside the evaluation directory.
OAKD_DATA = "stereodemo/stereodemo/datasets/oak-d"
#: Folder of the motorcycle pair inside the evaluation directory.
MOTORCYCLE_DATA = "scikit-image/skimage/data"
#: Middlebury calibration of motorcycle at 1/4 (DATA.md).
MOTO_F, MOTO_CX, MOTO_CY, MOTO_DOFFS, MOTO_BASELINE = 994.978, 311.193, 254.877, 31.086, 193.001
#: The OAK-D rig's right-camera row model, measured by
#: `python -m tools.eval.stereo_rows` on the 12 OAK-D pairs of the evaluation (see the model card).
OAKD_ROW_SCALE = 0.00221
#: Row offset of the same model at the principal row (pixels).
OAKD_ROW_OFFSET_PX = -0.185
#: Folder of the opencv-doc sample data inside the evaluation directory.
OPENCV_DATA = "opencv-doc/usr/share/doc/opencv-doc/examples/data"
#: Folder of the vismatch example pair inside the evaluation directory.
VISMATCH_DATA = "vismatch/vismatch/assets/example_test"
#: Suzanne intrinsics and camera rotations (object-to-camera, DATA.md).
SUZANNE_K = np.array([[700.0, 0, 320], [0, 700, 240], [0, 0, 1]])
SUZANNE_R1 = np.array([[0.96592587, 0.25881907, 0.0], [0.08852134, -0.33036613, -0.93969262],
                       [-0.24321036, 0.90767342, -0.34202018]])
SUZANNE_R2 = np.array([[0.96592587, -0.25881907, 0.0], [-0.08852134, -0.33036613, -0.93969262],
                       [0.24321036, 0.90767342, -0.34202018]])
#: Where the corners (0,0), (w,0), (w,h), (0,h) of warped.jpg lie in original.jpg (fractions of W, H).
VISMATCH_CORNERS = np.array([[0.15, 0.35], [0.95, 0.15], [0.90, 0.70], [0.25, 0.70]])
#: Millimetres per metre (motorcycle's baseline is given in mm).
MM_PER_M = 1000.0


@dataclass
class HomographySource:
    """A real pair: sequence name, image files 1 and 2, H mapping image 1 to image 2."""

    sequence: str
    image1: Path
    image2: Path
    h_12: np.ndarray


@dataclass
class StereoSource:
    """A rectified stereo pair: left (camera 0), right, intrinsics and T_0to1."""

    name: str
    left: Path
    right: Path
    k0: np.ndarray
    k1: np.ndarray
    t_0to1: np.ndarray


def corrected_right_k(k: np.ndarray, offset_px: float, scale: float) -> np.ndarray:
    """The right camera's intrinsics with the measured row model folded in."""
    out = np.array(k, np.float64)
    out[1, 1] *= 1.0 + scale
    out[1, 2] += offset_px
    return out


def intrinsics(f: float, cx: float, cy: float) -> np.ndarray:
    """3x3 pinhole matrix with fx = fy = f."""
    return np.array([[f, 0, cx], [0, f, cy], [0, 0, 1.0]])


def stereo_transform(baseline: float) -> np.ndarray:
    """T_0to1 of a rectified pair, camera 1 right of camera 0: X1 = X0 - b e_x."""
    t = np.eye(4)
    t[0, 3] = -baseline
    return t


def suzanne_h21() -> np.ndarray:
    """H mapping Blender_Suzanne2 pixels to Blender_Suzanne1 pixels."""
    k = SUZANNE_K
    return k @ SUZANNE_R1 @ SUZANNE_R2.T @ np.linalg.inv(k)


def vismatch_h(orig_wh: tuple[int, int], warped_wh: tuple[int, int]) -> np.ndarray:
    """H mapping original.jpg pixels to warped.jpg pixels."""
    (wo, ho), (ww, hw) = orig_wh, warped_wh
    src = np.array([[0, 0], [ww, 0], [ww, hw], [0, hw]], np.float32)
    dst = (VISMATCH_CORNERS * [wo, ho]).astype(np.float32)
    return np.linalg.inv(cv2.getPerspectiveTransform(src, dst))


def _size(path: Path) -> tuple[int, int]:
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise FileNotFoundError(f"cannot read {path}")
    return img.shape[1], img.shape[0]


def homography_sources(root: Path) -> list[HomographySource]:
    """The real homography pairs present under the evaluation directory."""
    out = []
    cv_dir = Path(root) / OPENCV_DATA
    if (cv_dir / "graf1.png").exists():
        fs = cv2.FileStorage(str(cv_dir / "H1to3p.xml"), cv2.FILE_STORAGE_READ)
        h13 = fs.getNode("H13").mat()
        fs.release()
        out.append(HomographySource("v_graf", cv_dir / "graf1.png", cv_dir / "graf3.png", h13))
    if (cv_dir / "Blender_Suzanne1.jpg").exists():
        out.append(HomographySource("v_suzanne", cv_dir / "Blender_Suzanne2.jpg",
                                    cv_dir / "Blender_Suzanne1.jpg", suzanne_h21()))
    vm = Path(root) / VISMATCH_DATA
    if (vm / "original.jpg").exists():
        h = vismatch_h(_size(vm / "original.jpg"), _size(vm / "warped.jpg"))
        out.append(HomographySource("v_vismatch", vm / "original.jpg", vm / "warped.jpg", h))
    return out


def stereo_sources(root: Path, row_corrected: bool = True) -> list[StereoSource]:
    """The OAK-D pairs and motorcycle present under the evaluation directory.

    With `row_corrected` the OAK-D right camera carries the rig's measured
    row model (`tools.eval.stereo_rows`); without it, the nominal calibration.
    """
    out = []
    oak = Path(root) / OAKD_DATA
    calib = oak / "stereodemo_calibration.json"
    if calib.exists():
        c = json.loads(calib.read_text())
        k0 = np.array([[c["fx"], 0, c["cx0"]], [0, c["fy"], c["cy"]], [0, 0, 1.0]])
        k1 = np.array([[c["fx"], 0, c["cx1"]], [0, c["fy"], c["cy"]], [0, 0, 1.0]])
        if row_corrected:
            k1 = corrected_right_k(k1, OAKD_ROW_OFFSET_PX, OAKD_ROW_SCALE)
        t = stereo_transform(c["baseline_meters"])
        for left in sorted(oak.glob("*_left.png")):
            right = left.with_name(left.name.replace("_left", "_right"))
            out.append(StereoSource(f"oak-d/{left.stem[:-len('_left')]}", left, right, k0, k1, t))
    moto = Path(root) / MOTORCYCLE_DATA
    if (moto / "motorcycle_left.png").exists():
        out.append(StereoSource("motorcycle", moto / "motorcycle_left.png", moto / "motorcycle_right.png",
                                intrinsics(MOTO_F, MOTO_CX, MOTO_CY),
                                intrinsics(MOTO_F, MOTO_CX + MOTO_DOFFS, MOTO_CY),
                                stereo_transform(MOTO_BASELINE / MM_PER_M)))
    return out
