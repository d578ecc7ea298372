"""`egomotion-diff`: ego-motion-compensated frame differencing (after Li et al., IROS 2016).

One module per stage (see ``README.md`` beside this file):

- `background`: KLT feature tracks and the RANSAC homography of the background
  (the shared `detectors.registration`), with each feature's residual motion;
- `candidates`: the registered CMO difference (the shared `detectors.morphology`),
  robust threshold, connected components;
- `silhouette`: groups of candidates grown to the object's silhouette;
- `parallax`: drops candidates that the local background motion explains;
- `tracks`: constant-velocity Kalman tracks (filterpy) carried by the
  homography, and the short confirmation;
- `detector`: `EgoDiffDetector` (``@register("egomotion-diff")``) and
  `EgoDiffParams`.
"""

from detectors.egodiff.background import BackgroundMotion, background_motion
from detectors.egodiff.candidates import CandidateParams, Candidates, find_candidates
from detectors.egodiff.detector import EgoDiffDetector, EgoDiffParams
from detectors.egodiff.parallax import ParallaxParams, explained_by_parallax
from detectors.egodiff.tracks import Tracker, TrackParams

__all__ = [
    "BackgroundMotion",
    "CandidateParams",
    "Candidates",
    "EgoDiffDetector",
    "EgoDiffParams",
    "ParallaxParams",
    "TrackParams",
    "Tracker",
    "background_motion",
    "explained_by_parallax",
    "find_candidates",
]
