"""CUBS2 total-energy control (TECS): the vehicle and gain records and one tick (cubs2.md §4.2, §4.5).

Reference: ``tecsTransition`` / ``TECSController`` in ``Vehicles/Cubs2/OuterLoopComponents.mo`` of
CogniPilot/modelica_models, after NASA CR-178285 Eq. 3-4. With the weight ``W = m g``, the drag
``D``, the estimated flight-path angle ``gamma``, acceleration ``a`` and roll ``phi``, each tick:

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
(nose-down) pitch when it wants more flight-path angle; with ``pitchKp = 0.075`` the command
stays within about +-0.05 rad, the loop gain is about 0.07 and altitude is flown through thrust.
Changing that sign is a lead decision (see ``tests/vehicles/test_cubs2_outer_loop.py``).

Consequence kept from the reference: on the first tick ``pre(thrust) = 0`` while ``T_ff`` is
large, so the tracking term drives the thrust integral straight to its lower clamp.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from controllers import pid
from geometry import checks


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


@dataclass(frozen=True)
class VehicleParameters:
    """The outer loop's model of the airframe (the reference's ``VehicleParameters``; immutable)."""

    gravity_m_s2: float = 9.81
    """g (m/s^2), > 0."""
    mass_kg: float = 0.063
    """Flight-tuned mass (kg), > 0 (the plant simulates 0.065 kg)."""
    max_thrust_n: float = 0.30
    """Thrust at full throttle (N), > 0; throttle stick = thrust / max_thrust_n."""
    trim_thrust_n: float = 0.12
    """Thrust feedforward at zero energy rate (N), >= 0 (40 % throttle)."""
    envelope_drag_n: float = 0.07
    """Drag D used for the acceleration bounds (N), >= 0."""

    def __post_init__(self):
        owner = "VehicleParameters"
        for name, check, unit in (("gravity_m_s2", checks.positive, "m/s^2"), ("mass_kg", checks.positive, "kg"),
                                  ("max_thrust_n", checks.positive, "N"), ("trim_thrust_n", checks.nonnegative, "N"),
                                  ("envelope_drag_n", checks.nonnegative, "N")):
            object.__setattr__(self, name, check(f"{owner}.{name}", getattr(self, name), unit))

    @property
    def weight_n(self) -> float:
        """W = m g (N)."""
        return self.mass_kg * self.gravity_m_s2


@dataclass(frozen=True, eq=False)
class TecsParameters:
    """TECS gains and limits (the reference's ``TecsParameters``; immutable)."""

    thrust_kp: float = 0.05
    """Thrust proportional gain per unit of energy-rate error, times W (1)."""
    thrust_ki: float = 0.004854133294500267
    """Thrust integral gain, times W (1/s): a 10 s unit-error ramp to 10 % throttle."""
    thrust_integral_limit_n: float = 0.03
    """Clamp of the thrust integral (N), >= 0."""
    pitch_kp: float = 0.075
    """Pitch proportional gain per unit of energy-distribution error (rad)."""
    pitch_ki: float = 0.0
    """Pitch integral gain (rad/s)."""
    pitch_integral_limit_rad: float = 0.0
    """Clamp of the pitch integral (rad), >= 0 (0: no integral)."""
    tracking_time_s: float = 0.2
    """Back-calculation time constant of both PIDs (s)."""
    pitch_limit_rad: float = 0.20943951023931953
    """|pitch| command limit (rad), >= 0 (12 deg)."""
    turn_thrust_gain: float = 0.5
    """Thrust feedforward per unit of excess load factor, times W (1)."""
    turn_pitch_gain: float = 0.0
    """Pitch feedforward per unit of excess load factor (rad)."""
    sample_period_s: float = 0.02
    """Tick period dt (s), > 0."""
    vehicle: VehicleParameters = field(default_factory=VehicleParameters)
    """The airframe model (weight, thrust, drag)."""

    def __post_init__(self):
        owner = "TecsParameters"
        if not isinstance(self.vehicle, VehicleParameters):
            raise ValueError(f"{owner}.vehicle must be a VehicleParameters, got {type(self.vehicle).__name__}")
        for name, check, unit in (("thrust_kp", checks.real, ""), ("thrust_ki", checks.real, "1/s"),
                                  ("thrust_integral_limit_n", checks.nonnegative, "N"),
                                  ("pitch_kp", checks.real, "rad"), ("pitch_ki", checks.real, "rad/s"),
                                  ("pitch_integral_limit_rad", checks.nonnegative, "rad"),
                                  ("tracking_time_s", checks.positive, "s"),
                                  ("pitch_limit_rad", checks.nonnegative, "rad"),
                                  ("turn_thrust_gain", checks.real, ""), ("turn_pitch_gain", checks.real, "rad"),
                                  ("sample_period_s", checks.positive, "s")):
            object.__setattr__(self, name, check(f"{owner}.{name}", getattr(self, name), unit))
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
    a_b = _clip(float(acceleration_sp), a_lo, a_hi)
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
        pitch=_clip(theta_ff + r_p.unconstrained, -p_max, p_max),
        thrust=_clip(t_ff + r_t.unconstrained, 0.0, t_max),
        pitch_preview=_clip(theta_ff + r_p.preview, -p_max, p_max),
        thrust_preview=_clip(t_ff + r_t.preview, 0.0, t_max),
    )
    return TecsResult(commands, TecsState(s_t, s_p, commands.pitch, commands.thrust),
                      te_c - te_e, ed_c - ed_e, a_b, t_ff)
