"""airprox datasets: the frame data model, the dataset registry, the flight
simulator and real-footage adapters.

`datasets` depends on neither `detectors` nor `metrics`.
"""

from datasets.model import Camera, DataWarning, Frame, Ownship, Sequence
from datasets.truth import TRUTH_COLUMNS, empty_truth

__all__ = ["TRUTH_COLUMNS", "Camera", "DataWarning", "Frame", "Ownship", "Sequence", "empty_truth"]
