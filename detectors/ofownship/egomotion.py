"""The ownship's ego-motion in the image: the predicted FOE and the rotational flow.

For a camera moving with velocity ``v`` and rotating at ``omega``, the image
motion of a static point splits into a translational part, radial from the focus
of expansion (the image of ``v``), and a rotational part that does not depend on
depth (Longuet-Higgins and Prazdny 1980). With navigation data both are known
without looking at the image:

- the FOE is ``K R_wc^T v``, the projection of the ownship's velocity into the
  camera (`datasets.sim.geometry.focus_of_expansion`, here kept homogeneous so
  that a velocity parallel to the image plane gives an FOE at infinity);
- the rotation of the camera between two frames, from the body-axis gyro rate
  ``omega`` (the mean rate over the frame interval), is
  ``R_rel = exp([omega dt]x)`` in the body frame; a static direction seen at
  ``p`` in the previous frame is seen at ``H p`` in the current one, with the
  infinite homography ``H = K C^T R_rel^T C K^-1`` (``C``: body-from-camera
  rotation, the mount then `datasets.sim.geometry.BODY_FROM_CAMERA`). The
  rotational flow ``H p - p`` is exact for a pure rotation at every depth;
  subtracting it from the measured flow leaves the translational flow (and the
  intruder's own motion).

The frames, rotations and Euler convention are the simulator's
(`datasets.sim.geometry`: world ``z`` up, body x forward / y left / z up, camera
x right / y down / z forward, aerospace Z-Y-X attitude).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from datasets.model import Camera, Ownship
from datasets.sim.geometry import BODY_FROM_CAMERA, body_rotation, camera_rotation
from detectors.ofdbscan.foe import FocusOfExpansion
from plumbing.params import param, validate
from plumbing.pixels import homography_to_opencv

Derotation = Literal["warp", "flow"]


@dataclass(frozen=True)
class OwnshipParams:
    """How the detector uses the frame's navigation data (`datasets.model.Ownship`).

    Attributes
    ----------
    predict_foe : bool
        Take the FOE from the ownship's velocity and attitude (``K R_wc^T v``)
        instead of estimating it from the flow; the paper's estimate is the
        fallback for frames without navigation data. Default True.
    derotate : bool
        Subtract the rotational flow of the gyro rate (`rotation_homography`)
        from every grid vector before the FOE and the direction test, on frames
        whose ``angular_rate`` is known. Default True.
    derotation : {"warp", "flow"}
        How. ``"flow"``: the rotational flow ``H p - p`` subtracted from each grid
        vector of the measured flow (the textbook de-rotation). ``"warp"``
        (default): the previous CMO frame warped by ``H`` before the flow, so that
        Farnebäck measures only the translational remainder. The same in exact
        arithmetic; on the simulator's frames with attitude jitter the flow of a
        large rotation is underestimated by 20-25 % (4.9 px predicted, 3.7 px
        measured), which the subtraction leaves as a residual of 0.3-0.9 px per
        cell over the terrain, against 0.2 px after the warp (the README,
        "De-rotation").
    warp_min_px : float
        ``"warp"`` warps only when the rotation moves some corner of the image by
        at least this many pixels (`rotation_extent`); a smaller rotation is
        subtracted from the flow instead, where the underestimate is a
        fraction of it and a warp would only resample (and smooth) the image.
        Default 0.5 px; the unjittered simulator's gyro bias and noise move the
        image by under 0.1 px per frame.
    mount_roll_deg, mount_pitch_deg, mount_yaw_deg : float
        The camera's mounting on the airframe, degrees (body-from-mount, the
        same Z-Y-X convention as the attitude; the simulator's
        ``CameraParams.roll_deg`` etc.). Default 0: looking along the nose.
    min_speed_mps : float
        Below this ground speed (m/s) the ownship is taken as still: no FOE,
        every long-enough vector is a candidate (the paper's still-camera
        case). Default 1 m/s, far below any flying speed.
    """

    predict_foe: bool = True
    derotate: bool = True
    derotation: Derotation = param("warp", choices=get_args(Derotation))
    warp_min_px: float = param(0.5, ge=0, lt=1e4)
    mount_roll_deg: float = param(0.0, ge=-180, le=180)
    mount_pitch_deg: float = param(0.0, ge=-180, le=180)
    mount_yaw_deg: float = param(0.0, ge=-180, le=180)
    min_speed_mps: float = param(1.0, ge=0, lt=1e3)

    def __post_init__(self) -> None:
        validate(self)

    @property
    def mount(self) -> np.ndarray:
        """Body-from-mount rotation (3, 3) of the camera."""
        return body_rotation(
            math.radians(self.mount_roll_deg),
            math.radians(self.mount_pitch_deg),
            math.radians(self.mount_yaw_deg),
        )


def world_from_camera(ownship: Ownship, mount: np.ndarray | None = None) -> np.ndarray:
    """World-from-camera rotation (3, 3) of the ownship's attitude and the mount."""
    return camera_rotation(body_rotation(*ownship.attitude), mount)


