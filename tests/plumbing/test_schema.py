"""One owner of the table layouts: producers, the store and the validators agree."""

import ast
from pathlib import Path

import pandas as pd
import pytest

from datasets.truth import empty_truth
from experiments.crops import crops_frame
from experiments.store import ResultStore, read_table, write_table
from metrics.validation import validate_detections, validate_frames
from plumbing import schema

REPO = Path(__file__).resolve().parents[2]
LAYOUTS = ("FRAME_COLUMNS", "TRUTH_COLUMNS", "DETECTION_COLUMNS", "TIMING_COLUMNS", "CROP_COLUMNS")


def test_no_other_module_defines_a_table_layout():
    """A layout assigned anywhere but `plumbing.schema` would be a second source."""
    found = []
    for path in REPO.rglob("*.py"):
        if path == REPO / "plumbing" / "schema.py" or "results" in path.parts:
            continue
        for node in ast.walk(ast.parse(path.read_bytes())):
            targets = (
                node.targets if isinstance(node, ast.Assign) else [node.target]
                if isinstance(node, ast.AnnAssign) else []
            )  # fmt: skip
            found += [
                f"{path.relative_to(REPO)}:{node.lineno} {t.id}"
                for t in targets
                if isinstance(t, ast.Name) and t.id in LAYOUTS
            ]
    assert found == []


def test_empty_tables_have_the_layout_dtypes():
    truth = empty_truth()
    assert list(truth.columns) == list(schema.TRUTH_COLUMNS)
    assert truth["collision"].dtype == bool and truth["frame"].dtype == "int64"
    crops = crops_frame([])
    assert list(crops.columns) == list(schema.CROP_COLUMNS)
    assert crops["jpeg"].dtype == object and str(crops["target"].dtype) == "Int64"


def test_a_stored_table_reads_back_in_its_layout(tmp_path):
    detections = pd.DataFrame(
        {
            "detector": ["d", "d"],
            "sequence": ["s", "s"],
            "frame": [0, 1],
            "x0": [1, 2],  # integers in, floats out
            "y0": [1, 2],
            "x1": [5, 6],
            "y1": [5, 6],
            "score": [0.5, 0.25],
            "track": [3, None],
            "extra": ["dropped", "dropped"],
        }
    )
    path = ResultStore(tmp_path).detections_path("d", "s")
    write_table(path, detections, key="k")
    back = read_table(path, schema.DETECTION_COLUMNS)
    assert list(back.columns) == list(schema.DETECTION_COLUMNS)
    assert back["x0"].tolist() == [1.0, 2.0] and back["track"].isna().tolist() == [False, True]
    assert str(back["track"].dtype) == "Int64"


@pytest.mark.parametrize("column", list(schema.DETECTION_COLUMNS))
def test_the_validator_requires_every_detection_column(column):
    _, index = validate_frames(pd.DataFrame({"sequence": ["s"], "frame": [0], "t": [0.0]}))
    detections = schema.empty(schema.DETECTION_COLUMNS).drop(columns=column)
    with pytest.raises(ValueError, match=f"misses the column\\(s\\) \\['{column}'\\]"):
        validate_detections(detections, index)
