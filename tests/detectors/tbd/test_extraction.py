import cv2
import numpy as np
from skimage.feature import peak_local_max

from detectors.silhouette import SilhouetteRule, silhouette_at
from detectors.tbd.extraction import (
    KalmanTrackAssigner,
    TrackAssigner,
    blob_box,
    find_peaks,
    silhouette_rule,
)
from detectors.tbd.params import AssociationParams, BoxParams


def silhouette_box(gray, row, col, *, min_size, fraction, search_radius, gap=0, sigmas=0.0):
    """The TBD box's silhouette (`silhouette_rule`) at pixel (row, col)."""
    box = BoxParams(
        silhouette_fraction=fraction,
        silhouette_radius=search_radius,
        silhouette_gap=gap,
        silhouette_sigmas=sigmas,
    )
    return silhouette_at(gray, row, col, silhouette_rule(box), min_size)


def test_the_silhouette_rule_of_the_default_box():
    assert silhouette_rule(BoxParams()) == SilhouetteRule(
        seed="peak", background="border", margin_px=24, on_cut="clip", fraction=0.3,
        sigmas=3.0, gap=2, inclusive=True,
    )  # fmt: skip


def test_peaks_are_separated_local_maxima_strongest_first():
    values = np.zeros((30, 40), np.float32)
    values[5, 5] = 1.0
    values[5, 8] = 0.9  # too close to the first
    values[20, 30] = 0.5
    values[25, 5] = 0.05  # below min_value
    assert find_peaks(values, 1, 10, 0.1) == [(5, 5)]
    assert find_peaks(values, 5, 10, 0.1) == [(5, 5), (20, 30)]
    assert find_peaks(values, 5, 2, 0.01) == [(5, 5), (5, 8), (20, 30), (25, 5)]


def test_peaks_equal_skimage_peak_local_max_on_smooth_random_maps():
    """skimage's peak_local_max (Euclidean spacing, borders included) is the
    reference; it is not used at run time because it is slower (`find_peaks`)."""
    rng = np.random.default_rng(11)
    for _ in range(40):
        values = cv2.GaussianBlur(rng.random((120, 160)).astype(np.float32), (0, 0), 2.0)
        low = float(np.quantile(values, 0.5))
        for k in (2, 3, 8):
            expected = peak_local_max(
                values, min_distance=10, threshold_abs=low, num_peaks=k, exclude_border=False,
                p_norm=2,
            )  # fmt: skip
            assert find_peaks(values, k, 10.0, low) == [tuple(map(int, rc)) for rc in expected]


def test_a_flat_map_gives_one_peak_per_separation_cell_at_most():
    peaks = find_peaks(np.ones((50, 50), np.float32), 3, 10, 0.5)
    assert len(peaks) == 3
    for i, (r, c) in enumerate(peaks):
        for r2, c2 in peaks[i + 1 :]:
            assert (r - r2) ** 2 + (c - c2) ** 2 >= 100


def test_box_covers_the_cmo_blob_and_grows_to_the_minimum_size():
    response = np.zeros((40, 40), np.float32)
    response[10:13, 20:22] = 0.2  # a 2 px wide, 3 px tall blob
    response[11, 21] = 0.3
    # Estimate one pixel off the blob's peak: the 3x3 seed still finds it.
    assert blob_box(response, 12, 22, min_size=1, fraction=0.5, search_radius=5) == (
        20.0,
        10.0,
        22.0,
        13.0,
    )
    x0, y0, x1, y1 = blob_box(response, 11, 21, min_size=8, fraction=0.5, search_radius=5)
    assert (x1 - x0, y1 - y0) == (8.0, 8.0)
    assert ((x0 + x1) / 2, (y0 + y1) / 2) == (21.0, 11.5)


def test_box_without_response_and_at_the_border_stays_inside_the_image():
    response = np.zeros((20, 30), np.float32)
    assert blob_box(response, 0, 29, min_size=8, fraction=0.5, search_radius=5) == (
        22.0,
        0.0,
        30.0,
        8.0,
    )


def test_track_ids_follow_the_nearest_estimate_within_the_gate():
    tracks = TrackAssigner(gate=5.0, memory=2)
    assert tracks.assign([(10, 10), (50, 50)], 0) == [0, 1]
    assert tracks.assign([(52, 50), (12, 11)], 1) == [1, 0]
    assert tracks.assign([(30, 30)], 2) == [2]  # out of every gate: a new track
    assert tracks.assign([(13, 12)], 3) == [0]  # track 0 remembered for 2 frames
    assert tracks.assign([(51, 51)], 6) == [3]  # track 1 forgotten after 2 frames