def predicted_foe(
    camera: Camera, ownship: Ownship, mount: np.ndarray | None = None, min_speed_mps: float = 1.0
) -> FocusOfExpansion | None:
    """The FOE of the ownship's velocity, as the detector's oriented homogeneous FOE.

    Parameters
    ----------
    camera : Camera
        Intrinsics (corner-origin pixels).
    ownship : Ownship
        ``velocity`` (world, m/s) and ``attitude`` (roll, pitch, yaw radians).
    mount : (3, 3) ndarray, optional
        Body-from-mount rotation; identity if omitted.
    min_speed_mps : float
        Slower than this: None (a still camera has no FOE).

    Returns
    -------
    FocusOfExpansion or None
        ``h = K v_cam / |K v_cam|``: ``W > 0`` when the ownship moves forward
        (the flow diverges from the point), ``W < 0`` backwards, ``W = 0`` for a
        velocity parallel to the image plane (the image translates along
        ``-(X, Y)``), the orientation `detectors.ofdbscan.foe.FocusOfExpansion`
        documents. ``method="ownship"``, no votes, inlier fraction NaN.
    """
    velocity = np.asarray(ownship.velocity, float)
    if float(np.linalg.norm(velocity)) < min_speed_mps:
        return None
    v_cam = world_from_camera(ownship, mount).T @ velocity
    h = camera.K @ v_cam
    h /= np.linalg.norm(h)
    return FocusOfExpansion(
        h=(float(h[0]), float(h[1]), float(h[2])),
        method="ownship",
        n_vectors=0,
        n_votes=0,
        inlier_fraction=math.nan,
    )


def rotation_homography(
    camera: Camera, angular_rate: np.ndarray, dt: float, mount: np.ndarray | None = None
) -> np.ndarray:
    """The image motion of a camera rotating at ``angular_rate`` for ``dt`` seconds.

    Parameters
    ----------
    camera : Camera
        Intrinsics.
    angular_rate : (3,) array_like
        Body-axis rate (x forward, y left, z up), rad/s: the mean over the interval
        (`datasets.model.Ownship.angular_rate`).
    dt : float
        The interval, seconds (one frame: ``1 / fps``).
    mount : (3, 3) ndarray, optional
        Body-from-mount rotation; identity if omitted.

    Returns
    -------
    (3, 3) ndarray
        ``H`` taking a previous-frame pixel (homogeneous, corner origin) to where
        the same static direction appears in the current frame.
    """
    rate = np.asarray(angular_rate, float)
    if rate.shape != (3,) or not np.all(np.isfinite(rate)):
        raise ValueError(f"angular_rate must be 3 finite numbers (rad/s), got {angular_rate!r}")
    c = (np.eye(3) if mount is None else mount) @ BODY_FROM_CAMERA
    r_rel = Rotation.from_rotvec(rate * dt).as_matrix()  # R_wb(k-1)^T R_wb(k)
    k = camera.K
    return k @ c.T @ r_rel.T @ c @ np.linalg.inv(k)


def rotational_flow(homography: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Displacement ``H p - p`` at the points ``(x, y)``: (N, 2) px per frame."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    mapped = np.column_stack([x, y, np.ones_like(x)]) @ homography.T
    return mapped[:, :2] / mapped[:, 2:3] - np.column_stack([x, y])


def rotation_extent(homography: np.ndarray, width: int, height: int) -> float:
    """Largest displacement, pixels, of the image's four corners under ``homography``."""
    x = np.array([0.0, width, 0.0, width])
    y = np.array([0.0, 0.0, height, height])
    return float(np.hypot(*rotational_flow(homography, x, y).T).max())


def warp_previous(
    image: np.ndarray, homography: np.ndarray, full_size: tuple[int, int]
) -> np.ndarray:
    """The previous frame's image as the current camera orientation would see it.

    Parameters
    ----------
    image : (h, w) ndarray
        The previous (prepared, possibly downscaled) CMO frame.
    homography : (3, 3) ndarray
        `rotation_homography` in full-size pixels (corner origin).
    full_size : (int, int)
        ``(width, height)`` of the full-size frame.

    Returns
    -------
    (h, w) ndarray
        Same dtype; outside the previous frame 0 (the CMO image's background).
    """
    height, width = image.shape[:2]
    scale = np.diag([width / full_size[0], height / full_size[1], 1.0])
    scaled = scale @ homography @ np.linalg.inv(scale)
    return cv2.warpPerspective(
        image,
        homography_to_opencv(scaled),
        (width, height),
        flags=cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=0,
    )
