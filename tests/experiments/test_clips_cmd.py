"""`python -m experiments clips`: the characteristics row of a synthetic clip with a
known camera pan, target speed, object size and background."""

import cv2
import numpy as np
import pandas as pd
import pytest

from datasets.model import Frame
from experiments.cli import main
from experiments.clips_cmd import clip_characteristics, markdown_table

PAN_PX = 2  # camera pan, px per frame (the whole scene shifts left)
SPEED_PX = 3  # target's image speed, px per frame
N = 8


class _Clip:
    """A 160 x 128 clip: flat sky above smoothed-noise ground, panning, with a
    6 x 4 px dark object in a loose 20 x 16 px box in the sky."""

    id = "synthetic"

    def __init__(self) -> None:
        rng = np.random.default_rng(3)
        ground = rng.integers(0, 255, (64, 400)).astype(np.float32)
        self.world = np.full((128, 400), 200, dtype=np.uint8)
        # Blurred noise: corners that Lucas-Kanade can follow.
        self.world[64:] = cv2.GaussianBlur(ground, (0, 0), 1.5).clip(0, 255).astype(np.uint8)

    def frames(self):
        for f in range(N):
            gray = np.ascontiguousarray(self.world[:, PAN_PX * f : PAN_PX * f + 160])
            x = 30 + SPEED_PX * f
            gray[30:34, x : x + 6] = 40
            yield Frame(index=f, t=f / 30, image=cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR))

    def load_labels(self) -> pd.DataFrame:
        x = 30 + SPEED_PX * np.arange(N) + 3.0  # object centre
        return pd.DataFrame(
            {
                "frame": np.arange(N),
                "target": 0,
                "x0": x - 10,
                "y0": 24.0,
                "x1": x + 10,
                "y1": 40.0,
                "visible": 1.0,
                "label": "AIRPLANE",
            }
        )


def test_clip_characteristics_of_a_known_clip():
    row = clip_characteristics(_Clip())
    assert row["frames"] == N and row["classes"] == "airplane"
    assert row["width_p50"] == pytest.approx(20.0) and row["height_p50"] == pytest.approx(16.0)
    assert row["share_wide_16"] == 1.0 and row["share_wide_32"] == 0.0
    assert (row["object_width_p50"], row["object_height_p50"]) == (6.0, 4.0)
    assert row["object_wide_3"] == 1.0 and row["object_wide_8"] == 0.0
    assert row["speed_median_px"] == pytest.approx(SPEED_PX)
    assert row["camera_median_px"] == pytest.approx(PAN_PX, abs=0.1)
    # Against the ground, which moves -2 px/frame, the target moves 3 + 2.
    assert row["relative_speed_median_px"] == pytest.approx(SPEED_PX + PAN_PX, abs=0.1)
    assert row["registration_failed_share"] == 0.0
    # The object (gray 40) moves onto sky (gray 200) in the registered difference.
    assert row["box_change_p50"] == pytest.approx(160, abs=5)
    # The ring around the box (16 px) stays in the flat sky: every frame is "sky";
    # 40 of the frame's 80 blocks of 16 px are ground; the 10 sky blocks above it
    # see the step to the ground through the Sobel kernel and the object's block
    # its edges, so at most 11 more count.
    assert row["sky_share"] == 1.0
    assert 40 / 80 <= row["textured_share_median"] <= 51 / 80
    text = markdown_table(pd.DataFrame([row]))
    assert "| `synthetic` | 8 | airplane | 20 / 20 / 20 |" in text
    assert "6 × 4" in text


def test_a_clip_without_labels_is_refused_by_name():
    clip = _Clip()
    clip.load_labels = lambda: None
    with pytest.raises(ValueError, match="sequence 'synthetic' has no label file"):
        clip_characteristics(clip)


def test_a_bad_config_is_a_usage_error(tmp_path, capsys):
    assert main(["clips", "--config", str(tmp_path / "none.toml"), "--out", str(tmp_path)]) == 2
    assert "none.toml" in capsys.readouterr().err
