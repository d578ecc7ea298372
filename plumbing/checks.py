"""Field checks of frozen parameter dataclasses: one loop and one message format.

A ``__post_init__`` lists ``(field, ok, rule)`` triples and calls `check_fields`,
which raises on the first that fails with
``<Params>: field '<field>' must be <rule>, got <value>``.
"""

from __future__ import annotations

from collections.abc import Iterable


def check_fields(params: object, checks: Iterable[tuple[str, bool, str]]) -> None:
    """Raise ValueError naming the first failed check of ``params``.

    Parameters
    ----------
    params : dataclass instance
        The parameters checked (its class name and the field's value go into the
        message).
    checks : iterable of (str, bool, str)
        ``(field name, whether its value is valid, the rule in words)``.

    Raises
    ------
    ValueError
        ``"<Params>: field '<name>' must be <rule>, got <value!r>"``.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class P:
    ...     k: int = 0
    >>> check_fields(P(k=-1), [("k", P(k=-1).k >= 0, ">= 0")])
    Traceback (most recent call last):
    ...
    ValueError: P: field 'k' must be >= 0, got -1
    """
    for name, ok, rule in checks:
        if not ok:
            raise ValueError(
                f"{type(params).__name__}: field '{name}' must be {rule}, "
                f"got {getattr(params, name)!r}"
            )
