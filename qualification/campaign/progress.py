"""The campaign progress bar: runs done, pass rate so far, ETA (stderr).

On a terminal one line redrawn in place (``\\r``); otherwise (a log, CI) a line every 5 % of the runs and at
the end. The ETA is the remaining runs times the mean wall time per completed run of this session divided
over the workers, i.e. the elapsed time per run done so far.
"""

from __future__ import annotations

import sys
import time

WIDTH = 24


def eta_text(seconds: float) -> str:
    if seconds != seconds or seconds == float("inf"):
        return "--"
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else f"{m}m{s:02d}s" if m else f"{s}s"


class ProgressBar:
    """``update(row)`` after each finished run; ``done`` and ``passed`` count the resumed rows too."""

    def __init__(self, total: int, done: int = 0, passed: int = 0, stream=None):
        self.stream = stream or sys.stderr
        self.total, self.done, self.passed = total, done, passed
        self._resumed = done
        self._start = time.perf_counter()
        self._tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._step = max(1, total // 20)

    def line(self) -> str:
        fraction = self.done / self.total if self.total else 1.0
        filled = int(round(WIDTH * fraction))
        new = self.done - self._resumed
        elapsed = time.perf_counter() - self._start
        eta = elapsed / new * (self.total - self.done) if new else float("nan")
        rate = f"{100.0 * self.passed / self.done:5.1f}%" if self.done else "  -- "
        return (f"[{'#' * filled}{'.' * (WIDTH - filled)}] {self.done}/{self.total} runs, pass rate {rate} so far, "
                f"ETA {eta_text(eta if self.done < self.total else 0.0)}")

    def update(self, row: dict) -> None:
        self.done += 1
        self.passed += row["status"] == "passed"
        if self._tty:
            self.stream.write("\r" + self.line() + ("\n" if self.done == self.total else ""))
        elif self.done % self._step == 0 or self.done == self.total:
            self.stream.write(self.line() + "\n")
        self.stream.flush()
