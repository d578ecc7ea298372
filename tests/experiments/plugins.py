"""Source of throw-away detector plugins for the runner's tests."""

BROKEN_SOURCE = """
import time
from dataclasses import dataclass

from detectors.base import Detection


@dataclass(frozen=True)
class P:
    fail_at: int = 2


class _Base:
    Params = P

    def __init__(self, params=None, *, seed=0):
        self.params = params if params is not None else P()
        self.seed = seed

    def reset(self, camera):
        self.width = camera.width


class Raises(_Base):
    def process(self, frame):
        if frame.index >= self.params.fail_at:
            raise RuntimeError("deliberate failure")
        return [Detection(0, 0, 4, 4, score=0.5)]


class Malformed(_Base):
    def process(self, frame):
        return [(0, 0, 4, 4)]


class OutOfImage(_Base):
    def process(self, frame):
        return [Detection(0, 0, self.width + 10, 4)]


class Slow(_Base):
    def process(self, frame):
        time.sleep(0.2)
        return []


class Hangs(_Base):
    def process(self, frame):
        time.sleep(30)
        return []


class HangsInReset(_Base):
    def reset(self, camera):
        time.sleep(30)

    def process(self, frame):
        return []


class SwallowsException(_Base):
    # Catches Exception around its work, as careless plugins do.

    def process(self, frame):
        try:
            time.sleep(30)
        except Exception:
            pass
        return []


class SwallowsEverything(_Base):
    # Ignores every interrupt: only killing its process stops it.

    def process(self, frame):
        while True:
            try:
                time.sleep(30)
            except BaseException:
                pass


class Exits(_Base):
    # Stands in for a native crash: the process ends at once.

    def process(self, frame):
        if frame.index >= self.params.fail_at:
            import os

            os._exit(3)
        return []


class NaNAfterConstruction(_Base):
    def process(self, frame):
        d = Detection(0, 0, 4, 4)
        object.__setattr__(d, "x1", float("nan"))
        return [d]


class InvertedAfterConstruction(_Base):
    def process(self, frame):
        d = Detection(0, 0, 4, 4)
        object.__setattr__(d, "x0", 10.0)
        return [d]
"""

BROKEN_ENTRY_POINTS = {
    "airprox.detectors": {
        "raises": "broken_detectors:Raises",
        "malformed": "broken_detectors:Malformed",
        "out-of-image": "broken_detectors:OutOfImage",
        "slow": "broken_detectors:Slow",
        "hangs": "broken_detectors:Hangs",
        "hangs-in-reset": "broken_detectors:HangsInReset",
        "swallows-exception": "broken_detectors:SwallowsException",
        "swallows-everything": "broken_detectors:SwallowsEverything",
        "exits": "broken_detectors:Exits",
        "nan-box": "broken_detectors:NaNAfterConstruction",
        "inverted-box": "broken_detectors:InvertedAfterConstruction",
    }
}


def install_broken(plugin_dist):
    return plugin_dist(
        "airprox-broken-detectors", {"broken_detectors": BROKEN_SOURCE}, BROKEN_ENTRY_POINTS
    )
