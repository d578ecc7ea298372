"""Threat selection and track management: from weighted particles to detections.

Stage 3 of `pf-saa` (see ``README.md`` beside this file). "The selection of
high-likelihood particles to represent objects posing a collision risk": after the
particle filter's update, a candidate whose existence probability (the weight its
nearby, high-likelihood particles take from it) reaches the extraction threshold is
an object. Its particles carry a label (the object hypothesis they descend from),
and the label holding most of that weight names the object. An object becomes a
detection once it has been extracted in ``confirm_frames`` frames (with gaps of at
most ``max_coast_frames``), and then keeps one track id for as long as it lives:

- supported frame: the box is the union of the boxes of the candidates it
  explains (one, unless the frame difference split the object), the score the
  largest existence probability among them. A frame difference shows a moving
  object where it is and where it was a frame earlier, so its box is the union of
  both; with ``trim_motion`` the trailing part (the track's velocity times one
  frame, at most half the box) is cut off, leaving the object's current extent;
- coasting (no candidate this frame, for at most ``report_coast_frames``): the last
  box size, centred on the weighted mean of the label's particles (which follow
  the camera's motion and the object's velocity), the score the label's weight;
- after more than ``max_coast_frames`` frames without a candidate, or when the
  label has lost all its particles, the track expires and its particles are
  removed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from detectors.base import Detection
from detectors.pfsaa.candidates import Candidates
from detectors.pfsaa.particles import ParticleSet, label_summary
from plumbing.params import param, search, validate


@dataclass(frozen=True)
class TrackParams:
    """Parameters of track management.

    Attributes
    ----------
    confirm_frames : int
        Frames in which an object must be extracted before it is reported ("k").
        3: together with the birth frame, an object is seen in four frames (a
        quarter of a second at 15 fps) before it is reported; clutter from the
        frame difference rarely repeats at a consistent place for that long.
    max_coast_frames : int
        Frames without a candidate after which a track expires. 5 (a third of a
        second at 15 fps) bridges short misses of the frame difference, which would
        otherwise fragment one object into several track ids.
    report_coast_frames : int
        While coasting, the track is still reported (at its predicted position) for
        this many frames. 2: the object is most likely still there, and the
        predicted box stays close for a couple of frames; must not exceed
        `max_coast_frames`.
    trim_motion : bool
        Cut the trailing part of the difference box (see the module docstring).
        True: the truth box is where the object is now; for a target moving by a
        sizeable part of its length per frame the untrimmed box is markedly larger.
    max_overlap : float
        A detection of which more than this fraction lies inside a larger
        detection is dropped (`suppress_contained`). 0.5: a wing tip's track
        inside the aircraft's silhouette is the same object, while two aircraft
        side by side overlap far less.
    """

    confirm_frames: int = param(3, integer=True, ge=1, search=search(1, 6))
    max_coast_frames: int = param(5, integer=True, ge=0)
    report_coast_frames: int = param(2, integer=True, ge=0)
    trim_motion: bool = True
    max_overlap: float = param(0.5, gt=0, le=1)

    def __post_init__(self) -> None:
        validate(
            self,
            [
                (
                    "report_coast_frames",
                    lambda: self.report_coast_frames <= self.max_coast_frames,
                    f"<= max_coast_frames = {self.max_coast_frames}",
                )
            ],
        )


def dominant_labels(
    labels: np.ndarray, contributions: np.ndarray, columns: np.ndarray
) -> np.ndarray:
    """For each candidate in ``columns``, the label whose particles take most of its
    weight (ties: the smallest label).

    Parameters
    ----------
    labels : (n,) ndarray of int64
        Particle labels.
    contributions : (n, M) ndarray
        Weight each particle takes from each candidate (`particles.UpdateResult`).
    columns : (K,) ndarray of int
        Candidates to label.

    Returns
    -------
    (K,) ndarray of int64
    """
    columns = np.asarray(columns, dtype=np.intp)
    if len(columns) == 0:
        return np.zeros(0, np.int64)
    unique, inverse = np.unique(labels, return_inverse=True)
    k = len(columns)
    # Label-by-candidate weight table in one bincount over (label, candidate) pairs.
    pairs = (inverse[:, None] * k + np.arange(k)[None, :]).ravel()
    table = np.bincount(pairs, weights=contributions[:, columns].ravel(), minlength=len(unique) * k)
    return unique[np.argmax(table.reshape(len(unique), k), axis=0)]


def consolidate_labels(
    particles: ParticleSet,
    contributions: np.ndarray,
    columns: np.ndarray,
    owners: np.ndarray,
) -> ParticleSet:
    """Give the particles that mostly support an extracted candidate its owner label.

    A particle takes the label ``owners[k]`` when candidate ``columns[k]`` is the one
    it takes most weight from and that weight is more than half its updated weight.
    Particles born around the same object in successive frames so join its track
    instead of founding duplicates.
    """
    columns = np.asarray(columns, dtype=np.intp)
    if len(columns) == 0 or len(particles) == 0:
        return particles
    own = contributions[:, columns]
    best = np.argmax(own, axis=1)
    share = own[np.arange(len(particles)), best]
    mine = share > 0.5 * particles.weight
    if not mine.any():
        return particles
    label = particles.label.copy()
    label[mine] = owners[best[mine]]
    return replace(particles, label=label)


@dataclass
class _Track:
    hits: int = 0
    misses: int = 0
    track_id: int | None = None
    size: tuple[float, float] = (1.0, 1.0)


def trim_trailing(box: tuple[float, float, float, float], velocity: np.ndarray) -> tuple:
    """Cut from a frame-difference ``box`` the part the object left during the last
    frame.

    The difference of an object displaced by ``d`` covers ``[a0 + min(d, 0),
    a1 + max(d, 0)]`` per axis, where ``[a0, a1]`` was its previous extent; its
    current extent is ``[a0 + d, a1 + d]``. The cut is at most half the box per axis.

    Parameters
    ----------
    box : (x0, y0, x1, y1)
    velocity : (2,) ndarray
        Displacement per frame ``(dx, dy)``, px.
    """
    x0, y0, x1, y1 = box
    out = [x0, y0, x1, y1]
    for axis, (lo, hi) in enumerate(((x0, x1), (y0, y1))):
        half = (hi - lo) / 2.0
        d = float(np.clip(velocity[axis], -half, half))
        if d > 0:
            out[axis] = lo + d
        else:
            out[axis + 2] = hi + d
    return tuple(out)


def suppress_contained(detections: list[Detection], max_overlap: float) -> list[Detection]:
    """Drop every detection lying mostly inside a larger one.

    Two tracks on one object (the silhouette of an aircraft and a fragment of its
    difference that found no silhouette, a wing tip) are one report: a detection
    of which more than ``max_overlap`` of the area lies inside a larger
    detection's box is dropped (non-maximum suppression by containment, larger
    boxes first).

    Parameters
    ----------
    detections : list of Detection
    max_overlap : float
        In (0, 1]; 1 keeps all but exact duplicates inside larger boxes.

    Returns
    -------
    list of Detection
        The kept ones, in their order.
    """
    if len(detections) < 2:
        return detections
    boxes = np.array([(d.x0, d.y0, d.x1, d.y1) for d in detections])
    area = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
    kept: list[int] = []
    for i in np.argsort(-area, kind="stable"):
        ix = np.minimum(boxes[kept, 2], boxes[i, 2]) - np.maximum(boxes[kept, 0], boxes[i, 0])
        iy = np.minimum(boxes[kept, 3], boxes[i, 3]) - np.maximum(boxes[kept, 1], boxes[i, 1])
        inside = np.clip(ix, 0, None) * np.clip(iy, 0, None)
        if not kept or inside.max() <= max_overlap * area[i]:
            kept.append(int(i))
    return [detections[i] for i in sorted(kept)]


def _clipped(cx: float, cy: float, w: float, h: float, width: int, height: int) -> tuple | None:
    x0, y0 = max(cx - w / 2, 0.0), max(cy - h / 2, 0.0)
    x1, y1 = min(cx + w / 2, float(width)), min(cy + h / 2, float(height))
    if x1 <= x0 or y1 <= y0:
        return None
    return (x0, y0, x1, y1)


class TrackManager:
    """Confirms, reports and expires the object hypotheses (labels) of the filter.

    Parameters
    ----------
    params : TrackParams
    """

    def __init__(self, params: TrackParams) -> None:
        self.params = params
        self._tracks: dict[int, _Track] = {}
        self._next_id = 1

    @property
    def labels(self) -> list[int]:
        """Labels currently tracked (tentative or confirmed), ascending."""
        return sorted(self._tracks)

    def track_id(self, label: int) -> int | None:
        """Public track id of ``label`` (None while tentative or unknown)."""
        track = self._tracks.get(label)
        return None if track is None else track.track_id

    def step(
        self,
        particles: ParticleSet,
        candidates: Candidates,
        columns: np.ndarray,
        owners: np.ndarray,
        existence: np.ndarray,
        image_size: tuple[int, int],
    ) -> tuple[list[Detection], list[int]]:
        """Advance every track by one frame.

        Parameters
        ----------
        particles : ParticleSet
            The updated particles (labels consolidated).
        candidates : Candidates
            This frame's candidates.
        columns : (K,) ndarray of int
            The extracted candidates.
        owners : (K,) ndarray of int64
            Their labels (`dominant_labels`).
        existence : (M,) ndarray
            Existence probability of every candidate.
        image_size : (int, int)
            ``(width, height)``.

        Returns
        -------
        detections : list of Detection
            Confirmed tracks, by ascending track id.
        expired : list of int
            Labels whose tracks expired this frame (their particles should go).
        """
        width, height = image_size
        p = self.params
        summary = label_summary(particles)
        present = summary.index()
        reported: list[tuple[int, Detection]] = []
        supported = sorted(set(np.asarray(owners).tolist()))
        for label in supported:
            mine = np.asarray(columns)[np.asarray(owners) == label]
            boxes = candidates.boxes[mine]
            box = (
                float(boxes[:, 0].min()),
                float(boxes[:, 1].min()),
                float(boxes[:, 2].max()),
                float(boxes[:, 3].max()),
            )
            # A silhouette is already where the object is now: nothing trails.
            if p.trim_motion and label in present and not candidates.grown[mine].any():
                box = trim_trailing(box, summary.velocity[present[label]])
            track = self._tracks.setdefault(label, _Track())
            track.hits += 1
            track.misses = 0
            track.size = (box[2] - box[0], box[3] - box[1])
            if track.track_id is None and track.hits >= p.confirm_frames:
                track.track_id = self._next_id
                self._next_id += 1
            if track.track_id is not None:
                score = float(np.max(existence[mine]))
                reported.append(
                    (track.track_id, Detection(*box, score=score, track=track.track_id))
                )
        expired = []
        for label in sorted(set(self._tracks) - set(supported)):
            track = self._tracks[label]
            track.misses += 1
            if track.misses > p.max_coast_frames or label not in present:
                expired.append(label)
                del self._tracks[label]
                continue
            if track.track_id is None or track.misses > p.report_coast_frames:
                continue
            i = present[label]
            cx, cy = summary.position[i]
            box = _clipped(float(cx), float(cy), *track.size, width, height)
            if box is not None:
                score = float(min(1.0, summary.mass[i]))
                reported.append(
                    (track.track_id, Detection(*box, score=score, track=track.track_id))
                )
        reported.sort(key=lambda item: item[0])
        return suppress_contained([det for _, det in reported], p.max_overlap), expired
