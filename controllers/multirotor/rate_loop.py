"""The body-rate loop and the sampled rate-control allocator (rate loop, moment limits, rotor allocation).

Reference: ``Control/Multirotor/RateLoop`` and ``Vehicles/Rdd2/RateControlAllocator.mo`` of
CogniPilot/modelica_models (rdd2.md §5.3). Frames and units: body FLU; rates in rad/s,
moments in N m, thrust in N, inertia in kg m^2, gains in 1/s.

The law, per axis ``a`` and tick:

    M = I ⊙ k ⊙ (omega_cmd - omega_meas) + omega_meas x (I ⊙ omega_meas)     (gyroscopic feed-forward on by default)
    M_a <- clip(M_a, -M_max,a, +M_max,a)

then ``u = allocation.commands(T_cmd, M)`` (:mod:`controllers.multirotor.allocation`). With
the moment-lag-free plant each axis is ``omega' = k (omega_cmd - omega)``: a first-order
rate response with time constant ``1/k`` (RDD2: 50 ms on roll and pitch, 100 ms on yaw).

:class:`RateControlAllocator` is the sampled LeafSystem; the pure functions
(:func:`body_moment`, :func:`limit_moment`, :meth:`RateLoopParameters.moment`) are what it
calls.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from geometry import checks
from systems.avionics import ARMED, rotor_command_layout
from systems.layouts import Field, VectorLayout

from ..symbolic import select
from .allocation import RotorAllocation

__all__ = [
    "RATE_COMMAND",
    "BODY_MOMENT",
    "ARMED",
    "RateLoopParameters",
    "armed_value",
    "body_moment",
    "limit_moment",
    "RateControlAllocator",
    "rotor_command_layout",
]

RATE_COMMAND = VectorLayout("rate_command", [
    Field("thrust_n", 1, "N", "collective thrust command along body +z"),
    Field("body_rate", 3, "rad/s", "angular velocity command, FLU body frame"),
])
"""What guidance sends the rate loop: collective thrust and the body-rate command (4)."""

BODY_MOMENT = VectorLayout("body_moment", [
    Field("body_moment", 3, "N m", "moment command after the per-axis limit, FLU body frame"),
])
"""The rate loop's limited moment command (3)."""

def _axes(name: str, value, sign: str) -> np.ndarray:
    a = checks.finite_array(name, value).reshape(-1) if np.ndim(value) <= 1 else None
    if a is None or a.shape != (3,):
        raise ValueError(f"{name} must have shape (3,) (body x, y, z), got shape {np.shape(value)}")
    ok = a > 0.0 if sign == ">0" else a >= 0.0
    if not np.all(ok):
        i = int(np.argmin(ok))
        raise ValueError(f"{name} must be {sign[0]} {sign[1:]} on every axis; {name}[{i}] = {a[i]}")
    return checks.readonly(a)


