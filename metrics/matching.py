"""Matching detections to targets, frame by frame, one-to-one (Hungarian).

Two named rules decide which (target, detection) pairs *may* match; the
assignment then picks, in each frame, the largest set of one-to-one matches
(`scipy.optimize.linear_sum_assignment`), ties broken by the higher IoU. Every
report states the rule it used (`MatchParams.describe`).

``paper``
    A detection hits a target when the target's centre lies inside the detection
    box and the box is not absurdly larger than the target: its area is at most
    ``max_area_ratio`` times the target's (the target's area taken as at least
    ``min_area_px``). The reference paper (Vera-Yanez et al. 2024, Sec. 4.2) counts
    a detection that "correctly classifies a hit" without giving a geometric rule;
    centre-inside is the natural reading for boxes drawn around optical-flow
    clusters, and the area cap keeps a box that covers half the image from
    "detecting" everything in it.
``aot``
    The Airborne Object Tracking challenge's rule: extended IoU
    (`metrics.boxes.extended_iou`, boxes under ``min_area_px`` dilated to it,
    aspect kept) ``>= iou_match`` is a match; a detection left unmatched whose
    extended IoU with every target of the frame is ``< iou_no_match`` is a false
    positive; one in the band between is "don't care" (neither TP nor FP). The
    challenge does not penalise a second detection of an already matched target
    either (its scorer matches pairs, not one-to-one); so under ``aot`` only a
    detection far from every target is a false positive.

"Don't care" targets: a target whose longer side is below ``min_size_px``, whose
``visible`` fraction is below ``min_visible`` or (``paper`` rule, the paper's
counting convention) whose width is below ``min_target_px`` is neither required nor
forbidden. It is not counted (missing it is no FN); a detection that hits it and
is not matched to a counted target is ignored (neither TP nor FP), however many
such detections there are — like COCO's "crowd" regions.

Matching order, per frame: counted targets are matched first (maximum number of
matches, then maximum total IoU), so a detection that could serve a counted and a
don't-care target serves the counted one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pandas as pd
from scipy.optimize import linear_sum_assignment

from metrics import boxes as bx
from metrics.validation import (
    FrameIndex,
    validate_detections,
    validate_frames,
    validate_truth,
)
from plumbing.params import param, validate

RULES: tuple[str, ...] = ("paper", "aot")

#: Status of a detection after matching.
TP, FP, IGNORED = "tp", "fp", "ignored"


@dataclass(frozen=True)
class MatchParams:
    """How detections are matched to targets.

    Attributes
    ----------
    rule : {"paper", "aot"}
        The matching rule (module docstring). Default ``"paper"``: the reference
        paper's protocol is the one airprox reproduces.
    max_area_ratio : float
        ``paper`` only: a detection box may be at most this many times the
        target's area (the target's area floored at ``min_area_px``). Default 25,
        i.e. a box about 5x the target's width and height: it still points the
        pilot's eyes (or an avoidance manoeuvre) at the target, while a box large
        enough to contain a random point of a 640x480 image with more than about
        1 % probability (2500 px^2 for a small target) does not count. Optical-flow
        cluster boxes are typically 1.5-3x a small target's size, well inside this.
    min_area_px : float
        Areas below this (square pixels) are raised to it: under ``aot`` boxes are
        dilated to it (the challenge's 100 px); under ``paper`` it is the floor of
        the target area in the ``max_area_ratio`` test, so a 3x3 px target may be
        detected by a box of up to 2500 px^2 (a dense-flow window cannot localise
        better than about 10x10 px). Default 100.
    min_size_px : float
        Targets whose longer side is below this (pixels) are "don't care". Default 2:
        a target of one pixel cannot be told from noise by any detector.
    min_visible : float
        Targets with a smaller ``visible`` fraction (hidden by cloud or terrain)
        are "don't care". Default 0.5: mostly hidden targets are not required.
    min_target_px : float
        ``paper`` only: the paper's counting convention. Targets narrower than
        this (box width, pixels) are "don't care", so a frame whose only target
        is narrower is a true negative when nothing is detected. Default 0
        (every target counts). The paper "can detect obstacles as small as 32
        pixels wide ... Objects smaller than this size are not recognised"
        (section 4.1), and its Table 1 implies that it did not count distant
        intruders: solving each row for TN with TP = 1
        (`metrics.convention.solve_counts`) gives a median true-negative share of
        69 % of the head-on frames (32 % close-in, 36 % crossing). On the
        simulator's head-on clips (3 km to closest approach) 8 px gives 70 %,
        32 px 94 %; no value changes close-in (its clips start at 28 px) or
        crossing (59 % without a target in view already) below 24 px. So
        ``experiments/configs/paper.toml`` sets 8 (README, "What it
        finds": the paper's Table 1 implies it). The encounter (DAA) metrics of
        the report count every target.
    iou_match : float
        ``aot`` only: extended IoU at or above which a pair matches. Default 0.2
        (the challenge's ``is_match`` threshold).
    iou_no_match : float
        ``aot`` only: an unmatched detection whose extended IoU with every target is
        below this is a false positive. Default 0.02 (the challenge's ``is_no_match``).
    """

    rule: Literal["paper", "aot"] = param("paper", choices=RULES)
    max_area_ratio: float = param(25.0, gt=0, finite=True)
    min_area_px: float = param(100.0, gt=0, finite=True)
    min_size_px: float = param(2.0, ge=0, finite=True)
    min_visible: float = param(0.5, ge=0, le=1)
    min_target_px: float = param(0.0, ge=0, finite=True)
    iou_match: float = param(0.2, gt=0, le=1)
    iou_no_match: float = param(0.02, gt=0, le=1)

    def __post_init__(self) -> None:
        validate(
            self,
            [
                (
                    "min_target_px",
                    lambda: self.min_target_px == 0 or self.rule == "paper",
                    "0 unless rule = 'paper' (it is the paper's counting convention)",
                ),
                (
                    "iou_no_match",
                    lambda: self.iou_no_match <= self.iou_match,
                    f"<= iou_match ({self.iou_match!r})",
                ),
            ],
        )

    def describe(self) -> str:
        """One line stating the rule and its parameters, for reports."""
        common = (
            f"targets smaller than {self.min_size_px:g} px or less than "
            f"{self.min_visible:.0%} visible are don't care"
        )
        if self.min_target_px > 0:
            common += (
                f"; the paper's counting: targets narrower than {self.min_target_px:g} px "
                "are don't care (encounter metrics count every target)"
            )
        if self.rule == "paper":
            return (
                "paper rule: a detection hits a target when the target's centre is inside "
                f"the box and the box area is at most {self.max_area_ratio:g}x the target's "
                f"(target area at least {self.min_area_px:g} px^2); one-to-one Hungarian "
                f"matching per frame; {common}"
            )
        return (
            f"aot rule: extended IoU (boxes under {self.min_area_px:g} px^2 dilated) >= "
            f"{self.iou_match:g} matches, a detection below {self.iou_no_match:g} with every "
            f"target is a false positive, between is don't care; one-to-one Hungarian "
            f"matching per frame; {common}"
        )


@dataclass(frozen=True)
class Prepared:
    """Validated tables with the frame row of every truth and detection row."""

    frames: pd.DataFrame
    index: FrameIndex
    truth: pd.DataFrame
    truth_fid: np.ndarray
    detections: pd.DataFrame
    det_fid: np.ndarray
    detectors: tuple[str, ...]


def prepare(
    truth: pd.DataFrame,
    detections: pd.DataFrame,
    frames: pd.DataFrame,
    detectors: list[str] | tuple[str, ...] | None = None,
    score_threshold: float | None = None,
) -> Prepared:
    """Validate the three tables and drop detections scoring below ``score_threshold``."""
    frames_v, index = validate_frames(frames)
    truth_v, truth_fid = validate_truth(truth, frames_v, index)
    det_v, det_fid, chosen = validate_detections(detections, index, detectors)
    if score_threshold is not None:
        if not math.isfinite(score_threshold):
            raise ValueError(f"score_threshold must be a finite number, got {score_threshold}")
        keep = det_v["score"].to_numpy() >= score_threshold
        det_v = det_v[keep].reset_index(drop=True)
        det_fid = det_fid[keep]
    return Prepared(frames_v, index, truth_v, truth_fid, det_v, det_fid, chosen)


def counted_targets(truth: pd.DataFrame, params: MatchParams) -> np.ndarray:
    """Which truth rows count (are not "don't care"), shape ``(n,)`` bool."""
    b = truth[["x0", "y0", "x1", "y1"]].to_numpy(dtype=float).reshape(-1, 4)
    counted = (bx.longer_side(b) >= params.min_size_px) & (
        truth["visible"].to_numpy(dtype=float) >= params.min_visible
    )
    if params.min_target_px > 0:
        counted &= (b[:, 2] - b[:, 0]) >= params.min_target_px
    return counted


def frame_pairs(target_fid: np.ndarray, det_fid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every (target, detection) pair that shares a frame.

    Parameters
    ----------
    target_fid : numpy.ndarray of int64, shape (T,)
        Frame row of each target, sorted ascending.
    det_fid : numpy.ndarray of int64, shape (D,)
        Frame row of each detection (any order).

    Returns
    -------
    pair_t, pair_d : numpy.ndarray of int64, shape (P,)
        Target and detection index of each pair, grouped by detection.
    """
    start = np.searchsorted(target_fid, det_fid, side="left")
    stop = np.searchsorted(target_fid, det_fid, side="right")
    n = stop - start
    pair_d = np.repeat(np.arange(len(det_fid), dtype=np.int64), n)
    offset = np.arange(len(pair_d), dtype=np.int64) - np.repeat(np.cumsum(n) - n, n)
    pair_t = start[pair_d] + offset
    return pair_t.astype(np.int64), pair_d


@dataclass(frozen=True)
class Pairs:
    """Candidate pairs of one detector's detections with the targets of their frame."""

    t: np.ndarray  # target index, int64 (P,)
    d: np.ndarray  # detection index, int64 (P,)
    fid: np.ndarray  # frame row, int64 (P,)
    valid: np.ndarray  # may match, bool (P,)
    near: np.ndarray  # aot: extended IoU >= iou_no_match, bool (P,)
    quality: np.ndarray  # IoU (paper) or extended IoU (aot), float (P,)


def candidate_pairs(
    target_boxes: np.ndarray,
    target_fid: np.ndarray,
    det_boxes: np.ndarray,
    det_fid: np.ndarray,
    params: MatchParams,
) -> Pairs:
    """All same-frame (target, detection) pairs and whether the rule lets them match."""
    pt, pd_ = frame_pairs(target_fid, det_fid)
    tb, db = target_boxes[pt], det_boxes[pd_]
    if params.rule == "paper":
        quality = bx.iou(tb, db)
        floor = np.maximum(bx.areas(tb), params.min_area_px)
        valid = bx.centre_inside(tb, db) & (bx.areas(db) <= params.max_area_ratio * floor)
        near = valid
    else:
        quality = bx.extended_iou(tb, db, params.min_area_px)
        valid = quality >= params.iou_match
        near = quality >= params.iou_no_match
    return Pairs(pt, pd_, target_fid[pt], valid, near, quality)


def assign(
    pair_t: np.ndarray,
    pair_d: np.ndarray,
    pair_fid: np.ndarray,
    quality: np.ndarray,
    n_targets: int,
    n_detections: int,
) -> np.ndarray:
    """One-to-one assignment per frame: which of the given admissible pairs are matched.

    Maximises the number of matches, then the total ``quality`` (so ties in the
    number of matches go to the better-overlapping pairs). Frames where no target
    and no detection takes part in two admissible pairs are matched directly (the
    pairs are the assignment); only frames with a conflict go to
    `scipy.optimize.linear_sum_assignment`.

    Parameters
    ----------
    pair_t, pair_d, pair_fid : numpy.ndarray of int64, shape (P,)
        Target, detection and frame of each admissible pair.
    quality : numpy.ndarray of float, shape (P,)
        In [0, 1]; the tie-breaker.
    n_targets, n_detections : int
        Sizes of the index spaces of ``pair_t`` and ``pair_d``.

    Returns
    -------
    numpy.ndarray of bool, shape (P,)
    """
    matched = np.zeros(len(pair_t), dtype=bool)
    if len(pair_t) == 0:
        return matched
    per_t = np.bincount(pair_t, minlength=n_targets)
    per_d = np.bincount(pair_d, minlength=n_detections)
    conflict = (per_t[pair_t] > 1) | (per_d[pair_d] > 1)
    conflict_frames = np.unique(pair_fid[conflict])
    in_conflict = np.isin(pair_fid, conflict_frames)
    matched[~in_conflict] = True
    idx = np.flatnonzero(in_conflict)
    if len(idx) == 0:
        return matched
    idx = idx[np.argsort(pair_fid[idx], kind="stable")]
    bounds = np.flatnonzero(np.diff(pair_fid[idx])) + 1
    for group in np.split(idx, bounds):
        rows, r = np.unique(pair_t[group], return_inverse=True)
        cols, c = np.unique(pair_d[group], return_inverse=True)
        # Lexicographic objective in one linear assignment: each match is worth 1,
        # plus its quality scaled so that all qualities together stay below 1.
        eps = 0.5 / min(len(rows), len(cols))
        weight = np.zeros((len(rows), len(cols)))
        weight[r, c] = 1.0 + eps * quality[group]
        which = np.full((len(rows), len(cols)), -1, dtype=np.int64)
        which[r, c] = group
        ri, ci = linear_sum_assignment(weight, maximize=True)
        chosen = which[ri, ci]
        matched[chosen[chosen >= 0]] = True
    return matched


@dataclass(frozen=True)
class DetectorMatch:
    """Matching outcome of one detector, aligned with the prepared tables.

    Attributes
    ----------
    status : numpy.ndarray of str, shape (D,)
        ``"tp"``, ``"fp"`` or ``"ignored"`` per detection of this detector.
    det_target : numpy.ndarray of int64, shape (D,)
        Matched target index (row of the prepared truth table) or -1.
    target_hit : numpy.ndarray of bool, shape (T,)
        Whether each truth row was hit: a counted target matched one-to-one, a
        don't-care target hit by a detection not matched elsewhere.
    target_det : numpy.ndarray of int64, shape (T,)
        Detection index (row of this detector's detections) matched to each
        counted target, or -1.
    """

    status: np.ndarray
    det_target: np.ndarray
    target_hit: np.ndarray
    target_det: np.ndarray


def match_detector(
    pairs: Pairs, counted: np.ndarray, n_detections: int, params: MatchParams, keep: np.ndarray
) -> DetectorMatch:
    """Match one detector's detections (those with ``keep``) to the targets."""
    n_targets = len(counted)
    use = pairs.valid & keep[pairs.d]
    admissible = use & counted[pairs.t]
    sel = np.flatnonzero(admissible)
    m = assign(
        pairs.t[sel], pairs.d[sel], pairs.fid[sel], pairs.quality[sel], n_targets, n_detections
    )
    mt, md = pairs.t[sel[m]], pairs.d[sel[m]]
    det_target = np.full(n_detections, -1, dtype=np.int64)
    det_target[md] = mt
    target_det = np.full(n_targets, -1, dtype=np.int64)
    target_det[mt] = md
    is_tp = det_target >= 0
    # Excused (ignored) detections: under `paper` those on a don't-care target, under
    # `aot` those with extended IoU >= iou_no_match with any target.
    soft = use & ~counted[pairs.t] if params.rule == "paper" else pairs.near & keep[pairs.d]
    excused = np.zeros(n_detections, dtype=bool)
    excused[pairs.d[soft]] = True
    status = np.where(is_tp, TP, np.where(excused, IGNORED, FP))
    status[~keep] = ""
    target_hit = target_det >= 0
    dont_care_hits = use & ~counted[pairs.t] & ~is_tp[pairs.d]
    target_hit[pairs.t[dont_care_hits]] = True
    return DetectorMatch(status, det_target, target_hit, target_det)


def take_or_na(values: np.ndarray, index: np.ndarray) -> pd.arrays.IntegerArray:
    """``values[index]`` as nullable Int64, NA where ``index`` is -1."""
    out = np.zeros(len(index), dtype=np.int64)
    ok = index >= 0
    out[ok] = values[index[ok]]
    return pd.arrays.IntegerArray(out, ~ok)


@dataclass(frozen=True)
class MatchResult:
    """Everything matching found, for counting and for the encounter metrics.

    Attributes
    ----------
    params : MatchParams
    score_threshold : float or None
        Detections scoring below it were dropped before matching.
    detectors : tuple of str
    frames : pandas.DataFrame
        The validated frames table (``sequence, frame, t``), sorted.
    targets : pandas.DataFrame
        One row per detector and truth row: ``detector, sequence, frame, t, target,
        range_m, visible, ttc_s, collision, size_px`` (longer side), ``counted``
        (bool: not don't care), ``hit`` (bool), ``detection`` (Int64 row of
        `detections` matched to it, counted targets only).
    detections : pandas.DataFrame
        The validated detections (after the score threshold) with ``status``
        (``"tp"``, ``"fp"``, ``"ignored"``) and ``target`` (Int64 id of the matched
        target).
    """

    params: MatchParams
    score_threshold: float | None
    detectors: tuple[str, ...]
    frames: pd.DataFrame
    targets: pd.DataFrame
    detections: pd.DataFrame


def match(
    truth: pd.DataFrame,
    detections: pd.DataFrame,
    frames: pd.DataFrame,
    params: MatchParams | None = None,
    score_threshold: float | None = None,
    detectors: list[str] | tuple[str, ...] | None = None,
) -> MatchResult:
    """Match every detector's detections to the truth, frame by frame.

    Parameters
    ----------
    truth, detections, frames : pandas.DataFrame
        The tables of `metrics.validation` (checked here).
    params : MatchParams, optional
        Default ``MatchParams()`` (the ``paper`` rule).
    score_threshold : float, optional
        Keep only detections with ``score >= score_threshold``.
    detectors : list of str, optional
        Detectors to score; one absent from ``detections`` is scored as silent.

    Returns
    -------
    MatchResult
    """
    params = params or MatchParams()
    prep = prepare(truth, detections, frames, detectors, score_threshold)
    return match_prepared(prep, params, score_threshold)


def match_prepared(
    prep: Prepared, params: MatchParams, score_threshold: float | None
) -> MatchResult:
    """`match` on already validated tables."""
    truth = prep.truth
    tboxes = truth[["x0", "y0", "x1", "y1"]].to_numpy(dtype=float).reshape(-1, 4)
    counted = counted_targets(truth, params)
    det_names = prep.detections["detector"].to_numpy()
    all_boxes = prep.detections[["x0", "y0", "x1", "y1"]].to_numpy(dtype=float).reshape(-1, 4)
    status = np.full(len(prep.detections), "", dtype=object)
    det_target = np.full(len(prep.detections), -1, dtype=np.int64)
    target_parts = []
    for name in prep.detectors:
        rows = np.flatnonzero(det_names == name)
        pairs = candidate_pairs(tboxes, prep.truth_fid, all_boxes[rows], prep.det_fid[rows], params)
        dm = match_detector(pairs, counted, len(rows), params, np.ones(len(rows), dtype=bool))
        status[rows] = dm.status
        det_target[rows] = dm.det_target
        detection = take_or_na(rows, dm.target_det)
        target_parts.append(
            truth.drop(columns=["x0", "y0", "x1", "y1"]).assign(
                size_px=bx.longer_side(tboxes),
                counted=counted,
                hit=dm.target_hit,
                detection=detection,
            )
        )
    if target_parts:
        targets = pd.concat(
            [p.assign(detector=n) for p, n in zip(target_parts, prep.detectors)], ignore_index=True
        )
    else:
        targets = (
            truth.drop(columns=["x0", "y0", "x1", "y1"])
            .iloc[:0]
            .assign(size_px=[], counted=[], hit=[], detection=pd.array([], dtype="Int64"))
        )
        targets = targets.assign(detector=pd.Series([], dtype=object))
    targets = targets[["detector", *[c for c in targets.columns if c != "detector"]]]
    matched_target = take_or_na(truth["target"].to_numpy(), det_target)
    dets = prep.detections.assign(status=status, target=matched_target)
    return MatchResult(params, score_threshold, prep.detectors, prep.frames, targets, dets)
