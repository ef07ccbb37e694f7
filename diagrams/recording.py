"""Recording a simulated diagram on a fixed output grid, post-event, into a :class:`qualification`-free table.

A row shows the state *after* the discrete updates of its instant (a ``VectorLogSink`` sampled at a
coinciding period would show the pre-update values; architecture.md §7). The recorded ports are named
by their layouts' columns with a prefix.

Two ways to get there. In general, at each output time the simulator advances to it and dispatches
the events pending there (``Simulator.AdvancePendingEvents``), and every probe is read. That call is
``AdvanceTo(now)``: after the events Drake takes a zero-length integrator step, which costs a full set
of derivative and witness evaluations per row (a fifth of the work of a 1 kHz diagram logged every
5 ms). When the diagram's events all lie on a known grid (``event_grid_s``: every periodic event at an
integer multiple of it, and no event at those instants changes the continuous state), the rows are read
without it, by a simulator monitor (called by Drake after every step) while the simulator advances in
about a hundred ``AdvanceTo`` calls: at the end of the step that lands on a row's instant ``t`` (before
its events) the monitor keeps the continuous state ``x(t)``; at the end of the next step (after the
events of ``t``, and before those of any later instant, a witness event included) it sets the context
back to ``(t, x(t))``, which with the discrete state after the events of ``t`` is exactly the
post-event context of ``t``, reads every probe, and restores the context (nothing of it is kept by
the integrator between steps): the same table bit for bit, no zero-length steps, and no
``AdvanceTo`` per row (each costs the active witness functions and the call). The last row is read
after ``AdvancePendingEvents`` (the simulation ends at the last output time, post-event).

A :class:`StateProbe` reads columns straight from a subsystem's continuous state (a plant's state and rotor
speeds, say), without evaluating the Python output port that would copy them.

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
from pydrake.systems.framework import EventStatus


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
class StateProbe:
    """Columns read straight from a subsystem's continuous state, no port evaluated: ``prefix`` + the layout's
    columns get ``x[first:first + size]`` (times ``scale`` when given, elementwise as a port's calc would).

    A plant output that only copies (or scales) part of the continuous state is a Python calc evaluated per
    row; read this way the row costs one state copy and gives the same numbers.
    """

    prefix: str
    system: object
    columns: tuple[str, ...]
    first: int
    scale: float | None = None

    @classmethod
    def of(cls, prefix: str, system, layout, first: int = 0, scale: float | None = None) -> "StateProbe":
        n = system.num_continuous_states()
        if not 0 <= first <= n - layout.size:
            raise ValueError(f"state probe {prefix}: entries {first}..{first + layout.size - 1} of layout "
                             f"{layout.name} lie outside the {n} continuous states of {system.get_name()}")
        return cls(prefix, system, tuple(layout.columns(prefix)), first, scale)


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


def record(simulator, probes, times, progress=None, event_grid_s: float | None = None):
    """``(columns, data)``: ``time_s`` and every probe's columns at each time (post-event); a :class:`Derived`
    entry's columns are computed after the run.

    ``event_grid_s``: every periodic event of the diagram lies on ``n * event_grid_s`` (the base tick) and no
    event there changes the continuous state. With it and output times on the grid at least one grid step
    apart, the rows are read by a monitor at the grid instants as Drake computes them (``n * event_grid_s``),
    without zero-length steps (module docstring); otherwise (or when the simulator already has a monitor, or
    its time is past the first output time) after ``AdvancePendingEvents``.

    ``progress(fraction)``, when given, is called about a hundred times. A Ctrl-C (SIGINT, main
    thread) during the run is held until the current row (on the grid: the current hundredth) is recorded
    and then raised here as
    ``KeyboardInterrupt``: raised inside a Python callback that Drake's C++ is running, it would
    reach the caller as a RuntimeError of the simulator instead.
    """
    columns = ("time_s",) + tuple(c for p in probes for c in p.columns)
    data = np.empty((len(times), len(columns)))
    context = simulator.get_context()
    ends = np.cumsum([1] + [len(p.columns) for p in probes]).tolist()
    slots = [(p.port, p.port.get_system().GetMyContextFromRoot(context), a, b)
             for p, a, b in zip(probes, ends[:-1], ends[1:]) if isinstance(p, Probe)]
    slots += [(p, p.system.GetMyContextFromRoot(context), a, b)
              for p, a, b in zip(probes, ends[:-1], ends[1:]) if isinstance(p, StateProbe)]
    grid = _grid_ticks(times, event_grid_s)  # output times as grid ticks: rows read by a monitor (module docstring)
    every = max(1, len(times) // 100)
    interrupted = []
    held = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, lambda *_: interrupted.append(True)) if held else None
    last = len(times) - 1
    first = 0
    try:
        if grid is not None and simulator.get_monitor() is None and context.get_time() <= grid[0] * event_grid_s:
            first = _record_on_grid(simulator, times, grid, event_grid_s, data, slots, progress, interrupted, every)
        for k in range(first, len(times)):
            t = times[k]
            row = data[k]
            row[0] = t
            if t > context.get_time():
                simulator.AdvanceTo(t if grid is None else grid[k] * event_grid_s)
            simulator.AdvancePendingEvents()
            _read(row, slots)
            if interrupted:
                raise KeyboardInterrupt
            if progress is not None and (k % every == 0 or k == last):
                progress((k + 1) / len(times))
    finally:
        if held:
            signal.signal(signal.SIGINT, previous)
    for p, a, b in zip(probes, ends[:-1], ends[1:]):
        if isinstance(p, Derived):
            data[:, a:b] = p.compute(data[:, [columns.index(c) for c in p.inputs]])
    return columns, data


class _GridRows:
    """The simulator monitor of :func:`_record_on_grid`: called after every step, it keeps ``x(t)`` at the end of
    the step that lands on a row's grid instant ``t`` (before its events), and at the end of the first step past
    ``t`` (after the events of ``t``, before any later one) reads the row from the post-event context of ``t``:
    time and continuous state set back to ``(t, x(t))``, the probes read, the context restored."""

    def __init__(self, simulator, times, instants, data, slots, stop: int):
        self.mutable = simulator.get_mutable_context()
        self.times, self.instants, self.data, self.slots, self.stop = times, instants, data, slots, stop
        self.next = 0  # the next row to read
        self.kept = None  # x(t) of that row, once its instant is reached
        self.error = None
        self._ok = EventStatus.DidNothing()

    def __call__(self, context):
        try:
            t = context.get_time()
            k = self.next
            if self.kept is not None and t > self.instants[k] * (1.0 + 1e-12) + 1e-15:
                now, ahead = t, context.get_continuous_state_vector().CopyToVector()
                self.mutable.SetTimeAndContinuousState(self.instants[k], self.kept)
                row = self.data[k]
                row[0] = self.times[k]
                _read(row, self.slots)
                self.mutable.SetTimeAndContinuousState(now, ahead)
                self.kept = None
                k = self.next = k + 1
            if k < self.stop and t == self.instants[k]:  # (again at Initialize: its events may set the state)
                self.kept = context.get_continuous_state_vector().CopyToVector()
            return self._ok
        except BaseException as error:  # raised again by _record_on_grid, outside Drake's C++
            self.error = error
            return EventStatus.Failed(None, f"recording row {self.next}: {error}")


def _record_on_grid(simulator, times, grid, event_grid_s, data, slots, progress, interrupted, every) -> int:
    """Rows ``0 .. len(times) - 2`` of :func:`record` read by a :class:`_GridRows` monitor while the simulator
    advances in about a hundred ``AdvanceTo`` calls (progress and Ctrl-C between them); returns the index of the
    first row left to read (the last one, read after its events)."""
    last = len(times) - 1
    instants = [k * event_grid_s for k in grid]
    rows = _GridRows(simulator, times, instants, data, slots, last)
    simulator.set_monitor(rows)
    try:
        rows(simulator.get_context())  # the context now: the first row's instant is kept if it is there
        for stop in list(range(every, last, every)) + [last]:
            try:
                simulator.AdvanceTo(instants[stop])
            except RuntimeError:
                if rows.error is not None:
                    raise rows.error from None
                raise
            if rows.error is not None:
                raise rows.error
            if interrupted:
                raise KeyboardInterrupt
            if progress is not None:
                progress(rows.next / len(times))
    finally:
        simulator.clear_monitor()
    return rows.next


def event_grid(base_s: float, periods) -> float | None:
    """``base_s`` when every period (s) of the diagram's periodic events (all at offset 0) is a whole multiple of
    it, else None: the ``event_grid_s`` of :func:`record`."""
    for period in periods:
        n = round(period / base_s)
        if n < 1 or abs(n * base_s - period) > 1e-9 * period:
            return None
    return float(base_s)


def _read(row, slots) -> None:
    for source, c, a, b in slots:
        if isinstance(source, StateProbe):
            x = c.get_continuous_state_vector().CopyToVector()[source.first:source.first + b - a]
            row[a:b] = x if source.scale is None else x * source.scale
        else:
            row[a:b] = source.Eval(c)


def _grid_ticks(times, event_grid_s):
    """The output times as whole grid ticks (ints), or None unless they are all on the grid and at least one
    tick apart (each row is read one tick after its output time)."""
    if event_grid_s is None or len(times) < 2:
        return None
    ticks = np.rint(np.asarray(times) / event_grid_s)
    if np.any(np.abs(ticks * event_grid_s - times) > 1e-9 * max(1.0, float(np.max(np.abs(times))))) or np.any(
            np.diff(ticks) < 1):
        return None
    return ticks.astype(np.int64).tolist()
