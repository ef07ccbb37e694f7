"""The wind source: :class:`WindSystem`, steady wind + 1-cosine gusts + Dryden turbulence at the vehicle.

The model (profiles, gust shape, MIL-F-8785C scale lengths and intensities, the exact sampled
shaping filters, the frozen-turbulence map) is :mod:`systems.wind_model`; this module is the Drake
system over it and the port layouts the plants read (:data:`WIND_WORLD`).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from geometry import checks, quaternion

from . import noise
from .layouts import Field, VectorLayout
from .rigid_body import STATE
from .wind_model import CHANNELS, DrydenFilter, WindConfig, gust_profile, steady_wind

WIND_WORLD = VectorLayout("wind_world", [Field("wind_world", 3, "m/s", "wind velocity (air relative to ground), ENU")])
"""The wind at the vehicle, ENU world frame (m/s): the plants' ``wind_world`` input."""
WIND_BODY = VectorLayout("wind_body", [Field("wind_body", 3, "m/s", "wind velocity, FLU body frame")])
"""The same wind in the vehicle's FLU body frame (m/s): ``R(q)^T wind_world``."""
AIRSPEED = VectorLayout("airspeed", [Field("airspeed", 1, "m/s", "the vehicle's speed through the air")])
"""The optional airspeed input of the frozen-turbulence map (m/s)."""
TURBULENCE = VectorLayout("turbulence", [
    Field("turbulence", 3, "m/s", "held Dryden turbulence in its axes: u along the mean wind, v left, w up",
          ("u", "v", "w"))])
"""The held turbulence components (m/s) in the turbulence axes (:attr:`WindConfig.turbulence_axes`)."""

_FILTER = slice(0, 5)
_AIR_DISTANCE = 5
_TURBULENCE = slice(6, 9)
_GUST = slice(9, 12)
_GUST_START = 12
DISCRETE_STATE_SIZE = 12
"""Discrete state: filter (5), air-path distance (m), held turbulence u v w (m/s), held gust ENU (m/s),
then one air-path distance at the start of each gust laid out in space (-1 until it starts)."""


