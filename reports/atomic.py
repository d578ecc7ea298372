"""Moved to `plumbing.atomic` (the store uses it too, and `experiments` should not
depend on `reports` for it); this re-export keeps code written against the old
path working."""

from plumbing.atomic import TEMPORARY_NAME, atomic_path, write_bytes, write_json, write_text

__all__ = ["TEMPORARY_NAME", "atomic_path", "write_bytes", "write_json", "write_text"]
