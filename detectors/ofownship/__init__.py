"""`of-foe-ownship`: the paper's optical-flow detector with the FOE predicted from the
ownship's navigation data and the flow de-rotated by its gyro (README in this folder).

Modules: `egomotion` (predicted FOE, rotational flow of the gyro rate) and
`detector` (the plugin; the stages are `detectors.ofdbscan`'s). ``README.md``
beside this file gives the parameters and the measurements.
"""

from detectors.ofownship.detector import HorizonMaskParams, OFOwnshipDetector, OFOwnshipParams
from detectors.ofownship.egomotion import OwnshipParams

__all__ = ["HorizonMaskParams", "OFOwnshipDetector", "OFOwnshipParams", "OwnshipParams"]
