"""The wind of a mission in its diagram: one :class:`~systems.wind.WindSystem` named ``wind`` and its probes.

Both builders (:mod:`diagrams.rdd2`, :mod:`diagrams.cubs2`) call :func:`add_wind`: a mission without a
``[wind]`` table gets no wind system (the plant's ``wind_world`` input stays unconnected: still air, at
the cost of a plant without wind), so its trace is unchanged.
"""

from __future__ import annotations

from systems.wind import TURBULENCE, WIND_BODY, WIND_WORLD, WindSystem

from .recording import Probe


def add_wind(builder, plant, mission, seed: int):
    """The mission's :class:`~systems.wind.WindSystem` named ``wind``, between the plant's ``state`` and its
    ``wind_world`` input (turbulence seed: the wind table's, else ``seed``); None (and nothing added, the plant
    in still air at today's cost) when the mission has no ``[wind]`` table."""
    if getattr(mission, "wind", None) is None:
        return None
    wind = builder.AddNamedSystem("wind", WindSystem(mission.wind, seed=seed))
    builder.Connect(plant.GetOutputPort("state"), wind.vehicle_state_port)
    builder.Connect(wind.wind_world_port, plant.GetInputPort("wind_world"))
    return wind


def wind_probes(wind) -> list:
    """The recorded wind: ``wind.wind_world`` (ENU), ``wind.wind_body`` (FLU) and ``wind.turbulence`` (u v w)."""
    return [Probe.of("wind.wind_world", wind.wind_world_port, WIND_WORLD),
            Probe.of("wind.wind_body", wind.wind_body_port, WIND_BODY),
            Probe.of("wind.turbulence", wind.turbulence_port, TURBULENCE)]