@dataclass(frozen=True, eq=False)
class RateLoopParameters:
    """Rate-loop gains, moment limits and period (immutable, validated: ValueError naming the field).

    Defaults are the reference block's (rdd2.md §5.3): inertia of RDD2, rate gain
    {20, 20, 10} 1/s, moment limit {2.6, 2.6, 0.30} N m, period 0.000625 s (the RDD2
    README-era missions run it at 0.001 s; see :mod:`vehicles.rdd2.gains`).
    """

    inertia_kg_m2: np.ndarray = (0.02166666666666667, 0.02166666666666667, 0.04000000000000001)
    """(3,) principal inertia diag(Ixx, Iyy, Izz) (kg m^2), > 0."""
    rate_gain_1_s: np.ndarray = (20.0, 20.0, 10.0)
    """(3,) rate-error bandwidth k per body axis (1/s), >= 0."""
    moment_limit_n_m: np.ndarray = (2.6, 2.6, 0.30)
    """(3,) symmetric per-axis moment limit M_max (N m), > 0: M_a is clipped to [-M_max,a, +M_max,a]."""
    gyroscopic_feedforward: bool = True
    """Add ``omega x (I ⊙ omega)`` (the rigid body's gyroscopic moment) to the command."""
    sample_period_s: float = 0.000625
    """Tick period (s), > 0; the first tick is at t = 0."""
    _hot: tuple = field(init=False, repr=False)

    def __post_init__(self):
        set_ = object.__setattr__
        inertia = _axes("inertia_kg_m2", self.inertia_kg_m2, ">0")
        gain = _axes("rate_gain_1_s", self.rate_gain_1_s, ">=0")
        limit = _axes("moment_limit_n_m", self.moment_limit_n_m, ">0")
        if not isinstance(self.gyroscopic_feedforward, bool):
            raise ValueError(f"gyroscopic_feedforward must be True or False, got {self.gyroscopic_feedforward!r}")
        set_(self, "inertia_kg_m2", inertia)
        set_(self, "rate_gain_1_s", gain)
        set_(self, "moment_limit_n_m", limit)
        set_(self, "sample_period_s", checks.positive("sample_period_s", self.sample_period_s, "s"))
        set_(self, "_hot", (tuple(inertia.tolist()), tuple((inertia * gain).tolist()), tuple(limit.tolist()),
                            self.gyroscopic_feedforward))

    @classmethod
    def from_plant(cls, params, **overrides) -> "RateLoopParameters":
        """The defaults with the inertia diagonal of a plant's parameters (``params.inertia_kg_m2``, 3 x 3)."""
        J = np.asarray(params.inertia_kg_m2, dtype=float)
        if J.shape != (3, 3) or np.max(np.abs(J - np.diag(np.diag(J)))) > 0.0:
            raise ValueError(f"inertia_kg_m2 must be diagonal for the per-axis rate loop, got {J.tolist()}")
        return cls(inertia_kg_m2=np.diag(J), **overrides)

    def moment(self, rate_command, rate_measured) -> list:
        """The limited body moment (list of 3, N m) for command and measured rates (rad/s, body FLU).

        Hot-path form of ``limit_moment(body_moment(...), moment_limit_n_m)``: scalar
        arithmetic on cached floats; runs on AutoDiffXd scalars too.
        """
        (jx, jy, jz), (gx, gy, gz), limits, gyro = self._hot
        cx, cy, cz = rate_command
        p, q, r = rate_measured
        m = [gx * (cx - p), gy * (cy - q), gz * (cz - r)]
        if gyro:
            hx, hy, hz = jx * p, jy * q, jz * r
            m[0] = m[0] + (q * hz - r * hy)
            m[1] = m[1] + (r * hx - p * hz)
            m[2] = m[2] + (p * hy - q * hx)
        for i, lim in enumerate(limits):
            x = m[i]
            m[i] = select(x > lim, lambda: x - x + lim, lambda: select(x < -lim, lambda: x - x - lim, lambda: x))
        return m


def body_moment(rate_command, rate_measured, inertia_kg_m2, rate_gain_1_s, gyroscopic_feedforward: bool = True):
    """``I ⊙ k ⊙ (omega_cmd - omega) [+ omega x (I ⊙ omega)]`` (3, N m), before the limit.

    Rates in rad/s (body FLU), inertia diagonal (3, kg m^2), gains (3, 1/s).
    """
    c = checks.finite_array("rate_command", rate_command).reshape(-1)
    w = checks.finite_array("rate_measured", rate_measured).reshape(-1)
    for name, a in (("rate_command", c), ("rate_measured", w)):
        if a.shape != (3,):
            raise ValueError(f"{name} must have shape (3,), got {a.shape}")
    inertia = _axes("inertia_kg_m2", inertia_kg_m2, ">0")
    gain = _axes("rate_gain_1_s", rate_gain_1_s, ">=0")
    m = inertia * gain * (c - w)
    if gyroscopic_feedforward:
        m = m + np.cross(w, inertia * w)
    return m


def limit_moment(moment_n_m, moment_limit_n_m) -> np.ndarray:
    """Per-axis clip of a body moment (3, N m) to ``[-M_max, +M_max]`` (3, > 0)."""
    m = checks.finite_array("moment_n_m", moment_n_m).reshape(-1)
    if m.shape != (3,):
        raise ValueError(f"moment_n_m must have shape (3,), got {m.shape}")
    limit = _axes("moment_limit_n_m", moment_limit_n_m, ">0")
    return np.clip(m, -limit, limit)


