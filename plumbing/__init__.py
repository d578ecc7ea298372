"""Shared plumbing of the five packages: the table layouts every package reads
and writes (`plumbing.schema`) and atomic file writes (`plumbing.atomic`). It
imports none of them, so each may import it.
"""
