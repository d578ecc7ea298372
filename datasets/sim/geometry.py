"""Rotations, camera poses and the pinhole projection of the simulator.

Frames: world right-handed with ``z`` up; the aircraft body
``x`` forward, ``y`` left, ``z`` up; the camera ``x`` right, ``y`` down, ``z``
forward. Pixel coordinates have their origin at the top-left corner of the image
(the centre of pixel ``(0, 0)`` is ``(0.5, 0.5)``), so with ``cx = width / 2`` the
optical axis meets the middle of the image. OpenCV's drawing and warping functions
put pixel centres at integers: `plumbing.pixels` converts.
"""

from __future__ import annotations

import math

import numpy as np

#: Camera axes expressed in body axes (columns): camera x = body -y (right),
#: camera y = body -z (down), camera z = body x (forward).
BODY_FROM_CAMERA = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def rot_x(a: float) -> np.ndarray:
    """Rotation by ``a`` radians about ``+x`` (right-handed)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation by ``a`` radians about ``+y``."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation by ``a`` radians about ``+z``."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def body_rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """World-from-body rotation of the aerospace Z-Y-X attitude (radians).

    ``yaw`` turns counter-clockwise about world ``+z`` from ``+x``; ``pitch`` is
    positive nose up; ``roll`` positive right wing down. With the body ``y`` axis
    pointing left, nose up is a negative rotation about it.

    Examples
    --------
    >>> np.round(body_rotation(0.0, math.radians(90), 0.0) @ [1, 0, 0], 6) + 0.0
    array([0., 0., 1.])
    """
    return rot_z(yaw) @ rot_y(-pitch) @ rot_x(roll)


def camera_rotation(body: np.ndarray, mount: np.ndarray | None = None) -> np.ndarray:
    """World-from-camera rotation for a camera mounted with ``mount`` on ``body``.

    Parameters
    ----------
    body : (3, 3) ndarray
        World-from-body rotation (`body_rotation`).
    mount : (3, 3) ndarray, optional
        Body-from-mount rotation (mounting angles and jitter); identity if omitted.
    """
    m = np.eye(3) if mount is None else mount
    return body @ m @ BODY_FROM_CAMERA


def project(
    points: np.ndarray, r_wc: np.ndarray, centre: np.ndarray, k: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Pinhole projection of world points.

    Parameters
    ----------
    points : (N, 3) ndarray
        World points, metres.
    r_wc : (3, 3) ndarray
        World-from-camera rotation.
    centre : (3,) ndarray
        Camera centre in the world, metres.
    k : (3, 3) ndarray
        Intrinsic matrix.

    Returns
    -------
    xy : (N, 2) ndarray
        Pixel coordinates (corner origin); meaningless where ``depth <= 0``.
    depth : (N,) ndarray
        Camera ``z`` of each point, metres.
    """
    cam = (np.asarray(points, float) - centre) @ r_wc
    depth = cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        x = k[0, 0] * cam[:, 0] / depth + k[0, 2]
        y = k[1, 1] * cam[:, 1] / depth + k[1, 2]
    return np.stack([x, y], axis=1), depth


def focus_of_expansion(velocity: np.ndarray, r_wc: np.ndarray, k: np.ndarray) -> np.ndarray:
    """The focus of expansion: the image of the camera's velocity direction.

    For a translating camera every static point's image moves away from the
    point where the velocity direction pierces the image plane, ``K v_cam``
    divided by its third component (paper, section 3.3).

    Returns
    -------
    (2,) ndarray
        Pixel coordinates (corner origin); NaN if the velocity is parallel to the
        image plane.
    """
    v = np.asarray(velocity, float) @ r_wc
    p = k @ v
    if abs(p[2]) < 1e-12:
        return np.array([np.nan, np.nan])
    return p[:2] / p[2]


def intrinsics(fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """The 3x3 intrinsic matrix."""
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
