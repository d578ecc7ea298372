"""``python -m experiments sim``: render one simulator encounter to a clip or PNGs,
and contact sheets of frames, with the truth boxes drawn on request.

Examples::

    python -m experiments sim --environment ocean --clouds yes --scenario head-on \\
        --altitude same --truth-boxes --out clip.mp4
    python -m experiments sim --environment mountains --clouds no --scenario all \\
        --altitude same --quick --contact-sheet sheet.png

    python -m experiments sim --environment mountains --scenario crossing \
        --detector of-foe-dbscan --overlay overlay.mp4

With ``--detector NAME --overlay PATH`` the detector runs over the encounter and
its view is written: the paper's Figure 3 panels for a detector with ``explain``
(`detectors.explain`), its boxes on the frame for any other.
"""

from __future__ import annotations

import argparse
import tomllib
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pandas as pd

from datasets.model import Frame
from datasets.sim import SimParams, SimSequence
from datasets.sim.params import ALTITUDES, CLOUDS, ENVIRONMENTS, NONE_SCENARIO, SCENARIOS
from experiments.errors import CommandFailed, UsageError
from experiments.progress import track
from plumbing.params import ParamError, make_params

VIDEO_SUFFIXES = {".mp4": "mp4v", ".avi": "MJPG"}
#: Colour of the truth boxes (BGR): green.
TRUTH_COLOUR = (60, 220, 60)
#: Colour of detections drawn by `overlay_images` (BGR): red.
DETECTION_COLOUR = (40, 40, 230)


def load_params(config: Path | None, quick: bool) -> SimParams:
    """Simulator parameters from an optional TOML file (fields of `SimParams`,
    nested tables for its parts, optionally under a ``[params]`` table) and the
    ``--quick`` switch.

    Raises
    ------
    experiments.errors.UsageError
        For an unreadable file or a bad parameter (the message names it).
    """
    table: dict[str, Any] = {}
    if config is not None:
        try:
            table = tomllib.loads(config.read_text())
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise UsageError(f"cannot read config {str(config)!r}: {exc}") from exc
        table = table.get("params", table)
    if quick:
        table = {**table, "profile": "quick"}
    try:
        return make_params(SimParams, table, where=f"sim config {str(config or '(defaults)')!r}")
    except ParamError as exc:
        raise UsageError(str(exc)) from exc


def select_sequences(
    params: SimParams,
    environment: str,
    clouds: str,
    scenario: str,
    altitude: str,
    seed: int = 0,
) -> list[SimSequence]:
    """The sequences named on the command line; ``scenario = "all"`` gives one per
    scenario (head-on, crossing, close-in) at ``altitude``."""
    scenarios = SCENARIOS if scenario == "all" else (scenario,)
    return [SimSequence(params, environment, clouds, s, altitude, seed) for s in scenarios]


def frames_with_truth(
    sequence: SimSequence, frames: Iterable[int] | None = None
) -> Iterator[tuple[Frame, pd.DataFrame]]:
    """Yield ``(frame, truth rows of that frame)`` for the selected frames (all by
    default), rendering one frame at a time."""
    truth = sequence.truth()
    by_frame = dict(iter(truth.groupby("frame")))
    empty = truth.iloc[0:0]
    indices = range(sequence.n_frames) if frames is None else frames
    for k in indices:
        yield sequence.render(k), by_frame.get(k, empty)


def draw_truth(image: np.ndarray, rows: pd.DataFrame, scale: float = 1.0) -> np.ndarray:
    """A copy of ``image`` with the truth boxes drawn (at least 7 px across, so a
    distant target's box stays visible) and labelled with their range."""
    out = image.copy()
    for row in rows.itertuples():
        x0, y0, x1, y1 = (v * scale for v in (row.x0, row.y0, row.x1, row.y1))
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        half_w, half_h = max((x1 - x0) / 2, 3.5), max((y1 - y0) / 2, 3.5)
        p0 = (round(cx - half_w - 1), round(cy - half_h - 1))
        p1 = (round(cx + half_w), round(cy + half_h))
        cv2.rectangle(out, p0, p1, TRUTH_COLOUR, 1, cv2.LINE_AA)
        label = f"{row.range_m:.0f} m"
        cv2.putText(
            out, label, (p0[0], max(p0[1] - 3, 9)), cv2.FONT_HERSHEY_PLAIN, 0.8, TRUTH_COLOUR
        )
    return out


def write_images(path: Path, images: Iterable[tuple[int, np.ndarray]], fps: float) -> int:
    """Write ``(frame index, BGR image)`` pairs to a video file (by suffix) or, for a
    path without suffix, a folder of PNGs; return the number of images written."""
    suffix = path.suffix.lower()
    writer = None
    count = 0
    if suffix == "":
        path.mkdir(parents=True, exist_ok=True)
    try:
        for index, image in images:
            if suffix == "":
                if not cv2.imwrite(str(path / f"frame_{index:05d}.png"), image):
                    raise CommandFailed(f"cannot write PNGs into {str(path)!r}")
            else:
                if writer is None:
                    path.parent.mkdir(parents=True, exist_ok=True)
                    fourcc = cv2.VideoWriter_fourcc(*VIDEO_SUFFIXES[suffix])
                    h, w = image.shape[:2]
                    writer = cv2.VideoWriter(str(path), fourcc, fps, (w, h))
                    if not writer.isOpened():
                        raise CommandFailed(f"cannot open {str(path)!r} for writing video")
                writer.write(image)
            count += 1
    finally:
        if writer is not None:
            writer.release()
    return count


