"""The realism statistics (`datasets.sim.realism`) on images with known answers."""

import math

import cv2
import numpy as np
import pytest

from datasets.sim.realism import (
    block_noise,
    blockiness,
    edge_width,
    frame_statistics,
    temporal_correlation,
)


def noisy_gradient(sigma: float, seed: int = 0) -> np.ndarray:
    """A smooth vertical gradient 60 -> 200 with white Gaussian noise (float)."""
    rng = np.random.default_rng(seed)
    base = np.linspace(60, 200, 256)[:, None] * np.ones((1, 320))
    return base + sigma * rng.standard_normal(base.shape)


@pytest.mark.parametrize("sigma", [1.0, 3.0, 6.0])
def test_block_noise_recovers_white_noise_std_on_a_gradient(sigma):
    bright, est = block_noise(noisy_gradient(sigma))
    assert len(est) > 50
    assert np.median(est) == pytest.approx(sigma, rel=0.05)
    assert bright.min() >= 60 and bright.max() <= 200


@pytest.mark.parametrize("blur", [1.0, 2.0])
def test_edge_width_of_a_gaussian_blurred_step_is_2_56_sigma(blur):
    """The 10-90 % rise of a step blurred by a Gaussian of std s is 2.563 s."""
    img = np.full((120, 160), 50.0, np.float32)
    img[:, 80:] = 200.0
    img = cv2.GaussianBlur(img, (0, 0), blur)
    # (profiles are sampled from the image itself: the smoothing only finds edges)
    want = 2 * 1.2816 * blur
    assert edge_width(np.rint(img).astype(np.uint8)) == pytest.approx(want, rel=0.1)


def test_no_edges_gives_nan():
    assert math.isnan(edge_width(np.full((64, 64), 100, np.uint8)))


def test_blockiness_is_one_without_compression_and_higher_with_jpeg():
    img = np.clip(noisy_gradient(2.0), 0, 255).astype(np.uint8)
    assert blockiness(img) == pytest.approx(1.0, abs=0.05)
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 40])
    assert ok and blockiness(cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE)) > 1.3


def test_temporal_correlation_of_independent_and_identical_noise():
    a = np.clip(noisy_gradient(3.0, 1), 0, 255).astype(np.uint8)
    b = np.clip(noisy_gradient(3.0, 2), 0, 255).astype(np.uint8)
    assert abs(temporal_correlation(a, b)) < 0.05
    assert temporal_correlation(a, a) == pytest.approx(1.0)


def test_frame_statistics_needs_two_frames():
    with pytest.raises(ValueError, match="at least 2 frames, got 1"):
        frame_statistics([np.zeros((32, 32, 3), np.uint8)])


def test_low_rate_h264_flattens_noise_and_correlates_it_in_time():
    """x264 at 150 kbit/s on a noisy still sky: the flat-patch noise nearly
    vanishes and what is left of the residual repeats from frame to frame; the
    round trip is deterministic."""
    from datasets.sim.realism import h264_roundtrip

    rng = np.random.default_rng(0)
    sky = np.linspace(70, 110, 240)[:, None, None] * np.ones((1, 320, 3))
    frames = [
        np.clip(sky + 3 * rng.standard_normal((240, 320, 3)), 0, 255).astype(np.uint8)
        for _ in range(12)
    ]
    coded = h264_roundtrip(frames, 15.0, 150_000)
    assert len(coded) == 12 and coded[0].shape == (240, 320, 3)
    before, after = frame_statistics(frames[6:]), frame_statistics(coded[6:])
    assert after["noise_0_120"] < 0.5 * before["noise_0_120"]
    assert after["temporal_corr"] > before["temporal_corr"] + 0.03
    again = h264_roundtrip(frames, 15.0, 150_000)
    assert all(np.array_equal(a, b) for a, b in zip(coded, again, strict=True))
    with pytest.raises(ValueError, match="bitrate must be >= 10000"):
        h264_roundtrip(frames, 15.0, 100)
    with pytest.raises(ValueError, match="at least 2 frames"):
        h264_roundtrip(frames[:1], 15.0, 150_000)
