"""`check_detector`: the conformance suite every detector plugin must pass.

Like scikit-learn's ``check_estimator``: plugin authors call it in their own tests,
and airprox's tests run it over every registered detector::

    from detectors.testing import check_detector

    def test_my_detector_conforms():
        check_detector(MyDetector)

It checks the contract of `detectors.base`:

- ``Params`` is a frozen dataclass, every field has a default, and it survives a
  JSON and pickle round trip (the runner hashes and ships it);
- the constructor stores ``params`` (and ``seed``, if it takes one: a detector
  without randomness need not) unchanged and sets no other attribute (like
  scikit-learn's ``check_no_attributes_set_in_init``: per-sequence state belongs
  in ``reset()``), and ``cls()`` uses the defaults;
- the same seed on the same frames gives identical detections (bit for bit);
- ``reset()`` really resets: a detector that has seen another sequence (of another
  image size) and is reset gives the same detections as a fresh one;
- ``process()`` leaves the frame untouched and returns a list of `Detection`
  whose boxes lie inside the image;
- frames with and without ownship navigation data are accepted.

Each failure raises `AssertionError` with a message naming the check.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import pickle
from dataclasses import replace

from datasets.model import Frame, Ownship, Sequence
from datasets.synthetic import SyntheticSequence, SyntheticSequenceParams
from detectors.base import Detection, detections_problem, validate_detector_class
from plumbing.params import params_json
from plumbing.plugins import construct, takes_seed


def conformance_sequences() -> tuple[Sequence, Sequence]:
    """The two short synthetic sequences the suite runs on.

    The first (320x240, 14 frames) has an expanding background and a blob moving
    across it; the second (256x192, 8 frames, other texture, blob moving down)
    is what a detector sees before being reset.
    """
    main = SyntheticSequence("conformance-main", SyntheticSequenceParams(n_frames=14), seed=11)
    other = SyntheticSequence(
        "conformance-other",
        SyntheticSequenceParams(width=256, height=192, n_frames=8, motion="top-to-bottom"),
        seed=12,
    )
    return main, other


def run_detector(detector: object, sequence: Sequence) -> list[list[Detection]]:
    """Reset ``detector`` for ``sequence`` and return its detections per frame."""
    detector.reset(sequence.camera)
    return [list(detector.process(frame)) for frame in sequence.frames()]


def _image_digest(frame: Frame) -> str:
    return hashlib.sha256(frame.image.tobytes()).hexdigest()


def check_detector(cls: type, *, seed: int = 7) -> None:
    """Run the conformance suite on the detector class ``cls``.

    Parameters
    ----------
    cls : type
        A detector class (see `detectors.base.Detector`).
    seed : int
        Seed given to the instances under test.

    Raises
    ------
    AssertionError
        Naming the first check that fails.
    """
    where = f"{cls.__module__}:{cls.__qualname__}"
    try:
        validate_detector_class(cls, where)
    except TypeError as exc:
        raise AssertionError(f"plugin shape: {exc}") from exc

    params = cls.Params()
    _check_params(cls, params, where)

    seeded = takes_seed(cls)
    detector = construct(cls, params, seed)
    assert detector.params == params, f"{where}: constructor must store params unchanged"
    if seeded:
        assert detector.seed == seed, f"{where}: constructor must store seed unchanged"
    _check_no_state_in_init(detector, seeded, where)
    assert cls().params == params, f"{where}: cls() must use the default Params()"

    main, other = conformance_sequences()
    first = _run_checked(construct(cls, params, seed), main, where)
    second = _run_checked(construct(cls, params, seed), main, where)
    assert first == second, f"{where}: two instances with the same seed gave different detections"

    reused = construct(cls, params, seed)
    _run_checked(reused, other, where)
    again = _run_checked(reused, main, where)
    assert again == first, (
        f"{where}: reset() does not really reset: after another sequence and reset(), the "
        "detections differ from a fresh instance's"
    )

    with_nav = _run_checked(construct(cls, params, seed), _with_ownship(main), where)
    assert len(with_nav) == main.n_frames, f"{where}: frames with ownship data failed"


def _check_no_state_in_init(detector: object, seeded: bool, where: str) -> None:
    """The constructor stores its arguments and nothing else (scikit-learn's
    ``check_no_attributes_set_in_init``): state made there would outlive a
    ``reset()`` or be shared between sequences."""
    allowed = {"params", "seed"} if seeded else {"params"}
    extra = sorted(set(getattr(detector, "__dict__", {})) - allowed)
    assert not extra, (
        f"{where}: the constructor must only store its arguments ({', '.join(sorted(allowed))}); "
        f"it also sets {', '.join(extra)}: create per-sequence state in reset()"
    )


def _check_params(cls: type, params: object, where: str) -> None:
    assert dataclasses.is_dataclass(params), f"{where}: Params() must be a dataclass instance"
    field = next(iter(dataclasses.fields(params)), None)
    if field is not None:
        try:
            setattr(params, field.name, getattr(params, field.name))
        except dataclasses.FrozenInstanceError:
            pass
        else:
            raise AssertionError(f"{where}: Params must be frozen")
    try:
        json.loads(params_json(params))
    except (TypeError, ValueError) as exc:
        raise AssertionError(f"{where}: Params must be JSON-serialisable: {exc}") from exc
    assert pickle.loads(pickle.dumps(params)) == params, f"{where}: Params must survive pickling"
    try:
        hashable = hash(params) == hash(replace(params))
    except TypeError as exc:
        raise AssertionError(
            f"{where}: Params must be hashable (use tuples, not lists): {exc}"
        ) from exc
    assert hashable, f"{where}: equal Params must hash equal"


def _run_checked(detector: object, sequence: Sequence, where: str) -> list[list[Detection]]:
    detector.reset(sequence.camera)
    width, height = sequence.camera.size
    out = []
    for frame in sequence.frames():
        before = _image_digest(frame)
        detections = detector.process(frame)
        assert _image_digest(frame) == before, f"{where}: process() modified frame {frame.index}"
        problem = detections_problem(detections, width, height)
        assert not problem, f"{where}: process() at frame {frame.index}: {problem}"
        out.append(detections)
    return out


class _OwnshipSequence(Sequence):
    """The frames of another sequence with straight-and-level ownship data added."""

    def __init__(self, base: Sequence) -> None:
        self.base = base
        self.id, self.meta, self.camera, self.n_frames = (
            base.id,
            base.meta,
            base.camera,
            base.n_frames,
        )

    def frames(self):
        for frame in self.base.frames():
            own = Ownship(frame.t, (55.6 * frame.t, 0.0, 304.8), (55.6, 0.0, 0.0), (0.0, 0.0, 0.0))
            yield Frame(frame.index, frame.t, frame.image, own)

    def truth(self):
        return self.base.truth()


def _with_ownship(sequence: Sequence) -> Sequence:
    return _OwnshipSequence(sequence)
