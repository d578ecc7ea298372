"""Which source confirmed each encounter: the `fusion` track ids read back.

For every target of a run of `fusion`, the first stable detection
(`metrics.encounters.first_detections`: ``m`` hits in the last ``n`` frames,
every target counted, as in the encounter tables) and the source that confirmed
the track of the detection matched to it on that frame (`sources.confirmed_by`),
plus the share of all the target's hits whose tracks each source confirmed.

    python -m detectors.fusion.confirmations results/fusion-s0 [--detector fusion]
        [--threshold SCORE]

prints one row per encounter and the count per source, with every stored
detection or only those scoring at least ``--threshold`` (a DAA operating
point); it reads the stored results only (`experiments.scoring.load_results`).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

import pandas as pd

from detectors.fusion.sources import confirmed_by
from metrics.encounters import EncounterMetricsParams, first_detections
from metrics.matching import MatchParams, MatchResult, match

SOURCES = ("tbd", "diff", "both")


def encounter_sources(
    result: MatchResult, params: EncounterMetricsParams | None = None
) -> pd.DataFrame:
    """Per target of ``result`` (one `fusion`-like detector): its first stable
    detection and the confirming source of that detection's track.

    Returns
    -------
    pandas.DataFrame
        ``sequence, target, detected, detect_frame, warning_s, detect_range_m,
        detect_size_px, source`` (the confirming source at the first stable
        detection, ``""`` if none) and ``hits_tbd, hits_diff, hits_both`` (hits
        by tracks each source confirmed).

    Raises
    ------
    ValueError
        If a matched detection has no track id (not a `fusion` detector).
    """
    first = first_detections(result, params)
    targets = result.targets[result.targets["hit"]]
    dets = result.detections
    rows = []
    for row in first.itertuples(index=False):
        hits = targets[(targets["sequence"] == row.sequence) & (targets["target"] == row.target)]
        tracks = dets.loc[hits["detection"].dropna().astype(int).to_numpy(), "track"]
        if tracks.isna().any():
            raise ValueError(
                f"sequence {row.sequence}: detections without a track id; "
                "is this a fusion detector?"
            )
        sources = [confirmed_by(int(t)) for t in tracks]
        source = ""
        if row.detected:
            at = hits[hits["frame"] == row.detect_frame]
            source = confirmed_by(int(dets.loc[int(at["detection"].iloc[0]), "track"]))
        rows.append(
            {
                "sequence": row.sequence,
                "target": row.target,
                "detected": bool(row.detected),
                "detect_frame": row.detect_frame,
                "warning_s": row.warning_s,
                "detect_range_m": row.detect_range_m,
                "detect_size_px": row.detect_size_px,
                "source": source,
                **{f"hits_{s}": sources.count(s) for s in SOURCES},
            }
        )
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m detectors.fusion.confirmations", description=__doc__.splitlines()[0]
    )
    parser.add_argument("results", help="an experiment's result directory")
    parser.add_argument("--detector", default="fusion", help="detector name (default fusion)")
    parser.add_argument(
        "--threshold", type=float, default=None, help="keep detections scoring at least this"
    )
    args = parser.parse_args(argv)
    from experiments.scoring import load_results

    results = load_results(args.results)
    options = results.options
    frames = results.scored_frames(args.detector)
    truth = results.truth[results.truth["sequence"].isin(set(frames["sequence"]))]
    dets = results.detections[results.detections["detector"] == args.detector]
    every: MatchParams = replace(options.match, min_target_px=0.0)
    result = match(
        truth, dets, frames, every, score_threshold=args.threshold, detectors=[args.detector]
    )
    table = encounter_sources(result, options.encounter)
    with pd.option_context("display.width", 200, "display.max_rows", 500):
        print(table.to_string(index=False))
        print()
        print(table[table["detected"]].groupby("source").size().to_string())
    return 0


if __name__ == "__main__":
    sys.exit(main())
