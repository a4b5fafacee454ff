"""A one-line progress bar on stderr, shown only on a terminal."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    """Callable ``(phase, fraction)`` that redraws at most 10 times a second."""

    def __init__(self, stream=None, width: int = 30):
        self.stream = stream or sys.stderr
        self.enabled = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.width = width
        self._last = 0.0

    def __call__(self, phase: str, fraction: float) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if fraction < 1.0 and now - self._last < 0.1:
            return
        self._last = now
        filled = int(round(self.width * fraction))
        bar = "#" * filled + "-" * (self.width - filled)
        self.stream.write(f"\r{phase:<9} [{bar}] {100 * fraction:5.1f}%")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\r" + " " * (self.width + 20) + "\r")
            self.stream.flush()
