"""The shared horizon stage: the horizon line of a frame, and masks relative to it.

Any detector can use it (`pf-saa` takes its registration features below the line,
`of-foe-ownship` optionally drops flow candidates well below it). Above the
horizon lie the sky (no texture) and clouds; below it the terrain or the sea,
whose texture moves with the ownship and is the source of ground clutter. A
collision-course intruder at the ownship's altitude is seen on the horizon
itself (its direction is horizontal), so a mask that suppresses ground clutter
must keep a margin below the line.

Two estimates, both as an image line ``l = (a, b, c)`` with ``a x + b y + c > 0``
on the sky side (pixel coordinates of the project: origin at the top-left corner
of the image):

- `horizon_from_attitude`: the vanishing line of the horizontal plane, from the
  ownship's roll and pitch, the camera mounting and the intrinsics, with the
  simulator's frames and rotations (`datasets.sim.geometry`: body x forward,
  y left, z up; `BODY_FROM_CAMERA`; `body_rotation`, Z-Y-X). Exact for a flat
  earth; it ignores the dip of the visible horizon below the horizontal (0.56
  degree at 300 m) and terrain that rises above it. `horizon_from_rotation` is
  the same line from a world-from-camera rotation (the simulator's exact pose:
  the truth the tests compare the image estimate with).
- `horizon_from_image`: the sky/ground boundary found in the image alone, so that
  a detector also works without navigation data. It is Ettinger et al.'s
  criterion (2003, "Vision-guided flight stability and control for micro air
  vehicles"): the line that best separates two pixel populations, searched over a
  grid of roll angles and offsets. Here the separation of a line is the fraction
  of the variance of two per-pixel features (gray level and local texture energy)
  explained by the split into above and below (an Otsu criterion along lines);
  the per-column cumulative sums make every candidate line cost one gather per
  column. The sky is required to be the smoother side; a frame in which no line
  separates well enough (all terrain, all sky, a random texture) has no horizon.

`line_errors` measures one line against another (tilt in degrees, offset in
pixels at the image centre).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

import cv2
import numpy as np

from datasets.model import Camera, Ownship
from datasets.sim.geometry import body_rotation, camera_rotation
from plumbing.params import param, validate

HorizonSource = Literal["auto", "image", "attitude", "none", "attitude-first"]
ImageMethod = Literal["otsu", "ridge"]
_SOURCES = get_args(HorizonSource)
_IMAGE_METHODS = get_args(ImageMethod)


@dataclass(frozen=True)
class HorizonParams:
    """Parameters of the horizon estimate and the below-horizon mask.

    Attributes
    ----------
    source : {"auto", "image", "attitude", "none", "attitude-first"}
        Where the horizon comes from. ``"auto"`` (default, `pf-saa`'s): the image
        estimate when it is confident, else the ownship attitude when the frame has
        it, else no horizon (features from the whole frame). The image is preferred
        there because it finds the true skyline, with mountains above the geometric
        horizon counted as ground; the attitude is the fallback because it needs
        navigation data the detector must be able to do without.
        ``"attitude-first"``: the attitude when the frame has it (exact for a flat
        earth, never fooled by a cloud bank), else the image estimate.
        ``"none"``: no horizon.
    analysis_width : int
        Width in pixels of the downscaled image on which every line of the grid is
        tried. 64 is enough to find a skyline that spans the image and keeps the
        full search (19 tilts x 49 rows at 4:3) well under a millisecond.
    refine_width : int
        Width of the image on which the best coarse line is refined (1-degree and
        1-pixel steps around it). 256 gives a 2.5-px grid at 640 px and 5 px at
        1280 px, within `margin_px`.
    max_roll_deg : float
        Largest horizon tilt searched, degrees either way. 45 covers the banking of
        normal manoeuvres (standard-rate turns bank 15-25 degrees).
    roll_step_deg : float
        Step of the tilt grid, degrees. 5 degrees moves the ends of a 640-px line
        by 14 px, about three analysis pixels: fine enough for a mask with a margin.
    min_separation : float
        Smallest explained variance fraction (0-1, mean over the two features) of
        the best line for the image estimate to count as confident. The sky/ground
        frames of the tests score about 0.55, random texture under 0.01; 0.3 sits
        between with room either way.
    min_fraction : float
        Smallest share of the image either side of a candidate line. 0.05 keeps a
        sliver of sky or ground from winning on noise.
    margin_px : float
        The mask starts this many pixels below the horizon line, so that an error
        of the estimate of a few pixels does not let sky or cloud features in.
    image_method : {"otsu", "ridge"}
        How `horizon_from_image` finds the line. ``"otsu"`` (default, `pf-saa`'s):
        the line that best separates the two pixel populations (the module
        docstring). ``"ridge"``: the line along which the image has the strongest
        consistent brightness ridge or step across it (`ridge_scores`): the
        simulator's hazy horizon is a ridge of brightness (the sky brightens down
        to it, the haze of the surface darkens away from it), which the Otsu split
        cuts at the middle of the haze band instead (measured on the simulator's
        sea: 80 px below the true line at 640x480, "README.md").
    ridge_half_width_px : float
        ``"ridge"``: distance either side of a line, full-size pixels, at which the
        gradient across it is compared. 10 px at 640 px: the brightness peak of
        the simulator's horizon rises and falls over 20-60 rows.
    ridge_search_px : float
        ``"ridge"``: how far above the Otsu line, full-size pixels, the ridge is
        sought. 120 px at 640x480 (the Otsu line lies 40-90 px below the true
        horizon on the simulator's seed-1 frames).
    min_ridge : float
        ``"ridge"``: smallest score (gray levels per pixel, the central mean over the
        columns) of a line for the estimate to count as confident. Texture has
        no consistent ridge along a line (its central mean is near 0); the horizons of
        the simulator's seed-1 frames score 1-4.
    """

    # RUF009: `param` returns a dataclass field (ruff cannot tell through the alias).
    source: HorizonSource = param("auto", choices=_SOURCES)
    analysis_width: int = param(64, integer=True, ge=16, le=2048)
    refine_width: int = param(256, integer=True, ge=16, le=2048)
    max_roll_deg: float = param(45.0, ge=0, lt=90)
    roll_step_deg: float = param(5.0, gt=0, le=45)
    min_separation: float = param(0.3, ge=0, le=1)
    min_fraction: float = param(0.05, gt=0, lt=0.5)
    margin_px: float = param(6.0, ge=0)
    image_method: ImageMethod = param("otsu", choices=_IMAGE_METHODS)
    ridge_half_width_px: float = param(10.0, gt=0, le=200)
    ridge_search_px: float = param(120.0, ge=0, le=4096)
    min_ridge: float = param(0.5, ge=0)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class Horizon:
    """A horizon line in pixel coordinates.

    Attributes
    ----------
    line : (3,) tuple of float
        ``(a, b, c)`` with ``a**2 + b**2 == 1``: a pixel ``(x, y)`` is on the sky side
        when ``a x + b y + c > 0``, and ``a x + b y + c`` is its signed distance to
        the line in pixels.
    separation : float
        For an image estimate, the explained variance fraction of the line (0-1);
        1.0 for a line from the attitude.
    source : str
        ``"image"`` or ``"attitude"``.
    """

    line: tuple[float, float, float]
    separation: float
    source: str

    def row_at(self, x: float) -> float:
        """Row ``y`` of the line at column ``x`` (for lines that are not vertical)."""
        a, b, c = self.line
        if abs(b) < 1e-12:
            raise ValueError("Horizon.row_at: the horizon line is vertical")
        return -(a * x + c) / b


def _normalised(line: np.ndarray) -> tuple[float, float, float]:
    norm = math.hypot(float(line[0]), float(line[1]))
    if norm == 0 or not np.all(np.isfinite(line)):
        raise ValueError(f"degenerate horizon line {line!r}")
    return (float(line[0] / norm), float(line[1] / norm), float(line[2] / norm))


def camera_to_world(
    attitude: tuple[float, float, float], mount: np.ndarray | None = None
) -> np.ndarray:
    """Rotation taking camera-frame vectors to the world frame.

    The simulator's convention (`datasets.sim.geometry.camera_rotation`): the camera
    (``x`` right, ``y`` down, ``z`` forward) looks along the airframe's nose, or
    along ``mount`` (body-from-mount rotation) when given; the airframe's attitude
    is ``(roll, pitch, yaw)`` as in `datasets.model.Ownship` (world ``z`` up, yaw
    counter-clockwise from ``+x``, pitch positive nose up, roll positive right wing
    down, Z-Y-X).

    Parameters
    ----------
    attitude : (3,) tuple of float
        ``(roll, pitch, yaw)``, radians.
    mount : (3, 3) ndarray, optional
        Body-from-mount rotation (the camera's mounting angles); identity if omitted.

    Returns
    -------
    (3, 3) ndarray
        ``R`` with ``v_world = R @ v_camera``.
    """
    return camera_rotation(body_rotation(*attitude), mount)


def horizon_from_rotation(camera: Camera, r_wc: np.ndarray, source: str = "attitude") -> Horizon:
    """The vanishing line of the horizontal plane for a world-from-camera rotation.

    A pixel ``p`` (homogeneous) sees the world direction ``R K^-1 p``; it is above the
    horizontal when ``e_z . R K^-1 p > 0``, so the line is ``l = K^-T R^T e_z``.

    Parameters
    ----------
    camera : Camera
        Intrinsics (pixel coordinates with the origin at the image corner).
    r_wc : (3, 3) ndarray
        World-from-camera rotation (for the simulator's exact pose:
        ``SimSequence.pose(k).r_wc``, mounting and jitter included).
    source : str
        Recorded in the result.

    Returns
    -------
    Horizon
        With ``separation=1.0``.
    """
    line = np.linalg.inv(camera.K).T @ np.asarray(r_wc, float).T @ np.array([0.0, 0.0, 1.0])
    return Horizon(_normalised(line), 1.0, source)


def horizon_from_attitude(
    camera: Camera, ownship: Ownship, mount: np.ndarray | None = None
) -> Horizon:
    """The vanishing line of the horizontal plane for the ownship's attitude.

    Parameters
    ----------
    camera : Camera
        Intrinsics (pixel coordinates with the origin at the image corner).
    ownship : Ownship
        Its ``attitude`` is used.
    mount : (3, 3) ndarray, optional
        Body-from-mount rotation of the camera; identity (along the nose) if omitted.

    Returns
    -------
    Horizon
        With ``source="attitude"`` and ``separation=1.0`` (`horizon_from_rotation`).
    """
    return horizon_from_rotation(camera, camera_to_world(ownship.attitude, mount))


def _features(small: np.ndarray) -> np.ndarray:
    """Gray level and gradient magnitude of a (downscaled) gray image, ``(2, h, w)``."""
    small = small.astype(np.float32)
    # Unsmoothed, so that the gradient of the skyline itself stays within a pixel of
    # it (smoothing would spread it into the sky and bias the line upwards).
    gx = cv2.Sobel(small, cv2.CV_32F, 1, 0, ksize=3, borderType=cv2.BORDER_REPLICATE)
    gy = cv2.Sobel(small, cv2.CV_32F, 0, 1, ksize=3, borderType=cv2.BORDER_REPLICATE)
    return np.stack([small, cv2.magnitude(gx, gy)])


def _downscale(gray: np.ndarray, width: int) -> np.ndarray:
    """``gray`` resized (area average) to ``width`` columns, aspect kept."""
    height, full_w = gray.shape
    if width >= full_w:
        return gray
    size = (width, max(4, round(height * width / full_w)))
    return cv2.resize(gray, size, interpolation=cv2.INTER_AREA)


def _separation(
    features: np.ndarray, slopes: np.ndarray, offsets: np.ndarray, min_fraction: float
) -> tuple[np.ndarray, np.ndarray]:
    """Separation of the lines ``y = offset + slope (x - w/2)`` on a feature image.

    Parameters
    ----------
    features : (F, h, w) ndarray
        Per-pixel features.
    slopes, offsets : (n,) ndarray
        The lines, in pixels of the feature image.
    min_fraction : float
        Lines leaving less than this share of the pixels on one side score -1.

    Returns
    -------
    separation : (n,) ndarray
        Mean over the features of the between-class variance (above/below the
        line) over the total variance, Otsu's criterion; -1 for rejected lines.
    smoother_above : (n,) ndarray of bool
        Whether the mean of the last feature (texture) is lower above the line.
    """
    n_features, height, width = features.shape
    x = np.arange(width) + 0.5 - width / 2.0
    boundary = offsets[:, None] + slopes[:, None] * x[None, :]
    # Rows r whose centre r + 0.5 lies above the boundary: r < boundary - 0.5.
    rows_above = np.clip(np.ceil(boundary - 0.5), 0, height).astype(np.int64)
    flat = rows_above * width + np.arange(width)[None, :]
    # Per-column cumulative sums with a leading zero row: entry (r, j) sums rows < r.
    table = np.zeros((n_features, height + 1, width), np.float32)
    np.cumsum(features, axis=1, out=table[:, 1:])
    table = table.reshape(n_features, -1)
    n_total = height * width
    count_above = rows_above.sum(axis=1).astype(np.float64)
    count_below = n_total - count_above
    sum_above = table[:, flat].sum(axis=-1, dtype=np.float64)  # (F, n)
    total = features.reshape(n_features, -1).sum(axis=1, dtype=np.float64)
    variance = features.reshape(n_features, -1).var(axis=1, dtype=np.float64)
    ok = (np.minimum(count_above, count_below) >= min_fraction * n_total) & np.all(variance > 1e-9)
    above = np.where(ok, count_above, 1.0)
    below = np.where(ok, count_below, 1.0)
    mean_above = sum_above / above
    mean_below = (total[:, None] - sum_above) / below
    explained = (above * below / n_total**2) * (mean_above - mean_below) ** 2
    explained = explained / np.maximum(variance, 1e-9)[:, None]
    separation = np.where(ok, explained.mean(axis=0), -1.0)
    return separation, mean_above[-1] < mean_below[-1]


def horizon_from_image(gray: np.ndarray, params: HorizonParams = HorizonParams()) -> Horizon | None:
    """The sky/ground line that best separates the image, or None if none does.

    Coarse to fine: every tilt of the grid and every analysis row on the image
    downscaled to ``params.analysis_width``, then the neighbourhood of the best
    line (one tilt step and two coarse rows either way, in 1-degree and 1-pixel
    steps) at ``params.refine_width``.

    Parameters
    ----------
    gray : (H, W) ndarray of uint8
        The frame, gray.
    params : HorizonParams
        Search grid and acceptance thresholds.

    Returns
    -------
    Horizon or None
        The best line (``source="image"``) when its separation reaches
        ``params.min_separation`` and the side above it is the smoother one.
    """
    if gray.ndim != 2:
        raise ValueError(f"horizon_from_image: expected a 2-D gray image, got shape {gray.shape}")
    height, width = gray.shape
    n_steps = math.floor(params.max_roll_deg / params.roll_step_deg + 1e-9)
    angles = np.deg2rad(params.roll_step_deg * np.arange(-n_steps, n_steps + 1))

    fine_gray = _downscale(gray, max(params.refine_width, params.analysis_width))
    coarse_gray = _downscale(fine_gray, params.analysis_width)
    coarse = _features(coarse_gray)
    sx, sy = width / coarse.shape[2], height / coarse.shape[1]
    rows = np.arange(coarse.shape[1] + 1, dtype=np.float64)
    grid_angle, grid_row = (g.ravel() for g in np.meshgrid(angles, rows, indexing="ij"))
    separation, _ = _separation(coarse, np.tan(grid_angle) * sx / sy, grid_row, params.min_fraction)
    best = int(np.argmax(separation))
    if separation[best] < 0:
        return None
    angle0, row0 = grid_angle[best], grid_row[best] * sy  # row0 in full-size pixels

    fine = _features(fine_gray)
    fx, fy = width / fine.shape[2], height / fine.shape[1]
    fine_angles = angle0 + np.deg2rad(
        np.arange(-math.floor(params.roll_step_deg), math.floor(params.roll_step_deg) + 1)
    )
    fine_angles = fine_angles[np.abs(fine_angles) <= math.radians(params.max_roll_deg) + 1e-9]
    fine_rows = np.arange(math.floor((row0 - 2 * sy) / fy), math.ceil((row0 + 2 * sy) / fy) + 1)
    fine_rows = fine_rows[(fine_rows >= 0) & (fine_rows <= fine.shape[1])].astype(np.float64)
    grid_angle, grid_row = (g.ravel() for g in np.meshgrid(fine_angles, fine_rows, indexing="ij"))
    separation, smoother_above = _separation(
        fine, np.tan(grid_angle) * fx / fy, grid_row, params.min_fraction
    )
    best = int(np.argmax(separation))
    score = float(separation[best])
    if score < params.min_separation or not smoother_above[best]:
        return None
    # The line is y = row * fy + tan(angle) (x - W/2) in full-size pixels.
    slope = math.tan(float(grid_angle[best]))
    offset = float(grid_row[best]) * fy
    line = np.array([slope, -1.0, offset - slope * width / 2.0])
    found = Horizon(_normalised(line), score, "image")
    return _ridge_refine(gray, found, params) if params.image_method == "ridge" else found


def ridge_scores(
    gray: np.ndarray, slopes: np.ndarray, offsets: np.ndarray, half_width: float
) -> np.ndarray:
    """Ridge-or-step score of the lines ``y = offset + slope (x - w/2)`` of an image.

    With ``g(t)`` the gradient across the line (downwards normal) on the line
    shifted by ``t`` pixels, the score of a column is
    ``max(m(g(-d)) - m(g(d)), |m(g(0))| - (|m(g(-d))| + |m(g(d))|) / 2)``
    (``d = half_width``; ``m`` the mean of the middle half, over the columns
    where all three samples lie inside the image): a brightness
    maximum along the line (rising towards it from above, falling below it) or a
    step edge along it. Medians of the signed values, so that texture, whose
    gradients point every way, cancels, and clouds, an intruder or a mountain
    crossing part of the line do not decide it; -1 when fewer than half the
    columns have all three samples inside.

    Parameters
    ----------
    gray : (h, w) ndarray
        Gray image (any size: the lines are in its pixels).
    slopes, offsets : (n,) ndarray
        The lines.
    half_width : float
        ``d``, pixels of ``gray``.

    Returns
    -------
    (n,) ndarray of float64
        Gray levels per pixel.
    """
    height, width = gray.shape
    smooth = cv2.GaussianBlur(gray.astype(np.float32), (0, 0), 1.0)
    gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3, borderType=cv2.BORDER_REPLICATE) / 8
    gy = cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3, borderType=cv2.BORDER_REPLICATE) / 8
    x = np.arange(width) + 0.5 - width / 2.0
    norm = np.sqrt(1.0 + slopes**2)
    columns = np.arange(width)[None, :]
    inside = np.ones((len(slopes), width), dtype=bool)

    def across(shift: float) -> np.ndarray:
        # The line shifted by ``shift`` px along its unit normal (-s, 1) / sqrt(1 + s^2).
        rows = (offsets + shift * norm - 0.5)[:, None] + slopes[:, None] * x[None, :]
        inside[...] &= (rows >= 0) & (rows <= height - 1)
        r = np.clip(np.rint(rows), 0, height - 1).astype(np.int64)
        return (gy[r, columns] - slopes[:, None] * gx[r, columns]) / norm[:, None]

    above, on, below = across(-half_width), across(0.0), across(half_width)
    counts = inside.sum(axis=1)
    out = np.full(len(slopes), -1.0)
    ok = counts >= width / 2
    if ok.any():
        # Central means of the signed values: texture's gradients cancel, a line's do not.
        n = counts[ok]
        above, on, below = (
            _interquartile_mean(np.where(inside, g, np.nan)[ok], n) for g in (above, on, below)
        )
        # A smooth gradient (the sky's) is neither: its slope is the same on the
        # line and either side of it.
        step = np.abs(on) - 0.5 * (np.abs(above) + np.abs(below))
        out[ok] = np.maximum(above - below, step)
    return out


def _interquartile_mean(values: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Mean of the middle half of each row's finite values (NaN marks the others).

    Robust like the median (a quarter of the columns either way can be anything)
    yet, unlike it, it changes smoothly as a line tilts away from a broad ridge,
    so that neighbouring tilts do not tie.
    """
    ordered = np.sort(values, axis=1)  # NaN last
    sums = np.concatenate(
        [np.zeros((len(ordered), 1)), np.cumsum(np.nan_to_num(ordered), axis=1)], axis=1
    )
    lo, hi = counts // 4, counts - counts // 4
    rows = np.arange(len(ordered))
    return (sums[rows, hi] - sums[rows, lo]) / np.maximum(hi - lo, 1)


def _ridge_refine(gray: np.ndarray, found: Horizon, params: HorizonParams) -> Horizon | None:
    """``image_method="ridge"``: from the Otsu line ``found``, the parallel line of
    the strongest ridge or step (`ridge_scores`) among the offsets from
    ``ridge_search_px`` above it to ``ridge_half_width_px`` below it (one
    refinement pixel steps): above, because the Otsu split of a hazy horizon lies
    in the haze band below the horizon (searching below too finds ridges in the
    terrain's shading)."""
    width = gray.shape[1]
    fine = _downscale(gray, params.refine_width).astype(np.float32)
    ratio = width / fine.shape[1]
    a, b, _ = found.line
    angle0 = math.atan(-a / b)  # the line is y = offset + slope x with slope = -a / b
    row0 = found.row_at(width / 2.0) / ratio
    # The tilt stays the Otsu line's (within a degree of the truth on the simulator's
    # frames): a broad ridge scores nearly the same over several degrees of tilt.
    angles = np.array([angle0])
    rows = row0 + np.arange(
        -math.floor(params.ridge_search_px / ratio),
        math.floor(params.ridge_half_width_px / ratio) + 1,
        dtype=np.float64,
    )
    rows = rows[(rows >= 0) & (rows <= fine.shape[0])]
    if len(rows) == 0:
        return found
    grid_angle, grid_row = (g.ravel() for g in np.meshgrid(angles, rows, indexing="ij"))
    score = ridge_scores(fine, np.tan(grid_angle), grid_row, params.ridge_half_width_px / ratio)
    best = int(np.argmax(score))
    if not score[best] >= params.min_ridge:
        return found
    slope = math.tan(float(grid_angle[best]))
    offset = float(grid_row[best]) * ratio
    line = np.array([slope, -1.0, offset - slope * width / 2.0])
    return Horizon(_normalised(line), found.separation, "image")


def estimate_horizon(
    gray: np.ndarray,
    camera: Camera,
    ownship: Ownship | None,
    params: HorizonParams = HorizonParams(),
    mount: np.ndarray | None = None,
) -> Horizon | None:
    """The horizon of one frame by ``params.source`` (see `HorizonParams`).

    ``mount`` (body-from-mount rotation of the camera, identity if omitted) is
    used by the attitude estimate.
    """
    if params.source == "none":
        return None
    if params.source == "attitude-first":
        if ownship is not None:
            return horizon_from_attitude(camera, ownship, mount)
        return horizon_from_image(gray, params)
    if params.source in ("auto", "image"):
        found = horizon_from_image(gray, params)
        if found is not None or params.source == "image":
            return found
    if ownship is not None:
        return horizon_from_attitude(camera, ownship, mount)
    return None


def below_horizon_mask(
    shape: tuple[int, int], horizon: Horizon | None, margin_px: float = 0.0
) -> np.ndarray:
    """uint8 mask, 255 at the pixels whose centre lies at least ``margin_px`` below
    the horizon; all 255 when there is no horizon.

    Parameters
    ----------
    shape : (int, int)
        ``(H, W)``.
    horizon : Horizon or None
        The line; None means the whole image.
    margin_px : float
        Distance in pixels below the line where the mask starts.

    Returns
    -------
    (H, W) ndarray of uint8
    """
    height, width = shape
    if horizon is None:
        return np.full((height, width), 255, np.uint8)
    a, b, c = horizon.line
    xs = (np.arange(width, dtype=np.float32) + 0.5) * np.float32(a)
    ys = (np.arange(height, dtype=np.float32) + 0.5) * np.float32(b) + np.float32(c + margin_px)
    below = (ys[:, None] + xs[None, :]) < 0
    return below.view(np.uint8) * np.uint8(255)


def signed_distance(horizon: Horizon, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Signed distance in pixels of points to the horizon, positive on the sky side.

    Parameters
    ----------
    horizon : Horizon
    x, y : ndarray
        Pixel coordinates (corner origin), any matching shapes.

    Returns
    -------
    ndarray of float64
        ``a x + b y + c``; negative below the horizon (the ground side).
    """
    a, b, c = horizon.line
    return a * np.asarray(x, float) + b * np.asarray(y, float) + c


def line_errors(estimate: Horizon, truth: Horizon, width: int, height: int) -> tuple[float, float]:
    """Tilt and offset error of a horizon estimate against the true line.

    Parameters
    ----------
    estimate, truth : Horizon
    width, height : int
        Image size: the offset is measured at the image centre.

    Returns
    -------
    angle_deg : float
        Angle between the two lines, degrees in [0, 90] (the tilt error).
    offset_px : float
        Pixels by which the estimate lies above the truth at the image centre
        (the centre's signed distance to the truth minus its signed distance to
        the estimate): positive when the estimate is too high, negative when too
        low.
    """
    a1, b1, _ = estimate.line
    a2, b2, _ = truth.line
    # Normals of unit length: the angle between the lines, sign-free (atan2 stays
    # accurate near 0, where acos of the dot product loses half the digits).
    angle = math.degrees(math.atan2(abs(a1 * b2 - b1 * a2), abs(a1 * a2 + b1 * b2)))
    cx, cy = width / 2.0, height / 2.0
    # Both lines oriented sky-positive: a centre at -d below a line is d px under it.
    offset = float(signed_distance(truth, cx, cy)) - float(signed_distance(estimate, cx, cy))
    return angle, offset
