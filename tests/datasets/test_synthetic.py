import hashlib

import numpy as np
import pytest

from datasets.registry import create
from datasets.synthetic import SyntheticSequence, SyntheticSequenceParams
from plumbing.params import ParamError


def test_truth_box_matches_the_dark_blob():
    params = SyntheticSequenceParams(noise_sigma=0.0, zoom_per_frame=0.0, n_frames=5)
    seq = SyntheticSequence("s", params, seed=1)
    truth = seq.truth()
    for frame, row in zip(seq.frames(), truth.itertuples(), strict=True):
        gray = frame.image[..., 0]
        ys, xs = np.nonzero(gray < 21)  # the blob is drawn at level 20
        # Fully covered pixels lie inside the truth box and touch its edges (+-1 px).
        assert xs.min() >= row.x0 - 0.5 and xs.max() + 1 <= row.x1 + 0.5
        assert abs(xs.min() - row.x0) <= 1.5 and abs(xs.max() + 1 - row.x1) <= 1.5
        assert abs(ys.min() - row.y0) <= 1.5 and abs(ys.max() + 1 - row.y1) <= 1.5


def test_same_seed_same_bytes_other_seed_other_bytes():
    def digest(seed):
        seq = SyntheticSequence("s", SyntheticSequenceParams(n_frames=3), seed=seed)
        return hashlib.sha256(b"".join(f.image.tobytes() for f in seq.frames())).hexdigest()

    assert digest(3) == digest(3)
    assert digest(3) != digest(4)


def test_dataset_has_one_sequence_per_motion_and_checks_names():
    ds = create("synthetic", motions=["top-to-bottom", "diagonal"])
    assert [s.meta["motion"] for s in ds.sequences()] == ["top-to-bottom", "diagonal"]
    with pytest.raises(
        ParamError,
        match=r"SyntheticParams\.motions: must be .*one of 'left-to-right'.*got \('sideways',\)",
    ):
        create("synthetic", motions=["sideways"])
