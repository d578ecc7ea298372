"""Known-answer tests of `cmo-hmm` and `cmo-viterbi` on synthetic frames."""

import re
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from datasets.memory import InMemorySequence
from datasets.model import Camera, Frame
from detectors.fusion import FusionParams
from detectors.registry import create, registry
from detectors.stationary import StationaryParams
from detectors.tbd import CmoHmmDetector, CmoViterbiDetector
from detectors.tbd.calibration import (
    NOISE_THRESHOLDS,
    false_alarm_rate,
    false_alarm_threshold,
    noise_frames,
    statistic_trace,
)
from detectors.tbd.measurement import cmo_response
from detectors.tbd.params import (
    RENAMED,
    VITERBI_CMO_LENGTH,
    BankParams,
    BoxParams,
    CmoHmmParams,
    CmoViterbiParams,
    PeakParams,
    ViterbiBankParams,
)
from detectors.testing import check_detector, run_detector
from plumbing.params import ParamError, field_type
from tests.detectors.tbd.scenes import dim_target, tbd_params

DETECTORS = (CmoHmmDetector, CmoViterbiDetector)

#: The defaults of the former flat parameter class, by its field names (written out
#: here, not derived: the nesting must not have changed one of them), except
#: ``stationary``, on by default since the stage keeps a translating camera's
#: near-still intruder (detectors/tbd/README.md, section 9), and cmo-viterbi's
#: ``cmo_length``, 7 since 2026-12-18 (`VITERBI_CMO_LENGTH`).
PREVIOUS_DEFAULTS = SimpleNamespace(
    cmo="lines", cmo_length=5, measurement="gaussian", epsilon=1.0 / 255.0, snr=2.0,
    z_max=20.0, z_norm=6.0, n_filters=4, patch_radius=2, patch_floor=0.05,
    patch_spread=1.2, fast_filters=8, fast_speed=6.0, fast_radius=3, jump=1e-3,
    forgetting=0.9, threshold=18.0, warmup=15, max_detections=1, min_separation=10.0,
    min_relative=1e-3, box="silhouette", min_box=8.0, blob_fraction=0.5, blob_radius=7,
    silhouette_fraction=0.3, silhouette_gap=2, silhouette_radius=24,
    silhouette_sigmas=3.0, track_gate=10.0, track_memory=5, register=False,
    stationary=True, stationary_candidates=8, stationary_params=StationaryParams(),
)  # fmt: skip
NAMES = {CmoHmmDetector: "cmo-hmm", CmoViterbiDetector: "cmo-viterbi"}


def _sky(cls, **overrides):
    """``cls`` with the threshold of featureless noisy sky (`NOISE_THRESHOLDS`):
    the default is calibrated on cluttered simulator footage, far above the
    statistic of the dim targets these scenes hold. ``overrides`` by dotted name,
    ``.`` written ``__`` (``box__kind="cmo"``)."""
    dotted = {k.replace("__", "."): v for k, v in overrides.items()}
    return cls(tbd_params(cls, {"decision.threshold": NOISE_THRESHOLDS[NAMES[cls]], **dotted}))


def _on_target(detections, centres, radius=4.0):
    """Per frame: is the strongest detection within ``radius`` px of the target?"""
    return np.array(
        [
            bool(dets) and np.hypot(*(np.array(dets[0].center) - centre)) < radius
            for dets, centre in zip(detections, centres)
        ]
    )


def _single_frame_hits(sequence, centres, threshold, radius=3.0):
    """Per frame: does a single-frame CMO threshold fire within ``radius`` px of the target?"""
    hits = []
    for frame, (x, y) in zip(sequence.frames(), centres):
        response = cmo_response(cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY))
        rows, cols = np.nonzero(response > threshold)
        hits.append(bool(np.any(np.hypot(cols + 0.5 - x, rows + 0.5 - y) < radius)))
    return np.array(hits)


def test_registered_under_their_names_and_conform():
    assert registry.get("cmo-hmm") is CmoHmmDetector
    assert registry.get("cmo-viterbi") is CmoViterbiDetector
    for cls in DETECTORS:
        check_detector(cls)


