"""Shared parameter sets for the simulator tests.

Scenes (textures, per-pixel geometry) are cached per process by
`datasets.sim.scene.scene_for`, keyed by the parameters: tests that use these
module-level parameter objects share them instead of rebuilding.
"""

from __future__ import annotations

import pytest

from datasets.sim import SimParams
from plumbing.params import make_params

QUICK = SimParams(profile="quick")
#: Paper geometry at the quick image size, frozen sea (for the optical-flow test).
STILL_SEA = make_params(SimParams, {"world": {"sea": {"drift_mps": 0.0}}}, "test")
#: No blur and no noise: pixels are exactly the composited scene.
CLEAN = make_params(
    SimParams,
    {"profile": "quick", "sensor": {"blur_sigma_px": 0.0, "read_noise": 0.0, "shot_noise": 0.0}},
    "test",
)


@pytest.fixture(scope="session")
def quick_params() -> SimParams:
    return QUICK
