"""Progress of long loops: a tqdm bar in a terminal, plain lines in a log.

A bar redrawn in place is what a terminal wants; in a log file (the stream is not
a TTY: ``run all > run.log 2>&1``, a CI job, ``nohup``) tqdm's carriage returns
make one unreadable line, or nothing at all until the end. There `LogProgress`
writes a whole line instead — on every finished item when items are few and slow
(``per_item=True``: a run's jobs, plus a heartbeat line every 30 s while a long
job runs), otherwise at most every ``every_s`` seconds (rendering frames) — with
the count done of the total, the elapsed time and the estimated time left. tqdm
has no such mode (its ``mininterval`` still writes ``\\r``-joined bar fragments),
hence this small class.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from typing import IO, TypeVar

from tqdm import tqdm

T = TypeVar("T")

#: Seconds between two log lines of a loop that is not reported per item.
LOG_EVERY_S = 30.0


def duration(seconds: float) -> str:
    """``seconds`` as ``"42s"``, ``"3m07s"`` or ``"1h02m"``.

    >>> duration(42.4), duration(187), duration(3725)
    ('42s', '3m07s', '1h02m')
    """
    s = round(max(seconds, 0.0))
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{(s % 3600) // 60:02d}m"


class LogProgress:
    """Progress as whole lines: ``"<desc>: 3/36 jobs (8%), elapsed 1m05s, ETA 12m00s"``.

    Parameters
    ----------
    total : int
        Items to do (0 or less: unknown, no percentage or ETA).
    desc : str
        What is counted, the line's prefix (e.g. ``"run"``).
    unit : str
        Name of an item (``"jobs"``, ``"frames"``).
    stream : text stream
        Where lines go.
    per_item : bool
        A line on every `update` (slow items); otherwise one at most every
        ``every_s`` seconds, and always one for the last item.
    every_s : float
        Seconds between lines when not ``per_item``.
    clock : callable
        Monotonic seconds (tests pass a fake one).
    heartbeat : bool
        Also write the line every ``every_s`` seconds while nothing finishes (a
        daemon thread calls `beat`): a run whose jobs take minutes still shows it
        is alive.
    """

    def __init__(
        self,
        total: int,
        desc: str,
        unit: str,
        stream: IO[str],
        per_item: bool = False,
        every_s: float = LOG_EVERY_S,
        clock: Callable[[], float] = time.monotonic,
        heartbeat: bool = False,
    ) -> None:
        self.total = int(total)
        self.desc, self.unit, self.stream = desc, unit, stream
        self.per_item, self.every_s, self.clock = per_item, every_s, clock
        self.done = 0
        self.postfix = ""
        self.start = self.last = clock()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = None
        if heartbeat:
            self._thread = threading.Thread(target=self._beat_loop, daemon=True)
            self._thread.start()

    def line(self) -> str:
        """The progress line for the current state."""
        elapsed = self.clock() - self.start
        parts = [f"{self.desc}: {self.done}/{self.total} {self.unit}"]
        if self.total > 0:
            parts[0] += f" ({100 * self.done / self.total:.0f}%)"
        parts.append(f"elapsed {duration(elapsed)}")
        if self.total > 0 and 0 < self.done < self.total:
            parts.append(f"ETA {duration(elapsed / self.done * (self.total - self.done))}")
        if self.postfix:
            parts.append(self.postfix)
        return ", ".join(parts)

    def set_postfix_str(self, text: str) -> None:
        """Extra text at the end of the line (tqdm's name for it)."""
        self.postfix = text

    def update(self, n: int = 1) -> None:
        """Count ``n`` more items done; write a line if one is due."""
        with self._lock:
            self.done += n
            now = self.clock()
            finished = self.total > 0 and self.done >= self.total
            if self.per_item or finished or now - self.last >= self.every_s:
                self._write(now)

    def beat(self) -> None:
        """Write the line if none was written for ``every_s`` seconds."""
        with self._lock:
            now = self.clock()
            if now - self.last >= self.every_s:
                self._write(now)

    def _write(self, now: float) -> None:
        self.last = now
        print(self.line(), file=self.stream, flush=True)

    def _beat_loop(self) -> None:
        while not self._stop.wait(1.0):
            self.beat()

    def close(self) -> None:
        """Stop the heartbeat, if any."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()


def is_terminal(stream: IO[str]) -> bool:
    """Whether ``stream`` is an interactive terminal."""
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty())


def progress(
    total: int,
    desc: str,
    unit: str,
    stream: IO[str] | None = None,
    per_item: bool = False,
    enabled: bool = True,
    clock: Callable[[], float] = time.monotonic,
    heartbeat: bool = False,
) -> tqdm | LogProgress:
    """A tqdm bar if ``stream`` (default stderr) is a terminal, else a `LogProgress`
    (with ``heartbeat``: a line every 30 s also while nothing finishes).

    Both have ``update(n)``, ``set_postfix_str(text)`` and ``close()``. With
    ``enabled=False`` a disabled tqdm bar (prints nothing).
    """
    stream = sys.stderr if stream is None else stream
    if not enabled or is_terminal(stream):
        return tqdm(
            total=total or None,
            unit=unit,
            desc=desc,
            file=stream,
            disable=not enabled,
            dynamic_ncols=True,
        )
    return LogProgress(
        total, desc, unit, stream, per_item=per_item, clock=clock, heartbeat=heartbeat
    )


def track(
    items: Iterable[T],
    total: int,
    desc: str,
    unit: str,
    stream: IO[str] | None = None,
    clock: Callable[[], float] = time.monotonic,
) -> Iterator[T]:
    """Yield ``items``, reporting progress (bar or log lines every 30 s) as they go."""
    bar = progress(total, desc, unit, stream=stream, clock=clock)
    try:
        for item in items:
            yield item
            bar.update(1)
    finally:
        bar.close()