#: Frames of 60 with a detection away from the target, by CMO element length and
#: target size (measured: 1 and 2 at 5 px, 2 and 5 at 7 px for cmo-viterbi): a 7 px
#: element (cmo-viterbi's default) sums more noise around a 1 px target.
OFF_TARGET_BOUND = {(5, 2): 2, (5, 1): 2, (7, 2): 2, (7, 1): 5}


@pytest.mark.parametrize("cls", DETECTORS, ids=["hmm", "viterbi"])
@pytest.mark.parametrize("length", [5, 7], ids=["5px-element", "7px-element"])
@pytest.mark.parametrize(("size", "contrast"), [(2, 10.0), (1, 16.0)], ids=["2px", "1px"])
def test_dim_slow_target_found_by_tbd_and_missed_by_a_single_frame_threshold(
    cls, length, size, contrast
):
    """The point of track-before-detect, on a 160x120 sky with noise of 4 levels RMS.

    A ``size`` px target of ``contrast`` levels (2.5 sigma for 2 px; 4 sigma for
    1 px, which spreads over two pixels as it moves) drifts right at 0.5 px/frame;
    three sequences of 40 frames. The single-frame detector thresholds the same
    CMO response at its maximum over 40 target-free frames (a false alarm rate of
    about 1/40 per frame, far more lenient than the track-before-detect
    threshold's 1e-3) and still misses the target on almost every frame; the
    filters find it as soon as their warm-up (15 frames) allows and keep it, with
    either CMO element of the two detectors' defaults (5 px `cmo-hmm`, 7 px
    `cmo-viterbi`).
    """
    single, first, on_target, off_target = [], [], [], 0
    for seed in (1, 2, 3):
        sequence, centres = dim_target(size=size, contrast=contrast, seed=seed)
        noise = noise_frames(160, 120, 40, 4.0, seed=100 + seed)
        single_threshold = max(
            float(cmo_response(cv2.cvtColor(f.image, cv2.COLOR_BGR2GRAY)).max()) for f in noise
        )
        single += list(_single_frame_hits(sequence, centres, single_threshold))
        # The CMO box: its centre is the filter's estimate. The default silhouette
        # box of a 2.5 sigma target takes in noise pixels next to it on some frames
        # (4 to 5 of these 60), which moves its centre off by more than 4 px.
        detections = run_detector(_sky(cls, box__kind="cmo", cmo__length=length), sequence)
        hits = _on_target(detections, centres)
        first.append(int(np.argmax(hits)) if hits.any() else None)
        on_target += list(hits[20:])
        off_target += sum(bool(d) and not h for d, h in zip(detections[20:], hits[20:]))
    assert np.mean(single) <= 0.1
    assert all(f is not None and f <= 20 for f in first), first
    assert np.mean(on_target) >= 0.85
    assert off_target <= OFF_TARGET_BOUND[length, size]  # of 60 frames


@pytest.mark.parametrize("cls", DETECTORS, ids=["hmm", "viterbi"])
def test_pure_noise_stays_below_the_threshold_at_the_stated_false_alarm_rate(cls):
    """1000 target-free frames after the warm-up, noise of 2, 4 and 8 levels: the
    featureless-sky threshold's false alarm rate is 0 <= 1e-3 per frame (its
    calibration, on other seeds and larger frames, is in README.md), and the
    default threshold, calibrated on cluttered footage, is far above it."""
    camera = Camera.from_fov(160, 120, 50.0, 15.0)
    params = tbd_params(cls, {"decision.threshold": NOISE_THRESHOLDS[NAMES[cls]]}).decision
    assert cls.Params().decision.threshold > 10 * params.threshold
    traces = [
        statistic_trace(cls(), camera, noise_frames(160, 120, 115, sigma, seed=500 + i))
        for i, sigma in enumerate([2.0, 4.0, 8.0] * 3 + [4.0])
    ]
    assert sum(t[params.warmup :].size for t in traces) == 1000
    assert false_alarm_rate(traces, params.threshold, params.warmup) <= 1e-3
    sequence = InMemorySequence(
        "noise", camera, [f.image for f in noise_frames(160, 120, 60, 4.0, seed=9)]
    )
    assert run_detector(_sky(cls), sequence) == [[]] * 60


