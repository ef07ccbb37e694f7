"""The attitude controller and stick mapping of a fixed-wing outer loop (cubs2.md §4.6).

Reference: the attitude controller of ``Vehicles/Cubs2/OuterLoopComponents.mo`` of
CogniPilot/modelica_models. From the guidance's course setpoint and the energy channel's pitch and
thrust to pilot-style normalised sticks ``(roll, pitch, yaw, throttle)`` for an onboard stabilizer:

* course error ``e_c = -wrap(heading_sp - atan2(v_y, v_x))`` (:func:`course_error`);
* a heading PID (:mod:`controllers.pid`, setpoint ``e_c``, measurement 0) to a bank command
  (:func:`heading_step`), rate-limited and clipped (:func:`roll_step`, :func:`rate_limit`);
* the sticks (:func:`stick_command`): roll ``k_a phi_cmd``, pitch ``trim + k_e theta_cmd +
  clip(k_p (theta_cmd - theta), +-limit)`` (:func:`pitch_feedback`), the yaw stick as given and
  throttle ``thrust / max_thrust``, each clipped to its travel.

Pitch sign (cubs2.md §3): pitch angles are B321 in ENU/FLU, positive nose-down, and a positive
pitch stick asks for nose-down. The record carries no defaults: an aircraft supplies them (the
CUBS2 set is :mod:`vehicles.cubs2.gains`). Everything is pure and float only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from controllers import pid
from geometry import checks
from geometry._scalar import clip, wrap_angle
from geometry.checks import FINITE, NONNEGATIVE, POSITIVE

from .tecs import VehicleParameters


def rate_limit(target: float, current: float, step: float) -> float:
    """``current`` moved toward ``target`` by at most ``step``: ``current + clip(target - current, +-step)``."""
    return current + clip(target - current, -step, step)


@dataclass(frozen=True, eq=False)
class AttitudeParameters:
    """The attitude controller and stick mapping (the reference's ``AttitudeParameters`` and gains; immutable)."""

    trim_elevator: float
    """Pitch stick offset (1)."""
    pitch_command_to_elevator_gain: float
    """Pitch stick per rad of pitch command (1/rad): 1 / the pitch the stabilizer flies at full stick."""
    roll_command_to_aileron_gain: float
    """Roll stick per rad of bank command (1/rad): 1 / the bank the stabilizer flies at full stick."""
    roll_limit_rad: float
    """Bank command limit (rad), >= 0."""
    roll_rate_limit_rad_s: float
    """Bank command rate limit (rad/s), >= 0."""
    heading_kp: float
    """Course error to bank (1)."""
    heading_ki: float
    """Course error integral to bank (1/s)."""
    heading_kd: float
    """Course error rate to bank (s)."""
    heading_integral_limit_rad: float
    """Clamp of the heading integral (rad), >= 0."""
    heading_tracking_time_s: float
    """Back-calculation time of the heading PID (s), > 0 and >= sample_period_s."""
    pitch_kp: float
    """Pitch-attitude error to pitch stick (1/rad)."""
    pitch_stick_limit: float
    """Limit of that feedback term (1), >= 0."""
    sample_period_s: float
    """Tick period (s), > 0."""

    def __post_init__(self):
        owner = "AttitudeParameters"
        checks.validate_fields(self, {
            "trim_elevator": FINITE, "pitch_command_to_elevator_gain": (FINITE, "1/rad"),
            "roll_command_to_aileron_gain": (FINITE, "1/rad"), "roll_limit_rad": (NONNEGATIVE, "rad"),
            "roll_rate_limit_rad_s": (NONNEGATIVE, "rad/s"), "heading_kp": FINITE, "heading_ki": (FINITE, "1/s"),
            "heading_kd": (FINITE, "s"), "heading_integral_limit_rad": (NONNEGATIVE, "rad"),
            "heading_tracking_time_s": (POSITIVE, "s"), "pitch_kp": (FINITE, "1/rad"),
            "pitch_stick_limit": NONNEGATIVE, "sample_period_s": (POSITIVE, "s")})
        try:
            heading = pid.PidParameters(
                kp=self.heading_kp, ki=self.heading_ki, kd=self.heading_kd, sample_period_s=self.sample_period_s,
                integral_limit=self.heading_integral_limit_rad, command_min=-self.roll_limit_rad,
                command_max=self.roll_limit_rad, tracking_time_s=self.heading_tracking_time_s)
        except ValueError as err:
            raise ValueError(f"{owner}: {err}") from None
        object.__setattr__(self, "heading_pid", heading)


class AttitudeState(NamedTuple):
    """The attitude controller's memory between ticks."""

    heading: pid.PidState
    applied_heading: float
    """pre(cmd_h): the heading PID's previous clipped command (rad)."""
    roll_state: float
    """pre(rollState): the rate-limited bank command (rad)."""


def attitude_initial_state() -> AttitudeState:
    """All zero, as in the reference."""
    return AttitudeState(pid.PidState(0.0, 0.0, 0.0), 0.0, 0.0)


def course_error(heading_sp: float, velocity_m_s) -> float:
    """``e_c = -wrap(heading_sp - atan2(v_y, v_x))`` (rad): negative when the course must increase (turn left)."""
    return -wrap_angle(heading_sp - math.atan2(velocity_m_s[1], velocity_m_s[0]))


def heading_step(params: AttitudeParameters, state: AttitudeState, course_err: float):
    """The heading PID on ``course_err`` (setpoint e_c, measurement 0): ``(cmd_h, preview_h, heading_state)``."""
    r, s = pid.step(params.heading_pid, state.heading, course_err, 0.0, state.applied_heading)
    return r.command, r.preview, s


def roll_step(params: AttitudeParameters, roll_state: float, target: float, limit: float) -> float:
    """``clip(rateLimit(target, roll_state, roll_rate_limit dt), +-limit)`` (rad)."""
    step = params.roll_rate_limit_rad_s * params.sample_period_s
    return clip(rate_limit(target, roll_state, step), -limit, limit)


def pitch_feedback(params: AttitudeParameters, pitch_cmd: float, pitch_est: float) -> float:
    """``p_cmd = clip(k_p (theta_cmd - theta), +-limit)``: the pitch PID (ki = kd = 0, so memory-free)."""
    lim = params.pitch_stick_limit
    return clip(params.pitch_kp * (pitch_cmd - pitch_est), -lim, lim)


def stick_command(params: AttitudeParameters, vehicle: VehicleParameters, roll_command: float, pitch_cmd: float,
                  pitch_est: float, yaw_stick: float, thrust_n: float) -> tuple[float, float, float, float]:
    """The normalised sticks ``(roll, pitch, yaw, throttle)`` (§4.6 step 5; positive pitch stick is nose-down)."""
    roll = clip(params.roll_command_to_aileron_gain * roll_command, -1.0, 1.0)
    pitch = clip(params.trim_elevator + params.pitch_command_to_elevator_gain * pitch_cmd
                  + pitch_feedback(params, pitch_cmd, pitch_est), -1.0, 1.0)
    return roll, pitch, clip(yaw_stick, -1.0, 1.0), clip(thrust_n / vehicle.max_thrust_n, 0.0, 1.0)
