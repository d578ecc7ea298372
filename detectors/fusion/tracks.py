"""Per-track fusion of the two evidence sources: association, confirmation, score.

Every frame brings measurements ``[x, y, s]`` (centre and size, px) from the
track-before-detect source, the differencing source or both (a TBD estimate
inside a difference blob is one measurement seen by both). Each track has a
Kalman filter over position, size and growth rate (`kalman`). Per frame:

1. where the background's homography from the previous frame is known (the
   differencing source's registration), every track's filter is first carried
   through it (`kalman.warp`): the camera's rotation moves every image point,
   and under jitter that jump (a median 7.5 px a frame at 4 px RMS on the quick
   profile) is beyond the gate of a filter that sees only the target's motion;
   then every filter is predicted to the frame's time;
2. measurements are assigned to tracks one to one by the Hungarian method
   (``scipy.optimize.linear_sum_assignment``) on the squared Mahalanobis
   distance of the positions, pairs beyond the ``gate`` (a chi-square quantile
   with 2 degrees of freedom) excluded: the predicted position, not the last
   one, so two targets whose paths cross keep their identities;
3. assigned tracks are updated; each unassigned measurement starts a tentative
   track; a track with more than ``max_misses`` frames in a row without a
   measurement is dropped;
4. a track is confirmed by either source: by ``tbd_hits`` frames with a TBD
   measurement, or by ``diff_hits`` frames with a difference measurement (the
   difference is a single-frame test, hence the longer confirmation); the
   first to reach its count is the track's confirming source ("both" when they
   reach it on the same frame), and the track id says it (`sources`);
5. the score of a confirmed track is its evidence (an exponential moving average
   of its measurements' normalised evidence) plus ``looming_gain`` times the
   significant growth rate (`kalman.significant_looming`, 1/s): a target that
   grows, the sign of a collision course, rises in the ranking, one of constant
   size does not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.optimize import linear_sum_assignment
from scipy.stats import chi2

from detectors.fusion import kalman
from detectors.fusion.kalman import KalmanParams
from detectors.fusion.sources import DIFF, TBD, source_name, track_id
from plumbing.params import param, validate

Box = tuple[float, float, float, float]

#: A cost that no gated pair reaches.
_FORBIDDEN = 1e12


@dataclass(frozen=True)
class TrackParams:
    """Association, confirmation and scoring of `FusionTracker`.

    Attributes
    ----------
    gate_probability : float
        A measurement may join a track if its position lies inside this
        probability region of the track's predicted position (chi-square, 2
        degrees of freedom; 0.999, a squared distance of 13.8).
    max_misses : int
        A track is dropped after this many frames in a row without a
        measurement (5: the TBD source reports one target per frame, and the
        difference of a target that does not move or grow can vanish for a
        few frames).
    tbd_hits : int
        Frames with a TBD measurement that confirm a track (2: the TBD
        statistic already integrates over frames; a second report at the
        predicted place rejects a jump of the arg-max to clutter).
    diff_hits : int
        Frames with a difference measurement that confirm a track (4).
    evidence_memory : float
        Weight of the past in the moving average of the evidence, in [0, 1)
        (0.8, about five frames).
    looming_gain : float
        Score per unit of significant growth rate, seconds (10: a target 12.5 s
        from contact, growth rate 0.08/s, gains 0.8 at most; chosen on seed 1's
        DAA collision courses with 5, 10, 12, 15 and 20: at 20 and 15 slowly
        growing terrain clutter outscored the intruders, at 5 the looming came
        too late; ``README.md``).
    looming_sigmas : float
        Only the growth rate above this many standard deviations of its
        estimate counts (2).
    max_tracks : int
        At most this many tracks at a time (64); further measurements start no
        track.
    looming_border_px : float
        A track whose object (silhouette or source box) has come within this
        many pixels of the image border in any of its frames scores no looming.
        A silhouette cut by the border changes size from frame to frame as the
        cut moves, and the registration's residue along the border flickers,
        which the filter reads as growth; a collision course keeps a constant
        bearing and does not enter from the edge. 24 px, the TBD source's
        silhouette window (`silhouette_radius`): a window cut by the border
        reads a biased background, and the size jumps before the object
        touches the edge (chosen on seed 1's intruder-free minute, where 0, 2
        and 8 px left the operating point unchanged; ``README.md``).
    looming_at_border : bool
        Score looming on border tracks too (False; True is the detector before
        the border rule, the ablation).
    looming_min_size_updates : int
        A track scores looming only once this many of its measurements' sizes
        have been taken in since its size (re)started (8, about half a second at
        15 fps; 0: from the first). A young track's growth rate rests on a few
        sizes of a few pixels; 8 and 15 gave the same operating point on seed 1.
    size_restart_after : int
        After this many measurements in a row whose size fell outside the
        filter's size gate (`kalman.KalmanParams.size_gate_probability`), the
        track's size and growth rate start again at the measured size, not
        growing (`kalman.restart_size`): the object really changed size (its
        silhouette took in a neighbour, or a part was lost), and a change
        that is not a growth is not looming.
    """

    gate_probability: float = param(0.999, gt=0, lt=1)
    max_misses: int = param(5, integer=True, ge=0)
    tbd_hits: int = param(2, integer=True, ge=1)
    diff_hits: int = param(4, integer=True, ge=1)
    evidence_memory: float = param(0.8, ge=0, lt=1)
    looming_gain: float = param(10.0, ge=0, finite=True)
    looming_sigmas: float = param(2.0, ge=0, finite=True)
    max_tracks: int = param(64, integer=True, ge=1)
    looming_border_px: float = param(24.0, ge=0, finite=True)
    looming_at_border: bool = param(False, choices=(True, False))
    looming_min_size_updates: int = param(8, integer=True, ge=0)
    size_restart_after: int = param(3, integer=True, ge=1)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class Measurement:
    """One object seen in one frame.

    Attributes
    ----------
    x, y : float
        Centre, px.
    size : float
        Apparent size, px (geometric mean of the object's box sides).
    box : (x0, y0, x1, y1)
        The box reported when the measurement updates a confirmed track.
    sources : int
        Bit mask of the sources that saw it (`sources.TBD`, `sources.DIFF`).
    evidence : float
        Normalised evidence (about 1 at the source's own threshold).
    border_gap : float
        Distance of the object (its silhouette and the sources' boxes) from the
        nearest image border, px (0: it touches it; infinite when unknown).
    """

    x: float
    y: float
    size: float
    box: Box
    sources: int
    evidence: float
    border_gap: float = math.inf


@dataclass
class Track:
    """A tracked object (mutable state of `FusionTracker`)."""

    kf: KalmanFilter
    box: Box
    evidence: float
    t: float
    hits: dict[int, int] = field(default_factory=lambda: {TBD: 0, DIFF: 0})
    misses: int = 0
    id: int | None = None
    source: str | None = None
    updated_by: int = 0
    #: The least `Measurement.border_gap` of the track's silhouettes so far, px.
    border_gap: float = math.inf
    #: Sizes taken in since the size (re)started, and sizes refused in a row.
    size_updates: int = 1
    size_rejections: int = 0

    @property
    def confirmed(self) -> bool:
        return self.id is not None


@dataclass(frozen=True)
class Report:
    """A confirmed track updated in this frame: its box, score (evidence plus
    ``looming_score``), id, confirming source, growth rate (1/s), time to contact
    (s) and the sources of this frame's measurement."""

    box: Box
    score: float
    track: int
    source: str
    looming_score: float
    looming: float
    time_to_contact: float
    updated_by: str


class FusionTracker:
    """Tracks of one sequence (the module docstring).

    Parameters
    ----------
    params : TrackParams
    kalman_params : KalmanParams
    frame_interval : float
        Seconds between frames (``1 / fps``), used when two frames have the same
        time stamp.
    """

    def __init__(
        self, params: TrackParams, kalman_params: KalmanParams, frame_interval: float
    ) -> None:
        self.params = params
        self.kalman_params = kalman_params
        self.frame_interval = frame_interval
        self.gate = float(chi2.ppf(params.gate_probability, df=2))
        self.size_gate = float(chi2.ppf(kalman_params.size_gate_probability, df=1))
        self.tracks: list[Track] = []
        self.n_confirmed = 0

    def step(
        self, t: float, measurements: list[Measurement], homography: np.ndarray | None = None
    ) -> list[Report]:
        """Predict, associate, update, confirm; the confirmed tracks updated at ``t``.

        ``homography`` (``(3, 3)``, previous frame to this one) carries the tracks
        into this frame's pixel grid first; None: the camera did not move (or
        its motion is unknown)."""
        kp = self.kalman_params
        for track in self.tracks:
            if homography is not None:
                kalman.warp(track.kf, homography)
            dt = t - track.t if t > track.t else self.frame_interval
            kalman.predict(track.kf, dt, kp)
            track.t = t
        assigned = self._associate(measurements)
        used = set()
        for ti, mi in assigned:
            track, m = self.tracks[ti], measurements[mi]
            used.add(mi)
            self._update(track, m)
            track.misses = 0
            track.box = m.box
            track.updated_by = m.sources
            track.border_gap = min(track.border_gap, m.border_gap)
            w = self.params.evidence_memory
            track.evidence = w * track.evidence + (1 - w) * m.evidence
            for bit in (TBD, DIFF):
                if m.sources & bit:
                    track.hits[bit] += 1
            self._confirm(track)
        updated = {ti for ti, _ in assigned}
        for ti, track in enumerate(self.tracks):
            if ti not in updated:
                track.misses += 1
                track.updated_by = 0
        self.tracks = [tr for tr in self.tracks if tr.misses <= self.params.max_misses]
        for mi, m in enumerate(measurements):
            if mi in used or len(self.tracks) >= self.params.max_tracks:
                continue
            track = Track(kalman.new_filter(m.x, m.y, m.size, kp), m.box, m.evidence, t)
            track.updated_by = m.sources
            track.border_gap = m.border_gap
            for bit in (TBD, DIFF):
                if m.sources & bit:
                    track.hits[bit] += 1
            self._confirm(track)
            self.tracks.append(track)
        return [self._report(tr) for tr in self.tracks if tr.confirmed and tr.misses == 0]

    def _associate(self, measurements: list[Measurement]) -> list[tuple[int, int]]:
        if not self.tracks or not measurements:
            return []
        z = np.array([[m.x, m.y, m.size] for m in measurements])
        cost = np.stack(
            [kalman.innovation_distance(tr.kf, z, self.kalman_params) for tr in self.tracks]
        )
        cost = np.where(cost <= self.gate, cost, _FORBIDDEN)
        rows, cols = linear_sum_assignment(cost)
        return [(int(r), int(c)) for r, c in zip(rows, cols) if cost[r, c] < _FORBIDDEN]

    def _update(self, track: Track, m: Measurement) -> None:
        """The filter's update, its size gated (`TrackParams.size_restart_after`)."""
        kp = self.kalman_params
        use_size = kalman.size_innovation(track.kf, m.size, kp) <= self.size_gate
        if use_size:
            track.size_rejections = 0
            track.size_updates += 1
        else:
            track.size_rejections += 1
            if track.size_rejections >= self.params.size_restart_after:
                kalman.restart_size(track.kf, m.size, kp)
                track.size_rejections, track.size_updates = 0, 1
        kalman.update(track.kf, m.x, m.y, m.size, kp, use_size=use_size)

    def _confirm(self, track: Track) -> None:
        if track.confirmed:
            return
        p = self.params
        mask = (TBD if track.hits[TBD] >= p.tbd_hits else 0) | (
            DIFF if track.hits[DIFF] >= p.diff_hits else 0
        )
        if mask:
            track.source = source_name(mask)
            track.id = track_id(self.n_confirmed, track.source)
            self.n_confirmed += 1

    def _report(self, track: Track) -> Report:
        p = self.params
        grow = kalman.significant_looming(track.kf, p.looming_sigmas)
        if not p.looming_at_border and track.border_gap <= p.looming_border_px:
            grow = 0.0  # a border-cut silhouette's size is not the object's
        if track.size_updates < p.looming_min_size_updates:
            grow = 0.0
        assert track.id is not None and track.source is not None
        return Report(
            box=track.box,
            score=track.evidence + p.looming_gain * grow,
            track=track.id,
            source=track.source,
            looming_score=p.looming_gain * grow,
            looming=kalman.looming(track.kf),
            time_to_contact=kalman.time_to_contact(track.kf),
            updated_by=source_name(track.updated_by),
        )