@pytest.mark.parametrize("cls", DETECTORS, ids=["hmm", "viterbi"])
def test_a_long_horizontal_line_is_suppressed_by_the_1d_cmo_but_not_by_the_square(cls):
    background = np.full((120, 160), 128.0)
    background[30, :] += 20.0  # a 1 px bright line across the image: a horizon, a contrail
    sequence, _ = dim_target(background=background, contrast=0.0)
    square = run_detector(_sky(cls, cmo__element="square"), sequence)
    rows = [d.center[1] for dets in square for d in dets]
    assert len(rows) >= 25 and all(abs(r - 30.5) <= 3 for r in rows)
    assert run_detector(_sky(cls), sequence) == [[]] * sequence.n_frames
    with_target, centres = dim_target(background=background, contrast=10.0, seed=1)
    on_target = _on_target(run_detector(_sky(cls), with_target), centres)
    assert on_target[20:].mean() >= 0.8


@pytest.mark.parametrize("cls", DETECTORS, ids=["hmm", "viterbi"])
def test_registration_follows_a_target_moved_by_a_panning_camera(cls):
    """The camera pans so the scene slides 3 px/frame left, more than the 2 px the
    patches allow: without registration the filters lose the target, with it the
    target's residual motion is its own 0.5 px/frame and it is found. With the 5 px
    CMO element: the 7 px one (`cmo-viterbi`'s default) also passes the cloud
    texture's smaller bumps, and the registered Viterbi filter is on target in
    72 % of these frames instead of 100 % (measured)."""
    rng = np.random.default_rng(5)
    # A smooth cloud-like background: corners to register on, little CMO response.
    texture = cv2.GaussianBlur(rng.normal(0.0, 1.0, (120, 360)).astype(np.float32), (0, 0), 6.0)
    texture = texture / texture.std() * 25.0 + 128.0
    sequence, centres = dim_target(
        background=texture, pan=(-3.0, 0.0), start=(120.0, 40.0), contrast=10.0
    )
    plain = _sky(cls, cmo__length=5)
    assert not _on_target(run_detector(plain, sequence), centres)[15:].any()
    registered = _sky(cls, registration__enabled=True, cmo__length=5)
    on_target = _on_target(run_detector(registered, sequence), centres)
    assert registered.n_registered == sequence.n_frames - 1
    assert on_target[15:].mean() >= 0.8


@pytest.mark.parametrize("cls", DETECTORS, ids=["hmm", "viterbi"])
@pytest.mark.parametrize("box", ["cmo", "silhouette"])
def test_box_score_and_track_of_a_detection(cls, box):
    """A 2 px target of 3 sigma: the CMO blob box is ``min_box`` (8) to 10 px; the
    silhouette box (default) may take in noise pixels next to the target (those
    departing from the sky by 3 sigma, joined across the 4 px gap): up to 20 px,
    far from the 49 px window."""
    sequence, centres = dim_target(size=2, contrast=12.0, seed=3)
    detector = _sky(cls, box__kind=box)
    detector.reset(sequence.camera)
    tracks = set()
    for frame, centre in zip(sequence.frames(), centres):
        detections = detector.process(frame)
        if frame.index < 20:
            continue
        (det,) = detections
        assert det.score == detector.statistic > detector.params.decision.threshold
        top = 10.0 if box == "cmo" else 20.0
        assert 8.0 <= det.width <= top and 8.0 <= det.height <= top
        assert det.x0 <= centre[0] <= det.x1 and det.y0 <= centre[1] <= det.y1
        tracks.add(det.track)
    assert len(tracks) == 1


