"""`detectors.silhouette`: the one silhouette box of pf-saa, the TBD box and fusion."""

import numpy as np
import pytest

from detectors.silhouette import SilhouetteRule, silhouette_at, silhouette_box
from plumbing.params import ParamError


def _scene(value: float = 112.0) -> np.ndarray:
    gray = np.full((80, 100), 100, np.uint8)
    gray[30:34, 40:60] = 140  # a bright bar
    gray[34:37, 44:50] = value  # a rim of exactly 12 levels by default
    return gray


def test_the_level_itself_is_foreground_only_with_inclusive():
    """Background 100, noise 0, level = min_contrast 12: the rim at 112 departs by
    exactly the level and joins the bar with the inclusive rule only."""
    rule = SilhouetteRule(seed="box", sigmas=0.0, fraction=0.0, min_contrast=12.0, margin_px=24)
    box = np.array([50.0, 31.0, 52.0, 33.0])
    inclusive = silhouette_box(_scene(), box, rule)
    strict = silhouette_box(_scene(), box, SilhouetteRule(**{**vars(rule), "inclusive": False}))
    assert inclusive.tolist() == [40, 30, 60, 37]
    assert strict.tolist() == [40, 30, 60, 34]


def test_peak_seed_takes_its_own_polarity_and_box_seed_both():
    """A bright bar with a dark blob touching it: seeded on the bar, "peak" keeps
    the bright pixels only; "box" (either polarity) takes the dark blob as well."""
    gray = np.full((80, 100), 100, np.uint8)
    gray[30:34, 40:60] = 160
    gray[34:40, 55:58] = 40  # dark, touching the bar's lower edge
    peak = SilhouetteRule(seed="peak", fraction=0.3, sigmas=0.0, margin_px=20)
    assert silhouette_at(gray, 31, 45, peak, 1.0) == (40.0, 30.0, 60.0, 34.0)
    both = SilhouetteRule(seed="box", fraction=0.0, sigmas=0.0, min_contrast=20.0, margin_px=20)
    assert silhouette_box(gray, np.array([44.0, 30.0, 46.0, 32.0]), both).tolist() == [
        40, 30, 60, 40,
    ]  # fmt: skip


def test_a_cut_silhouette_is_clipped_or_the_window_doubled():
    """A 60 px bar, the window's margin 10 px around a 2 px box on it: "clip" cuts
    the box to the window (22 px), "double" doubles the margin to 20 then 40 px and
    finds the whole bar; with no doubling left it gives no box."""
    gray = np.full((80, 160), 100, np.uint8)
    gray[40:43, 50:110] = 150
    box = np.array([79.0, 40.0, 81.0, 42.0])
    clip = SilhouetteRule(seed="box", fraction=0.0, sigmas=0.0, min_contrast=20.0, margin_px=10)
    assert silhouette_box(gray, box, clip).tolist() == [69, 40, 91, 43]
    double = SilhouetteRule(**{**vars(clip), "on_cut": "double", "max_doublings": 2})
    assert silhouette_box(gray, box, double).tolist() == [50, 40, 110, 43]
    once = SilhouetteRule(**{**vars(clip), "on_cut": "double", "max_doublings": 1})
    assert silhouette_box(gray, box, once) is None


def test_rule_fields_are_checked():
    with pytest.raises(ParamError, match=r"SilhouetteRule\.seed: must be one of 'peak', 'box'"):
        SilhouetteRule(seed="blob")
    with pytest.raises(ParamError, match=r"SilhouetteRule\.inclusive: must be true or false"):
        SilhouetteRule(inclusive=1)