def test_blob_threshold_is_relative_to_the_local_background():
    response = np.full((30, 30), 0.1, np.float32)  # a uniform background response
    response[14:16, 14:17] = 0.3  # a 3x2 blob rising 0.2 above it
    response[10, 10] = 0.19  # below the half-rise level 0.2, not part of the blob
    response[13, 13] = 0.21  # above it and touching the blob diagonally
    box = blob_box(response, 15, 15, min_size=1, fraction=0.5, search_radius=6)
    assert box == (13.0, 13.0, 17.0, 16.0)


def _sky(seed=0, shape=(60, 80), level=200.0, sigma=2.0):
    rng = np.random.default_rng(seed)
    return rng.normal(level, sigma, shape)


def test_silhouette_box_covers_an_aircraft_wider_than_the_cmo_from_one_end():
    """A dark 20 x 6 px fuselage on bright sky, the estimate on its tail (one end,
    where the CMO responds): the box covers the whole silhouette."""
    gray = _sky()
    gray[30:36, 20:40] = 60.0  # the fuselage, 140 levels darker
    gray[27:30, 38:40] = 60.0  # a fin on its right end, 3 px tall
    gray = np.clip(np.rint(gray), 0, 255).astype(np.uint8)
    box = silhouette_box(gray, 28, 39, min_size=8, fraction=0.5, search_radius=24)
    assert box == (20.0, 27.0, 40.0, 36.0)
    # The same with a bright aircraft on a dark background (the other polarity).
    box = silhouette_box(255 - gray, 28, 39, min_size=8, fraction=0.5, search_radius=24)
    assert box == (20.0, 27.0, 40.0, 36.0)


def test_silhouette_box_of_a_flat_window_and_of_an_object_larger_than_the_window():
    flat = np.full((40, 40), 120, np.uint8)
    assert silhouette_box(flat, 20, 20, min_size=8, fraction=0.5, search_radius=6) == (
        16.5,
        16.5,
        24.5,
        24.5,
    )
    gray = np.full((100, 100), 200, np.uint8)
    gray[47:53, 10:90] = 50  # 80 px wide, wider than the 2 * 6 + 1 px window
    # The window's frame is mostly background; the silhouette is cut to the window
    # (x 44 to 57) and its 6 rows grown to 8 about their centre.
    box = silhouette_box(gray, 50, 50, min_size=8, fraction=0.5, search_radius=6)
    assert box == (44.0, 46.0, 57.0, 54.0)
    gray[40:60] = 50  # the window inside the object: no background to tell it by
    box = silhouette_box(gray, 50, 50, min_size=8, fraction=0.5, search_radius=6)
    assert box == (46.5, 46.5, 54.5, 54.5)


def test_silhouette_seed_is_the_strongest_departure_next_to_the_estimate():
    gray = np.full((30, 30), 100, np.uint8)
    gray[10, 11] = 160  # one pixel right of the estimate, bright
    gray[20:22, 20:22] = 20  # far away, stronger, not connected
    box = silhouette_box(gray, 10, 10, min_size=1, fraction=0.5, search_radius=12)
    assert box == (11.0, 10.0, 12.0, 11.0)


def test_silhouette_parts_a_gap_apart_are_joined_without_growing_the_box():
    """A fuselage and a wheel 2 px below it (the gear leg too faint to show): with
    ``gap = 2`` the wheel, where the estimate is, brings in the fuselage."""
    gray = np.full((40, 60), 200, np.uint8)
    gray[10:16, 10:40] = 40  # fuselage
    gray[18:20, 24:26] = 40  # wheel, rows 16 and 17 between them are sky
    alone = silhouette_box(gray, 18, 24, min_size=1, fraction=0.5, search_radius=20)
    assert alone == (24.0, 18.0, 26.0, 20.0)
    joined = silhouette_box(gray, 18, 24, min_size=1, fraction=0.5, search_radius=20, gap=2)
    assert joined == (10.0, 10.0, 40.0, 20.0)


