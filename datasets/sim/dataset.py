"""The `sim` dataset: the paper's 36 airprox encounters, rendered on demand."""

from __future__ import annotations

from dataclasses import replace
from types import MappingProxyType

from datasets.model import Sequence
from datasets.registry import register
from datasets.sim.encounter import daa_visible
from datasets.sim.params import NONE_MANOEUVRES, NONE_SCENARIO, SimParams
from datasets.sim.sequence import SimSequence


def none_manoeuvre(params: SimParams, flight: int, environment: str, clouds: str) -> dict:
    """`OwnshipParams` overrides of intruder-free flight ``flight`` of the ``daa``
    grid (`SimParams.none_manoeuvres`; a constant turn away from the clear
    ocean becomes S-turns with a climb or descent)."""
    name = params.none_manoeuvres[flight % len(params.none_manoeuvres)]
    return manoeuvre_overrides(name, environment, clouds)


def manoeuvre_overrides(name: str, environment: str, clouds: str) -> dict:
    """`OwnshipParams` overrides of the `NONE_MANOEUVRES` entry ``name`` in an
    environment: a constant turn away from the clear ocean (it would leave the
    mountain valley or meet the scattered clouds) becomes S-turns with a climb
    (``turn-left``) or a descent (``turn-right``)."""
    if name.startswith("turn-") and (environment != "ocean" or clouds == "yes"):
        name = "weave-left+climb" if name == "turn-left" else "weave-right+descent"
    return dict(NONE_MANOEUVRES[name])


@register("sim")
class SimDataset:
    """The flight simulator's encounter grid (paper, section 4.1).

    ``environments x clouds x scenarios x altitudes`` sequences in that nesting
    order (36 by default), then, with ``include_none``, one ``none`` sequence (no
    intruder) per environment and clouds.

    With ``encounters = "daa"`` (the detect-and-avoid grid, sim README):
    ``environments x clouds x ownship speeds x scenarios x altitudes``, leaving out
    the kinds a forward camera cannot see at a speed (`daa_visible`), then
    ``none_flights`` intruder-free flights per environment and clouds. Each kind
    is followed by its copies flown with the ownship manoeuvres of
    `DaaGridParams.manoeuvres` (none by default).

    Parameters
    ----------
    params : SimParams, optional
        Defaults to ``SimParams()`` (the paper grid at 640 x 480).
    seed : int
        Fixes every random choice (textures, clouds, noise, jitter).

    Examples
    --------
    >>> ds = SimDataset(SimParams(profile="quick"))
    >>> [s.id for s in ds.sequences()][:2]
    ['ocean-clear-head-on-higher', 'ocean-clear-head-on-same']
    """

    Params = SimParams
    group_columns = ("environment", "clouds", "scenario", "altitude")
    #: ``run --quick``: the same grid, small and short (`datasets.sim.params.QuickParams`).
    quick_params = MappingProxyType({"profile": "quick"})

    def __init__(self, params: SimParams | None = None, *, seed: int = 0) -> None:
        self.params = params if params is not None else SimParams()
        self.seed = seed

    def sequences(self) -> list[Sequence]:
        p = self.params
        if p.encounters == "daa":
            return self._daa_sequences()
        out: list[Sequence] = []
        for env in p.environments:
            for clouds in p.clouds:
                for scenario in p.scenarios:
                    for altitude in p.altitudes:
                        out.append(SimSequence(p, env, clouds, scenario, altitude, self.seed))
        if p.include_none:
            for env in p.environments:
                for clouds in p.clouds:
                    out.append(SimSequence(p, env, clouds, NONE_SCENARIO, "", self.seed))
        return out

    def _daa_sequences(self) -> list[Sequence]:
        p = self.params
        speeds = p.ownship_speeds_kt or (p.ownship.speed_kt,)
        heights = p.none_heights_ft or (p.ownship.height_ft,)
        out: list[Sequence] = []
        for env in p.environments:
            for clouds in p.clouds:
                for speed in speeds:
                    q = replace(p, ownship=replace(p.ownship, speed_kt=speed))
                    for scenario in p.scenarios:
                        if daa_visible(scenario, q) is not None:
                            continue
                        for altitude in p.altitudes:
                            if daa_visible(scenario, q, altitude) is not None:
                                continue  # a manoeuvre took the start behind the wing
                            out.append(SimSequence(q, env, clouds, scenario, altitude, self.seed))
                        for name in p.daa.manoeuvres:  # opt-in manoeuvring copies
                            own = replace(q.ownship, **manoeuvre_overrides(name, env, clouds))
                            m = replace(q, ownship=own)
                            for altitude in p.altitudes:
                                if daa_visible(scenario, m, altitude) is not None:
                                    continue
                                out.append(
                                    SimSequence(m, env, clouds, scenario, altitude, self.seed)
                                )
        if p.include_none:
            for env in p.environments:
                for clouds in p.clouds:
                    for i in range(p.none_flights):
                        own = replace(
                            p.ownship,
                            speed_kt=speeds[i % len(speeds)],
                            height_ft=heights[(i // len(speeds)) % len(heights)],
                            **none_manoeuvre(p, i, env, clouds),
                        )
                        q = replace(p, ownship=own)
                        out.append(
                            SimSequence(q, env, clouds, NONE_SCENARIO, "", self.seed, flight=i)
                        )
        return out
