"""Traces: every logged signal of a mission on one time grid, named by the port layouts.

A :class:`Trace` is a table with a ``time_s`` column first; column names come
from :meth:`systems.layouts.VectorLayout.columns` with the logging system's name
as prefix (``plant.state.position_world.x``). The canonical 7-column trajectory
log (``time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad``) is derived from it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import artifacts
from .trajectory_log import TrajectoryLog


@dataclass(frozen=True)
class Trace:
    """A logged mission: ``data[:, 0]`` is ``time_s``; ``columns`` names every column."""

    columns: tuple[str, ...]
    data: np.ndarray = field(repr=False)

    def __post_init__(self):
        if self.columns[0] != "time_s" or self.data.ndim != 2 or self.data.shape[1] != len(self.columns):
            raise ValueError(f"trace: time_s first and {len(self.columns)} columns expected, got {self.data.shape}")
        if len(set(self.columns)) != len(self.columns):
            raise ValueError("trace: duplicate column names")
        self.data.setflags(write=False)

    @property
    def time_s(self) -> np.ndarray:
        return self.data[:, 0]

    def column(self, name: str) -> np.ndarray:
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(f"trace has no column {name!r}") from None

    def columns_with_prefix(self, prefix: str) -> np.ndarray:
        """The columns whose names start with ``prefix`` (in order), as an (N, k) array."""
        idx = [i for i, c in enumerate(self.columns) if c.startswith(prefix)]
        if not idx:
            raise KeyError(f"trace has no columns starting with {prefix!r}")
        return self.data[:, idx]

    def write_csv(self, path):
        return artifacts.write_csv(path, self.columns, self.data)


def trajectory(trace: Trace, position_prefix: str, euler_prefix: str) -> TrajectoryLog:
    """The canonical trajectory log of ``trace``: its times, the 3 position and the 3 roll-pitch-yaw columns."""
    return TrajectoryLog(trace.time_s, trace.columns_with_prefix(position_prefix),
                         trace.columns_with_prefix(euler_prefix), source="trace")
