"""Evidence sources of the `fusion` detector and how a track id names its confirmer.

A `fusion` track is confirmed by one of two sources: the track-before-detect
filter bank (``"tbd"``, the far, few-pixel phase) or the registered frame
difference (``"diff"``, once the target is large enough to change the image), or
by both on the same frame (``"both"``). `Detection` has no free-form label
field, so the confirming source is encoded in the track id, which every stored
detection keeps: ``track = 4 * serial + code`` with ``code`` 1 (tbd), 2 (diff)
or 3 (both), a bit mask. `confirmed_by` reads it back, so the stored results
alone say which stage confirmed each encounter. Ids are given when a track is
confirmed, so they stay unique within a sequence.

>>> track_id(0, "diff")
2
>>> confirmed_by(track_id(5, "tbd"))
'tbd'
"""

from __future__ import annotations

from typing import Literal

Source = Literal["tbd", "diff", "both"]

#: Bit of each evidence source; "both" is their union.
TBD = 1
DIFF = 2
CODES: dict[str, int] = {"tbd": TBD, "diff": DIFF, "both": TBD | DIFF}
NAMES: dict[int, str] = {code: name for name, code in CODES.items()}


def track_id(serial: int, source: str) -> int:
    """Track id of the ``serial``-th confirmed track of a sequence (from 0),
    confirmed by ``source`` (``"tbd"``, ``"diff"`` or ``"both"``)."""
    if source not in CODES:
        raise ValueError(f"source must be one of {', '.join(CODES)}, got {source!r}")
    if serial < 0:
        raise ValueError(f"serial must be >= 0, got {serial}")
    return 4 * serial + CODES[source]


def confirmed_by(track: int) -> str:
    """The source that confirmed the track with id ``track`` (`track_id`'s inverse)."""
    code = int(track) % 4
    if code not in NAMES:
        raise ValueError(f"track id {track} is not a fusion track id (its code is {code})")
    return NAMES[code]


def source_name(mask: int) -> str:
    """``"tbd"``, ``"diff"`` or ``"both"`` for a non-zero bit mask of sources."""
    if mask not in NAMES:
        raise ValueError(f"source mask must be 1, 2 or 3, got {mask}")
    return NAMES[mask]
