"""The shared horizon stage: the horizon line of a frame from
the ownship attitude where known and from the image otherwise, and masks relative
to it. Used by `pf-saa` (features below the horizon) and, opt-in, by
`of-foe-ownship` (ground clutter below a margin). See ``README.md`` beside this
file for the measured errors on the simulator's frames.
"""

from detectors.horizon.line import (
    Horizon,
    HorizonParams,
    HorizonSource,
    below_horizon_mask,
    camera_to_world,
    estimate_horizon,
    horizon_from_attitude,
    horizon_from_image,
    horizon_from_rotation,
    line_errors,
    signed_distance,
)

__all__ = [
    "Horizon",
    "HorizonParams",
    "HorizonSource",
    "below_horizon_mask",
    "camera_to_world",
    "estimate_horizon",
    "horizon_from_attitude",
    "horizon_from_image",
    "horizon_from_rotation",
    "line_errors",
    "signed_distance",
]
