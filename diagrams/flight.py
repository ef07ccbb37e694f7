"""Build and fly any registered vehicle's mission: the builder its registration names, one recorder.

:func:`build` asks the :mod:`vehicles.registry` which builder flies ``mission.vehicle``
and returns its :class:`~diagrams.mission_diagram.MissionDiagram`; :func:`fly` simulates
it on the mission's output grid (rows at ``k * output_step_s``, each after the events of
its instant: :func:`diagrams.recording.record`) and returns a :class:`Flown`.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from systems import precompile
from systems.simulation import make_simulator
from vehicles import registry

from .mission_diagram import MissionDiagram
from .recording import output_times, record


MISSION_ACCURACY = 1e-5
"""Integrator (and witness-localisation) accuracy of a flown mission. Against the stored
accuracy-1e-10 references (``tests/diagrams/test_references.py``) every shipped mission stays within
0.4 mm of the reference path and lands within 0.4 mm with the same touchdown counts, while error-
controlled RK3 needs 28% fewer steps than at 1e-6 (the 1 ms rate ticks are the floor)."""


class Flown(NamedTuple):
    """A flown mission: what was built, the trace columns and rows, and the wall time of the simulation (s)."""

    built: MissionDiagram
    columns: tuple
    data: np.ndarray
    wall_s: float


def build(mission, noise: bool = True, seed: int | None = None) -> MissionDiagram:
    """The diagram of ``mission`` from its vehicle's registered builder (``noise``/``seed`` override the file's)."""
    vehicle = registry.vehicle(mission.vehicle)
    return registry.resolve(vehicle.builder)(mission, vehicle, noise=noise, seed=seed)


def shortened(mission, duration_s: float):
    """The same mission cut to ``duration_s`` (s)."""
    return replace(mission, duration_s=float(duration_s))


def fly(mission, duration_s: float | None = None, noise: bool = True, seed: int | None = None,
        progress=None) -> Flown:
    """Simulate ``mission`` (or its first ``duration_s``); ``progress(fraction)`` is called about 100 times.
    On a cold numba cache the mission's ``kernel_modules`` are compiled in a second process meanwhile
    (:mod:`systems.precompile`).

    Inside :func:`served`, a flight it holds for this mission object (whole, same ``noise`` and ``seed``) is taken
    from there: the diagram is built here, the table comes from where it was flown."""
    if duration_s is None and _SERVED:
        table = _SERVED[-1].get((id(mission), noise, seed))
        if table is not None:
            columns, data, wall_s = table()
            if progress is not None:
                progress(1.0)
            return Flown(build(mission, noise, seed), columns, data, wall_s)
    if duration_s is not None:
        mission = shortened(mission, duration_s)
    built = build(mission, noise, seed)
    precompile.start(built.kernel_modules)  # on a cold cache only: compiled while this flight compiles the rest
    simulator = make_simulator(built.diagram, accuracy=MISSION_ACCURACY)
    times = output_times(mission.duration_s, mission.output_step_s)
    start = time.perf_counter()
    columns, data = record(simulator, built.probes, times, progress, built.event_grid_s)
    return Flown(built, columns, data, time.perf_counter() - start)


def fly_table(mission, noise: bool = True, seed: int | None = None) -> tuple:
    """``(columns, data, wall_s)`` of :func:`fly`: plain data, for a flight in another process."""
    flown = fly(mission, noise=noise, seed=seed)
    return flown.columns, flown.data, flown.wall_s


_SERVED: list = []


@contextmanager
def served(tables: dict):
    """Within the block, :func:`fly` of a mission object ``m`` with ``(noise, seed)`` returns the table
    ``tables[(id(m), noise, seed)]()`` (a callable giving :func:`fly_table`'s triple, e.g. a future's result)
    instead of flying it: flights made elsewhere (in parallel) reach code that calls :func:`fly`."""
    _SERVED.append(dict(tables))
    try:
        yield
    finally:
        _SERVED.pop()
