"""The analytic motion field of the simulator's background, for tests and for
detectors' ground truth.

For a static world the image motion of a pixel between two frames is exact: take
the surface point its ray meets at frame ``k`` (sea or terrain, from the same
geometry the renderer uses) and project it with the camera of frame ``k + n``;
the difference is the true flow (SIMULATOR-NOTES.md). Where the ray meets only
sky (at infinity) the flow is that of a point at infinity, ``K R' R^T K^-1``,
which is zero without rotation.
"""

from __future__ import annotations

import numpy as np

from datasets.sim.geometry import project
from datasets.sim.sea import sea_distance
from datasets.sim.sequence import SimSequence


def surface_points(sequence: SimSequence, k: int) -> tuple[np.ndarray, np.ndarray]:
    """World point seen by every pixel of frame ``k``, and where it is finite.

    Returns
    -------
    points : (H, W, 3) float64
        The sea or terrain point each pixel's ray meets (NaN for sky).
    distance : (H, W) float64
        Its distance from the camera, metres (``inf`` for sky).

    Raises
    ------
    ValueError
        If the camera is rotated against the level view (mounting roll/pitch,
        camera or attitude jitter): the field is then defined through the homography and this
        helper does not resample it.
    """
    scene = sequence.scene
    pose = sequence.pose(k)
    if scene.needs_warp or scene.state(pose).needs_warp:
        raise ValueError(
            f"sequence {sequence.id!r}: surface_points needs a level camera (camera roll_deg "
            "and pitch_deg 0, sensor jitter_deg_rms 0, no attitude_jitter, no ownship "
            "manoeuvre)"
        )
    view = scene.view
    rays = view.rays
    if scene.sea is not None:
        distance = sea_distance(rays, scene.height, sequence.params.world.earth_radius_m)
    else:
        hits = scene.terrain.trace(pose.position, (0, view.height), (0, view.width))
        distance = hits.depth_image().astype(np.float64)
    with np.errstate(invalid="ignore"):
        points = pose.position + rays * distance[..., None]
    points[~np.isfinite(distance)] = np.nan
    return points, distance


def motion_field(sequence: SimSequence, k: int, step: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """True image motion of the background from frame ``k`` to ``k + step``.

    Returns
    -------
    flow : (H, W, 2) float64
        Displacement ``(dx, dy)`` in pixels of each pixel's surface point (sky:
        zero, as a point at infinity under a pure translation).
    distance : (H, W) float64
        Distance of each pixel's surface point at frame ``k`` (``inf``: sky).
    """
    points, distance = surface_points(sequence, k)
    cam = sequence.camera
    h, w = cam.height, cam.width
    xs, ys = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    after = sequence.pose(k + step)
    finite = np.isfinite(distance)
    flow = np.zeros((h, w, 2))
    xy, _ = project(points[finite], after.r_wc, after.position, cam.K)
    flow[finite, 0] = xy[:, 0] - xs[finite]
    flow[finite, 1] = xy[:, 1] - ys[finite]
    return flow, distance