def write_clip(
    path: Path, items: Iterable[tuple[Frame, pd.DataFrame]], fps: float, boxes: bool
) -> int:
    """Write frames (with their truth boxes if ``boxes``) as `write_images` does."""
    images = (
        (frame.index, draw_truth(frame.image, rows) if boxes else frame.image)
        for frame, rows in items
    )
    return write_images(path, images, fps)


def overlay_images(
    detector: Any, sequence: SimSequence, frames: range
) -> Iterator[tuple[int, np.ndarray]]:
    """A detector's view of the selected frames, one image per frame.

    The detector sees every frame from the first (its state depends on them all);
    only the frames in ``frames`` are drawn. A detector with ``explain`` (see
    `detectors.explain`) gets the paper's Figure 3 panels (`draw_overlay`: frame
    with FOE and detections, CMO image, kept vectors); any other gets its
    detections (red) and the truth (green) drawn on the frame.
    """
    from detectors.explain import Explainable, draw_overlay

    explainable = isinstance(detector, Explainable)
    detector.reset(sequence.camera)
    for frame, rows in frames_with_truth(sequence, range(frames.stop)):
        if explainable:
            explanation = detector.explain(frame)
        else:
            detections = detector.process(frame)
        if frame.index not in frames:
            continue
        if explainable:
            boxes = rows[["x0", "y0", "x1", "y1"]].to_numpy()
            yield frame.index, draw_overlay(frame.image, explanation, boxes)
        else:
            image = draw_truth(frame.image, rows)
            for d in detections:
                p0, p1 = (round(d.x0), round(d.y0)), (round(d.x1) - 1, round(d.y1) - 1)
                cv2.rectangle(image, p0, p1, DETECTION_COLOUR, 1, cv2.LINE_AA)
            yield frame.index, image