class WindSystem(LeafSystem):
    """The wind at the vehicle: steady wind (height profile) + discrete gusts + Dryden turbulence.

    ::

                       ┌────────────┐ ──▶ wind_world   (3, ENU)
        vehicle_state ▶│ WindSystem │ ──▶ wind_body    (3, FLU)
        airspeed ─────▶│            │ ──▶ turbulence   (3, u v w)
                       └────────────┘

    .. pydrake_system::

        name: WindSystem
        input_ports:
        - vehicle_state
        - airspeed
        output_ports:
        - wind_world
        - wind_body
        - turbulence

    Port attributes: ``vehicle_state_port``, ``airspeed_port``, ``wind_world_port``,
    ``wind_body_port``, ``turbulence_port``.

    Inputs: ``vehicle_state`` (:data:`systems.rigid_body.STATE`: the position gives the height above
    ground ``z - ground_height_m``, the attitude the body components, the body velocity the airspeed
    when ``airspeed`` is not connected); ``airspeed`` (1, m/s, optional: connected, it is the
    frozen-turbulence speed and the air-path speed of the gusts laid out in space; unconnected, the
    system uses ``|R v_b - wind|`` with the wind it outputs).

    Outputs (no dependence on ``airspeed``, so no algebraic loop through a plant's air data):
    ``wind_world = steady(h) + gusts + turbulence`` (ENU, m/s; a profiled steady part is continuous in
    the height, a uniform one constant, so the output is then cached between samples; the gusts and
    the turbulence are sampled every ``config.sample_period_s`` from t = 0 and held); ``wind_body = R(q)^T wind_world`` (FLU, m/s; ``R`` the raw Hamilton matrix the plants use);
    ``turbulence`` the held turbulence components in their axes (m/s).

    State: none for a steady wind alone, or with zero turbulence and zero-amplitude gusts (the output is
    then a pure function of the position, with no events);
    otherwise the discrete state of :data:`DISCRETE_STATE_SIZE` (+ one entry per gust laid out in space) and
    a periodic update. Sample ``k`` (at ``t_k = k h``) draws the five normal deviates of index ``k``
    on :data:`systems.wind_model.CHANNELS` under the turbulence seed (``seed`` when the
    configuration gives none): sample 0 from the stationary distribution, the next ones by the
    exact filter step at the airspeed ``max(V, minimum_airspeed_m_s)`` and the scale lengths of
    the height at ``t_k``; the intensities of that height scale the unit-variance outputs.

    Scalar type: float only (a sampled source; the plants are scalar-templated and linearise with
    their ``wind_world`` input fixed).
    """

    def __init__(self, config: WindConfig, seed: int = 0):
        super().__init__()
        checks.instance_of("config", config, WindConfig)
        self.config = config
        turbulence = config.turbulence
        self.seed = noise.check_integer("seed", seed if turbulence is None or turbulence.seed is None
                                        else turbulence.seed, 0, noise.MASK64)
        self._source = noise.NormalSource(self.seed, CHANNELS) if turbulence is not None else None
        self._axes = config.turbulence_axes
        self._space_gusts = [i for i, g in enumerate(config.gusts) if g.in_space]
        # zero turbulence and zero gusts need no samples: the wind is then exactly the steady one, event-free
        self.sampled = (turbulence is not None and not turbulence.is_zero) or any(g.amplitude_m_s > 0.0
                                                                                  for g in config.gusts)

        self.vehicle_state_port = STATE.declare_input(self, "vehicle_state")
        self.airspeed_port = AIRSPEED.declare_input(self)
        # A uniform steady wind does not depend on where the vehicle is: the world wind then changes only at
        # the samples (the plants' derivatives read a cached value between them).
        self.height_dependent = config.steady is not None and config.steady.profile != "uniform"
        position = [self.input_port_ticket(self.vehicle_state_port.get_index())]
        prerequisites = list(position) if self.height_dependent else []
        if self.sampled:
            self._initial = self._sample0()
            self._group = self.DeclareDiscreteState(BasicVector(self._initial))
            self.DeclarePeriodicDiscreteUpdateEvent(config.sample_period_s, 0.0, self._update)
            prerequisites.append(self.xd_ticket())
            # the held gusts + turbulence in ENU, as plain floats: recomputed only when a sample changes them
            self._held = self.DeclareCacheEntry(
                "held wind", ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_held),
                {self.xd_ticket()})
        self.wind_world_port = WIND_WORLD.declare_output(self, self._calc_world, "wind_world",
                                                         set(prerequisites or [self.nothing_ticket()]))
        self.wind_body_port = WIND_BODY.declare_output(self, self._calc_body, "wind_body",
                                                       set(prerequisites if self.height_dependent else position +
                                                           prerequisites))
        self.turbulence_port = TURBULENCE.declare_output(self, self._calc_turbulence, "turbulence",
                                                         {self.xd_ticket()} if self.sampled else {self.nothing_ticket()})

    # --- the samples ---

    def _sample0(self) -> np.ndarray:
        x = np.zeros(DISCRETE_STATE_SIZE + len(self._space_gusts))
        x[_GUST_START:] = -1.0
        if self._source is not None:
            x[_FILTER] = DrydenFilter.stationary(self._source.draw(0))
        return x

    def _turbulence(self, filter_state, height_m: float) -> list:
        t = self.config.turbulence
        if t is None:
            return [0.0, 0.0, 0.0]
        su, sv, sw = t.intensities(height_m)
        yu, yv, yw = DrydenFilter.output(filter_state)
        return [su * yu, sv * yv, sw * yw]

    def _gusts(self, t: float, air_distance: float, starts) -> list:
        total = [0.0, 0.0, 0.0]
        j = 0
        for g in self.config.gusts:
            if g.in_space:
                start = starts[j]
                j += 1
                value = gust_profile(g.amplitude_m_s, g.length_m, air_distance - start) if start >= 0.0 else 0.0
            else:
                value = gust_profile(g.amplitude_m_s, g.duration_s, t - g.start_s)
            for i in range(3):
                total[i] += value * g.direction[i]
        return total

    def _update(self, context, discrete_state):
        config = self.config
        h = config.sample_period_s
        t = context.get_time()
        k = int(round(t / h))
        s = self.vehicle_state_port.Eval(context).tolist()
        old = context.get_discrete_state_vector().CopyToVector()
        height = s[2] - config.ground_height_m
        if self.airspeed_port.HasValue(context):
            airspeed = float(self.airspeed_port.Eval(context)[0])
        else:
            R = quaternion.to_matrix(s[6:10]).tolist()
            u, v, w = s[3:6]
            wind = self._wind(s, self._held_wind(old.tolist()) if self.sampled else None)
            airspeed = math.sqrt(sum((R[i][0] * u + R[i][1] * v + R[i][2] * w - wind[i]) ** 2 for i in range(3)))
        new = old.copy()
        if k == 0:
            new[:] = self._initial
        else:
            new[_AIR_DISTANCE] = old[_AIR_DISTANCE] + airspeed * h
            turbulence = config.turbulence
            if turbulence is not None:
                new[_FILTER] = DrydenFilter.step(old[_FILTER].tolist(), self._source.draw(k), h,
                                                 max(airspeed, turbulence.minimum_airspeed_m_s),
                                                 turbulence.scale_lengths(height))
        for j, i in enumerate(self._space_gusts):
            if new[_GUST_START + j] < 0.0 and t >= config.gusts[i].start_s:
                new[_GUST_START + j] = new[_AIR_DISTANCE]
        new[_TURBULENCE] = self._turbulence(new[_FILTER].tolist(), height)
        new[_GUST] = self._gusts(t, new[_AIR_DISTANCE], new[_GUST_START:].tolist())
        discrete_state.get_mutable_vector(0).SetFromVector(new)

    # --- outputs ---

    def _held_wind(self, x) -> tuple:
        """The held gusts + turbulence (ENU, m/s) of the discrete state ``x`` (a list)."""
        (ue, un, _), (ve, vn, _) = self._axes
        tu, tv, tw = x[_TURBULENCE]
        ge, gn, gu = x[_GUST]
        return (ge + tu * ue + tv * ve, gn + tu * un + tv * vn, gu + tw)

    def _calc_held(self, context, value):
        value.set_value(self._held_wind(context.get_discrete_state_vector().CopyToVector().tolist()))

    def _wind(self, s, held) -> list:
        e, n, u = steady_wind(self.config.steady, s[2] - self.config.ground_height_m if self.height_dependent else 0.0)
        if held is None:
            return [e, n, u]
        return [e + held[0], n + held[1], u + held[2]]

    def _state(self, context):
        return self._held.Eval(context) if self.sampled else None

    def _calc_world(self, context, output):
        s = self.vehicle_state_port.Eval(context).tolist() if self.height_dependent else None
        output.SetFromVector(np.array(self._wind(s, self._state(context))))

    def _calc_body(self, context, output):
        s = self.vehicle_state_port.Eval(context).tolist()
        w = self._wind(s, self._state(context))
        R = quaternion.to_matrix(s[6:10]).tolist()
        output.SetFromVector(np.array([R[0][i] * w[0] + R[1][i] * w[1] + R[2][i] * w[2] for i in range(3)]))

    def _calc_turbulence(self, context, output):
        output.SetFromVector(context.get_discrete_state_vector().CopyToVector()[_TURBULENCE] if self.sampled
                             else np.zeros(3))

