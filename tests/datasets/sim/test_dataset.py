import pickle

import numpy as np
import pytest

from datasets.model import Sequence
from datasets.registry import create, get
from datasets.sim import SimDataset, SimParams, SimSequence
from datasets.sim.clouds import CloudSprite
from datasets.truth import TRUTH_COLUMNS, validate_truth
from plumbing.params import make_params

from .conftest import QUICK


def test_registered_as_sim_with_the_paper_grid():
    cls = get("sim")
    assert cls is SimDataset
    assert cls.group_columns == ("environment", "clouds", "scenario", "altitude")
    seqs = create("sim").sequences()
    assert len(seqs) == 36 and all(isinstance(s, Sequence) for s in seqs)
    assert len({s.id for s in seqs}) == 36
    assert seqs[0].id == "ocean-clear-head-on-higher"
    assert seqs[-1].id == "mountains-clouds-close-in-lower"
    assert {s.meta["environment"] for s in seqs} == {"ocean", "mountains"}
    assert {s.meta["clouds"] for s in seqs} == {"no", "yes"}


def test_meta_records_the_encounter():
    s = SimSequence(SimParams(), "mountains", "yes", "head-on", "same")
    assert s.id == "mountains-clouds-head-on-same"
    m = s.meta
    assert (m["environment"], m["clouds"], m["scenario"], m["altitude"]) == (
        "mountains",
        "yes",
        "head-on",
        "same",
    )
    assert m["collision"] == "yes" and float(m["cpa_m"]) == 0.0
    assert all(isinstance(k, str) and isinstance(v, str) for k, v in m.items())
    lower = SimSequence(SimParams(), "ocean", "no", "close-in", "lower").meta
    assert lower["collision"] == "no" and float(lower["cpa_m"]) == pytest.approx(19.81, abs=0.01)


def test_include_none_adds_one_intruder_free_sequence_per_environment():
    seqs = SimDataset(make_params(SimParams, {"include_none": True}, "t")).sequences()
    none = [s for s in seqs if s.meta["scenario"] == "none"]
    assert [s.id for s in none] == [
        "ocean-clear-none",
        "ocean-clouds-none",
        "mountains-clear-none",
        "mountains-clouds-none",
    ]
    assert all(s.meta["altitude"] == "" and s.truth().empty for s in none)
    assert list(none[0].truth().columns) == list(TRUTH_COLUMNS)


def test_unknown_names_of_a_sequence_are_errors_naming_the_choices():
    with pytest.raises(ValueError, match="scenario 'loop' is not one of head-on, crossing"):
        SimSequence(SimParams(), "ocean", "no", "loop", "same")
    with pytest.raises(ValueError, match="altitude 'up' is not one of higher, same, lower"):
        SimSequence(SimParams(), "ocean", "no", "head-on", "up")


@pytest.mark.parametrize("scenario", ["head-on", "crossing", "close-in"])
def test_truth_table_is_valid_and_consistent(scenario):
    s = SimSequence(SimParams(), "ocean", "no", scenario, "same")
    truth = s.truth()
    validate_truth(truth, s.id)
    assert list(truth.columns) == list(TRUTH_COLUMNS)
    assert truth.frame.is_monotonic_increasing and truth.frame.max() < s.n_frames
    assert (truth.x0 >= 0).all() and (truth.x1 <= 640).all() and (truth.y1 <= 480).all()
    assert np.all(np.diff(truth.ttc_s) < 0)  # time to closest approach runs down
    assert truth.collision.eq(s.encounter.collision).all()
    assert np.allclose(truth.t, truth.frame / 15.0)
    rel = np.linalg.norm([s.encounter.relative(s.sim_time(k)) for k in truth.frame], axis=1)
    np.testing.assert_allclose(truth.range_m, rel)


def test_head_on_truth_grows_as_the_range_closes():
    truth = SimSequence(SimParams(), "ocean", "no", "head-on", "higher").truth()
    width = (truth.x1 - truth.x0).to_numpy()
    assert width[0] == pytest.approx(11.0 * 686.2 / 3000, rel=0.05)  # about 2.5 px at 3 km
    inside = truth[(truth.y0 > 0) & (truth.y1 < 480) & (truth.x0 > 0) & (truth.x1 < 640)]
    assert np.all(np.diff((inside.x1 - inside.x0).to_numpy()) > 0)


@pytest.mark.parametrize("scenario", ["head-on", "crossing", "close-in"])
def test_quick_windows_show_a_growing_intruder(scenario):
    for altitude in ("higher", "same", "lower"):
        s = SimSequence(QUICK, "ocean", "no", scenario, altitude)
        truth = s.truth()
        assert s.n_frames == 50 and s.camera.size == (320, 240)
        assert len(truth) >= 40, (altitude, len(truth))
        width = (truth.x1 - truth.x0).to_numpy()
        assert np.all(np.diff(truth.range_m) < 0) or scenario == "crossing"
        assert width.max() > 1.5 * width[0] and width.max() >= 8, (altitude, width)


