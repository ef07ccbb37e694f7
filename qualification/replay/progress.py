"""A one-line progress bar on standard error for long replays (only on a terminal)."""

from __future__ import annotations

import sys
import time

WIDTH = 30
INTERVAL_S = 0.25


class Progress:
    """``label [#####.....]  42%  12.3 s of log`` rewritten in place at most every 0.25 s; silent when
    ``enabled`` is false or standard error is not a terminal."""

    def __init__(self, label: str, total: int, enabled: bool = True, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = enabled and total > 0 and (stream is not None or self.stream.isatty())
        self.label, self.total = label, total
        self._last = 0.0
        self._shown = False

    def update(self, done: int, log_time_s: float) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self._last < INTERVAL_S and done < self.total:
            return
        self._last = now
        frac = done / self.total
        filled = int(round(frac * WIDTH))
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (WIDTH - filled)}] {frac:4.0%}  "
                          f"{log_time_s:7.1f} s of log")
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        if self._shown:
            self.stream.write("\n")
            self.stream.flush()
