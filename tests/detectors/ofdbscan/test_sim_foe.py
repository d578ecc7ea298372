"""The FOE estimate against the simulator's exact focus of expansion.

`SimSequence.frame_truth` gives, for every frame, the projection of the ownship
velocity (``foe_x``, ``foe_y``): the FOE of a static scene. The sea is still by
default (``SeaParams.drift_mps = 0``), so over the ocean too the background flow
radiates from it. Quick profile (320 x 240, 50 frames at 15 fps), seed 1, clear
sky, no intruder; errors over the frames after the first second. The frames are
those of the simulator's old defaults (sensor noise, whitecaps, the old mip
rules: still options): on the calm, noise-free sea of the paper profile at
320 x 240 only a few cells move 0.1 px/frame, too few for an FOE (at 640 x 480
the per-frame FOE is found in every frame, median error 7.6 px).

Tolerances, from the errors measured on these frames:

- the paper's per-frame estimate (default, ``foe.smoothing_s = 0``): median 14.7
  px (ocean) and 13.7 px (mountains), largest 28.4 and 29.8 px. Most of the
  background moves a fraction of a pixel per frame, where Farnebäck's direction
  noise on CMO frames is about 13 degrees; the estimate scatters around the truth.
- the temporal-average ablation (``foe.smoothing_s = 1``): median 7.3 and 6.0 px,
  largest 11.4 and 11.3 px (under 3 % of the 400 px diagonal). What remains is a
  bias of the CMO flow near the horizon, which averaging does not remove.
"""

from functools import cache

import numpy as np
import pytest

from datasets.sim import SimParams, SimSequence
from datasets.sim.params import REALISTIC_NOISE
from detectors.ofdbscan import OFDBSCANDetector, OFDBSCANParams
from detectors.ofdbscan.foe import FOEParams
from plumbing.params import make_params

PARAMS = make_params(
    SimParams,
    {
        "profile": "quick",
        "sensor": REALISTIC_NOISE,
        "world": {
            "sea": {"whitecaps": True, "mip_footprint": "mean"},
            "terrain": {"mip_footprint": "across"},
        },
    },
    "test",
)
SETTLED_S = 1.0
PER_FRAME = OFDBSCANParams()
AVERAGED = OFDBSCANParams(foe=FOEParams(smoothing_s=1.0))


@cache
def foe_errors(environment: str, params: OFDBSCANParams) -> np.ndarray:
    """Distance (px) from the detector's FOE to the exact one, frames after 1 s."""
    sequence = SimSequence(PARAMS, environment, "no", "none", "", 1)
    truth = sequence.frame_truth()
    exact = truth[["foe_x", "foe_y"]].to_numpy(float)
    detector = OFDBSCANDetector(params)
    detector.reset(sequence.camera)
    errors = []
    for k, frame in enumerate(sequence.frames()):
        explanation = detector.explain(frame)
        if truth.t[k] < SETTLED_S:
            continue
        assert explanation.foe is not None, (environment, k, explanation.info["foe_reason"])
        errors.append(np.hypot(*np.subtract(explanation.foe, exact[k])))
    assert len(errors) >= 30
    return np.asarray(errors)


def test_the_sea_is_still():
    assert PARAMS.world.sea.drift_mps == 0.0


@pytest.mark.parametrize("environment", ["ocean", "mountains"])
def test_per_frame_foe_is_near_the_simulator_foe(environment):
    errors = foe_errors(environment, PER_FRAME)
    assert np.median(errors) < 18.0, errors
    assert errors.max() < 36.0, errors


@pytest.mark.parametrize("environment", ["ocean", "mountains"])
def test_averaged_foe_is_within_a_few_pixels_of_the_simulator_foe(environment):
    errors = foe_errors(environment, AVERAGED)
    assert np.median(errors) < 9.0, errors
    assert errors.max() < 15.0, errors
    # What the average buys over the paper's per-frame estimate.
    assert np.median(errors) < 0.6 * np.median(foe_errors(environment, PER_FRAME))
