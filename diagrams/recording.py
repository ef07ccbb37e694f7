"""Recording a simulated diagram on a fixed output grid, post-event, into a :class:`qualification`-free table.

At each output time the simulator advances to it and dispatches the events
pending there (``Simulator.AdvancePendingEvents``), so a row shows the state
*after* the discrete updates of that instant (a ``VectorLogSink`` sampled at a
coinciding period would show the pre-update values; architecture.md §7). The
recorded ports are named by their layouts' columns with a prefix.

Lean logging: a :class:`Derived` entry among the probes is not evaluated during the run; its
columns are computed after it, row by row, from recorded columns (the truth navigation record
from the logged plant state, rotor speeds and wind, say, instead of a per-row evaluation of the
truth chain), with the same arithmetic as the port it stands for, so the table is the same.
"""

from __future__ import annotations

import math
import signal
import threading
from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class Probe:
    """One recorded output port: ``prefix`` + the port's layout column names."""

    prefix: str
    port: object
    columns: tuple[str, ...]

    @classmethod
    def of(cls, prefix: str, port, layout) -> "Probe":
        if port.size() != layout.size:
            raise ValueError(f"probe {prefix}: port {port.get_name()} has {port.size()} entries, layout {layout.name} {layout.size}")
        return cls(prefix, port, tuple(layout.columns(prefix)))


@dataclass(frozen=True)
class Derived:
    """Columns computed after the run from recorded ones: ``compute(inputs)`` maps the ``(rows, len(inputs))``
    block of the recorded columns named ``inputs`` to the ``(rows, len(columns))`` block of ``columns``."""

    columns: tuple[str, ...]
    inputs: tuple[str, ...]
    compute: Callable[[np.ndarray], np.ndarray]

    @classmethod
    def of(cls, prefix: str, layout, inputs, compute) -> "Derived":
        return cls(tuple(layout.columns(prefix)), tuple(inputs), compute)


def output_times(duration_s: float, step_s: float) -> np.ndarray:
    """``0, step, 2 step, ..., duration`` computed as ``k * step`` (no accumulated rounding)."""
    n = int(math.floor(duration_s / step_s + 1e-9))
    return np.arange(n + 1) * step_s


def record(simulator, probes, times, progress=None):
    """``(columns, data)``: ``time_s`` and every probe's columns at each time (post-event); a :class:`Derived`
    entry's columns are computed after the run.

    ``progress(fraction)``, when given, is called about a hundred times. A Ctrl-C (SIGINT, main
    thread) during the run is held until the current row is recorded and then raised here as
    ``KeyboardInterrupt``: raised inside a Python callback that Drake's C++ is running, it would
    reach the caller as a RuntimeError of the simulator instead.
    """
    columns = ("time_s",) + tuple(c for p in probes for c in p.columns)
    data = np.empty((len(times), len(columns)))
    context = simulator.get_context()
    ends = np.cumsum([1] + [len(p.columns) for p in probes]).tolist()
    slots = [(p.port, p.port.get_system().GetMyContextFromRoot(context), a, b)
             for p, a, b in zip(probes, ends[:-1], ends[1:]) if isinstance(p, Probe)]
    every = max(1, len(times) // 100)
    interrupted = []
    held = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, lambda *_: interrupted.append(True)) if held else None
    try:
        for k, t in enumerate(times):
            if t > context.get_time():
                simulator.AdvanceTo(t)
            simulator.AdvancePendingEvents()
            row = data[k]
            row[0] = t
            for port, c, a, b in slots:
                row[a:b] = port.Eval(c)
            if interrupted:
                raise KeyboardInterrupt
            if progress is not None and (k % every == 0 or k == len(times) - 1):
                progress((k + 1) / len(times))
    finally:
        if held:
            signal.signal(signal.SIGINT, previous)
    for p, a, b in zip(probes, ends[:-1], ends[1:]):
        if isinstance(p, Derived):
            data[:, a:b] = p.compute(data[:, [columns.index(c) for c in p.inputs]])
    return columns, data
