"""Crops kept at job time for the report's galleries."""

import cv2
import numpy as np
import pandas as pd

from experiments.crops import (
    MAX_WINDOW_PX,
    MIN_WINDOW_PX,
    CropParams,
    FalseAlarmCrops,
    target_crop_frames,
    target_crops,
    window,
)


def _image(seed=0):
    return np.random.default_rng(seed).integers(0, 255, (120, 160, 3), dtype=np.uint8)


def test_window_is_square_inside_the_image_and_around_the_box():
    assert window(np.array([50, 50, 54, 54]), 160, 120) == (52 - 16, 52 - 16, MIN_WINDOW_PX)
    # 2 x 20 + 16 = 56 px; at the corner it is shifted inside, not cut.
    assert window(np.array([0, 0, 20, 10]), 160, 120) == (0, 0, 56)
    assert window(np.array([150, 110, 160, 120]), 160, 120) == (160 - 36, 120 - 36, 36)
    # Never larger than the image.
    assert window(np.array([0, 0, 160, 120]), 160, 120)[2] == 120


def test_only_detections_that_cannot_hit_a_target_are_kept_best_per_place():
    image = _image()
    crops = FalseAlarmCrops("d", "s", CropParams(per_sequence=2, cell_px=32))
    truth = np.array([[100.0, 50, 110, 60]])  # centre (105, 55)
    boxes = np.array(
        [
            [102, 52, 108, 58],  # contains the centre, small: could hit -> not kept
            [0, 0, 300 / 2, 119],  # contains the centre but huge (> 25 x 100 px^2): kept
            [10, 10, 14, 14],  # far away: kept
            [11, 11, 15, 15],  # same 32 px cell, lower score: loses
        ],
        dtype=float,
    )
    crops.add(3, image, boxes, np.array([0.9, 0.5, 0.8, 0.7]), truth)
    crops.add(4, image, np.array([[12.0, 12, 16, 16]]), np.array([0.8]), truth)  # tie: frame 3
    table = crops.table()
    assert list(table["score"]) == [0.8, 0.5]
    assert list(table["frame"]) == [3, 3]
    assert list(table["x0"]) == [10.0, 0.0]
    assert set(table["kind"]) == {"false_alarm"} and table["target"].isna().all()
    patch = cv2.imdecode(np.frombuffer(table["jpeg"].iloc[0], np.uint8), cv2.IMREAD_COLOR)
    assert patch.shape == (MIN_WINDOW_PX, MIN_WINDOW_PX, 3)
    # Same input, same bytes.
    again = FalseAlarmCrops("d", "s", CropParams(per_sequence=2, cell_px=32))
    again.add(3, image, boxes, np.array([0.9, 0.5, 0.8, 0.7]), truth)
    again.add(4, image, np.array([[12.0, 12, 16, 16]]), np.array([0.8]), truth)
    assert list(again.table()["jpeg"]) == list(table["jpeg"])


def test_a_large_window_is_shrunk():
    image = np.zeros((480, 640, 3), np.uint8)
    crops = FalseAlarmCrops("d", "s")
    crops.add(0, image, np.array([[0.0, 0, 200, 200]]), np.array([1.0]), np.zeros((0, 4)))
    row = crops.table().iloc[0]
    assert row["window_px"] == 416
    patch = cv2.imdecode(np.frombuffer(row["jpeg"], np.uint8), cv2.IMREAD_COLOR)
    assert patch.shape[:2] == (MAX_WINDOW_PX, MAX_WINDOW_PX)


def test_each_target_is_cropped_where_it_looks_largest_while_half_visible():
    truth = pd.DataFrame(
        {
            "frame": [0, 1, 2, 0, 1],
            "target": [0, 0, 0, 1, 1],
            "x0": [10.0, 10, 10, 50, 50],
            "y0": [10.0, 10, 10, 50, 50],
            "x1": [12.0, 20, 30, 52, 53],
            "y1": [12.0, 20, 30, 52, 53],
            "visible": [1.0, 1.0, 0.2, 1.0, 0.4],  # frame 2 of target 0 mostly hidden
        }
    )
    assert target_crop_frames(truth) == {1: [1], 0: [3]}
    rows = target_crops(truth, "s", 1, _image(), [1])
    assert rows[0]["target"] == 0 and rows[0]["kind"] == "target"
    assert (rows[0]["x0"], rows[0]["x1"]) == (10.0, 20.0)
    assert target_crop_frames(truth.iloc[0:0]) == {}


def test_no_detections_no_crops():
    crops = FalseAlarmCrops("d", "s")
    crops.add(0, _image(), np.zeros((0, 4)), np.zeros(0), np.zeros((0, 4)))
    assert len(crops.table()) == 0
