"""``python -m experiments clips [--config FILE] [--out DIR]``: per-clip characteristics.

For every labelled clip of a footage config (default: the Halmstad validation
clips, ``experiments/configs/halmstad-validation.toml``), one row of what a
detector is up against (`metrics.clips`): frames, label classes, the target's
width and height percentiles, the share of labelled frames with a target at least
3 / 8 / 16 / 32 px wide and the size of the object inside the (loose) box, the
target's image speed and its speed against the background, the camera's motion
(median background displacement between consecutive frames, from the homography
of `detectors.registration` fitted to corners away from the label boxes) and the
local background's texture around the box (sky or ground). Written to
``DIR/clips.csv`` and ``DIR/clips.md`` (default ``results/clips``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pandas as pd

from experiments.errors import CommandFailed, UsageError

DEFAULT_CONFIG = "experiments/configs/halmstad-validation.toml"

#: Columns of the Markdown table and their headers (the CSV has every column).
MARKDOWN_COLUMNS: dict[str, str] = {
    "clip": "clip",
    "frames": "frames",
    "classes": "label classes",
    "width_px": "box width p10 / p50 / p90 (px)",
    "height_px": "box height p10 / p50 / p90 (px)",
    "box_wide": "box ≥ 3 / 8 / 16 / 32 px wide",
    "object_px": "object w × h, p50 (px)",
    "object_wide": "object ≥ 3 / 8 / 16 / 32 px wide",
    "speed_px": "target image speed, median / p90 (px/frame)",
    "relative_px": "target against background, median / p90 (px/frame)",
    "box_change": "largest change in the box, p50 (gray levels)",
    "camera_px": "camera motion, median / p90 (px/frame)",
    "sky_share": "frames against sky",
    "textured": "frame textured (ground), median",
}


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    clips = subparsers.add_parser(
        "clips",
        help="per-clip characteristics of labelled footage (target size, speed, camera motion)",
        description=(
            "One row per labelled clip of a footage config: frames, label classes, the "
            "target's width and height percentiles, the share of frames with a target at "
            "least 3/8/16/32 px wide, its image speed, the camera's motion and whether the "
            "target is seen against sky or ground. Writes clips.csv and clips.md."
        ),
    )
    clips.add_argument(
        "--config", default=DEFAULT_CONFIG, metavar="FILE.toml", help=f"default {DEFAULT_CONFIG}"
    )
    clips.add_argument(
        "--out", type=Path, default=Path("results/clips"), metavar="DIR", help="default %(default)s"
    )
    clips.set_defaults(func=clips_command)


def _boxes(labels: pd.DataFrame) -> dict[int, np.ndarray]:
    """Frame index to its ``(N, 4)`` label boxes ``x0, y0, x1, y1``."""
    xyxy = labels[["x0", "y0", "x1", "y1"]].to_numpy(dtype=float)
    groups = pd.Series(np.arange(len(labels))).groupby(labels["frame"].to_numpy()).groups
    return {int(f): xyxy[np.asarray(idx)] for f, idx in groups.items()}


def _centres(xyxy: np.ndarray) -> np.ndarray:
    return 0.5 * (xyxy[:, :2] + xyxy[:, 2:])


def clip_characteristics(sequence: Any, params: Any = None) -> dict[str, Any]:
    """The characteristics row of one labelled footage sequence (module docstring).

    Parameters
    ----------
    sequence : datasets.video.FootageSequence
        A clip with ``load_labels`` (labels in `datasets.labels.LABEL_COLUMNS`).
    params : metrics.clips.ClipStatsParams, optional
        Percentiles, widths, the ring and the sky threshold.

    Raises
    ------
    ValueError
        The sequence has no labels.
    """
    from detectors.registration import estimate_homography, warp_previous
    from metrics.clips import (
        ClipStatsParams,
        background_texture,
        box_difference,
        centre_speeds,
        homography_displacement,
        object_extent,
        residual_speeds,
        size_summary,
        textured_share,
    )

    p = params if params is not None else ClipStatsParams()
    load = getattr(sequence, "load_labels", None)
    labels = load() if load is not None else None
    if labels is None:
        raise ValueError(f"sequence {sequence.id!r} has no label file: nothing to characterise")
    where = f"sequence {sequence.id!r}"
    row: dict[str, Any] = {"clip": sequence.id}
    boxes = _boxes(labels)
    camera: list[float] = []
    texture: list[float] = []
    objects: list[tuple[float, float]] = []
    residual: list[np.ndarray] = []
    change: list[float] = []
    textured: list[float] = []
    previous = None
    n_frames = 0
    for frame in sequence.frames():
        n_frames += 1
        gray = cv2.cvtColor(np.asarray(frame.image), cv2.COLOR_BGR2GRAY)
        here = boxes.get(frame.index)
        if previous is not None:
            # Corners on the target would measure the target, not the background.
            mask = np.full(gray.shape, 255, dtype=np.uint8)
            for x0, y0, x1, y1 in boxes.get(frame.index - 1, np.zeros((0, 4))):
                pad = p.ring_px
                mask[
                    max(0, int(y0 - pad)) : max(0, int(np.ceil(y1 + pad))),
                    max(0, int(x0 - pad)) : max(0, int(np.ceil(x1 + pad))),
                ] = 0
            reg = estimate_homography(previous, gray, mask=mask)
            if here is not None:
                # Registered where the registration holds, else as for a still camera.
                warped = (
                    previous if reg.homography is None else warp_previous(previous, reg.homography)
                )
                change.append(box_difference(gray, warped, here))
            if here is not None and frame.index - 1 in boxes:
                residual.append(
                    residual_speeds(
                        _centres(boxes[frame.index - 1]), _centres(here), reg.homography
                    )
                )
            camera.append(
                homography_displacement(reg.homography, gray.shape[1], gray.shape[0], p.grid)
            )
        if here is not None:
            texture.append(background_texture(gray, here, p.ring_px))
            # The widest object of the frame, as for the boxes' shares.
            extents = [object_extent(gray, tuple(b), p.ring_px, p.contrast) for b in here]
            objects.append(max(extents))
        textured.append(textured_share(gray, p.sky_texture))
        previous = gray
    if n_frames == 0:
        raise ValueError(f"{where}: no frame could be read")
    row["frames"] = n_frames
    row["classes"] = " ".join(sorted(set(labels["label"].astype(str).str.lower())))
    row.update(size_summary(labels, p, where))
    speeds = centre_speeds(labels, where)
    row["speed_median_px"] = float(np.median(speeds)) if len(speeds) else float("nan")
    row["speed_p90_px"] = float(np.percentile(speeds, 90)) if len(speeds) else float("nan")
    rel = np.concatenate(residual) if residual else np.zeros(0)
    rel = rel[np.isfinite(rel)]
    row["relative_speed_median_px"] = float(np.median(rel)) if len(rel) else float("nan")
    row["relative_speed_p90_px"] = float(np.percentile(rel, 90)) if len(rel) else float("nan")
    diff = np.asarray(change, dtype=float)
    diff = diff[np.isfinite(diff)]
    row["box_change_p50"] = float(np.median(diff)) if len(diff) else float("nan")
    cam = np.asarray(camera, dtype=float)
    found = cam[np.isfinite(cam)]
    row["camera_median_px"] = float(np.median(found)) if len(found) else float("nan")
    row["camera_p90_px"] = float(np.percentile(found, 90)) if len(found) else float("nan")
    row["registration_failed_share"] = float(np.mean(~np.isfinite(cam))) if len(cam) else 0.0
    tex = np.asarray(texture, dtype=float)
    tex = tex[np.isfinite(tex)]
    row["texture_median"] = float(np.median(tex)) if len(tex) else float("nan")
    row["sky_share"] = float(np.mean(tex < p.sky_texture)) if len(tex) else float("nan")
    obj = np.asarray(objects, dtype=float).reshape(-1, 2)
    row["object_width_p50"] = float(np.median(obj[:, 0])) if len(obj) else float("nan")
    row["object_height_p50"] = float(np.median(obj[:, 1])) if len(obj) else float("nan")
    for n in p.min_widths_px:
        row[f"object_wide_{n:g}"] = float(np.mean(obj[:, 0] >= n)) if len(obj) else float("nan")
    row["textured_share_median"] = float(np.median(textured))
    return row


def _percent(value: float) -> str:
    return "–" if not np.isfinite(value) else f"{100 * value:.0f} %"


def _num(value: float, digits: int = 1) -> str:
    return "–" if not np.isfinite(value) else f"{value:.{digits}f}"


#: The widths of the default `metrics.clips.ClipStatsParams`, as the columns name them.
WIDTHS = ("3", "8", "16", "32")


def markdown_table(table: pd.DataFrame) -> str:
    """The Markdown form of the characteristics table (`MARKDOWN_COLUMNS`; the
    default percentiles and widths of `metrics.clips.ClipStatsParams`)."""
    lines = [
        "| " + " | ".join(MARKDOWN_COLUMNS.values()) + " |",
        "| --- | ---: | --- | " + " | ".join(["---:"] * (len(MARKDOWN_COLUMNS) - 3)) + " |",
    ]
    for r in table.to_dict("records"):
        cells = [
            f"`{r['clip']}`",
            f"{int(r['frames'])}",
            str(r["classes"]),
            " / ".join(f"{r[f'width_p{q}']:.0f}" for q in ("10", "50", "90")),
            " / ".join(f"{r[f'height_p{q}']:.0f}" for q in ("10", "50", "90")),
            " / ".join(_percent(r[f"share_wide_{n}"]) for n in WIDTHS),
            f"{r['object_width_p50']:.0f} × {r['object_height_p50']:.0f}",
            " / ".join(_percent(r[f"object_wide_{n}"]) for n in WIDTHS),
            f"{_num(r['speed_median_px'])} / {_num(r['speed_p90_px'])}",
            f"{_num(r['relative_speed_median_px'])} / {_num(r['relative_speed_p90_px'])}",
            _num(r["box_change_p50"], 0),
            f"{_num(r['camera_median_px'], 2)} / {_num(r['camera_p90_px'], 2)}",
            _percent(r["sky_share"]),
            _percent(r["textured_share_median"]),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def clips_command(args: argparse.Namespace) -> int:
    from datasets.registry import registry
    from experiments.config import ConfigError, load_config
    from plumbing.params import ParamError, make_params
    from plumbing.plugins import PluginError, construct

    try:
        config = load_config(args.config)
        cls = registry.get(config.dataset)
        params = make_params(
            cls.Params, config.dataset_params, where=f"{args.config}: dataset {config.dataset!r}"
        )
        sequences = list(construct(cls, params, config.seed).sequences())
    except (ConfigError, PluginError, ParamError, ValueError, OSError) as exc:
        raise UsageError(str(exc)) from exc
    rows = []
    for sequence in sequences:
        print(f"clips: {sequence.id}", file=sys.stderr)
        try:
            rows.append(clip_characteristics(sequence))
        except ValueError as exc:
            raise CommandFailed(str(exc)) from exc
    table = pd.DataFrame(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out / "clips.csv", index=False, float_format="%.4g")
    (args.out / "clips.md").write_text(markdown_table(table))
    print(markdown_table(table))
    print(f"wrote {args.out / 'clips.csv'} and {args.out / 'clips.md'}", file=sys.stderr)
    return 0
