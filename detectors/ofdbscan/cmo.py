"""Stage 1: gray conversion and the close-minus-open (CMO) filter.

"Initially, the close-minus-open (CMO) morphological filter [38] is applied to the
image, as depicted in Figure 2a, to diminish noise, segregate elements, and
consolidate separated entities" (Vera-Yanez et al. 2024, section 3). "The CMO
algorithm is the difference between the morphological closure and opening of the
input scene" (section 3.1). The morphology itself is `detectors.morphology`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import cv2
import numpy as np

from detectors.morphology import close_minus_open, close_minus_open_lines, structuring_element
from plumbing.params import param, search, validate

CMOShape = Literal["rect", "ellipse", "cross", "lines"]


@dataclass(frozen=True)
class CMOParams:
    """Parameters of the CMO stage.

    Attributes
    ----------
    shape : {"rect", "ellipse", "cross", "lines"}
        Structuring element. ``"rect"`` (default) is the plain square element of
        the grayscale closing and opening the paper describes (its Eq. 1 with a flat
        element); ``"lines"`` is the QUT variant of Lai, Mejias and Ford (minimum of
        the horizontal and vertical line CMO), which also suppresses long straight
        edges such as the horizon.
    size : int
        Side of the element in pixels (the line length for ``"lines"``). The paper
        gives none. CMO keeps features narrower than the element and flattens wider
        regions, so the element decides how much background texture is left for the
        flow to track: too small and the flow has little to hold on to, too large
        and broad clutter passes. 11 px keeps texture up to about 10 px and the
        outline and details of a 32 px aircraft while removing smooth gradients. On
        the expanding-texture sequences of `datasets.synthetic` (4 x 15 frames) the
        detector finds 21, 38, 56 and 60 of the 60 blobs with 5, 7, 11 and 15 px
        (3, 3, 16 and 9 false detections); on a sample of simulator frames 5, 7 and
        11 px differ little.
    """

    shape: CMOShape = param("rect", choices=get_args(CMOShape))
    size: int = param(11, integer=True, ge=2, search=search(5, 21))

    def __post_init__(self) -> None:
        validate(self)


def cmo_kernel(params: CMOParams) -> np.ndarray | None:
    """The structuring element of ``params`` (None for ``"lines"``, built on use)."""
    if params.shape == "lines":
        return None
    return structuring_element(params.shape, params.size)


def cmo_image(image: np.ndarray, params: CMOParams, kernel: np.ndarray | None = None) -> np.ndarray:
    """Gray CMO image of a BGR (or gray) frame.

    Parameters
    ----------
    image : (H, W, 3) or (H, W) ndarray of uint8
        BGR frame or gray image.
    params : CMOParams
        Element shape and size.
    kernel : ndarray, optional
        Precomputed `cmo_kernel` (saves rebuilding it every frame).

    Returns
    -------
    (H, W) ndarray of uint8
        ``close(I) - open(I)`` of the gray image.
    """
    if image.dtype != np.uint8 or image.ndim not in (2, 3):
        raise ValueError(
            f"image must be an (H, W, 3) BGR or (H, W) gray uint8 array, got {image.dtype} "
            f"with shape {image.shape}"
        )
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
    if params.shape == "lines":
        return close_minus_open_lines(gray, params.size)
    return close_minus_open(gray, kernel if kernel is not None else cmo_kernel(params))
