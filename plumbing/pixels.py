"""The project's pixel convention and OpenCV's, and the conversions between them.

The project (truth, detections, `datasets.model`) puts the origin of pixel
coordinates at the top-left *corner* of the top-left pixel: pixel ``(i, j)``
(row, column) covers ``[j, j + 1) x [i, i + 1)`` and its centre is
``(j + 0.5, i + 0.5)``. OpenCV (drawing, warping, optical flow, component
centroids) and array indices put pixel *centres* at integers. A point in OpenCV's
coordinates is therefore half a pixel up and left of the same point in the
project's, and a homography between two frames conjugates by that shift.

>>> opencv_to_project(np.array([[0.0, 0.0]]))
array([[0.5, 0.5]])
>>> project_to_opencv(np.array([[0.5, 0.5]]))
array([[0., 0.]])
>>> h = np.array([[1.0, 0.0, 3.0], [0.0, 1.0, -2.0], [0.0, 0.0, 1.0]])  # a shift
>>> bool(np.array_equal(homography_to_opencv(h), h))  # a translation commutes
True
"""

from __future__ import annotations

import numpy as np

#: ``p_project = FROM_OPENCV @ p_opencv`` in homogeneous coordinates.
FROM_OPENCV = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.5], [0.0, 0.0, 1.0]])
#: ``p_opencv = TO_OPENCV @ p_project``; the exact inverse of `FROM_OPENCV`.
TO_OPENCV = np.array([[1.0, 0.0, -0.5], [0.0, 1.0, -0.5], [0.0, 0.0, 1.0]])


def opencv_to_project(points: np.ndarray) -> np.ndarray:
    """Points ``(..., 2)`` (x, y) from OpenCV's (or array-index) coordinates, pixel
    centres at integers, to the project's, pixel centres at half-integers."""
    return points + 0.5


def project_to_opencv(points: np.ndarray) -> np.ndarray:
    """Points ``(..., 2)`` (x, y) from the project's coordinates to OpenCV's."""
    return points - 0.5


def homography_to_opencv(homography: np.ndarray) -> np.ndarray:
    """A 3x3 homography between project pixel coordinates, as one between OpenCV's
    (for `cv2.warpPerspective` and the like)."""
    return TO_OPENCV @ homography @ FROM_OPENCV


def homography_from_opencv(homography: np.ndarray) -> np.ndarray:
    """A 3x3 homography between OpenCV pixel coordinates (from `cv2.findHomography`
    and the like), as one between the project's."""
    return FROM_OPENCV @ homography @ TO_OPENCV
