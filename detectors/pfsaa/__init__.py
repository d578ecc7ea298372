"""`pf-saa`: the particle-filter sense-and-avoid detector (the paper's ref. [54]).

One module per stage: the shared `detectors.horizon` (below-horizon mask for the registration),
`candidates` (blobs of the registered frame difference), `particles` (the SMC-PHD
particle filter), `tracks` (threat selection and track ids) and `detector` (the
plugin class). ``README.md`` beside this file maps the paper's description to the
code, sentence by sentence, and gives every parameter's default with its reason.
"""

from detectors.pfsaa.detector import PfSaaDetector, PfSaaParams

__all__ = ["PfSaaDetector", "PfSaaParams"]
