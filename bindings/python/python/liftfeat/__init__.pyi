from os import PathLike
from typing import Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

DESCRIPTOR_DIM: int
USER_BORDER: int

class LiftfeatError(Exception): ...

class Features:
    @property
    def keypoints(self) -> npt.NDArray[np.float32]: ...  # (N, 2) x, y
    @property
    def scores(self) -> npt.NDArray[np.float32]: ...  # (N,)
    @property
    def descriptors(self) -> npt.NDArray[np.float32]: ...  # (N, 64)
    @property
    def normals(self) -> npt.NDArray[np.float32]: ...  # (N, 3)
    @property
    def image_size(self) -> Tuple[int, int]: ...  # (width, height)
    def __len__(self) -> int: ...

class Extractor:
    def __init__(
        self,
        model: Optional[Union[str, PathLike[str]]] = None,
        precision: str = "fp32",
        top_k: int = 4096,
        threshold: float = 0.1,
        border: Optional[int] = None,
        subpixel: bool = True,
        threads: int = 1,
        max_pixels: int = ...,
    ) -> None: ...
    def extract(self, image: npt.NDArray[np.uint8]) -> Features: ...
    def extract_file(self, path: Union[str, PathLike[str]]) -> Features: ...
    def clone(self) -> "Extractor": ...

def match(
    a: Features,
    b: Features,
    ratio: Optional[float] = None,
    min_similarity: Optional[float] = None,
    int8: bool = False,
    threads: int = 1,
) -> npt.NDArray[np.int64]: ...  # (M, 2)
def match_descriptors(
    d0: npt.NDArray[np.float32],
    d1: npt.NDArray[np.float32],
    ratio: Optional[float] = None,
    min_similarity: Optional[float] = None,
    int8: bool = False,
    threads: int = 1,
) -> npt.NDArray[np.int64]: ...  # (M, 2)
def estimate_homography(
    pts0: npt.ArrayLike, pts1: npt.ArrayLike, threshold: float = 3.0, seed: int = 0
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]: ...
def estimate_pose(
    pts0: npt.ArrayLike,
    pts1: npt.ArrayLike,
    k0: npt.ArrayLike,
    k1: npt.ArrayLike,
    threshold: float = 1.0,
    seed: int = 0,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.bool_]]: ...
