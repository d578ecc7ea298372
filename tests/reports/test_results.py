"""`Results`: which detectors are reported, which frames each is scored on, and
whether the paper's grid tables apply."""

import pandas as pd
import pytest

from metrics.options import MetricsOptions
from tests.reports import handmade

GRID = {"environment": ["ocean"], "clouds": ["no"], "scenario": ["head-on"], "altitude": ["same"]}


def test_a_detector_is_scored_only_on_the_sequences_it_finished():
    frames = pd.concat([handmade.results().frames, handmade.results().frames.assign(sequence="t")])
    results = handmade.results(frames=frames, finished={"a": ["t"], "b": []})
    assert set(results.scored_frames("a")["sequence"]) == {"t"}
    assert len(results.scored_frames("b")) == 0
    assert len(results.scored_frames("never-run")) == 0


def test_the_paper_grid_needs_all_four_columns_and_is_not_the_daa_grid():
    assert handmade.results(meta=pd.DataFrame({"sequence": ["s"], **GRID})).is_paper_grid()
    partial = {k: v for k, v in GRID.items() if k != "altitude"}
    assert not handmade.results(meta=pd.DataFrame({"sequence": ["s"], **partial})).is_paper_grid()
    daa = pd.DataFrame({"sequence": ["s"], **GRID, "grid": ["daa"]})
    assert not handmade.results(meta=daa).is_paper_grid()


def test_too_few_precision_recall_points_are_refused_with_the_value():
    with pytest.raises(
        ValueError, match=r"^MetricsOptions\.pr_points: must be an integer >= 2, got 1$"
    ):
        MetricsOptions(pr_points=1)
    assert not MetricsOptions().aot.same_track  # most detectors report no track ids
