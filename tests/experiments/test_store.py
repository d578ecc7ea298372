import os

import pandas as pd
import pytest

from experiments.store import ResultStore, read_table, stored_key, write_table
from plumbing.atomic import atomic_path, write_text


def test_table_round_trip_keeps_key_and_dtypes(tmp_path):
    df = pd.DataFrame({"sequence": ["a"], "frame": [3], "t": [0.2]})
    path = tmp_path / "x" / "frames.parquet"
    write_table(path, df, key="abc123")
    assert stored_key(path) == "abc123"
    back = read_table(path, {"sequence": "str", "frame": "int64", "t": "float64"})
    pd.testing.assert_frame_equal(back, df)


def test_same_table_same_bytes(tmp_path):
    df = pd.DataFrame({"frame": [1, 2], "score": [0.5, 0.25]})
    write_table(tmp_path / "a.parquet", df, key="k")
    write_table(tmp_path / "b.parquet", df, key="k")
    assert (tmp_path / "a.parquet").read_bytes() == (tmp_path / "b.parquet").read_bytes()


def test_missing_or_corrupt_file_has_no_key(tmp_path):
    assert stored_key(tmp_path / "none.parquet") is None
    (tmp_path / "bad.parquet").write_bytes(b"not parquet")
    assert stored_key(tmp_path / "bad.parquet") is None


def test_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "out.txt"
    write_text(target, "old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("killed mid-write")
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["out.txt"]


def test_unwritable_directory_is_reported(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(OSError):
        ResultStore(blocker / "sub").check_writable()
