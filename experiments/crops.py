"""Small image crops kept at job time, for the report's galleries.

A report never renders or decodes footage again, yet its galleries show what
the detectors saw: the false alarms they scored highest and the targets they
missed. So each job keeps, while the frames stream by, a few crops:

- per detector, the highest-scoring detections that cannot hit a target of their
  frame under the paper rule (the report checks each against the experiment's
  own rule and keeps only the false alarms), at most one
  per cell of a ``cell_px`` grid — a false alarm that repeats at one place over a
  hundred frames takes one slot, not the whole gallery — and at most ``per_sequence``
  of them;
- per target, one crop at the frame where it looks largest (while at least half
  visible where possible), for the gallery of misses.

A crop is a square window around the box, ``2 x`` its longer side plus a margin,
at least `MIN_WINDOW_PX` and at most `MAX_WINDOW_PX` wide (a larger window is
shrunk to it), stored as JPEG; about 2-4 kB each, so the crops of the full
paper grid take a few MB. Everything is chosen deterministically (score, then
frame, then position), so the same run stores the same bytes.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import pandas as pd

from metrics.matching import MatchParams, candidate_pairs
from plumbing.params import param, validate
from plumbing.schema import CROP_COLUMNS

__all__ = ["CROP_COLUMNS", "FalseAlarmCrops", "crops_frame", "target_crops"]

MIN_WINDOW_PX = 32
MAX_WINDOW_PX = 160
JPEG_QUALITY = 90


@dataclass(frozen=True)
class CropParams:
    """How many false-alarm crops a job keeps.

    Attributes
    ----------
    per_sequence : int
        False-alarm crops kept per detector and sequence. Default 6: the report's
        gallery shows the 12 highest over all sequences, and a detector's worst
        false alarms are rarely all in one sequence.
    cell_px : int
        Side of the grid cells (px) of which each keeps its best false alarm only.
    """

    per_sequence: int = param(6, integer=True, ge=0)
    cell_px: int = param(32, integer=True, ge=1)

    def __post_init__(self) -> None:
        validate(self)


def window(box: np.ndarray, width: int, height: int) -> tuple[int, int, int]:
    """The square crop window ``(x, y, side)`` around ``box`` (x0, y0, x1, y1), inside
    a ``width`` x ``height`` image (shifted, not cut, at the borders)."""
    x0, y0, x1, y1 = (float(v) for v in box)
    side = int(np.clip(2 * max(x1 - x0, y1 - y0) + 16, MIN_WINDOW_PX, MAX_WINDOW_PX * 4))
    side = min(side, width, height)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    x = int(np.clip(round(cx - side / 2), 0, width - side))
    y = int(np.clip(round(cy - side / 2), 0, height - side))
    return x, y, side


def crop_jpeg(image: np.ndarray, x: int, y: int, side: int) -> bytes:
    """The ``side``-px square at ``(x, y)`` of ``image`` as JPEG, shrunk to at most
    `MAX_WINDOW_PX`."""
    patch = image[y : y + side, x : x + side]
    if side > MAX_WINDOW_PX:
        patch = cv2.resize(patch, (MAX_WINDOW_PX, MAX_WINDOW_PX), interpolation=cv2.INTER_AREA)
    ok, buffer = cv2.imencode(".jpg", patch, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    if not ok:
        raise ValueError("could not encode a crop as JPEG")
    return buffer.tobytes()


def _row(
    detector: str,
    sequence: str,
    frame: int,
    kind: str,
    target: object,
    score: float,
    box: np.ndarray,
    image: np.ndarray,
) -> dict:
    """One crops-table row: the crop window around ``box`` (x0, y0, x1, y1) in
    ``image`` (H x W x 3 BGR), with what it shows."""
    height, width = image.shape[:2]
    x, y, side = window(box, width, height)
    return {
        "detector": detector,
        "sequence": sequence,
        "frame": int(frame),
        "kind": kind,
        "target": target,
        "score": float(score),
        "x0": float(box[0]),
        "y0": float(box[1]),
        "x1": float(box[2]),
        "y1": float(box[3]),
        "window_x": x,
        "window_y": y,
        "window_px": side,
        "jpeg": crop_jpeg(image, x, y, side),
    }


def crops_frame(rows: list[dict]) -> pd.DataFrame:
    """Rows of `_row` as a crops table (typed, possibly empty)."""
    frame = pd.DataFrame(rows, columns=list(CROP_COLUMNS))
    types = {c: t for c, t in CROP_COLUMNS.items() if t != "bytes"}
    frame = frame.astype(types)
    frame["jpeg"] = frame["jpeg"].astype(object)
    return frame


class FalseAlarmCrops:
    """Keeps the best false-alarm crops of one detector on one sequence.

    Parameters
    ----------
    detector, sequence : str
    params : CropParams
    """

    def __init__(self, detector: str, sequence: str, params: CropParams | None = None) -> None:
        self.detector, self.sequence = detector, sequence
        self.params = params or CropParams()
        self.best: dict[tuple[int, int], tuple[float, int, dict]] = {}

    def add(self, frame_index: int, image: np.ndarray, boxes: np.ndarray, scores: np.ndarray,
            truth_boxes: np.ndarray) -> None:  # fmt: skip
        """Consider this frame's detections (``boxes`` (D, 4), ``scores`` (D,)) given
        its truth boxes (T, 4): candidates are those that could hit no target under
        the paper rule's defaults (no target centre inside, or the box over
        ``max_area_ratio`` times the target). The report keeps only those its
        matching rule really counts as false alarms."""
        if not len(boxes):
            return
        # The matching rule's own pair test (paper rule, default parameters), all
        # boxes being of one frame.
        one_frame_t = np.zeros(len(truth_boxes), np.int64)
        one_frame_d = np.zeros(len(boxes), np.int64)
        pairs = candidate_pairs(truth_boxes, one_frame_t, boxes, one_frame_d, MatchParams())
        free = np.ones(len(boxes), dtype=bool)
        free[pairs.d[pairs.valid]] = False
        cell = self.params.cell_px
        for i in np.flatnonzero(free):
            box = boxes[i]
            key = (int((box[0] + box[2]) / 2 // cell), int((box[1] + box[3]) / 2 // cell))
            old = self.best.get(key)
            # Higher score wins; on a tie the earlier frame stays.
            if old is None or scores[i] > old[0]:
                row = _row(self.detector, self.sequence, frame_index, "false_alarm", pd.NA,
                           scores[i], box, image)  # fmt: skip
                self.best[key] = (float(scores[i]), frame_index, row)

    def table(self) -> pd.DataFrame:
        """The kept crops, best first (at most ``per_sequence``)."""
        ranked = sorted(self.best.items(), key=lambda kv: (-kv[1][0], kv[1][1], kv[0]))
        return crops_frame([entry[2] for _, entry in ranked[: self.params.per_sequence]])


def target_crop_frames(truth: pd.DataFrame) -> dict[int, list[int]]:
    """Frame -> truth row positions of the crop of each target: the frame where it
    looks largest while at least half visible (any frame if never)."""
    if not len(truth):
        return {}
    size = np.maximum(truth["x1"] - truth["x0"], truth["y1"] - truth["y0"]).to_numpy(float)
    half = truth["visible"].to_numpy(float) >= 0.5
    order = pd.DataFrame(
        {"target": truth["target"].to_numpy(), "half": half, "size": size,
         "frame": truth["frame"].to_numpy(), "pos": np.arange(len(truth))}
    ).sort_values(["target", "half", "size", "frame"], ascending=[True, False, False, True],
                  kind="stable")  # fmt: skip
    chosen = order.drop_duplicates("target")
    out: dict[int, list[int]] = {}
    for frame, pos in zip(chosen["frame"], chosen["pos"]):
        out.setdefault(int(frame), []).append(int(pos))
    return out


def target_crops(truth: pd.DataFrame, sequence: str, frame_index: int, image: np.ndarray,
                 positions: list[int]) -> list[dict]:  # fmt: skip
    """Crop rows of the truth rows at ``positions`` (all of frame ``frame_index``)."""
    rows = []
    for pos in positions:
        r = truth.iloc[pos]
        box = np.array([r["x0"], r["y0"], r["x1"], r["y1"]], dtype=float)
        rows.append(_row("", sequence, frame_index, "target", int(r["target"]), np.nan, box, image))
    return rows
