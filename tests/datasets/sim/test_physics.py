"""The simulator's physics: truth against pixels, apparent size, motion field,
focus of expansion, determinism."""

import hashlib
import math
import pickle

import cv2
import numpy as np
import pytest

from datasets.sim import SimDataset, SimParams, SimSequence
from datasets.sim.geometry import focus_of_expansion, project
from datasets.sim.motion import motion_field
from plumbing.params import make_params

from .conftest import CLEAN, QUICK, STILL_SEA


def intruder_over_flat_background(seq: SimSequence, k: int) -> np.ndarray:
    """Frame ``k``'s intruder alone, composited over a flat gray level canvas
    and seen by the real camera exactly as the renderer does it."""
    scene = seq.scene
    pose = seq.pose(k)
    enc = seq.encounter
    state = scene.intruder_state(enc.intruder.position(pose.t), enc.intruder.velocity)
    canvas = np.full((scene.view.height, scene.view.width, 3), 0.5, np.float32)
    depth = np.full(canvas.shape[:2], np.inf, np.float32)
    scene.composite_intruder(canvas, depth, pose, state)
    return scene.warp(canvas, pose)


def pixel_extent(image: np.ndarray, level: float = 0.5, tol: float = 2e-3):
    """Bounding box (x0, y0, x1, y1) of the pixels that differ from ``level``."""
    ys, xs = np.nonzero(np.abs(image - level).max(axis=2) > tol)
    return xs.min(), ys.min(), xs.max() + 1, ys.max() + 1


JITTERY = make_params(
    SimParams,
    {
        "profile": "quick",
        "camera": {"pitch_deg": -4.0, "roll_deg": 3.0},
        "sensor": {"jitter_deg_rms": 0.3},
    },
    "test",
)


@pytest.mark.parametrize("params", [QUICK, SimParams(), JITTERY], ids=["quick", "paper", "rotated"])
@pytest.mark.parametrize("scenario", ["head-on", "crossing", "close-in"])
def test_truth_box_matches_the_rendered_intruder_within_one_pixel(params, scenario):
    """Every pixel the intruder touches, and no other, lies within 1 px of the
    truth box. A rotated camera (mounting pitch/roll, jitter) resamples the
    level view bilinearly, which spreads any edge over one more pixel."""
    tol = 1.0 if params is not JITTERY else 2.0
    seq = SimSequence(params, "ocean", "no", scenario, "higher")
    truth = seq.truth().set_index("frame")
    frames = truth.index[np.linspace(0, len(truth) - 1, 5).astype(int)]
    for k in frames:
        x0, y0, x1, y1 = pixel_extent(intruder_over_flat_background(seq, int(k)))
        row = truth.loc[k]
        assert abs(x0 - row.x0) <= tol and abs(x1 - row.x1) <= tol, (k, (x0, x1), (row.x0, row.x1))
        assert abs(y0 - row.y0) <= tol and abs(y1 - row.y1) <= tol, (k, (y0, y1), (row.y0, row.y1))


@pytest.mark.parametrize("range_m", [60.0, 120.0, 250.0])
def test_apparent_wingspan_is_span_times_fx_over_range(range_m):
    """Head-on, wings across the view: the silhouette's width, measured with
    sub-pixel coverage at its tips, is span * fx / range within 5 % (range:
    the depth of the wing)."""
    p = SimParams()
    seq = SimSequence(p, "ocean", "no", "head-on", "same")
    enc = seq.encounter
    closing = -(enc.intruder.velocity[0] - enc.ownship.velocity[0])
    t = (p.encounter.head_on_range_m - range_m) / closing
    k = round(t * p.camera.fps)
    pose = seq.pose(k)
    state = seq.scene.intruder_state(enc.intruder.position(pose.t), enc.intruder.velocity)
    raster, _ = seq.scene.level_raster(pose, state)  # level camera: the image itself
    # The wing is the widest part. A tip column's share of it is its coverage
    # relative to the next column inward (same wing section, fully spanned).
    column = raster.coverage.sum(axis=0)
    nz = np.flatnonzero(column > 0)
    left, right = nz[0], nz[-1]
    f_left = min(1.0, column[left] / column[left + 1])
    f_right = min(1.0, column[right] / column[right - 1])
    width = float(right - left - 1 + f_left + f_right)
    depth = float(enc.intruder.position(pose.t)[0] - pose.position[0])
    expected = p.intruder.wingspan_m * seq.camera.fx / depth
    assert width == pytest.approx(expected, rel=0.05)


