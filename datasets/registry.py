"""The dataset registry and the dataset plugin protocol.

A dataset is a class with a frozen ``Params`` dataclass whose ``sequences()``
returns the (lazy, picklable) sequences it holds::

    @register("sim")
    class SimDataset:
        Params = SimParams
        group_columns = ("environment", "clouds", "scenario", "altitude")
        def __init__(self, params: SimParams | None = None, *, seed: int = 0): ...
        def sequences(self) -> list[Sequence]: ...

Third-party packages declare ``[project.entry-points."airprox.datasets"]``.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from datasets.model import Sequence
from plumbing.params import check_params_class
from plumbing.plugins import Registry

#: The project's own dataset modules, imported on first discovery.
BUILTIN_MODULES: tuple[str, ...] = (
    "datasets.synthetic",
    "datasets.sim",
    "datasets.halmstad",
    "datasets.aot",
    "datasets.video",
)


@runtime_checkable
class Dataset(Protocol):
    """What the runner needs of a dataset.

    Attributes
    ----------
    Params : type
        Frozen dataclass of parameters, every field defaulted.
    params : Params
        The instance's parameters, as given.
    group_columns : tuple of str
        The `Sequence.meta` keys results are grouped by in reports, outermost
        first.
    quick_params : dict, optional
        The ``Params`` overrides of the dataset's small, short version, which
        ``run --quick`` applies (the simulator's: ``{"profile": "quick"}``). A
        dataset without it has no quick version and ``--quick`` says so.
    """

    Params: type
    params: Any
    group_columns: tuple[str, ...]

    def sequences(self) -> list[Sequence]:
        """The sequences of the dataset, in a fixed order; frames are not decoded."""
        ...


def _validate_dataset_class(cls: type, where: str) -> None:
    if not isinstance(cls, type):
        raise TypeError(f"{where}: must be a class, got {cls!r}")
    check_params_class(getattr(cls, "Params", None), where)
    if not callable(getattr(cls, "sequences", None)):
        raise TypeError(f"{where}: has no sequences() method")
    groups = getattr(cls, "group_columns", None)
    if not (isinstance(groups, tuple) and all(isinstance(g, str) for g in groups)):
        raise TypeError(f"{where}: group_columns must be a tuple of str, got {groups!r}")


registry = Registry(
    kind="dataset",
    group="airprox.datasets",
    builtin_modules=BUILTIN_MODULES,
    validate=_validate_dataset_class,
)

register = registry.register
available = registry.available
get = registry.get
create = registry.create
