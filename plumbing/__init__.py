"""Shared plumbing of the five packages: the table layouts every package reads
and writes (`plumbing.schema`), atomic file writes (`plumbing.atomic`) and the
parameter dataclasses' declared constraints, search spaces and overrides
(`plumbing.params`). It imports none of the five, so each may import it.
"""
