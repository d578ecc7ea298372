"""Shared plumbing of the five packages: the table layouts every package reads
and writes (`plumbing.schema`), the pixel-coordinate convention and its OpenCV
conversions (`plumbing.pixels`), atomic file writes (`plumbing.atomic`), parameter
dataclasses' declared constraints, search spaces and overrides (`plumbing.params`)
and the generic plugin registry (`plumbing.plugins`; `detectors.registry` and
`datasets.registry` are its two instances). It imports none of the five, so each
may import it.
"""
