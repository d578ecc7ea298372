"""`fusion`: track-before-detect and registered differencing, fused per track.

Registered as ``fusion``. Modules, one concept each:

- `sources`: the two evidence sources and the track-id code naming the one that
  confirmed a track;
- `evidence`: the differencing source, blobs of the registered frame difference;
- `kalman`: the per-track Kalman filter over position, size and growth rate,
  the growth rate (looming) and the time to contact;
- `tracks`: association, confirmation by either source, the score;
- `detector`: the parameters and the registered detector (the TBD source is
  `detectors.tbd`'s `cmo-hmm`, called as a component).

``README.md`` beside this file has the method and the measured results.
"""

from detectors.fusion.detector import FusionDetector, FusionParams
from detectors.fusion.evidence import DifferenceEvidence, DifferenceParams
from detectors.fusion.kalman import KalmanParams
from detectors.fusion.sources import confirmed_by
from detectors.fusion.tracks import FusionTracker, TrackParams

__all__ = [
    "DifferenceEvidence",
    "DifferenceParams",
    "FusionDetector",
    "FusionParams",
    "FusionTracker",
    "KalmanParams",
    "TrackParams",
    "confirmed_by",
]
