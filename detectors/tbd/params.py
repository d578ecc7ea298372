"""Parameters of `cmo-hmm` and `cmo-viterbi`, nested by pipeline stage.

One frozen dataclass per stage, in pipeline order (``README.md`` beside this file,
sections 1-9): the CMO pre-filter (`CmoParams`), the measurement likelihood
(`MeasurementParams`), the filter bank (`BankParams`, `ViterbiBankParams`), the
decision (`DecisionParams`), the peaks (`PeakParams`), the boxes (`BoxParams`), the
track ids (`AssociationParams`), and the two optional stages, registration
(`TbdRegistrationParams`) and fixed ground features (`TbdStationaryParams`).
`CmoHmmParams` and `CmoViterbiParams` hold one of each. A config names a field by
its stage: ``[detectors.params.cmo-hmm] decision = { threshold = 20.0 }``, or
``"decision.threshold"`` in a search space.

The parameters were one flat class before; `RENAMED` maps each old name to its
dotted new one, and `plumbing.params.make_params` refuses an old name with the new
one in the message.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import ClassVar, Literal

from detectors.registration import RegistrationParams
from detectors.stationary import StationaryParams
from plumbing.params import param, search, validate


@dataclass(frozen=True)
class CmoParams:
    """The close-minus-open (CMO) pre-filter (``README.md``, section 1).

    Attributes
    ----------
    element : {"lines", "square"}
        Structuring elements: ``"lines"`` (default, QUT): the minimum of the
        ``length x 1`` and ``1 x length`` CMOs, which suppresses long edges;
        ``"square"``: one ``length`` square.
    length : int
        Element length in pixels, >= 2; 5 passes targets up to about 4 px wide (the
        paper's dim targets are a few pixels).
    """

    element: Literal["lines", "square"] = param("lines", choices=("lines", "square"))
    length: int = param(5, integer=True, ge=2, search=search(3, 9))

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class MeasurementParams:
    """The measurement likelihood of the CMO response (``README.md``, section 2).

    Attributes
    ----------
    model : {"gaussian", "ratio"}
        ``"gaussian"`` (default) a Gaussian likelihood ratio of the standardised CMO
        response; ``"ratio"`` the CMO response itself (as the paper), weaker on dim
        targets (`detectors.tbd.measurement`).
    epsilon : float
        ``"ratio"``: added to the response, one gray level (1/255) by default so
        that a pixel with zero response does not rule the target out.
    snr : float
        ``"gaussian"``: assumed target response in noise standard deviations (2:
        the dim targets track-before-detect is for, which a single-frame threshold
        misses).
    z_max : float
        ``"gaussian"``: clip of the standardised response (20). The paper's dim
        targets are a few sigma, but the grid's aircraft reach tens of sigma:
        clipped at 6 they score no higher than the sun glint, ridges and cloud
        edges of intruder-free footage (seed 1: no detection at all at a threshold
        with no false alarm there, see ``README.md``), clipped at 20 they stand out
        (with ``z_norm``).
    z_norm : float
        ``"gaussian"``: clip of the standardised response in the frame mean that
        normalises the likelihood, at most ``z_max`` to matter;
        ``snr (z_max - z_norm) <= 60`` keeps ``b`` finite in float32. 6 (the former
        ``z_max``): the normaliser is that of the noise and clutter, not of the
        bright target's own pixels, which would otherwise divide its likelihood down
        as ``z_max`` grows. Equal to ``z_max`` it is the plain mean-1 normalisation.
    """

    model: Literal["gaussian", "ratio"] = param("gaussian", choices=("gaussian", "ratio"))
    epsilon: float = param(1.0 / 255.0, gt=0, finite=True)
    snr: float = param(2.0, gt=0, finite=True, search=search(1.0, 4.0))
    z_max: float = param(20.0, gt=0, finite=True)
    z_norm: float = param(6.0, gt=0, finite=True)

    def __post_init__(self) -> None:
        # b reaches exp(snr (z_max - z_norm)) times the normaliser's scale: keep it,
        # and its products with the state probabilities, finite in float32.
        validate(
            self,
            [
                (
                    "z_max",
                    lambda: self.snr * (self.z_max - self.z_norm) <= 60,
                    "such that snr * (z_max - z_norm) <= 60",
                )
            ],
        )


@dataclass(frozen=True)
class BankParams:
    """The filter bank: direction-sector and fast-motion transition patches and the
    jump probability (``README.md``, sections 3-5).

    Attributes
    ----------
    n_filters : int
        Filters in the bank, one direction sector each, in [1, 16]; 4 as in the paper.
    patch_radius : int
        Largest target motion per frame in pixels along x and y, in [1, 5]: 2 gives
        the paper's 5x5 patches (slow image motion, as on a collision course).
    patch_floor : float
        Weight of the out-of-sector moves relative to in-sector ones, in [0, 1]
        (0.05), so that a filter can follow a target that turns.
    patch_spread : float
        Gaussian taper of the patch by ring ``max(|dx|, |dy|)``, pixels, >= 0 (1.2:
        ring weights 1, 0.71, 0.25): favours the slow image motion of a target on a
        collision course while keeping 2 px/frame possible; 0 gives flat sectors.
    fast_filters : int
        Fast-motion filters added to the bank (`transitions.velocity_filters`), one
        per velocity direction, in [0, 16]; 0 for none (the paper's bank). The
        sector patches reach 2 px/frame; a crossing aircraft moves 3 to 20 px/frame
        in the simulator's grid.
    fast_speed : float
        Image speed of the fast filters' velocities, px/frame, in (0, 50] (6: with
        ``fast_radius`` 3 a filter covers 3 to 9 px/frame along its direction, and 8
        directions 45 degrees apart leave no gap at 6 px/frame,
        6 * 2 sin(22.5 deg) = 4.6 px < 2 * 3 + 1).
    fast_radius : int
        Half-size of the fast filters' flat patch, px, in [0, 10] (3: the
        uncertainty about the velocity; the flat patch costs the same at any size,
        `hmm.hmm_predict`).
    jump : float
        Probability per frame that the target jumps to any pixel, in (0, 1) (1e-3):
        lets a target appear anywhere and a filter let go of noise.
    """

    n_filters: int = param(4, integer=True, ge=1, le=16)
    patch_radius: int = param(2, integer=True, ge=1, le=5)
    patch_floor: float = param(0.05, ge=0, le=1)
    patch_spread: float = param(1.2, ge=0, finite=True)
    fast_filters: int = param(8, integer=True, ge=0, le=16)
    fast_speed: float = param(6.0, gt=0, le=50)
    fast_radius: int = param(3, integer=True, ge=0, le=10)
    jump: float = param(1e-3, gt=0, lt=1, search=search(1e-5, 1e-1, log=True))

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class ViterbiBankParams(BankParams):
    """The Viterbi filter bank: `BankParams` plus the max-product implementation.

    Attributes
    ----------
    method : {"grouped", "shifts", "scipy"}
        Implementation of the max-product prediction (same result): grouped flat
        dilations (default, the fastest), shifted copies, or
        ``scipy.ndimage.grey_dilation`` (``README.md``, section 5).
    """

    method: Literal["grouped", "shifts", "scipy"] = param(
        "grouped", choices=("grouped", "shifts", "scipy")
    )


@dataclass(frozen=True)
class DecisionParams:
    """The test statistic and the decision (``README.md``, section 6).

    Attributes
    ----------
    forgetting : float
        Forgetting factor ``beta`` of the test statistic, in [0, 1) (0.9: a memory
        of about ten frames, the few frames track-before-detect integrates).
    threshold : float
        A target is declared when the largest statistic exceeds it. The default (18)
        is tuned on the simulator's grid of seed 1: the pooled F-score has a plateau
        from 16 to 20 and 18 is its top for both detectors. It trades false alarms
        for range: on seed 1's intruder-free sequences of the corrected
        (Unity-like) grid (748 frames after the warm-up) the statistic exceeds it
        on every frame (2026-12-18; 23 % on the grid before). For a stated false
        alarm rate calibrate on target-free footage
        (`calibration.false_alarm_threshold`; ``python -m experiments bench
        tbd-calib-sim``): 32.08 (HMM) and 31.53 (Viterbi) give none on those
        frames, at a lower recall, or choose the operating point from the stored
        scores (`metrics.operating_point`, the DAA experiment); on featureless
        noisy sky far lower thresholds give the same false alarm rate
        (`calibration.NOISE_THRESHOLDS`). See ``README.md``.
    warmup : int
        No target is declared on the first ``warmup`` frames after `reset`, >= 0
        (15, 1.5 times the statistic's memory ``1 / (1 - beta)``): the statistic
        starts at 0 and settles to its (negative) noise level only after about that
        many frames; on the way it crosses values that set the threshold far higher
        than it needs to be later.
    """

    forgetting: float = param(0.9, ge=0, lt=1, search=search(0.5, 0.99))
    threshold: float = param(18.0, finite=True, search=search(10.0, 40.0))
    warmup: int = param(15, integer=True, ge=0)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class PeakParams:
    """Which maxima of the winning filter's map are reported (``README.md``, section 7).

    Attributes
    ----------
    max_detections : int
        Targets per frame, >= 1: 1 (default) reports the arg-max only, as the paper;
        more adds further local maxima of the winning filter's map. A filter models
        one target, so a second target's probability is relative to the first and
        usually tiny: lower ``min_relative`` to see it.
    min_separation : float
        Least distance in pixels between two reported targets, >= 1 (10).
    min_relative : float
        Further maxima need at least this fraction of the peak's probability, in
        (0, 1] (1e-3).
    """

    max_detections: int = param(1, integer=True, ge=1)
    min_separation: float = param(10.0, ge=1, finite=True)
    min_relative: float = param(1e-3, gt=0, le=1)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class BoxParams:
    """The box reported around a peak (``README.md``, section 7).

    Attributes
    ----------
    kind : {"silhouette", "cmo"}
        What the box covers: ``"silhouette"`` (default) the object in the gray frame
        (`detectors.silhouette` with `extraction.silhouette_rule`): the CMO responds
        to a part of an aircraft wider than its element only (a wing tip, the fin),
        and a box on that part
        fails the matching against the aircraft's box; ``"cmo"`` the CMO blob
        (`extraction.blob_box`), the few-pixel target's box.
    min_size : float
        Least box side in pixels, >= 1 (8): a state is one pixel, a target a few.
    blob_fraction : float
        ``"cmo"``: the box covers the CMO blob where the response is at least this
        fraction of its peak, in (0, 1] (0.5, the half-maximum extent).
    blob_radius : int
        ``"cmo"``: largest blob half-size in pixels considered, >= 1 (7: the CMO
        passes nothing wider than its element, 5 px, anyway).
    silhouette_fraction : float
        ``"silhouette"``: the box covers the pixels departing from the background by
        at least this fraction of the seed's departure, in (0, 1] (0.3, below
        ``blob_fraction``: the lit and shaded parts of one aircraft differ in
        contrast and must stay one silhouette; ``silhouette_sigmas`` keeps the noise
        out).
    silhouette_gap : int
        ``"silhouette"``: pieces up to ``2 silhouette_gap`` px apart are one object,
        in [0, 10] (2: wheels and fin joined to the fuselage by structure too thin
        or faint to show).
    silhouette_radius : int
        ``"silhouette"``: half-size in pixels of the window searched, >= 1 (24: boxes
        up to 49 px, the close and crossing aircraft of the 640 x 480 grid; the
        window's outer frame must still be background).
    silhouette_sigmas : float
        ``"silhouette"``: the silhouette's pixels also depart from the background by
        at least this many noise standard deviations, >= 0 (3: a dim target's
        silhouette must not run into the noise around it).
    """

    kind: Literal["silhouette", "cmo"] = param("silhouette", choices=("silhouette", "cmo"))
    min_size: float = param(8.0, ge=1, finite=True)
    blob_fraction: float = param(0.5, gt=0, le=1)
    blob_radius: int = param(7, integer=True, ge=1)
    silhouette_fraction: float = param(0.3, gt=0, le=1)
    silhouette_gap: int = param(2, integer=True, ge=0, le=10)
    silhouette_radius: int = param(24, integer=True, ge=1)
    silhouette_sigmas: float = param(3.0, ge=0, finite=True)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class AssociationParams:
    """Track ids: reports linked from frame to frame (``README.md``, section 7).

    Attributes
    ----------
    method : {"kalman", "nearest"}
        ``"kalman"`` (default): a constant-velocity Kalman filter per track, an estimate
        continues the track whose predicted position it is within ``kalman_gate``
        of (squared Mahalanobis distance of the innovation;
        `extraction.KalmanTrackAssigner`); ``"nearest"``: the nearest last position
        within ``gate`` px (`extraction.TrackAssigner`), which a crossing aircraft
        (3 to 20 px/frame) outruns. Track ids do not change the frame counts (P, R,
        F); on simulator seed 1 (validation) the Kalman filter cut the changes of
        id on the intruder from 21 to 7 (HMM) and 18 to 8 (Viterbi) on the 36 quick
        sequences and from 20 to 2 and 22 to 5 on 4 full-size crossing ones
        (``README.md``, section 7).
    gate : float
        ``"nearest"``: largest jump in pixels of a target between reports for it to
        keep its track id, >= 0 (10).
    memory : int
        Frames a track id is remembered without a report, >= 0 (5).
    kalman_gate : float
        ``"kalman"``: largest squared Mahalanobis distance of the innovation of a
        continued track, > 0 (9.21, the 0.99 quantile of chi-square with 2 degrees
        of freedom).
    measurement_sigma : float
        ``"kalman"``: standard deviation of a reported position, px, > 0 (3: the
        filter's arg-max sits on the part of an aircraft the CMO passes, a wing tip
        or the fin, which changes from frame to frame by a few pixels).
    acceleration_sigma : float
        ``"kalman"``: standard deviation of the image acceleration, px/frame^2,
        >= 0 (1: a crossing aircraft's image speed changes slowly).
    initial_speed_sigma : float
        ``"kalman"``: standard deviation of a new track's velocity along each
        axis, px/frame, > 0 (10: the first gate, about 33 px, covers the first move
        of a target crossing at 20 px/frame).
    """

    method: Literal["kalman", "nearest"] = param("kalman", choices=("kalman", "nearest"))
    gate: float = param(10.0, ge=0, finite=True)
    memory: int = param(5, integer=True, ge=0)
    kalman_gate: float = param(9.21, gt=0, finite=True)
    measurement_sigma: float = param(3.0, gt=0, finite=True)
    acceleration_sigma: float = param(1.0, ge=0, finite=True)
    initial_speed_sigma: float = param(10.0, gt=0, finite=True)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class TbdRegistrationParams:
    """Optional registration of the state maps into the current frame
    (``README.md``, section 8).

    Attributes
    ----------
    enabled : bool
        Register the filters' state maps into the current frame by the background
        homography (`detectors.registration`) before each prediction; off by default
        (the paper relies on a slowly moving sky background).
    homography : RegistrationParams
        Feature tracking and RANSAC of the homography's estimate.
    """

    enabled: bool = False
    homography: RegistrationParams = field(default_factory=RegistrationParams)

    #: The former ``registration`` table held the `RegistrationParams` fields.
    renamed_fields: ClassVar[MappingProxyType[str, str]] = MappingProxyType(
        {name: f"homography.{name}" for name in RegistrationParams.__dataclass_fields__}
    )

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class TbdStationaryParams:
    """Optional suppression of fixed ground features (``README.md``, section 9).

    Attributes
    ----------
    enabled : bool
        Suppress candidates fixed to the textured background they sit on
        (`detectors.stationary`): each frame the ``candidates`` largest CMO blobs
        and the last reported peaks are tested, the CMO response of the attached
        ones is zeroed before the bank's update (so the filters do not accumulate a
        bush or a sign for the whole clip), and a peak inside an attached blob is
        not reported. On by default since the test leaves a translating camera's
        near-still intruder alone (``README.md``, section 9, for the validation
        measurement that decided it).
    candidates : int
        CMO blobs tested per frame, in [1, 64] (8).
    test : StationaryParams
        Parameters of the stationary-feature test.
    """

    enabled: bool = True
    candidates: int = param(8, integer=True, ge=1, le=64)
    test: StationaryParams = field(default_factory=StationaryParams)

    def __post_init__(self) -> None:
        validate(self)


#: The flat parameter names of the detectors before they were nested by stage,
#: and where each one is now (dotted). `plumbing.params.make_params` refuses an old
#: name (given where a stage's table is expected, or unknown) naming the new one.
RENAMED: MappingProxyType[str, str] = MappingProxyType(
    {
        "cmo": "cmo.element",
        "cmo_length": "cmo.length",
        "measurement": "measurement.model",
        "epsilon": "measurement.epsilon",
        "snr": "measurement.snr",
        "z_max": "measurement.z_max",
        "z_norm": "measurement.z_norm",
        "n_filters": "bank.n_filters",
        "patch_radius": "bank.patch_radius",
        "patch_floor": "bank.patch_floor",
        "patch_spread": "bank.patch_spread",
        "fast_filters": "bank.fast_filters",
        "fast_speed": "bank.fast_speed",
        "fast_radius": "bank.fast_radius",
        "jump": "bank.jump",
        "forgetting": "decision.forgetting",
        "threshold": "decision.threshold",
        "warmup": "decision.warmup",
        "max_detections": "peaks.max_detections",
        "min_separation": "peaks.min_separation",
        "min_relative": "peaks.min_relative",
        "box": "box.kind",
        "min_box": "box.min_size",
        "blob_fraction": "box.blob_fraction",
        "blob_radius": "box.blob_radius",
        "silhouette_fraction": "box.silhouette_fraction",
        "silhouette_gap": "box.silhouette_gap",
        "silhouette_radius": "box.silhouette_radius",
        "silhouette_sigmas": "box.silhouette_sigmas",
        "track_gate": "association.gate",
        "track_memory": "association.memory",
        "register": "registration.enabled",
        "stationary": "stationary.enabled",
        "stationary_candidates": "stationary.candidates",
        "stationary_params": "stationary.test",
    }
)

#: `CmoViterbiParams` had ``method`` as well.
RENAMED_VITERBI: MappingProxyType[str, str] = MappingProxyType({**RENAMED, "method": "bank.method"})


@dataclass(frozen=True)
class TbdParams:
    """Parameters shared by `CmoHmmDetector` and `CmoViterbiDetector`, one field per
    stage of the pipeline (the classes' docstrings give each parameter).

    Attributes
    ----------
    cmo : CmoParams
        The CMO pre-filter.
    measurement : MeasurementParams
        The measurement likelihood.
    bank : BankParams
        The filter bank's transition patches and jump probability.
    decision : DecisionParams
        Test statistic, threshold and warm-up.
    peaks : PeakParams
        Which maxima of the winning map are reported.
    box : BoxParams
        The box around a reported peak.
    association : AssociationParams
        Track ids.
    registration : TbdRegistrationParams
        Optional registration of the state maps (off).
    stationary : TbdStationaryParams
        Optional suppression of fixed ground features (off).
    """

    cmo: CmoParams = field(default_factory=CmoParams)
    measurement: MeasurementParams = field(default_factory=MeasurementParams)
    bank: BankParams = field(default_factory=BankParams)
    decision: DecisionParams = field(default_factory=DecisionParams)
    peaks: PeakParams = field(default_factory=PeakParams)
    box: BoxParams = field(default_factory=BoxParams)
    association: AssociationParams = field(default_factory=AssociationParams)
    registration: TbdRegistrationParams = field(default_factory=TbdRegistrationParams)
    stationary: TbdStationaryParams = field(default_factory=TbdStationaryParams)

    renamed_fields: ClassVar[MappingProxyType[str, str]] = RENAMED

    def __post_init__(self) -> None:
        validate(self)  # each stage must be its Params class (from the annotations)


@dataclass(frozen=True)
class CmoHmmParams(TbdParams):
    """Parameters of `CmoHmmDetector` (all of `TbdParams`).

    The default threshold (``decision.threshold`` 18) is tuned on the simulator's
    grid of seed 1 (`DecisionParams`); above 32.08 no frame of seed 1's
    intruder-free footage raises a false alarm, at a lower recall. See
    ``README.md``.
    """


#: `cmo-viterbi`'s CMO element length, px (`cmo-hmm` keeps `CmoParams`'s 5): 7 since
#: 2026-12-18, chosen on the validation clips and simulator seed 1, where it raised
#: the pooled airplane F 47.8 -> 52.3 % and seed 1's paper-grid F 58.0 -> 65.0 %;
#: for `cmo-hmm` the seed-1 collision courses spoke against it (top-level
#: ``README.md``, "What the TBD failures share, and `cmo-viterbi`'s new default").
VITERBI_CMO_LENGTH = 7


@dataclass(frozen=True)
class CmoViterbiParams(TbdParams):
    """Parameters of `CmoViterbiDetector`: those of `TbdParams`, with the bank's
    max-product implementation (``bank.method``, `ViterbiBankParams`).

    The default threshold (``decision.threshold`` 18) is tuned like
    `CmoHmmParams`'s, on the same plateau; every frame of seed 1's intruder-free
    footage exceeds it (above 31.53 none does). The CMO element is 7 px
    (`VITERBI_CMO_LENGTH`), not `CmoParams`'s 5.
    """

    cmo: CmoParams = field(default_factory=lambda: CmoParams(length=VITERBI_CMO_LENGTH))
    bank: ViterbiBankParams = field(default_factory=ViterbiBankParams)

    renamed_fields: ClassVar[MappingProxyType[str, str]] = RENAMED_VITERBI
