"""The detector registry.

In-tree detectors register with ``@register(name)``; third-party packages declare
an entry point in the group ``airprox.detectors``::

    [project.entry-points."airprox.detectors"]
    my-detector = "my_package.module:MyDetector"

`available` lists every name and where it comes from without importing any
third-party plugin; `get` loads one; `create` instantiates it with parameter
overrides checked by name and type.
"""

from __future__ import annotations

from detectors.base import validate_detector_class
from plumbing.plugins import Registry

#: The project's own detector modules, imported on first discovery.
BUILTIN_MODULES: tuple[str, ...] = (
    "detectors.framediff",
    "detectors.fusion.detector",
    "detectors.ofdbscan.detector",
    "detectors.ofownship.detector",
    "detectors.pfsaa.detector",
    "detectors.tbd",
    "detectors.egodiff.detector",
)

registry = Registry(
    kind="detector",
    group="airprox.detectors",
    builtin_modules=BUILTIN_MODULES,
    validate=validate_detector_class,
)

register = registry.register
available = registry.available
get = registry.get
create = registry.create
