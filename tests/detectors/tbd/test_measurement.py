import numpy as np
import pytest

from detectors.tbd.measurement import cmo_response, likelihood, log_likelihood


def _noise(seed=0, sigma=4.0, shape=(60, 80)):
    rng = np.random.default_rng(seed)
    return np.clip(np.rint(rng.normal(128, sigma, shape)), 0, 255).astype(np.uint8)


def test_the_1d_cmo_suppresses_a_long_horizontal_line_the_square_cmo_keeps():
    gray = np.full((40, 80), 100, np.uint8)
    gray[20, :] = 140  # a 1 px horizon line, 40 levels brighter
    gray[8, 40] = 140  # a 1 px target
    lines = cmo_response(gray, "lines", 5)
    square = cmo_response(gray, "square", 5)
    assert np.allclose(square[20, 5:75], 40 / 255)
    assert lines[20].max() == 0
    assert np.isclose(lines[8, 40], 40 / 255) and np.isclose(square[8, 40], 40 / 255)
    assert lines.dtype == np.float32


def test_both_likelihood_models_have_mean_one_over_the_frame():
    response = cmo_response(_noise())
    for model in ("ratio", "gaussian"):
        b = likelihood(response, model)
        assert b.dtype == np.float32 and b.min() > 0
        assert abs(float(b.mean(dtype=np.float64)) - 1.0) < 1e-4, model


def test_ratio_model_is_the_shifted_response_over_its_mean():
    response = np.array([[0.0, 1.0], [2.0, 5.0]], np.float32) / 255
    b = likelihood(response, "ratio", epsilon=1 / 255)
    assert np.allclose(b, np.array([[1, 2], [3, 6]]) / 3.0)


def test_gaussian_model_depends_only_on_the_standard_score():
    """Scaling the response (a noisier camera) or offsetting it leaves b unchanged."""
    response = cmo_response(_noise())
    a = likelihood(response, "gaussian", snr=2.0)
    b = likelihood(0.5 * response + 0.1, "gaussian", snr=2.0)
    assert np.allclose(a, b, rtol=1e-4)
    # b is proportional to exp(snr z): the ratio of two pixels is exp(snr (z1 - z0)).
    z = (response - response.mean()) / response.std()
    i, j = np.unravel_index(np.argmax(z), z.shape), np.unravel_index(np.argmin(z), z.shape)
    assert np.isclose(a[i] / a[j], np.exp(2.0 * (z[i] - z[j])), rtol=1e-3)


def test_gaussian_model_clips_outliers_and_a_flat_frame_is_uninformative():
    response = np.zeros((10, 10), np.float32)
    response[0, 0] = 1.0  # z = 9.95 before clipping at 3
    b = likelihood(response, "gaussian", snr=1.0, z_max=3.0)
    z0 = -1.0 / 99**0.5  # the other pixels' standard score
    assert np.isclose(b[0, 0] / b[1, 1], np.exp(3.0 - z0), rtol=1e-4)
    assert np.all(likelihood(np.full((4, 4), 0.2, np.float32), "gaussian") == 1.0)


def test_log_likelihood_is_the_log_of_likelihood():
    response = cmo_response(_noise(1))
    for model in ("ratio", "gaussian"):
        assert np.allclose(
            log_likelihood(response, model), np.log(likelihood(response, model)), atol=1e-4
        )


def test_unknown_choices_are_named():
    with pytest.raises(ValueError, match="CMO kind 'disc' is not one of lines, square"):
        cmo_response(_noise(), "disc")
    with pytest.raises(ValueError, match="measurement model 'poisson' is not one of"):
        likelihood(np.zeros((2, 2), np.float32), "poisson")


def test_z_norm_clips_the_normaliser_only():
    """A 10 x 10 frame with one bright pixel (z = 9.95, the others -0.1005), snr 1,
    z_max 20: ``log b = z - log(mean(exp(min(z, z_norm))))``, so with z_norm = 3 the
    bright pixel keeps its z and the normaliser is that of the dark pixels plus
    e^3; with z_norm = z_max (the default) it is the plain mean-1 model."""
    response = np.zeros((10, 10), np.float32)
    response[0, 0] = 1.0
    z1, z0 = 0.99 / 0.0995, -0.01 / 0.0995
    log_b = log_likelihood(response, "gaussian", snr=1.0, z_max=20.0, z_norm=3.0)
    norm = np.log((99 * np.exp(z0) + np.exp(3.0)) / 100)
    assert np.isclose(log_b[0, 0], z1 - norm, atol=1e-3)
    assert np.isclose(log_b[1, 1], z0 - norm, atol=1e-3)
    plain = log_likelihood(response, "gaussian", snr=1.0, z_max=20.0)
    assert np.isclose(plain[0, 0], z1 - np.log((99 * np.exp(z0) + np.exp(z1)) / 100), atol=1e-3)
    assert log_b[0, 0] > plain[0, 0] + 4.0  # the bright pixel no longer sets its own scale
    b = likelihood(response, "gaussian", snr=1.0, z_max=20.0, z_norm=3.0)
    assert np.allclose(np.log(b), log_b, atol=1e-4)
    same = log_likelihood(response, "gaussian", snr=1.0, z_max=20.0, z_norm=20.0)
    assert np.allclose(same, plain)


def test_a_very_bright_target_stays_finite():
    """snr z = 100 would overflow exp in float32 (e^88): the log-mean-exp is shifted."""
    response = np.zeros((20, 20), np.float32)
    response[3, 4] = 1.0  # z = 19.97
    for z_norm in (None, 6.0):
        log_b = log_likelihood(response, "gaussian", snr=5.0, z_max=20.0, z_norm=z_norm)
        b = likelihood(response, "gaussian", snr=5.0, z_max=20.0, z_norm=z_norm)
        assert np.all(np.isfinite(log_b)) and np.all(np.isfinite(b[log_b < 80]))


def test_the_measurement_default_z_max_is_the_detectors():
    import inspect

    from detectors.tbd import CmoHmmParams, CmoViterbiParams

    for function in (likelihood, log_likelihood):
        default = inspect.signature(function).parameters["z_max"].default
        assert (
            default
            == CmoHmmParams().measurement.z_max
            == CmoViterbiParams().measurement.z_max
            == 20.0
        )
