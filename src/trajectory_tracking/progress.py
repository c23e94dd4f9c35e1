"""A tiny dependency-free progress bar on stderr for long Monte Carlo runs.

Silent when stderr is not a TTY or when ``quiet`` is set, so logs and tests stay clean.
"""

from __future__ import annotations

import sys
import time
from typing import IO, Optional

BAR_WIDTH = 30
"""Width of the bar [characters]."""

MIN_REDRAW_S = 0.1
"""Minimum time between two redraws [s]."""


class Progress:
    """Progress bar: ``with Progress(total, "exp 4") as p: ... p.update()``.

    Args:
        total: number of units of work.
        label: text before the bar.
        quiet: never draw.
        stream: where to draw (default ``sys.stderr``).
    """

    def __init__(self, total: int, label: str = "", quiet: bool = False,
                 stream: Optional[IO[str]] = None) -> None:
        self.total = max(int(total), 1)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = (not quiet) and bool(isatty and isatty())
        self.done = 0
        self._t0 = time.monotonic()
        self._last = 0.0

    def update(self, n: int = 1) -> None:
        """Advance by ``n`` units and redraw (rate-limited)."""
        self.done = min(self.done + n, self.total)
        now = time.monotonic()
        if self.enabled and (now - self._last >= MIN_REDRAW_S or self.done == self.total):
            self._last = now
            self._draw(now)

    def _draw(self, now: float) -> None:
        frac = self.done / self.total
        fill = round(frac * BAR_WIDTH)
        bar = "#" * fill + "-" * (BAR_WIDTH - fill)
        self.stream.write(f"\r{self.label} [{bar}] {self.done}/{self.total} {now - self._t0:5.1f}s")
        self.stream.flush()

    def close(self) -> None:
        """Finish the line."""
        if self.enabled:
            self._draw(time.monotonic())
            self.stream.write("\n")
            self.stream.flush()
            self.enabled = False

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