def test_frames_stream_read_only_images_with_ownship():
    s = SimSequence(QUICK, "mountains", "no", "close-in", "same")
    frames = s.frames()
    f0 = next(frames)
    assert f0.image.shape == (240, 320, 3) and f0.image.dtype == np.uint8
    assert not f0.image.flags.writeable
    assert f0.ownship is not None and f0.ownship.velocity[0] == pytest.approx(108 * 0.514444)
    assert f0.ownship.position[2] == pytest.approx(1000 * 0.3048)
    assert sum(1 for _ in frames) == s.n_frames - 1


def test_sequences_pickle_without_their_scene():
    s = SimSequence(QUICK, "ocean", "no", "head-on", "same")
    s.render(0)
    data = pickle.dumps(s)
    assert len(data) < 20_000
    assert pickle.loads(data).truth().equals(s.truth())


def test_rendered_intruder_is_only_inside_its_truth_box():
    """With and without the intruder, the same frame differs only inside the
    truth box (grown by the optics blur's reach)."""
    s = SimSequence(QUICK, "mountains", "yes", "crossing", "lower")
    truth = s.truth().set_index("frame")
    scene = s.scene
    for k in truth.index[::10]:
        pose = s.pose(int(k))
        enc = s.encounter
        state = scene.intruder_state(enc.intruder.position(pose.t), enc.intruder.velocity)
        diff = np.abs(scene.render(pose, state) - scene.render(pose, None)).max(axis=2)
        ys, xs = np.nonzero(diff > 1e-4)
        row = truth.loc[k]
        assert xs.min() >= row.x0 - 1 and xs.max() + 1 <= row.x1 + 1
        assert ys.min() >= row.y0 - 1 and ys.max() + 1 <= row.y1 + 1


def _behind(scene, pose, x, y, distance):
    """An intruder state on the ray through canvas pixel (x, y) at ``distance``."""
    ray = scene.view.rays[y, x]
    return scene.intruder_state(pose.position + ray * distance, [-50.0, 0.0, 0.0])


def test_terrain_hides_an_intruder_behind_a_ridge():
    s = SimSequence(SimParams(), "mountains", "no", "head-on", "same")
    scene, pose = s.scene, s.pose(0)
    hits = scene.terrain.trace(pose.position, (0, 480), (0, 640))
    depth = hits.depth_image()
    # A ridge pixel: terrain within 8 km, a few rows below the ridge line.
    ys, xs = np.nonzero(np.isfinite(depth) & (depth < 8000) & (np.arange(480)[:, None] < 235))
    y, x = int(ys[0]) + 3, int(xs[0])
    d = float(depth[y, x])
    hidden = scene.intruder_truth(pose, _behind(scene, pose, x, y, d + 300.0))
    in_front = scene.intruder_truth(pose, _behind(scene, pose, x, y, d - 300.0))
    assert hidden is not None and hidden.visible < 0.2
    assert in_front is not None and in_front.visible > 0.99
    # The renderer agrees: the hidden intruder leaves the frame unchanged.
    state = _behind(scene, pose, x, y, d + 300.0)
    if hidden.visible == 0.0:
        assert np.array_equal(scene.render(pose, state), scene.render(pose, None))


def test_a_cloud_between_camera_and_intruder_lowers_its_visible_fraction():
    s = SimSequence(SimParams(), "ocean", "yes", "head-on", "same")
    scene, pose = s.scene, s.pose(0)
    clouds = scene.clouds
    # Put a thick cloud 600 m ahead, off the track, and the intruder behind it.
    sprite = CloudSprite(600.0, -150.0, float(pose.position[2]), 120.0, 0)
    saved = clouds.sprites, clouds._centres, clouds._radii
    try:
        clouds.sprites = [sprite]
        clouds._centres = np.array([[sprite.x, sprite.y, sprite.z]])
        clouds._radii = np.array([sprite.radius])
        direction = np.array([sprite.x, sprite.y, sprite.z]) - pose.position
        direction /= np.linalg.norm(direction)
        behind = scene.intruder_state(pose.position + direction * 1200.0, [-50.0, 0.0, 0.0])
        before = scene.intruder_state(pose.position + direction * 400.0, [-50.0, 0.0, 0.0])
        assert scene.intruder_truth(pose, behind).visible < 0.5
        assert scene.intruder_truth(pose, before).visible == pytest.approx(1.0)
    finally:
        clouds.sprites, clouds._centres, clouds._radii = saved


def test_batched_sprite_homographies_equal_the_single_ones():
    from datasets.sim.clouds import sprite_homography

    s = SimSequence(QUICK, "ocean", "yes", "head-on", "same")
    scene, pose = s.scene, s.pose(0)
    r_level = scene.level_rotation(pose.attitude)
    visible = scene.clouds.visible_sprites(r_level, pose.position)
    assert len(visible) > 5
    idx = [i for _, i in visible]
    batch = scene.clouds.homographies(idx, r_level, pose.position, scene.view.k)
    for i, h in zip(idx, batch):
        single = sprite_homography(scene.clouds.sprites[i], r_level, pose.position, scene.view.k)
        np.testing.assert_allclose(h, single, rtol=1e-12, atol=1e-9)
