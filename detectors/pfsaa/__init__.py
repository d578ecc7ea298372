"""`pf-saa`: the particle-filter sense-and-avoid detector (the paper's ref. [54]).

One module per stage, in the order a frame goes through them:

1. the shared `detectors.horizon`: the horizon and the mask below it, where the
   registration (`detectors.registration`) takes its features;
2. `candidates`: blobs of the registered frame difference, each sized by
   `extent` (the object's extent in the current frame);
3. `parallax`: candidates the local background motion explains are dropped;
4. `particles`: the SMC-PHD particle filter (predict, update, births, resampling);
5. `tracks`: threat selection, confirmation and track ids;

and `detector`, the plugin class that runs them. ``README.md`` beside this file
maps the paper's description to the code, sentence by sentence, and gives every
parameter's default with its reason.
"""

from detectors.pfsaa.detector import PfSaaDetector, PfSaaParams

__all__ = ["PfSaaDetector", "PfSaaParams"]