@pytest.mark.parametrize("cls", DETECTORS, ids=["hmm", "viterbi"])
def test_two_equal_targets_are_both_reported_as_further_maxima(cls):
    """With ``max_detections = 3`` and a low ``min_relative``, two equally dim
    targets far apart are both among the detections; the weaker is scored below
    the stronger by its log probability relative to the peak (a filter models one
    target, so this works while the two are of similar strength; see README.md)."""
    one, centres_a = dim_target(contrast=14.0, start=(30.0, 30.0), seed=4)
    other, centres_b = dim_target(contrast=14.0, start=(110.0, 90.0), seed=5)
    flat, _ = dim_target(contrast=0.0, seed=5)
    images = [  # add the second target's signal only, not its noise again
        cv2.add(a.image, cv2.subtract(b.image, f.image))
        for a, b, f in zip(one.frames(), other.frames(), flat.frames())
    ]
    params = tbd_params(
        cls,
        {
            "peaks.max_detections": 3,
            "peaks.min_relative": 1e-12,
            "decision.threshold": NOISE_THRESHOLDS[NAMES[cls]],
            "box.kind": "cmo",  # centred on the estimates (the silhouette may take in noise)
        },
    )
    out = run_detector(cls(params), InMemorySequence("two", one.camera, images))
    both = []
    for dets, a, b in list(zip(out, centres_a, centres_b))[20:]:
        centres = [np.array(d.center) for d in dets]
        both.append(
            any(np.hypot(*(c - a)) < 4 for c in centres)
            and any(np.hypot(*(c - b)) < 4 for c in centres)
        )
        scores = [d.score for d in dets]
        assert scores == sorted(scores, reverse=True) and scores[1] < scores[0]
    assert np.mean(both) >= 0.9
    # Each target keeps one track id (a noise maximum among the three may get its own).
    near = {
        d.track
        for dets, a, b in list(zip(out, centres_a, centres_b))[20:]
        for d in dets
        if min(np.hypot(*(np.array(d.center) - a)), np.hypot(*(np.array(d.center) - b))) < 4
    }
    assert len(near) == 2


def test_viterbi_methods_give_identical_detections():
    sequence, _ = dim_target(contrast=12.0, n_frames=25)
    outs = [
        run_detector(_sky(CmoViterbiDetector, bank__method=m), sequence)
        for m in ("grouped", "shifts", "scipy")
    ]
    assert outs[0] == outs[1] == outs[2] and any(outs[0])


def test_frames_must_match_the_camera_and_reset_comes_first():
    detector = CmoHmmDetector()
    frame = Frame(3, 0.2, np.zeros((48, 64, 3), np.uint8))
    with pytest.raises(RuntimeError, match=r"call reset\(camera\) before process\(\)"):
        detector.process(frame)
    detector.reset(Camera.from_fov(80, 60, 50.0, 15.0))
    with pytest.raises(
        ValueError, match=r"frame 3 is 64x48, but reset\(\) was given a 80x60 camera"
    ):
        detector.process(frame)