def contact_sheet(
    sequences: list[SimSequence], columns: int = 4, tile_width: int = 200, boxes: bool = True
) -> np.ndarray:
    """A grid of frames: one row per sequence, ``columns`` frames evenly spaced
    over it, each tile labelled with the frame number, time and (if the
    intruder is in view) its range."""
    rows_out = []
    for seq in track(sequences, len(sequences), "contact sheet", "sequences"):
        n = seq.n_frames
        picks = np.linspace(0, n - 1, columns).round().astype(int)
        tiles = []
        for frame, truth in frames_with_truth(seq, picks):
            scale = tile_width / frame.image.shape[1]
            tile = cv2.resize(frame.image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
            if boxes:
                tile = draw_truth(tile, truth, scale)
            text = f"#{frame.index}  t={frame.t:.1f} s"
            (tw, th), _ = cv2.getTextSize(text, cv2.FONT_HERSHEY_PLAIN, 0.8, 1)
            tile[: th + 5, : tw + 6] //= 3  # darken behind the label
            cv2.putText(tile, text, (3, th + 2), cv2.FONT_HERSHEY_PLAIN, 0.8, (255, 255, 255), 1)
            tiles.append(tile)
        band = np.full((14, tile_width * columns, 3), 32, np.uint8)
        cv2.putText(band, seq.id, (3, 11), cv2.FONT_HERSHEY_PLAIN, 0.9, (255, 255, 255), 1)
        rows_out += [band, np.hstack(tiles)]
    return np.vstack(rows_out)


def save_png(path: Path, image: np.ndarray, colours: int = 0) -> None:
    """Write a PNG at the highest compression; with ``colours`` (2-256), as a
    palette image of that many colours (median cut, no dithering): a third of
    the size, for sheets committed to the repository.

    Raises
    ------
    experiments.errors.CommandFailed
        If the file cannot be written.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        if colours:
            from PIL import Image

            rgb = Image.fromarray(cv2.cvtColor(image, cv2.COLOR_BGR2RGB))
            rgb.quantize(colours, dither=Image.Dither.NONE).save(path, optimize=True)
        elif not cv2.imwrite(str(path), image, [cv2.IMWRITE_PNG_COMPRESSION, 9]):
            raise OSError("OpenCV could not encode the image")
    except (OSError, ValueError) as exc:
        raise CommandFailed(f"cannot write {str(path)!r}: {exc}") from exc


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "sim",
        help="render a simulator encounter to a clip, PNGs or a contact sheet",
        description=(
            "Render one encounter of the flight simulator (dataset 'sim') and write it as "
            "a video (.mp4, .avi), a folder of PNGs (a path without suffix), and/or a "
            "contact sheet PNG of evenly spaced frames."
        ),
    )
    parser.add_argument("--environment", choices=ENVIRONMENTS, default="ocean")
    parser.add_argument("--clouds", choices=CLOUDS, default="no")
    parser.add_argument(
        "--scenario",
        choices=(*SCENARIOS, NONE_SCENARIO, "all"),
        default="head-on",
        help="'all': the three airprox scenarios (contact sheet: one row each)",
    )
    parser.add_argument("--altitude", choices=ALTITUDES, default="same")
    parser.add_argument("--seed", type=int, default=0, help="config seed (default 0)")
    parser.add_argument("--quick", action="store_true", help="the quick profile (320x240, short)")
    parser.add_argument("--config", type=Path, help="TOML file of simulator parameters")
    parser.add_argument("--truth-boxes", action="store_true", help="draw the truth boxes")
    parser.add_argument(
        "--frames", metavar="A:B", help="only frames A to B-1 (Python slice, either may be empty)"
    )
    parser.add_argument("--out", type=Path, help="video file (.mp4, .avi) or PNG folder")
    parser.add_argument(
        "--detector", metavar="NAME", help="run this registered detector (with --overlay)"
    )
    parser.add_argument(
        "--overlay",
        type=Path,
        metavar="PATH",
        help="write the detector's view (video file or PNG folder): Figure 3 panels for "
        "detectors that explain themselves (of-foe-dbscan), else boxes on the frame",
    )
    parser.add_argument("--contact-sheet", type=Path, metavar="PNG", help="write a contact sheet")
    parser.add_argument("--columns", type=int, default=4, help="contact sheet columns (4)")
    parser.add_argument(
        "--tile-width", type=int, default=200, help="contact sheet tile width in px (200)"
    )
    parser.add_argument(
        "--sheet-colours",
        type=int,
        default=0,
        metavar="N",
        help="write the contact sheet as a palette PNG of N colours (2-256; smaller file)",
    )
    parser.set_defaults(func=run)


def _frame_range(text: str | None, n: int) -> range:
    if text is None:
        return range(n)
    try:
        a, b = text.split(":")
        return range(n)[slice(int(a) if a else None, int(b) if b else None)]
    except ValueError as exc:
        raise UsageError(f"--frames must look like A:B (e.g. 10:60), got {text!r}") from exc


def run(args: argparse.Namespace) -> int:
    if (args.detector is None) != (args.overlay is None):
        raise UsageError("--detector and --overlay go together")
    if args.out is None and args.contact_sheet is None and args.overlay is None:
        raise UsageError("nothing to do: give --out, --overlay and/or --contact-sheet")
    for option, path in (("--out", args.out), ("--overlay", args.overlay)):
        if path is not None and path.suffix and path.suffix.lower() not in VIDEO_SUFFIXES:
            raise UsageError(
                f"{option} {str(path)!r}: use a video file ({', '.join(VIDEO_SUFFIXES)}) or a "
                "folder path without suffix for PNGs"
            )
    detector = None
    if args.detector is not None:
        from detectors.registry import registry
        from plumbing.plugins import PluginError

        try:
            detector = registry.create(args.detector, seed=args.seed)
        except (PluginError, ParamError) as exc:
            raise UsageError(str(exc)) from exc
    if args.columns < 1 or args.tile_width < 16:
        raise UsageError("--columns must be >= 1 and --tile-width >= 16")
    if args.sheet_colours and not 2 <= args.sheet_colours <= 256:
        raise UsageError(f"--sheet-colours must be in [2, 256], got {args.sheet_colours}")
    params = load_params(args.config, args.quick)
    sequences = select_sequences(
        params, args.environment, args.clouds, args.scenario, args.altitude, args.seed
    )
    if args.out is not None:
        if len(sequences) != 1:
            raise UsageError("--out renders one sequence: choose a --scenario, not 'all'")
        seq = sequences[0]
        frames = _frame_range(args.frames, seq.n_frames)
        rendered = track(frames_with_truth(seq, frames), len(frames), f"{seq.id}: render", "frames")
        count = write_clip(args.out, rendered, seq.camera.fps, args.truth_boxes)
        print(f"{seq.id}: wrote {count} frames to {args.out}")
    if detector is not None:
        if len(sequences) != 1:
            raise UsageError("--overlay renders one sequence: choose a --scenario, not 'all'")
        seq = sequences[0]
        frames = _frame_range(args.frames, seq.n_frames)
        drawn = track(
            overlay_images(detector, seq, frames), len(frames), f"{seq.id}: overlay", "frames"
        )
        count = write_images(args.overlay, drawn, seq.camera.fps)
        print(f"{seq.id}: wrote {count} {args.detector} overlay frames to {args.overlay}")
    if args.contact_sheet is not None:
        sheet = contact_sheet(sequences, args.columns, args.tile_width, args.truth_boxes)
        save_png(args.contact_sheet, sheet, args.sheet_colours)
        print(f"wrote contact sheet {args.contact_sheet} ({sheet.shape[1]}x{sheet.shape[0]})")
    return 0