def farneback_error(seq: SimSequence, k: int, step: int) -> tuple[float, float]:
    """Median endpoint error of Farneback flow against the analytic motion field
    on the textured surface (not sky, not the image border), and the median
    true flow (the error a zero-flow answer would make)."""
    g0 = cv2.cvtColor(seq.render(k).image, cv2.COLOR_BGR2GRAY)
    g1 = cv2.cvtColor(seq.render(k + step).image, cv2.COLOR_BGR2GRAY)
    flow = cv2.calcOpticalFlowFarneback(g0, g1, None, 0.5, 3, 15, 3, 5, 1.2, 0)
    true, distance = motion_field(seq, k, step)
    mask = np.isfinite(distance) & (distance < 5000.0)
    mask[:20], mask[-20:], mask[:, :20], mask[:, -20:] = False, False, False, False
    assert mask.sum() > 0.2 * mask.size
    error = np.linalg.norm(flow - true, axis=2)[mask]
    return float(np.median(error)), float(np.median(np.linalg.norm(true, axis=2)[mask]))


@pytest.mark.parametrize("environment", ["ocean", "mountains"])
def test_farneback_flow_agrees_with_the_analytic_motion_field(environment):
    """Three frames apart, Farneback on the gray frames gets the motion within
    half its size. (The sea's mip level follows the larger
    footprint axis, as a GPU's trilinear filter does: the waves are smoother
    across the view and the 3-frame endpoint error on the sea rose from 0.22 to
    0.56 px of 1.45 px, while between consecutive frames it fell from 0.23 to
    0.20 px and the direction error by a factor of ten: see the next test.)"""
    seq = SimSequence(STILL_SEA, environment, "no", "none", "")
    error, zero_flow_error = farneback_error(seq, 0, 3)
    assert zero_flow_error > 1.0  # the test has motion to get wrong
    assert error < 0.5 * zero_flow_error


def test_motion_field_radiates_from_the_focus_of_expansion():
    seq = SimSequence(STILL_SEA, "mountains", "no", "none", "")
    flow, distance = motion_field(seq, 0, 3)
    foe = seq.frame_truth().loc[0, ["foe_x", "foe_y"]].to_numpy(float)
    h, w = distance.shape
    xs, ys = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    radial = np.stack([xs - foe[0], ys - foe[1]], axis=-1)
    ok = np.isfinite(distance) & (np.linalg.norm(flow, axis=2) > 0.05)
    cross = radial[..., 0] * flow[..., 1] - radial[..., 1] * flow[..., 0]
    dot = (radial * flow).sum(axis=2)
    sin = np.abs(cross[ok]) / (
        np.linalg.norm(radial, axis=2)[ok] * np.linalg.norm(flow, axis=2)[ok]
    )
    assert np.all(dot[ok] > 0) and np.percentile(sin, 99) < 1e-3


@pytest.mark.parametrize("params", [QUICK, JITTERY], ids=["level", "rotated"])
def test_focus_of_expansion_is_the_projection_of_the_ownship_velocity(params):
    seq = SimSequence(params, "ocean", "no", "crossing", "same")
    ft = seq.frame_truth()
    assert list(ft.columns[:5]) == ["sequence", "frame", "t", "foe_x", "foe_y"]
    for k in (0, 17, seq.n_frames - 1):
        pose = seq.pose(k)
        v = pose.velocity / np.linalg.norm(pose.velocity)
        # A point straight ahead along the velocity projects onto the FOE at any
        # distance: it is the vanishing point of the direction of travel.
        pts = pose.position + np.outer([10.0, 1000.0, 1e6], v)
        xy, depth = project(pts, pose.r_wc, pose.position, seq.camera.K)
        assert np.all(depth > 0)
        np.testing.assert_allclose(xy, np.tile(ft.loc[k, ["foe_x", "foe_y"]], (3, 1)), atol=1e-6)
    if params is QUICK:  # a level camera looking along the track: the image centre
        np.testing.assert_allclose(ft[["foe_x", "foe_y"]], [[160.0, 120.0]] * len(ft), atol=1e-9)
    else:
        assert ft.foe_x.std() > 0.1  # jitter moves it


def test_focus_of_expansion_function_on_a_hand_worked_case():
    k = np.array([[100.0, 0, 50], [0, 100.0, 40], [0, 0, 1]])
    r_wc = np.array([[0.0, 0, 1], [-1, 0, 0], [0, -1, 0]])  # camera looks along world +x
    # Velocity 10 m/s forward, 1 m/s left, 2 m/s up: x = 50 - 100 * 0.1, y = 40 - 100 * 0.2.
    np.testing.assert_allclose(focus_of_expansion([10.0, 1.0, 2.0], r_wc, k), [40.0, 20.0])


def digest(seq: SimSequence, frames=(0, 7, 23)) -> str:
    h = hashlib.sha256()
    for k in frames:
        h.update(seq.render(k).image.tobytes())
    return h.hexdigest()


@pytest.mark.parametrize("environment", ["ocean", "mountains"])
def test_same_seed_same_bytes_other_seed_other_bytes(environment):
    def seq(seed):
        return next(
            s
            for s in SimDataset(QUICK, seed=seed).sequences()
            if s.id == f"{environment}-clouds-crossing-same"
        )

    first = digest(seq(3))
    assert digest(seq(3)) == first
    assert digest(pickle.loads(pickle.dumps(seq(3)))) == first
    assert digest(seq(4)) != first