@pytest.mark.parametrize(
    ("overrides", "fragment"),
    [
        ({"cmo": {"element": "disc"}}, "'disc' is not one of 'lines', 'square'"),
        (
            {"decision": {"forgetting": 1.0}},
            r"'cmo-hmm'\.decision: DecisionParams\.forgetting: must be in \[0, 1\), got 1\.0",
        ),
        ({"bank": {"jump": 0.0}}, r"BankParams\.jump: must be in \(0, 1\), got 0\.0"),
        (
            {"bank": {"n_filters": 0}},
            r"BankParams\.n_filters: must be an integer in \[1, 16\], got 0",
        ),
        ({"bank": {"patch_radius": 2.5}}, "expected an integer"),
        (
            {"decision": {"treshold": 1.0}},
            "unknown parameter 'treshold'; valid names: forgetting, threshold, warmup",
        ),
        (
            {"registration": {"homography": {"min_inliers": "many"}}},
            "min_inliers.*expected an integer",
        ),
        (
            {"measurement": {"z_norm": 0.0}},
            r"MeasurementParams\.z_norm: must be a finite number > 0, got 0\.0",
        ),
        (
            {"measurement": {"z_max": 40.0}},
            r"MeasurementParams\.z_max: must be such that snr \* \(z_max - z_norm\) <= 60, "
            r"got 40\.0",
        ),
        (
            {"bank": {"fast_filters": 17}},
            r"BankParams\.fast_filters: must be an integer in \[0, 16\], got 17",
        ),
        ({"bank": {"fast_speed": 0.0}}, r"BankParams\.fast_speed: must be in \(0, 50\], got 0\.0"),
        (
            {"bank": {"fast_radius": 11}},
            r"BankParams\.fast_radius: must be an integer in \[0, 10\], got 11",
        ),
        ({"box": {"kind": "circle"}}, "'circle' is not one of 'silhouette', 'cmo'"),
        (
            {"box": {"silhouette_fraction": 0.0}},
            r"BoxParams\.silhouette_fraction: must be in \(0, 1\], got 0\.0",
        ),
        (
            {"box": {"silhouette_gap": -1}},
            r"BoxParams\.silhouette_gap: must be an integer in \[0, 10\], got -1",
        ),
        (
            {"box": {"silhouette_radius": 0}},
            r"BoxParams\.silhouette_radius: must be an integer >= 1, got 0",
        ),
        (
            {"box": {"silhouette_sigmas": -1.0}},
            r"BoxParams\.silhouette_sigmas: must be a finite number >= 0, got -1\.0",
        ),
        ({"bank": {"method": "grouped"}}, "unknown parameter 'method'"),  # cmo-viterbi's only
    ],
)
def test_bad_parameters_are_refused_with_the_field_named(overrides, fragment):
    with pytest.raises(ParamError, match=fragment):
        create("cmo-hmm", **overrides)


@pytest.mark.parametrize(
    ("name", "old", "new"),
    [(n, old, new) for n in ("cmo-hmm", "cmo-viterbi") for old, new in RENAMED.items()]
    + [("cmo-viterbi", "method", "bank.method")],
)
def test_a_former_flat_parameter_name_is_refused_naming_its_new_dotted_name(name, old, new):
    """Every former flat name (`params.RENAMED`), given as before (a value, not a
    table: ``cmo = "square"``, ``stationary = true``), is refused with its new name;
    the new name holds a field of the same default."""
    default = getattr(PREVIOUS_DEFAULTS, old) if old != "method" else "grouped"
    if (name, old) == ("cmo-viterbi", "cmo_length"):
        default = VITERBI_CMO_LENGTH
    with pytest.raises(ParamError, match=rf"parameter '{old}' is now '{re.escape(new)}'"):
        create(name, **{old: default})
    value = registry.get(name).Params()
    for part in new.split("."):
        value = getattr(value, part)
    assert value == default


def test_each_detector_has_its_own_cmo_element_and_a_partial_override_keeps_it():
    """`cmo-viterbi`'s element is 7 px, `cmo-hmm`'s (and `fusion`'s TBD source's) 5 px;
    overriding another field of the ``cmo`` table leaves the detector's length."""
    assert CmoViterbiParams().cmo.length == VITERBI_CMO_LENGTH == 7
    assert CmoHmmParams().cmo.length == 5 == FusionParams().tbd.cmo.length
    square = create("cmo-viterbi", cmo={"element": "square"}).params.cmo
    assert (square.element, square.length) == ("square", VITERBI_CMO_LENGTH)
    assert create("cmo-hmm", cmo={"element": "square"}).params.cmo.length == 5
    assert create("cmo-viterbi", cmo={"length": 5}).params.cmo.length == 5


def test_the_former_registration_table_names_its_new_place():
    with pytest.raises(ParamError, match=r"'max_corners' is now 'homography\.max_corners'"):
        create("cmo-hmm", registration={"max_corners": 50})
    with pytest.raises(ParamError, match=r"search space names 'snr', now 'measurement\.snr'"):
        field_type(CmoHmmParams, "snr")
    assert field_type(CmoHmmParams, "measurement.snr") is float