def test_a_dim_silhouette_stops_at_the_noise():
    """A 2 px target 24 levels dark in noise of 4: at a tenth of its departure the
    noise around it joins; at 3 sigma of the measured noise only the target does."""
    gray = np.clip(np.rint(_sky(seed=3, shape=(61, 61), level=128.0, sigma=4.0)), 0, 255)
    gray[30:32, 30:32] -= 24
    gray = gray.astype(np.uint8)
    loose = silhouette_box(gray, 30, 30, min_size=1, fraction=0.1, search_radius=24)
    strict = silhouette_box(gray, 30, 30, min_size=1, fraction=0.1, search_radius=24, sigmas=3)
    assert (loose[2] - loose[0]) * (loose[3] - loose[1]) > 20
    assert strict[0] >= 29 and strict[1] >= 29 and strict[2] <= 33 and strict[3] <= 33
    # A seed within the noise: the minimum box around the estimate.
    flat = np.clip(np.rint(_sky(seed=4, shape=(61, 61), level=128.0)), 0, 255).astype(np.uint8)
    assert silhouette_box(flat, 30, 30, min_size=4, fraction=0.3, search_radius=24, sigmas=3) == (
        28.5,
        28.5,
        32.5,
        32.5,
    )


def _kalman(**overrides):
    p = AssociationParams(method="kalman", **overrides)
    return KalmanTrackAssigner(
        p.kalman_gate, p.memory, p.measurement_sigma, p.acceleration_sigma, p.initial_speed_sigma
    )


def test_a_target_crossing_at_15_px_per_frame_keeps_one_track_id():
    """Known answer: 15 px/frame along x with 0.5 px of position noise; the
    constant-velocity filter keeps id 0 on all 30 frames (and through a gap of two
    frames without a report, coasting on its prediction), while the 10 px gate on
    the last position starts a new track on every frame."""
    rng = np.random.default_rng(3)
    xs = 20.0 + 15.0 * np.arange(30) + rng.normal(0, 0.5, 30)
    ys = 200.0 + rng.normal(0, 0.5, 30)
    kalman, nearest = _kalman(), TrackAssigner(gate=10.0, memory=5)
    ids_k, ids_n = [], []
    for k, (x, y) in enumerate(zip(xs, ys)):
        if k in (12, 13):  # no report on two frames
            continue
        ids_k += kalman.assign([(x, y)], k)
        ids_n += nearest.assign([(x, y)], k)
    assert ids_k == [0] * 28
    assert ids_n == list(range(28))


def test_two_crossing_targets_keep_their_track_ids():
    """Known answer: two targets crossing in an X at 10 px/frame along each axis
    (2 px apart at the crossing, frame 10), reported in a random order each frame,
    keep ids 0 and 1 from the first frame to the last."""
    rng = np.random.default_rng(5)
    tracks = _kalman()
    for k in range(21):
        a = (10.0 * k + rng.normal(0, 0.3), 10.0 * k + rng.normal(0, 0.3))
        b = (200.0 - 10.0 * k + rng.normal(0, 0.3), 2.0 + 10.0 * k + rng.normal(0, 0.3))
        if rng.random() < 0.5:
            assert tracks.assign([a, b], k) == [0, 1]
        else:
            assert tracks.assign([b, a], k) == [1, 0]


def test_kalman_tracks_start_forget_and_gate_like_the_nearest_neighbour():
    tracks = _kalman(memory=2)
    assert tracks.assign([(10, 10), (50, 50)], 0) == [0, 1]
    assert tracks.assign([(52, 50), (12, 11)], 1) == [1, 0]
    assert tracks.assign([(150, 150)], 2) == [2]  # outside every gate: a new track
    assert tracks.assign([(16, 13)], 3) == [0]  # track 0 remembered for 2 frames
    assert tracks.assign([(56, 51)], 6) == [3]  # track 1 forgotten after 2 frames


def test_the_mahalanobis_gate_of_a_new_track_is_hand_worked():
    """A new track: P = diag(s^2, v^2, s^2, v^2), s = 2, v = 10; one frame later
    (acceleration noise 0) the predicted position variance is s^2 + v^2 = 104 per
    axis and the innovation's S = 104 + s^2 = 108, so a move of d px has squared
    distance d^2 / 108: 31 px (961 / 108 = 8.90) continues the track at the gate
    9.21, 32 px (1024 / 108 = 9.48) does not."""
    for step, same in ((31.0, True), (32.0, False)):
        tracks = _kalman(measurement_sigma=2.0, initial_speed_sigma=10.0, acceleration_sigma=0.0)
        tracks.assign([(100.0, 100.0)], 0)
        assert (tracks.assign([(100.0 + step, 100.0)], 1) == [0]) is same
