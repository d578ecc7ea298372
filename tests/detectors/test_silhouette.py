"""`detectors.silhouette`: the one silhouette box of pf-saa, the TBD box and fusion."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage
from skimage.filters import apply_hysteresis_threshold

from detectors.silhouette import (
    SilhouetteRule,
    hysteresis_components,
    silhouette_at,
    silhouette_box,
)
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


def test_hysteresis_hand_worked():
    """Weak pixels (> 1) join a strong one (> 2) through 8-connected weak paths."""
    image = np.array(
        [
            [3, 2, 0, 0, 0, 0],
            [0, 0, 2, 0, 0, 2],  # (1, 2) touches (0, 1) diagonally
            [0, 0, 0, 0, 0, 2],  # a weak component without a strong pixel
            [0, 0, 0, 0, 0, 0],
            [2, 0, 0, 3, 0, 0],  # a lone strong pixel; a lone weak one
            [1, 0, 0, 0, 0, 0],  # 1 is not above low (strict, like skimage's)
        ],
        np.float32,
    )
    labels, stats, strong = hysteresis_components(image > 1.0, image > 2.0)
    expected = np.zeros(image.shape, bool)
    expected[0, 0] = expected[0, 1] = expected[1, 2] = expected[4, 3] = True
    np.testing.assert_array_equal(strong[labels], expected)
    boxes = {tuple(stats[k, :4]) for k in np.flatnonzero(strong)}  # left, top, w, h
    assert boxes == {(0, 0, 3, 2), (3, 4, 1, 1)}
    # skimage's is 4-connected: the diagonal step is cut off there.
    library = apply_hysteresis_threshold(image, 1.0, 2.0)
    assert not library[1, 2] and library[0, 1]


def _definition(image, low, high, structure):
    """Hysteresis by its definition: components of ``image > low`` (connected by
    ``structure``) that hold a pixel above ``high``."""
    labels, _ = ndimage.label(image > low, structure=structure)
    keep = np.unique(labels[(image > high) & (labels > 0)])
    return np.isin(labels, keep) & (labels > 0)


@settings(max_examples=150, deadline=None)
@given(
    image=arrays(
        np.float32,
        st.tuples(st.integers(1, 24), st.integers(1, 24)),
        elements=st.sampled_from([0.0, 5.0, 12.5, 20.0, 30.0]),
    ),
    low=st.sampled_from([4.0, 12.5, 19.0]),
    gap=st.sampled_from([0.0, 6.0, 15.0]),
)
def test_hysteresis_is_its_definition_and_skimage_at_4_connectivity(image, low, gap):
    high = low + gap
    labels, stats, strong = hysteresis_components(image > low, image > high)
    mask = strong[labels]
    np.testing.assert_array_equal(mask, _definition(image, low, high, np.ones((3, 3))))
    # The same definition 4-connected is exactly skimage's.
    np.testing.assert_array_equal(
        _definition(image, low, high, None), apply_hysteresis_threshold(image, low, high)
    )
    # Every kept component's box is the box of its pixels.
    for k in np.flatnonzero(strong):
        ys, xs = np.nonzero(labels == k)
        assert tuple(stats[k, :4]) == (xs.min(), ys.min(), np.ptp(xs) + 1, np.ptp(ys) + 1)