def test_a_frame_renders_the_same_alone_and_in_sequence():
    seq = SimSequence(QUICK, "ocean", "yes", "head-on", "lower", seed=1)
    frames = seq.frames()
    next(frames)
    second = next(frames)
    assert np.array_equal(second.image, seq.render(1).image)


def test_noise_has_the_configured_statistics():
    """Over a flat scene the sensor noise has the photon-transfer variance."""
    from datasets.sim.sensor import expose

    p = make_params(
        SimParams, {"sensor": {"blur_sigma_px": 0.0, "read_noise": 2.0, "shot_noise": 0.03}}, "t"
    ).sensor
    level = 100.0 / 255.0
    image = expose(np.full((200, 300, 3), level, np.float32), p, np.random.default_rng(0))
    expected = math.sqrt(2.0**2 + p.shot_noise * 100.0)
    # Quantisation adds 1/12 gray level squared.
    assert image.astype(float).std() == pytest.approx(math.sqrt(expected**2 + 1 / 12), rel=0.03)
    assert image.astype(float).mean() == pytest.approx(100.0, abs=0.05)


def test_clean_sensor_passes_the_scene_through():
    seq = SimSequence(CLEAN, "ocean", "no", "crossing", "same")
    scene, pose, enc = seq.scene, seq.pose(0), seq.encounter
    state = scene.intruder_state(enc.intruder.position(pose.t), enc.intruder.velocity)
    radiance = scene.render(pose, state)
    image = seq.render(0).image
    expected = np.clip(np.round(radiance * 255.0), 0, 255)
    assert np.abs(image.astype(float) - expected).max() <= 1


def test_jpeg_compression_is_applied_when_asked():
    jpeg = make_params(SimParams, {"profile": "quick", "sensor": {"jpeg_quality": 40}}, "t")
    plain = SimSequence(QUICK, "ocean", "no", "head-on", "same").render(3).image
    lossy = SimSequence(jpeg, "ocean", "no", "head-on", "same").render(3).image
    assert not np.array_equal(plain, lossy)
    mse = float(np.mean((plain.astype(float) - lossy.astype(float)) ** 2))
    assert 10 * math.log10(255**2 / mse) > 30  # same scene, mild compression loss


def cmo_flow_cross_error(params: SimParams, environment: str, k: int = 40) -> float:
    """90th percentile, over the moving surface, of the error of the paper
    detector's flow (11 px close-minus-open, Farneback) between consecutive
    frames ``k, k + 1`` across the analytic motion direction, pixels: the part
    of the error that turns a background vector away from the FOE."""
    from detectors.ofdbscan.cmo import CMOParams, cmo_image
    from detectors.ofdbscan.flow import DenseFlow, FlowParams

    seq = SimSequence(params, environment, "no", "none", "", seed=1)
    flow = DenseFlow(FlowParams())
    c0, c1 = (flow.prepare(cmo_image(seq.render(i).image, CMOParams())) for i in (k, k + 1))
    measured = flow(c0, c1)
    true, distance = motion_field(seq, k, 1)
    speed = np.linalg.norm(true, axis=2)
    mask = np.isfinite(distance) & (speed > 0.1)
    mask[:20], mask[-20:], mask[:, :20], mask[:, -20:] = False, False, False, False
    assert mask.sum() > 0.2 * mask.size  # most of the frame is moving surface
    unit = true / np.maximum(speed, 1e-9)[..., None]
    across = np.abs(measured[..., 0] * unit[..., 1] - measured[..., 1] * unit[..., 0])
    return float(np.percentile(across[mask], 90))


@pytest.mark.parametrize("environment", ["ocean", "mountains"])
def test_noise_free_background_flow_follows_the_analytic_field_within_a_quarter_pixel(
    environment,
):
    """The paper profile: consecutive noise-free frames at 640x480;
    the detector's flow deviates from the true motion direction by less than
    0.25 px in 90 % of the moving sea and terrain. (Measured: 0.08 px on the
    sea, 0.22 px on the mountains; with the sensor noise of REALISTIC_NOISE and
    the sea's old mip rule, 0.49 px and 0.44 px at frames 20 and 100.)"""
    assert SimParams().sensor.read_noise == 0 and SimParams().sensor.shot_noise == 0
    assert cmo_flow_cross_error(SimParams(), environment) < 0.25


def test_sea_mip_level_from_the_mean_footprint_aliases_into_spurious_flow():
    """The regression the test above guards: the sea's waves read from the
    mip level of the geometric-mean footprint (the simulator's old default)
    alias, and the flow leaves the true direction by far more than 0.25 px."""
    old = make_params(SimParams, {"world": {"sea": {"mip_footprint": "mean"}}}, "test")
    assert cmo_flow_cross_error(old, "ocean") > 0.3