def armed_value(port, context) -> bool:
    """The optional arming input: True when unconnected, else its value > 0.5."""
    return (not port.HasValue(context)) or port.Eval(context)[0] > 0.5


class RateControlAllocator(LeafSystem):
    """The sampled rate loop and rotor allocation in one LeafSystem (rdd2.md §5.3).

    ::

        rate_command ──────────▶ ┌──────────────────────┐ ──▶ rotor_command
        angular_velocity_body ─▶ │ RateControlAllocator │ ──▶ body_moment
        armed (optional) ──────▶ └──────────────────────┘

    .. pydrake_system::

        name: RateControlAllocator
        input_ports:
        - rate_command
        - angular_velocity_body
        - armed
        output_ports:
        - rotor_command
        - body_moment

    Port attributes: ``rate_command_port``, ``angular_velocity_body_port``, ``armed_port``,
    ``rotor_command_port``, ``body_moment_port``.

    Inputs: ``rate_command`` (:data:`RATE_COMMAND`: thrust N, body rate rad/s FLU),
    ``angular_velocity_body`` (3, rad/s, FLU: the gyro or the navigation estimate's
    body rate) and the optional ``armed`` (:data:`ARMED`; unconnected = armed).
    Discrete state: two groups, ``u`` (n) and ``M`` (3), zero at start. Every
    ``sample_period_s`` (first tick at t = 0) the update computes the limited moment
    ``M`` from the inputs (:meth:`RateLoopParameters.moment`) and ``u =
    allocation.commands(T, M)``, and holds both until the next tick. Outputs:
    ``rotor_command`` (n, normalised, command order) is the held ``u`` when armed
    and 0 otherwise (the gate follows ``armed`` continuously, as in the reference,
    so it is the only direct feedthrough); ``body_moment`` (:data:`BODY_MOMENT`)
    the held ``M`` (a state output port of its group). Float only: the sampled
    systems are simulated, and the closed-loop analysis (:mod:`controllers.analysis`)
    linearises a scalar-templated continuous-time equivalent that calls the same
    pure functions.
    """

    def __init__(self, rate_loop: RateLoopParameters, allocation: RotorAllocation):
        super().__init__()
        if not isinstance(rate_loop, RateLoopParameters):
            raise ValueError(f"rate_loop must be RateLoopParameters, got {type(rate_loop).__name__}")
        if not isinstance(allocation, RotorAllocation):
            raise ValueError(f"allocation must be a RotorAllocation, got {type(allocation).__name__}")
        self.rate_loop = rate_loop
        self.allocation = allocation
        n = allocation.rotor_count
        self._n = n
        self.rotor_command_layout = rotor_command_layout(n)

        self.rate_command_port = RATE_COMMAND.declare_input(self)
        self.angular_velocity_body_port = self.DeclareVectorInputPort("angular_velocity_body", 3)
        self.armed_port = ARMED.declare_input(self)
        self._command_group = self.DeclareDiscreteState(BasicVector(np.zeros(n)))
        self._moment_group = self.DeclareDiscreteState(BasicVector(np.zeros(3)))
        self.DeclarePeriodicDiscreteUpdateEvent(rate_loop.sample_period_s, 0.0, self._update)
        self.rotor_command_port = self.rotor_command_layout.declare_output(
            self, self._calc_rotor_command, "rotor_command",
            {self.discrete_state_ticket(self._command_group), self.armed_port.ticket()})
        self.body_moment_port = self.DeclareStateOutputPort(BODY_MOMENT.name, self._moment_group)

    def _update(self, context, discrete_state):
        thrust, cx, cy, cz = self.rate_command_port.Eval(context).tolist()
        w = self.angular_velocity_body_port.Eval(context).tolist()
        m = self.rate_loop.moment((cx, cy, cz), w)
        u = self.allocation.commands(thrust, m)
        discrete_state.get_mutable_value(self._command_group)[:] = u
        discrete_state.get_mutable_value(self._moment_group)[:] = m

    def _calc_rotor_command(self, context, output):
        if armed_value(self.armed_port, context):
            output.SetFromVector(context.get_discrete_state(self._command_group).get_value())
        else:
            output.SetFromVector(np.zeros(self._n))
