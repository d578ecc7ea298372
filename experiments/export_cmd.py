"""``python -m experiments export DIR --format mot|aot``: stored results in the
format of an external scorer (`reports.export`), so they can be checked against
the reference implementations.

``mot`` writes TrackEval's MOTChallenge layout (ground truth and one tracker per
detector); ``aot`` writes one results JSON per detector and a ``groundtruth.json``
in the Airborne Object Tracking layout, with matching image names. Nothing is run:
the detections and truth are the stored ones, and the image size and frame rate
of each sequence come from the dataset recorded in the manifest (its name,
parameters and seed), whose sequences are listed without decoding a frame.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from experiments.errors import CommandFailed, UsageError

FORMATS = ("mot", "aot")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    export = subparsers.add_parser(
        "export",
        help="write stored detections and truth in an external scorer's format (mot, aot)",
        description=(
            "Write the stored detections and truth of an experiment directory for an "
            "external scorer: 'mot', TrackEval's MOTChallenge layout; 'aot', the Airborne "
            "Object Tracking challenge's results and groundtruth JSON. Nothing is run."
        ),
    )
    export.add_argument("directory", type=Path, metavar="DIR", help="e.g. results/paper")
    export.add_argument("--format", required=True, choices=FORMATS, help="the scorer's format")
    export.add_argument(
        "--out", type=Path, metavar="OUT", help="output directory (default DIR/export-FORMAT)"
    )
    export.set_defaults(func=export_command)


def seqinfo(root: Path) -> pd.DataFrame:
    """``sequence, n_frames, fps, width, height`` of the stored experiment's
    sequences, from the dataset its manifest records.

    Raises
    ------
    UsageError
        The dataset cannot be created again (unknown name, bad parameters,
        missing footage), naming it.
    """
    from datasets.registry import registry
    from experiments.store import ResultStore
    from plumbing.params import ParamError, make_params
    from plumbing.plugins import PluginError
    from reports.export import seqinfo_from_sequences

    manifest = ResultStore(root).read_manifest()
    dataset = manifest.dataset
    try:
        cls = registry.get(dataset.name)
        params = make_params(cls.Params, dataset.params, where=f"{root}: dataset {dataset.name!r}")
        sequences = list(cls(params, seed=manifest.experiment.seed).sequences())
    except (PluginError, ParamError, ValueError, OSError) as exc:
        raise UsageError(
            f"{root}: the dataset {dataset.name!r} of these results cannot be listed again "
            f"(needed for the image sizes and frame rates): {exc}"
        ) from exc
    stored = set(dataset.sequences)
    return seqinfo_from_sequences(s for s in sequences if s.id in stored)


def export_command(args: argparse.Namespace) -> int:
    from experiments.scoring import load_results
    from reports.export import write_aot_groundtruth, write_aot_results, write_trackeval

    root: Path = args.directory
    if not (root / "manifest.json").exists():
        raise UsageError(
            f"{root} holds no experiment results (no manifest.json); "
            "run `python -m experiments run ...` first"
        )
    try:
        results = load_results(root)
    except (OSError, ValueError) as exc:
        raise UsageError(f"{root}/manifest.json cannot be read: {exc}") from exc
    if not any(results.finished.values()):
        raise CommandFailed(f"{root}: no detector finished on any sequence: nothing to export")
    info = seqinfo(root)
    out = args.out if args.out is not None else root / f"export-{args.format}"
    detectors = sorted(name for name, done in results.finished.items() if done)
    if args.format == "mot":
        written = write_trackeval(results.detections, results.truth, info, out, detectors=detectors)
        what = f"TrackEval MOTChallenge layout in {written}"
    else:
        paths = write_aot_results(results.detections, out)
        paths.append(write_aot_groundtruth(results.truth, info, out))
        what = f"{len(paths) - 1} AOT results files and groundtruth.json in {out}"
    print(f"exported {', '.join(detectors)} ({len(info)} sequences): {what}", file=sys.stderr)
    return 0
