"""The rendering fast paths (`datasets/sim/README.md`, "Same bytes, less time")
give the same bytes as the numpy
expressions they replace (property tests; the whole-frame check is the pinned
paper-grid hashes of test_manoeuvre.py)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from datasets.sim.camera import camera_profile
from datasets.sim.exposure import _sigma_lut, develop, vignette
from datasets.sim.scene import put_pixels
from datasets.sim.sensor import jpeg_round_trip, unit_noise
from datasets.sim.textures import MipPlan, weighted_colour

SHAPES = st.one_of(
    st.tuples(st.integers(1, 300)),
    st.tuples(st.integers(1, 40), st.integers(1, 40)),
)


@settings(max_examples=40, deadline=None)
@given(SHAPES, st.integers(0, 2**31))
def test_weighted_colour_is_the_broadcast_product(shape, seed):
    rng = np.random.default_rng(seed)
    w = rng.uniform(-2, 2, shape).astype(np.float32)
    c = rng.uniform(0, 1, 3).astype(np.float32)
    got = weighted_colour(w, c)
    want = w[..., None] * c
    assert got.shape == want.shape and got.dtype == want.dtype
    assert got.tobytes() == want.tobytes()
    # Other dtypes keep numpy's promotion.
    wide = weighted_colour(w.astype(np.float64), c)
    assert wide.dtype == np.float64
    np.testing.assert_array_equal(wide, w.astype(np.float64)[..., None] * c)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 500), st.integers(0, 2**31))
def test_put_pixels_is_the_row_assignment(n, seed):
    rng = np.random.default_rng(seed)
    flat = rng.random((600, 3), dtype=np.float32)
    want = flat.copy()
    index = rng.choice(600, size=min(n, 600), replace=False)
    colour = rng.random((index.size, 3), dtype=np.float32)
    want[index] = colour
    put_pixels(flat, index, colour)
    assert flat.tobytes() == want.tobytes()


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0, 12, width=32), min_size=0, max_size=400))
def test_mip_plan_order_and_bounds_are_the_stable_sort(levels):
    lv = np.array(levels, np.float32)
    plan = MipPlan.build(lv)
    lo = lv.astype(np.int16)
    order = np.argsort(lo, kind="stable")
    assert np.array_equal(plan.order, order)
    counts = np.bincount(lo, minlength=1) if lo.size else np.zeros(1, int)
    ends = np.cumsum(counts)
    want = [(i, int(e - c), int(e)) for i, (c, e) in enumerate(zip(counts, ends)) if c > 0]
    assert plan.bounds == want
    assert plan.level.tobytes() == lv[order].tobytes()


def reference_develop(radiance, profile, rng, hfov_deg, gain):
    """`develop` without motion blur as written before the fast paths
    (numpy broadcasts over the channel axis, clip to uint8)."""
    import cv2

    h, w = radiance.shape[:2]
    vig = vignette(w, h, float(hfov_deg), profile.vignetting)
    out = cv2.multiply(radiance, vig, scale=255.0 * gain, dtype=cv2.CV_8U)
    out = cv2.GaussianBlur(out, (0, 0), profile.blur_sigma_px, borderType=cv2.BORDER_REPLICATE)
    luma = cv2.cvtColor(out, cv2.COLOR_BGR2GRAY)
    sigma = cv2.LUT(luma, _sigma_lut(float(profile.read_noise), float(profile.shot_noise)))
    noise = sigma * unit_noise(rng, luma.shape)
    noisy = out.astype(np.int16)
    noisy += np.rint(noise).astype(np.int16)[..., None]
    hh, hw = (h + 1) // 2, (w + 1) // 2
    chroma = unit_noise(rng, (hh, hw, 3))
    chroma *= (np.float32(profile.chroma_noise) * sigma[::2, ::2])[..., None]
    quads = np.rint(chroma).astype(np.int16)
    noisy += cv2.resize(quads, (2 * hw, 2 * hh), interpolation=cv2.INTER_NEAREST)[:h, :w]
    out = np.clip(noisy, 0, 255, out=noisy).astype(np.uint8)
    return jpeg_round_trip(out, profile.jpeg_quality)


@settings(max_examples=12, deadline=None)
@given(
    st.sampled_from(["realistic", "harsh"]),
    st.integers(2, 48),
    st.integers(2, 48),
    st.floats(0.3, 3.0),
    st.integers(0, 2**31),
)
def test_develop_matches_the_broadcast_pipeline(name, h, w, gain, seed):
    """Odd sizes, saturation (gain up to 3) and both noisy profiles."""
    profile = camera_profile(name)
    radiance = np.random.default_rng(seed).uniform(0, 1.1, (h, w, 3)).astype(np.float32)
    got = develop(radiance, profile, np.random.default_rng(seed + 1), 50.0, (), gain)
    want = reference_develop(radiance, profile, np.random.default_rng(seed + 1), 50.0, gain)
    assert got.tobytes() == want.tobytes()


@settings(max_examples=30, deadline=None)
@given(
    st.one_of(
        st.tuples(st.integers(0, 50)), st.tuples(st.integers(1, 9), st.integers(1, 9), st.just(3))
    ),
    st.integers(0, 2**31),
)
def test_unit_noise_reads_the_generators_bytes(shape, seed):
    """`unit_noise` draws the uint32 words that ``Generator.bytes`` is defined
    by: the same samples as summing ``rng.bytes(4 n)`` (the frames' noise of
    before), and the generator left in the same state."""
    n = int(np.prod(shape))
    a, b = np.random.default_rng(seed), np.random.default_rng(seed)
    raw = np.frombuffer(a.bytes(4 * n), np.uint8).reshape(4, n).astype(np.uint16).sum(axis=0)
    want = (
        (raw.astype(np.float32) - np.float32(4 * 127.5))
        * np.float32(1.0 / (4 * (256**2 - 1) / 12.0) ** 0.5)
    ).reshape(shape)
    got = unit_noise(b, shape)
    assert got.dtype == np.float32 and got.tobytes() == want.tobytes()
    assert a.bytes(16) == b.bytes(16)
