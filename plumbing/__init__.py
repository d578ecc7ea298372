"""Shared plumbing of the five packages: the table layouts every package reads
and writes (`plumbing.schema`), atomic file writes (`plumbing.atomic`) and the
field-check loop of parameter dataclasses (`plumbing.checks`). It imports none of
them, so each may import it.
"""
