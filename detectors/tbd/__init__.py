"""Track-before-detect baselines: CMO + HMM filter bank and CMO + Viterbi.

The two detectors of Lai, Mejias and Ford, "Airborne vision-based
collision-detection system", J. Field Robotics 28(2), 2011 (the reference paper's
ref. [55]), registered as ``cmo-hmm`` and ``cmo-viterbi``. Modules, one concept
each:

- `measurement`: the CMO pre-filter and the measurement likelihood;
- `transitions`: the direction-sector transition patches of the filter bank;
- `hmm`: the HMM filter (sum-product) on the pixel grid;
- `viterbi`: the Viterbi filter (max-product, log domain) on the pixel grid;
- `bank`: filter banks, the test statistic with forgetting factor, registration;
- `extraction`: peaks, boxes from the CMO blob, track ids;
- `params`: the parameter classes, one per pipeline stage;
- `detectors`: the two registered detectors;
- `calibration`: thresholds for a stated false alarm rate on pure noise.

``README.md`` beside this file lists the equations, their sources and what was
inferred.
"""

from detectors.tbd.detectors import CmoHmmDetector, CmoViterbiDetector
from detectors.tbd.params import CmoHmmParams, CmoViterbiParams, TbdParams

__all__ = [
    "CmoHmmDetector",
    "CmoHmmParams",
    "CmoViterbiDetector",
    "CmoViterbiParams",
    "TbdParams",
]
