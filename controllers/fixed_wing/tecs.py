"""Total-energy control (TECS) of a fixed-wing aircraft: the airframe and gain records and one tick.

Reference: ``tecsTransition`` / ``TECSController`` in ``Vehicles/Cubs2/OuterLoopComponents.mo`` of
CogniPilot/modelica_models (cubs2.md §4.2, §4.5), after NASA CR-178285 Eq. 3-4. The records carry
no defaults: an aircraft supplies its own (the CUBS2 set is :mod:`vehicles.cubs2.gains`).

With the weight ``W = m g``, the drag ``D``, the estimated flight-path angle ``gamma``,
acceleration ``a`` and roll ``phi``, each tick:

* ``a_b = clip(a_sp, -D/m, (T_max - D)/m)``;
* total-energy rate (specific, in units of g): ``TE_c = gamma_sp + a_b/g``, ``TE_e = gamma + a/g``;
  energy distribution: ``ED_c = gamma_sp - a_b/g``, ``ED_e = gamma - a/g``;
* turn compensation ``n_ex = 1/max(cos phi, 0.5) - 1``; feedforward
  ``T_ff = T_trim + W (TE_c + k_turn,T n_ex)``, ``theta_ff = k_turn,theta n_ex``;
* thrust PID (:mod:`controllers.pid`) on ``TE_c - TE_e`` with ``kp = W k_T``, ``ki = W k_TI``,
  integral clamp ``+-I_T`` (N), limits ``+-T_max``, tracking ``c_tr = dt / tracking_time``,
  previous applied ``pre(thrust) - T_ff`` (this tick's ``T_ff``);
  pitch PID on ``ED_c - ED_e`` with ``kp = k_theta``, ``ki = k_thetaI``, clamp ``+-I_theta``,
  limits ``+-theta_max``, previous applied ``pre(pitch) - theta_ff``;
* ``thrust = clip(T_ff + u_T, 0, T_max)`` and ``pitch = clip(theta_ff + u_theta, +-theta_max)``
  from the PIDs' *unconstrained* outputs ``u``; the previews use the integral-free parts.

Pitch sign (cubs2.md §3): ``pitch`` is a **B321 pitch angle, positive nose-down** in this
project's ENU/FLU frames. The reference math is kept as written, so TECS asks for a positive
(nose-down) pitch when it wants more flight-path angle; with the CUBS2 ``pitch_kp = 0.075`` the
command stays within about +-0.05 rad, the loop gain is about 0.07 and altitude is flown through
thrust. Changing that sign is a lead decision (see ``tests/vehicles/test_cubs2_outer_loop.py``).

Consequence kept from the reference: on the first tick ``pre(thrust) = 0`` while ``T_ff`` is
large, so the tracking term drives the thrust integral straight to its lower clamp.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from controllers import pid
from geometry import checks
from geometry._scalar import clip
from geometry.checks import FINITE, NONNEGATIVE, POSITIVE


@dataclass(frozen=True)
class VehicleParameters:
    """The energy controller's model of the airframe (the reference's ``VehicleParameters``; immutable)."""

    gravity_m_s2: float
    """g (m/s^2), > 0."""
    mass_kg: float
    """Mass (kg), > 0: the controller's (flight-tuned) value, which need not be the plant's."""
    max_thrust_n: float
    """Thrust at full throttle (N), > 0; throttle stick = thrust / max_thrust_n."""
    trim_thrust_n: float
    """Thrust feedforward at zero energy rate (N), >= 0."""
    envelope_drag_n: float
    """Drag D used for the acceleration bounds (N), >= 0."""

    def __post_init__(self):
        checks.validate_fields(self, {
            "gravity_m_s2": (POSITIVE, "m/s^2"), "mass_kg": (POSITIVE, "kg"), "max_thrust_n": (POSITIVE, "N"),
            "trim_thrust_n": (NONNEGATIVE, "N"), "envelope_drag_n": (NONNEGATIVE, "N")})

    @property
    def weight_n(self) -> float:
        """W = m g (N)."""
        return self.mass_kg * self.gravity_m_s2


@dataclass(frozen=True, eq=False)
class TecsParameters:
    """TECS gains and limits (the reference's ``TecsParameters``; immutable)."""

    thrust_kp: float
    """Thrust proportional gain per unit of energy-rate error, times W (1)."""
    thrust_ki: float
    """Thrust integral gain, times W (1/s)."""
    thrust_integral_limit_n: float
    """Clamp of the thrust integral (N), >= 0."""
    pitch_kp: float
    """Pitch proportional gain per unit of energy-distribution error (rad)."""
    pitch_ki: float
    """Pitch integral gain (rad/s)."""
    pitch_integral_limit_rad: float
    """Clamp of the pitch integral (rad), >= 0 (0: no integral)."""
    tracking_time_s: float
    """Back-calculation time constant of both PIDs (s), > 0 and >= sample_period_s."""
    pitch_limit_rad: float
    """|pitch| command limit (rad), >= 0."""
    turn_thrust_gain: float
    """Thrust feedforward per unit of excess load factor, times W (1)."""
    turn_pitch_gain: float
    """Pitch feedforward per unit of excess load factor (rad)."""
    sample_period_s: float
    """Tick period dt (s), > 0."""
    vehicle: VehicleParameters
    """The airframe model (weight, thrust, drag)."""

    def __post_init__(self):
        owner = "TecsParameters"
        checks.instance_of(f"{owner}.vehicle", self.vehicle, VehicleParameters)
        checks.validate_fields(self, {
            "thrust_kp": FINITE, "thrust_ki": (FINITE, "1/s"), "thrust_integral_limit_n": (NONNEGATIVE, "N"),
            "pitch_kp": (FINITE, "rad"), "pitch_ki": (FINITE, "rad/s"),
            "pitch_integral_limit_rad": (NONNEGATIVE, "rad"), "tracking_time_s": (POSITIVE, "s"),
            "pitch_limit_rad": (NONNEGATIVE, "rad"), "turn_thrust_gain": FINITE, "turn_pitch_gain": (FINITE, "rad"),
            "sample_period_s": (POSITIVE, "s")})
        v = self.vehicle
        w = v.weight_n
        try:
            thrust = pid.PidParameters(
                kp=w * self.thrust_kp, ki=w * self.thrust_ki, sample_period_s=self.sample_period_s,
                integral_limit=self.thrust_integral_limit_n, command_min=-v.max_thrust_n,
                command_max=v.max_thrust_n, tracking_time_s=self.tracking_time_s)
            pitch = pid.PidParameters(
                kp=self.pitch_kp, ki=self.pitch_ki, sample_period_s=self.sample_period_s,
                integral_limit=self.pitch_integral_limit_rad, command_min=-self.pitch_limit_rad,
                command_max=self.pitch_limit_rad, tracking_time_s=self.tracking_time_s)
        except ValueError as err:
            raise ValueError(f"{owner}: {err}") from None
        object.__setattr__(self, "thrust_pid", thrust)
        object.__setattr__(self, "pitch_pid", pitch)
        object.__setattr__(self, "_bounds", (-v.envelope_drag_n / v.mass_kg,
                                             (v.max_thrust_n - v.envelope_drag_n) / v.mass_kg))


class TecsCommands(NamedTuple):
    """The reference's ``TecsCommands``."""

    pitch: float
    """B321 pitch command (rad), positive nose-down (cubs2.md §3)."""
    thrust: float
    """Thrust command (N), in [0, max_thrust_n]."""
    pitch_preview: float
    """clip(theta_ff + integral-free pitch PID output) (rad)."""
    thrust_preview: float
    """clip(T_ff + integral-free thrust PID output) (N)."""


class TecsState(NamedTuple):
    """The TECS memory: both PID states and the previously *applied* commands."""

    thrust: pid.PidState
    pitch: pid.PidState
    applied_pitch: float
    """pre(commands.pitch): the pitch command applied last tick (rad)."""
    applied_thrust: float
    """pre(commands.thrust): the thrust command applied last tick (N)."""


class TecsResult(NamedTuple):
    """One TECS tick: the commands, the next state and diagnostics."""

    commands: TecsCommands
    state: TecsState
    """Next state; its applied commands are this tick's commands (replace them when overridden)."""
    energy_rate_error: float
    """TE_c - TE_e (1)."""
    energy_distribution_error: float
    """ED_c - ED_e (1)."""
    bounded_acceleration: float
    """a_b (m/s^2)."""
    thrust_feedforward: float
    """T_ff (N)."""


def initial_state() -> TecsState:
    """All zero, as in the reference."""
    return TecsState(pid.PidState(0.0, 0.0, 0.0), pid.PidState(0.0, 0.0, 0.0), 0.0, 0.0)


def tecs_step(params: TecsParameters, state: TecsState, flight_path_angle_sp: float, acceleration_sp: float,
              flight_path_angle: float, acceleration: float, roll: float) -> TecsResult:
    """One TECS tick (module docstring); angles in rad, accelerations in m/s^2; pure."""
    v = params.vehicle
    g, w = v.gravity_m_s2, v.weight_n
    a_lo, a_hi = params._bounds
    a_b = clip(float(acceleration_sp), a_lo, a_hi)
    te_c = flight_path_angle_sp + a_b / g
    te_e = flight_path_angle + acceleration / g
    ed_c = flight_path_angle_sp - a_b / g
    ed_e = flight_path_angle - acceleration / g
    n_ex = 1.0 / max(math.cos(roll), 0.5) - 1.0
    t_ff = v.trim_thrust_n + w * (te_c + params.turn_thrust_gain * n_ex)
    theta_ff = params.turn_pitch_gain * n_ex
    r_t, s_t = pid.step(params.thrust_pid, state.thrust, te_c, te_e, state.applied_thrust - t_ff)
    r_p, s_p = pid.step(params.pitch_pid, state.pitch, ed_c, ed_e, state.applied_pitch - theta_ff)
    t_max, p_max = v.max_thrust_n, params.pitch_limit_rad
    commands = TecsCommands(
        pitch=clip(theta_ff + r_p.unconstrained, -p_max, p_max),
        thrust=clip(t_ff + r_t.unconstrained, 0.0, t_max),
        pitch_preview=clip(theta_ff + r_p.preview, -p_max, p_max),
        thrust_preview=clip(t_ff + r_t.preview, 0.0, t_max),
    )
    return TecsResult(commands, TecsState(s_t, s_p, commands.pitch, commands.thrust),
                      te_c - te_e, ed_c - ed_e, a_b, t_ff)
