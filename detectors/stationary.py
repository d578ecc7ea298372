"""Stationary-feature stage: is a candidate fixed to the background it sits on?

A small blob on the ground (a bush on rocks, an object on an airfield, a sign on a
building) passes a detector's spatial filter in every frame, so a
track-before-detect filter accumulates it and reports it for the whole clip. What
tells it from an aircraft is that it moves *with* the textured background around
it, whatever the camera does: still when the camera is still, panned when it pans.
An aircraft moves against that background; so does an intruder on a collision
course, which holds a constant bearing and is nearly still in the image of a
flying camera while the ground flows past it.

The test, per candidate box in the current frame and the frame ``baseline``
frames earlier:

1. the candidate's own displacement ``d_c``: the box's patch found in the earlier
   frame by normalised cross-correlation (``cv2.matchTemplate``) within
   ``search_px``, if its peak reaches ``min_correlation`` (else undecided);
2. the background's displacement ``d_b`` around it: pyramidal Lucas-Kanade
   (``cv2.calcOpticalFlowPyrLK``, with its minimum-eigenvalue texture test and a
   forward-backward check, as `detectors.registration`) of ``ring_points`` points
   on an ellipse ``margin`` pixels outside the box, their median displacement;
3. the ground's displacement ``d_g`` at the candidate: the background homography
   between the two frames (`detectors.registration.estimate_homography`, RANSAC
   over the whole frame, so the dominant background rather than what surrounds
   the candidate), refitted without the corners within ``ground_distance`` of the
   candidate where there are any (they may lie on the candidate's own object: a
   large aircraft over smooth cloud); no ground motion where too few remain;
4. *attached* when at least ``min_textured`` of the ring points were measured (the
   background is textured: sky and smooth cloud are not, so the test never
   suppresses a candidate whose surroundings cannot be measured), a homography
   was found, ``|d_c - d_b| <= tolerance_px`` (the candidate moves with what
   surrounds it) and ``|d_b - d_g| <= tolerance_px`` (and that moves with the
   ground: a small bright part of a large aircraft moves with the aircraft's
   textured body around it, but the body moves against the ground);
5. *undecidable*, so never attached, when the frame's navigation data
   (`datasets.model.Ownship`) say that the camera translates (speed at least
   ``min_speed``) and the ground at the candidate moves by less than
   ``min_parallax_px`` beyond what the camera's rotation alone can move it (the
   attitude change over the baseline, ``f * angle * (1 + (r / f)^2)`` at a
   distance ``r`` from the principal point). A camera that translates sees a fixed
   ground feature move with the ground's parallax, and a collision-course
   intruder (constant bearing) move with the rotation only; where the ground has
   no parallax (near the focus of expansion, distant terrain) both are still in
   front of a still background and cannot be told apart, so the candidate is
   kept. A large near-still intruder is the case this step is for: its small
   bright parts (the CMO's blobs) sit on its own textured body, which is as
   still as the distant terrain behind it. Without navigation data (a ground
   camera on a pan/tilt mount, as the Halmstad clips) the camera is taken not to
   translate: everything fixed then moves with the ground homography, and step 4
   decides.

6. optionally (``parallax_test``, off by default), with navigation data:
   *attached* also when the candidate's own displacement is the parallax of a
   fixed point, whatever its surroundings. The attitudes at the two frames give
   where a direction fixed in the world, seen at the candidate now, was seen
   in the earlier frame (``K R_e^T R_c K^-1 p``, the rotation's part of the
   motion); what the candidate moved beyond that is translation, which for a
   fixed point points towards the earlier frame's focus of expansion (the
   image of the ownship's velocity, ``K R_e^T v``). So a candidate whose
   remainder is at least ``min_parallax_px`` long and within
   ``parallax_angle_deg`` of the line to the FOE moves as the fixed world
   does (Longuet-Higgins and Prazdny 1980: the translational flow of a static
   point is radial from the FOE at any depth), and one on a collision course,
   at a constant bearing, has no remainder and is kept. Unlike step 4 it needs
   no texture around the candidate (a glint on a smooth sea, a ridge against
   the sky); unlike it, it also attaches an intruder whose image moves
   radially from the FOE: one on a track parallel to the ownship's (the
   reference paper's recall ceiling, `detectors/ofdbscan/README.md`) and,
   once near, one on a collision course but a little above or below the
   ownship (measured: ``detectors/tbd/README.md``, "The parallax test"), which
   is why it is an option. The camera is taken to look along the nose (the
   simulator's default mounting).

Limits (physics, not the method): with a still camera, a hovering object in front
of a textured background is indistinguishable from a fixed one and is attached; a
translating camera without navigation data is treated as a still or panning one,
so a near-still intruder over its own textured body can be attached.

Detectors use it through a parameter (``stationary.enabled`` of the CMO
track-before-detect detectors, on by default, which zero the CMO response of
attached candidates before the filter bank's update, so the filter's state does
not lock onto them; they pass each frame's ``ownship`` on).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from datasets.model import Camera, Ownship
from detectors.ofownship.egomotion import world_from_camera
from detectors.registration import Registration, RegistrationParams, estimate_homography
from plumbing.params import param, validate


@dataclass(frozen=True)
class StationaryParams:
    """Parameters of `StationaryFilter`.

    Attributes
    ----------
    baseline : int
        Frames between the two images compared (10: 1/3 s at 30 fps, long enough
        for a slowly panned background to move a few pixels).
    margin : float
        Distance of the background ring outside the candidate's box, pixels (12: more
        than half the Lucas-Kanade window, so a ring window does not reach the box).
    ring_points : int
        Points on the ring (16).
    lk_window : int
        Lucas-Kanade window side, pixels (15).
    lk_levels : int
        Lucas-Kanade pyramid levels (3).
    min_eigen : float
        Lucas-Kanade ``minEigThreshold``: a ring point whose window has less
        texture is not measured (OpenCV's scale: the smaller eigenvalue of the
        window's gradient matrix divided by its pixel count; default 1e-3).
    fb_max_error : float
        Largest forward-backward error of a measured ring point, pixels (1).
    min_textured : float
        Fraction of the ring points inside the image that must be measured for the
        test to decide, in (0, 1]; at least half the ring must be inside. 0.5: on
        the validation clips a sign on a corrugated wall (whose stripes Lucas-Kanade
        rejects, the aperture problem) is measured in 121 of 303 frames at 0.5, in
        none at 0.75; the labelled targets, on sky, in none at either.
    tolerance_px : float
        Largest difference between candidate and background displacement over the
        baseline, pixels, of an attached candidate (1.5).
    search_px : int
        Largest displacement of the candidate over the baseline searched for,
        pixels (32).
    min_correlation : float
        Smallest normalised cross-correlation of the candidate's patch with its
        best match in the earlier frame for its displacement to count, in [-1, 1]
        (0.6): a fixed feature reappears nearly unchanged (the four fixed features
        of the validation clips: at least 0.6 in 1076 of their 1077 attached
        frames, the bush at least 0.99), a dim target in noise does not (0.47 where
        a 2 px target of 2.5 sigma in noise was attached), and its peak is then
        noise.
    min_speed : float
        Ownship speed from which the camera is taken to translate, m/s (1: a
        hovering or standing platform below it; the simulator's ownships fly at
        tens of m/s). Used only where the frames carry navigation data.
    min_parallax_px : float
        A translating camera: smallest displacement of the ground at the candidate
        over the baseline, beyond the rotation's, for the test to decide, pixels
        (2: above the 1.5 px tolerance, so that "moves with the ground" means the
        ground moved). On simulator seed 1 (quick) the intruder's CMO blobs sit on
        its still body in front of ground that moves 0.26 px (median) over the
        baseline, while the ownship flies straight. Step 6 takes it as the
        shortest remainder beyond the rotation that it calls parallax.
    ground_distance : float
        Corners of the ground homography nearer to the candidate than this fraction
        of the image diagonal are left out of it, in [0, 1) (0.2: 164 px on the
        640x512 Halmstad clips, more than the 100 px airliner of V_AIRPLANE_044,
        whose corners otherwise make the homography over its smooth cloud; 0 keeps
        every corner).
    registration : RegistrationParams
        Corner tracking and RANSAC of the ground homography (the defaults of
        `detectors.registration`).
    parallax_test : bool
        Step 6: with navigation data, also attach a candidate whose displacement,
        the camera's rotation removed, is the parallax of a fixed point (default
        False: it also attaches an intruder on a track parallel to the ownship's,
        and a collision-course one a little above or below it once near).
    parallax_angle_deg : float
        Step 6: largest angle between that remainder and the line to the focus of
        expansion, degrees (20).
    """

    baseline: int = param(10, integer=True, ge=1)
    margin: float = param(12.0, ge=0)
    ring_points: int = param(16, integer=True, ge=4)
    lk_window: int = param(15, integer=True, ge=3)
    lk_levels: int = param(3, integer=True, ge=0)
    min_eigen: float = param(1e-3, ge=0)
    fb_max_error: float = param(1.0, gt=0)
    min_textured: float = param(0.5, gt=0, le=1)
    tolerance_px: float = param(1.5, ge=0)
    search_px: int = param(32, integer=True, ge=1)
    min_correlation: float = param(0.6, ge=-1, le=1)
    min_speed: float = param(1.0, ge=0, finite=True)
    min_parallax_px: float = param(2.0, ge=0, finite=True)
    ground_distance: float = param(0.2, ge=0, lt=1)
    registration: RegistrationParams = field(default_factory=RegistrationParams)
    parallax_test: bool = False
    parallax_angle_deg: float = param(20.0, gt=0, lt=90)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class Attachment:
    """Outcome of `StationaryFilter.test` for ``N`` boxes.

    Attributes
    ----------
    attached : (N,) ndarray of bool
        Fixed to the background (to be suppressed).
    measured : (N,) ndarray of bool
        The test could decide (a history frame exists, the ring is textured, the
        candidate's patch has contrast and is found again in the earlier frame).
    candidate : (N, 2) ndarray of float
        Candidate displacement (dx, dy) from the current to the earlier frame,
        pixels (NaN where not measured).
    background : (N, 2) ndarray of float
        Median ring displacement, same convention.
    ground : (N, 2) ndarray of float
        Displacement the ground homography predicts at the box's centre, same
        convention (NaN without a homography).
    textured : (N,) ndarray of float
        Fraction of the ring's points inside the image that Lucas-Kanade measured
        (NaN where the ring was not tracked).
    ambiguous : (N,) ndarray of bool
        The camera translates and the ground at the candidate has less parallax
        than ``min_parallax_px``: left unattached by steps 4-5 whatever the
        displacements say.
    parallax : (N,) ndarray of bool
        Attached by step 6: the candidate moves as a fixed point of the world
        (all False unless ``parallax_test``).
    """

    attached: np.ndarray
    measured: np.ndarray
    candidate: np.ndarray
    background: np.ndarray
    ground: np.ndarray
    textured: np.ndarray
    ambiguous: np.ndarray
    parallax: np.ndarray


def rotation_angle(earlier: Ownship, current: Ownship) -> float:
    """Angle of the body rotation between two attitudes, radians.

    The camera is fixed to the body, so its rotation is the body's conjugated by
    the (unknown) mounting rotation, which leaves the angle unchanged.
    """

    def world_from_body(own: Ownship) -> Rotation:
        roll, pitch, yaw = own.attitude
        # datasets.model.Ownship: aerospace Z-Y-X, nose up is a negative rotation
        # about the body's left-pointing y axis.
        return Rotation.from_euler("ZYX", [yaw, -pitch, roll])

    return float((world_from_body(earlier).inv() * world_from_body(current)).magnitude())


def rotation_remainder(
    camera: Camera, earlier: Ownship, current: Ownship, points: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """Step 6's prediction: where ``points`` would have been without translation.

    A direction fixed in the world seen at ``p`` in the current frame was seen at
    ``K R_e^T R_c K^-1 p`` in the earlier one (``R``: world-from-camera of each
    frame's attitude, the camera along the nose). A point that is really fixed
    was seen nearer the earlier frame's focus of expansion ``K R_e^T v`` than
    that, on the line to it: with the camera's centres ``c`` and ``c + v dt``, its
    earlier image is ``pi(X_e)`` and the rotation-only one ``pi(X_e - R_e^T v dt)``,
    collinear with the epipole ``pi(R_e^T v)`` (Longuet-Higgins and Prazdny 1980;
    exact for a constant velocity over the baseline).

    Parameters
    ----------
    camera : Camera
        Intrinsics (corner-origin pixels).
    earlier, current : Ownship
        Navigation data of the two frames; ``earlier.velocity`` gives the FOE.
    points : (N, 2) ndarray
        Pixels in the current frame.

    Returns
    -------
    tuple of two (N, 2) ndarrays, or None
        ``offset``: the current pixel minus its rotation-only earlier position,
        so that a candidate displaced by ``d`` (current to earlier) has the
        remainder ``d + offset`` beyond the rotation; ``towards``: from the
        rotation-only position to the FOE. NaN where the direction was behind
        the earlier camera. None when the camera does not move forward (no FOE
        ahead of it).

    Examples
    --------
    Flying straight along the nose, a fixed point at 100 m, 10 m to the right,
    seen 1/3 s apart at 50 m/s: its earlier image lies on the line to the FOE
    (the image centre), the remainder pointing at it.

    >>> cam = Camera.from_fov(640, 480, hfov_deg=50.0, fps=30.0)
    >>> own = lambda t: Ownship(t, (50.0 * t, 0, 0), (50.0, 0, 0), (0, 0, 0))
    >>> point = lambda t: cam.cx + cam.fx * 10.0 / (100.0 - 50.0 * t)  # x, right
    >>> now, before = point(1 / 3), point(0.0)
    >>> offset, towards = rotation_remainder(cam, own(0.0), own(1 / 3), np.array([[now, 240.0]]))
    >>> remainder = (before - now) + offset[0, 0]  # d + offset, along x
    >>> round(float(remainder), 2), bool(np.sign(remainder) == np.sign(towards[0, 0]))
    (-13.72, True)
    """
    velocity = np.asarray(earlier.velocity, float)
    k = camera.K
    r_earlier = world_from_camera(earlier)
    foe = k @ (r_earlier.T @ velocity)
    if foe[2] <= 0:
        return None
    points = np.asarray(points, float).reshape(-1, 2)
    rays = np.linalg.inv(k) @ np.column_stack([points, np.ones(len(points))]).T
    seen = k @ r_earlier.T @ world_from_camera(current) @ rays
    before = np.full((len(points), 2), np.nan)
    ahead = seen[2] > 0
    before[ahead] = (seen[:2, ahead] / seen[2, ahead]).T
    return points - before, foe[:2] / foe[2] - before


def _moves_as_fixed_point(
    remainder: np.ndarray, towards: np.ndarray, params: StationaryParams
) -> bool:
    """Step 6's decision: ``remainder`` (2,) px at least ``min_parallax_px`` long
    and within ``parallax_angle_deg`` of ``towards`` (2,), the line to the FOE."""
    length = float(np.hypot(*remainder))
    if not (length >= params.min_parallax_px) or not np.all(np.isfinite(towards)):
        return False
    cosine = float(remainder @ towards) / (length * max(float(np.hypot(*towards)), 1e-9))
    return cosine >= float(np.cos(np.radians(params.parallax_angle_deg)))


class StationaryFilter:
    """Keeps the last ``baseline`` gray frames and tests boxes of the newest one.

    Parameters
    ----------
    params : StationaryParams, optional
    camera : Camera, optional
        Intrinsics of the frames, needed for step 5 (frames pushed with navigation
        data); without it step 5 is refused when navigation data arrive.
    """

    def __init__(
        self, params: StationaryParams | None = None, camera: Camera | None = None
    ) -> None:
        self.params = params if params is not None else StationaryParams()
        self.camera = camera
        self.history: deque[np.ndarray] = deque(maxlen=self.params.baseline + 1)
        self.ownships: deque[Ownship | None] = deque(maxlen=self.params.baseline + 1)

    def reset(self) -> None:
        """Forget every frame (a new sequence)."""
        self.history.clear()
        self.ownships.clear()

    def push(self, gray: np.ndarray, ownship: Ownship | None = None) -> None:
        """Add the current frame, (H, W) uint8, with its navigation data if known."""
        if gray.ndim != 2 or gray.dtype != np.uint8:
            raise ValueError(
                f"StationaryFilter.push: expected an (H, W) uint8 gray frame, got shape "
                f"{gray.shape} {gray.dtype}"
            )
        if ownship is not None and self.camera is None:
            raise ValueError(
                "StationaryFilter.push: a frame with navigation data (ownship) needs the "
                "camera's intrinsics: give StationaryFilter(params, camera)"
            )
        self.history.append(gray)
        self.ownships.append(ownship)

    def _translates(self) -> bool:
        """Navigation data at both ends of the baseline say the camera moves
        (steps 5 and 6: the newest frame's speed at least ``min_speed``)."""
        earlier, current = self.ownships[0], self.ownships[-1]
        if earlier is None or current is None:
            return False
        return float(np.linalg.norm(current.velocity)) >= self.params.min_speed

    def _rotation_px(self, centres: np.ndarray) -> float | np.ndarray | None:
        """Largest image motion the camera's rotation over the baseline gives at
        ``centres`` ((N, 2) px), or None when the camera does not translate (or the
        navigation data are missing at either end)."""
        if not self._translates():
            return None
        earlier, current = self.ownships[0], self.ownships[-1]
        assert earlier is not None and current is not None and self.camera is not None
        cam = self.camera
        angle = rotation_angle(earlier, current)
        # A rotation by a small angle moves a pixel at radius r from the principal
        # point by at most f * angle * (1 + (r / f)^2) (the largest derivative of
        # f * tan over the field); a bound, so step 5 errs towards keeping.
        r2 = ((centres[:, 0] - cam.cx) / cam.fx) ** 2 + ((centres[:, 1] - cam.cy) / cam.fy) ** 2
        return max(cam.fx, cam.fy) * angle * (1.0 + r2)

    def test(self, boxes: np.ndarray) -> Attachment:
        """Which of ``boxes`` ((N, 4) x0, y0, x1, y1 in the newest frame) are attached."""
        boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
        n = len(boxes)
        nan2 = np.full((n, 2), np.nan)
        out = Attachment(
            np.zeros(n, bool), np.zeros(n, bool), nan2.copy(), nan2.copy(), nan2.copy(),
            np.full(n, np.nan), np.zeros(n, bool), np.zeros(n, bool),
        )  # fmt: skip
        if n == 0 or len(self.history) <= self.params.baseline:
            return out
        current, earlier = self.history[-1], self.history[0]
        centres = np.stack([(boxes[:, 0] + boxes[:, 2]) / 2, (boxes[:, 1] + boxes[:, 3]) / 2], 1)
        fixed = None
        if self.params.parallax_test and self._translates():
            assert self.camera is not None  # push refuses navigation data without it
            earlier_own, current_own = self.ownships[0], self.ownships[-1]
            assert earlier_own is not None and current_own is not None
            # The candidate's displacement d is added per box below: the
            # remainder is (centre + d) - before = d + (centre - before).
            fixed = rotation_remainder(self.camera, earlier_own, current_own, centres)
        found = estimate_homography(current, earlier, self.params.registration)
        if found.homography is None and fixed is None:
            return out  # the ground's motion is unknown: nothing can be called fixed
        textured = np.zeros(n, bool)
        if found.homography is not None:
            out.ground[:] = self._ground_motion(found, centres, current.shape)
            rotation = self._rotation_px(centres)
            if rotation is not None:
                parallax = np.hypot(out.ground[:, 0], out.ground[:, 1]) - rotation
                out.ambiguous[:] = parallax < self.params.min_parallax_px
            background, textured, fraction = self._ring_motion(current, earlier, boxes)
            out.background[:] = background
            out.textured[:] = fraction
        tol = self.params.tolerance_px
        for i, box in enumerate(boxes):
            if not (textured[i] or fixed is not None):
                continue
            d = self._patch_motion(current, earlier, box)
            if d is None:
                continue
            out.candidate[i] = d
            out.measured[i] = True
            if fixed is not None:
                remainder, towards = fixed[0][i] + d, fixed[1][i]
                out.parallax[i] = _moves_as_fixed_point(remainder, towards, self.params)
            out.attached[i] = out.parallax[i] or bool(
                textured[i]
                and not out.ambiguous[i]
                and np.hypot(*(d - out.background[i])) <= tol
                and np.hypot(*(out.background[i] - out.ground[i])) <= tol
            )
        return out

    def _ground_motion(
        self, found: Registration, centres: np.ndarray, shape: tuple[int, ...]
    ) -> np.ndarray:
        """Displacement of the ground at each of ``centres`` ((N, 2) px): the
        homography of the corners farther than ``ground_distance`` from it.

        A large aircraft over smooth cloud holds most of the frame's corners, so the
        whole-frame RANSAC homography is the aircraft's motion and its own parts
        would move "with the ground"; without the corners near the candidate the
        homography is the ground's, or there are too few corners to say (NaN).
        """
        p = self.params
        ground = np.full((len(centres), 2), np.nan)
        assert found.homography is not None and found.points is not None
        assert found.moved is not None and found.inliers is not None
        radius = p.ground_distance * float(np.hypot(shape[0], shape[1]))
        distance = np.linalg.norm(found.points[None, :, :] - centres[:, None, :], axis=2)
        far = distance > radius
        for i in range(len(centres)):
            homography = found.homography
            if (found.inliers & ~far[i]).any():
                # Refit without the corners near the candidate (its own object's).
                if far[i].sum() < p.registration.min_inliers:
                    continue
                homography, inliers = cv2.findHomography(
                    found.points[far[i]], found.moved[far[i]], cv2.RANSAC,
                    p.registration.ransac_threshold,
                )  # fmt: skip
                if homography is None or int(inliers.sum()) < p.registration.min_inliers:
                    continue
            moved = cv2.perspectiveTransform(centres[i].reshape(1, 1, 2), homography)
            ground[i] = moved.reshape(2) - centres[i]
        return ground

    def _ring_motion(
        self, current: np.ndarray, earlier: np.ndarray, boxes: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Median LK displacement of each box's ring, whether enough was measured,
        and the measured fraction of the ring's points inside the image."""
        p = self.params
        height, width = current.shape
        angles = np.linspace(0.0, 2 * np.pi, p.ring_points, endpoint=False)
        cx, cy = (boxes[:, 0] + boxes[:, 2]) / 2, (boxes[:, 1] + boxes[:, 3]) / 2
        rx = (boxes[:, 2] - boxes[:, 0]) / 2 + p.margin
        ry = (boxes[:, 3] - boxes[:, 1]) / 2 + p.margin
        px = cx[:, None] + rx[:, None] * np.cos(angles)[None, :]
        py = cy[:, None] + ry[:, None] * np.sin(angles)[None, :]
        points = np.stack([px, py], axis=-1).reshape(-1, 1, 2).astype(np.float32)
        inside = (
            (points[:, 0, 0] >= 0)
            & (points[:, 0, 0] <= width - 1)
            & (points[:, 0, 1] >= 0)
            & (points[:, 0, 1] <= height - 1)
        )
        window = (p.lk_window, p.lk_window)
        criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01)
        back, st_b, _ = cv2.calcOpticalFlowPyrLK(
            current, earlier, points, None, winSize=window, maxLevel=p.lk_levels,
            criteria=criteria, minEigThreshold=p.min_eigen,
        )  # fmt: skip
        again, st_a, _ = cv2.calcOpticalFlowPyrLK(
            earlier, current, back, None, winSize=window, maxLevel=p.lk_levels,
            criteria=criteria, minEigThreshold=p.min_eigen,
        )  # fmt: skip
        fb = np.linalg.norm((again - points).reshape(-1, 2), axis=1)
        good = inside & (st_b.ravel() == 1) & (st_a.ravel() == 1) & (fb < p.fb_max_error)
        shift = (back - points).reshape(len(boxes), p.ring_points, 2).astype(float)
        good = good.reshape(len(boxes), p.ring_points)
        shift[~good] = np.nan
        # Ring points off the image do not count against the texture: a sign at
        # the frame's edge has half a ring, which must be enough.
        n_inside = inside.reshape(len(boxes), p.ring_points).sum(axis=1)
        fraction = good.sum(axis=1) / np.maximum(n_inside, 1)
        textured = (2 * n_inside >= p.ring_points) & (fraction >= p.min_textured)
        median = np.full((len(boxes), 2), np.nan)
        if textured.any():
            median[textured] = np.nanmedian(shift[textured], axis=1)
        return median, textured, fraction

    def _patch_motion(
        self, current: np.ndarray, earlier: np.ndarray, box: np.ndarray
    ) -> np.ndarray | None:
        """Displacement of the box's patch into the earlier frame (NCC peak), or None."""
        p = self.params
        height, width = current.shape
        x0, y0 = max(int(np.floor(box[0])), 0), max(int(np.floor(box[1])), 0)
        x1, y1 = min(int(np.ceil(box[2])), width), min(int(np.ceil(box[3])), height)
        if x1 - x0 < 3 or y1 - y0 < 3:
            return None
        template = current[y0:y1, x0:x1]
        if float(template.std()) < 1.0:
            return None  # no contrast: the correlation peak would be arbitrary
        s = p.search_px
        sx0, sy0 = max(x0 - s, 0), max(y0 - s, 0)
        sx1, sy1 = min(x1 + s, width), min(y1 + s, height)
        region = earlier[sy0:sy1, sx0:sx1]
        score = cv2.matchTemplate(region, template, cv2.TM_CCOEFF_NORMED)
        _, peak, _, (bx, by) = cv2.minMaxLoc(score)
        if peak < p.min_correlation:
            return None  # the patch is not found again: its displacement is noise
        dx, dy = float(bx + sx0 - x0), float(by + sy0 - y0)
        # Sub-pixel peak by a parabola through the neighbours, where they exist.
        if 0 < bx < score.shape[1] - 1:
            left, mid, right = score[by, bx - 1], score[by, bx], score[by, bx + 1]
            den = left - 2 * mid + right
            dx += float(0.5 * (left - right) / den) if den < 0 else 0.0
        if 0 < by < score.shape[0] - 1:
            up, mid, down = score[by - 1, bx], score[by, bx], score[by + 1, bx]
            den = up - 2 * mid + down
            dy += float(0.5 * (up - down) / den) if den < 0 else 0.0
        return np.array([dx, dy])
