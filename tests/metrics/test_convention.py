"""The paper's counting convention, solved from its published Table 1."""

from __future__ import annotations

import numpy as np
import pytest

from metrics import MatchParams
from metrics.convention import no_target_share, published_tn_share, solve_counts
from tests.metrics.tables_helpers import frames_table, target, truth_table


def test_solve_counts_on_hand_worked_cases():
    # P = R = A = 1/2 with TP = 1: FP = FN = 1, and (1 + TN) / (3 + TN) = 1/2 gives TN = 1.
    fp, fn, tn = solve_counts(0.5, 0.5, 0.5)
    assert (float(fp), float(fn), float(tn)) == (1.0, 1.0, 1.0)
    # TP 4, FP 1, FN 4, TN 11: P = 0.8, R = 0.5, A = 15 / 20; scaled to TP = 4.
    fp, fn, tn = solve_counts(0.8, 0.5, 0.75, tp=4.0)
    assert np.allclose([fp, fn, tn], [1.0, 4.0, 11.0])


@pytest.mark.parametrize(
    ("p", "r", "a", "name"),
    [(0.0, 0.5, 0.5, "precision"), (0.5, 1.5, 0.5, "recall"), (0.5, 0.5, 1.0, "accuracy")],
)
def test_solve_counts_rejects_scores_outside_their_range(p, r, a, name):
    with pytest.raises(ValueError, match=name):
        solve_counts(p, r, a)


def test_published_table1_counts_most_head_on_frames_as_true_negatives():
    """Issue 14's evidence, from ../shared/paper/paper_tables.csv (vendored in
    metrics/reference/): the median TN share is 69 % head-on, 32 % close-in,
    36 % crossing, and the median false positives per frame at most 0.21."""
    shares = published_tn_share()
    assert len(shares) == 36
    median = shares.groupby("scenario")["tn_share"].median()
    assert median["head-on"] == pytest.approx(0.695, abs=0.002)
    assert median["close-in"] == pytest.approx(0.323, abs=0.002)
    assert median["crossing"] == pytest.approx(0.359, abs=0.002)
    assert shares.groupby("scenario")["fp_per_frame"].median().max() < 0.21
    # Every implied count is a non-negative number of frames.
    assert (shares[["fp", "fn", "tn"]] >= 0).all().all()


def test_no_target_share_counts_frames_without_a_counted_target():
    # Sequence a, 4 frames: a 5 px target in frames 0-1, a 12 px one in frame 2.
    truth = truth_table(
        [
            target("a", 0, (0, 0, 5, 5)),
            target("a", 1, (0, 0, 5, 5)),
            target("a", 2, (0, 0, 12, 5)),
        ]
    )
    frames = frames_table(a=4)
    every = no_target_share(truth, frames)
    assert every[["sequence", "frames", "no_target"]].values.tolist() == [["a", 4, 1]]
    paper = no_target_share(truth, frames, MatchParams(min_target_px=8.0))
    assert paper["share"].tolist() == [0.75]
