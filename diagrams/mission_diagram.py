"""The one record every mission builder returns: :class:`MissionDiagram`.

A built mission is its Drake :class:`~pydrake.systems.framework.Diagram`, the named
subsystems in it, the exported output ports, the probes recorded on the output grid,
and the navigation settings actually used (the sensor suite the sensors were built
with and the estimator configuration the filter was told; None for a mission flown on
truth alone), so that qualification reads numbers from what flew instead of restating them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np


@dataclass(frozen=True, eq=False)
class MissionDiagram:
    """A built mission (immutable record); ``built["plant"]`` is the subsystem named ``plant``."""

    mission: object
    """The validated mission (:mod:`vehicles.missions`)."""
    vehicle: object
    """The :class:`vehicles.registry.Vehicle` that flies it."""
    diagram: object
    """The pydrake Diagram."""
    systems: MappingProxyType = field(repr=False)
    """Every named subsystem by its name in the diagram."""
    exported: tuple = ()
    """The names of the diagram's exported output ports."""
    probes: tuple = field(default=(), repr=False)
    """The recorded ports (:class:`diagrams.recording.Probe`), in trace column order."""
    initial_state: np.ndarray = field(default=None, repr=False)
    """The plant's initial continuous state."""
    sensor_suite: object = field(default=None, repr=False)
    """The :class:`systems.sensor_suite.SensorSuite` the sensors were built with (None: no sensors)."""
    estimator: object = field(default=None, repr=False)
    """The estimator configuration the filter was told (None: no estimator)."""
    settings: MappingProxyType = field(default_factory=lambda: MappingProxyType({}), repr=False)
    """Builder-specific parameters actually used (e.g. CUBS2's outer-loop parameters)."""
    event_grid_s: float | None = None
    """The base tick every periodic event of the diagram lies on (s), or None: lets
    :func:`diagrams.recording.record` read the rows without zero-length steps."""
    kernel_modules: tuple = ()
    """Modules of compiled kernels the flight runs that :func:`diagrams.flight.fly` may have compiled ahead in a
    second process on a cold cache (:mod:`systems.precompile`)."""

    def __post_init__(self):
        object.__setattr__(self, "systems", MappingProxyType(dict(self.systems)))
        object.__setattr__(self, "settings", MappingProxyType(dict(self.settings)))

    def __getitem__(self, name: str):
        try:
            return self.systems[name]
        except KeyError:
            raise KeyError(f"{self.diagram.get_name()} has no subsystem {name!r}; subsystems: "
                           f"{', '.join(self.systems)}") from None
