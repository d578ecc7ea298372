"""`sim`: airprox's flight simulator (README in this folder).

A deterministic numpy/OpenCV renderer of the forward camera of a light aircraft
with an intruder on an airprox course, reproducing the set-up of the paper's
section 4.1 (head-on, crossing and close-in encounters, intruder higher, at the
same altitude or lower, over the ocean or mountains, with clear sky or clouds),
with exact ground truth. See ``datasets/sim/README.md`` for what it models and
what it does not.

Public API: `SimDataset` (registered as ``sim``), `SimParams` and its parts,
`SimSequence`.
"""

from datasets.sim.dataset import SimDataset
from datasets.sim.params import (
    CameraParams,
    CloudParams,
    EncounterGeometryParams,
    IntruderParams,
    OwnshipParams,
    QuickParams,
    SeaParams,
    SensorParams,
    SimParams,
    SkyParams,
    TerrainParams,
    WorldParams,
)
from datasets.sim.sequence import FRAME_TRUTH_COLUMNS, SimSequence, sequence_id

__all__ = [
    "FRAME_TRUTH_COLUMNS",
    "CameraParams",
    "CloudParams",
    "EncounterGeometryParams",
    "IntruderParams",
    "OwnshipParams",
    "QuickParams",
    "SeaParams",
    "SensorParams",
    "SimDataset",
    "SimParams",
    "SimSequence",
    "SkyParams",
    "TerrainParams",
    "WorldParams",
    "sequence_id",
]