def test_params_range_errors_without_the_registry():
    with pytest.raises(
        ValueError,
        match=r"ViterbiBankParams\.method: must be one of 'grouped', 'shifts', 'scipy', got 'fft'",
    ):
        ViterbiBankParams(method="fft")
    with pytest.raises(ValueError, match=r"PeakParams\.min_relative: must be in \(0, 1\], got 0.0"):
        PeakParams(min_relative=0.0)
    with pytest.raises(
        ValueError, match=r"BoxParams\.kind: must be one of 'silhouette', 'cmo', got 'circle'"
    ):
        BoxParams(kind="circle")
    with pytest.raises(ValueError, match=r"CmoViterbiParams\.bank: must be a ViterbiBankParams"):
        CmoViterbiParams(bank=BankParams())


def test_overrides_reach_the_detector():
    detector = create(
        "cmo-viterbi",
        decision={"threshold": 0.5},
        registration={"homography": {"max_corners": 50}},
        bank={"method": "shifts"},
    )
    p = detector.params
    assert p.decision.threshold == 0.5 and p.registration.homography.max_corners == 50
    assert p.bank.method == "shifts" and p.bank.fast_filters == 8


@pytest.mark.parametrize("cls", DETECTORS, ids=["hmm", "viterbi"])
def test_the_gaussian_model_detects_more_than_the_papers_ratio_model_at_equal_false_alarms(cls):
    """Each model's threshold set for a false alarm rate of 1e-2 per frame on
    target-free noise (its statistic has its own scale); then the fraction of
    frames of a 2 px target of 2.25 sigma (9 levels) above it (frames 20 on)."""
    camera = Camera.from_fov(160, 120, 50.0, 15.0)
    detection = {}
    for model in ("gaussian", "ratio"):
        params = tbd_params(cls, {"measurement.model": model})
        noise = [
            statistic_trace(cls(params), camera, noise_frames(160, 120, 60, sigma, seed=700 + i))
            for i, sigma in enumerate([2.0, 4.0, 8.0] * 3)
        ]
        threshold = false_alarm_threshold(noise, 1e-2, params.decision.warmup)
        target = np.concatenate(
            [
                statistic_trace(
                    cls(params), camera, dim_target(contrast=9.0, seed=seed)[0].frames()
                )[20:]
                for seed in (1, 2, 3)
            ]
        )
        detection[model] = float(np.mean(target > threshold))
    assert detection["gaussian"] >= 0.8
    assert detection["ratio"] <= detection["gaussian"] - 0.3, detection


@pytest.mark.parametrize("cls", DETECTORS, ids=["hmm", "viterbi"])
def test_fast_filters_follow_a_target_crossing_faster_than_the_sector_patches_allow(cls):
    """A 2 px target of 4 sigma moving 4 px/frame, twice the sector patches' reach:
    at equal false alarm rates (1e-2 per frame on noise, each bank its own
    threshold) the bank with fast filters declares it on most frames, the sector
    filters alone, which must jump to follow it, on few."""
    camera = Camera.from_fov(160, 120, 50.0, 15.0)
    found = {}
    for fast in (0, 8):
        params = tbd_params(cls, {"bank.fast_filters": fast, "decision.threshold": 1e9})
        noise = [
            statistic_trace(cls(params), camera, noise_frames(160, 120, 60, 4.0, seed=800 + i))
            for i in range(4)
        ]
        threshold = false_alarm_threshold(noise, 1e-2, params.decision.warmup)
        hits = []
        for seed in (1, 2):
            sequence, centres = dim_target(
                contrast=16.0, velocity=(4.0, 0.0), start=(5.0, 60.0), n_frames=36, seed=seed
            )
            detector = cls(
                tbd_params(cls, {"bank.fast_filters": fast, "decision.threshold": threshold})
            )
            hits += list(_on_target(run_detector(detector, sequence), centres, radius=6.0)[20:])
        found[fast] = float(np.mean(hits))
    assert found[8] >= 0.8, found
    assert found[0] <= found[8] - 0.4, found
