"""The deployable CUBS2 outer loop: estimator, guidance, TECS, attitude/stick mapping and the takeoff phase.

Reference: ``Vehicles/Cubs2/OuterLoop.mo`` + ``OuterLoopComponents.mo`` of CogniPilot/modelica_models
(cubs2.md §4), plus the takeoff phase the project lead decided (cubs2.md §10). A 50 Hz sampled
autopilot: pose samples in, pilot-style normalised sticks ``(roll, pitch, yaw, throttle)`` out, for
the onboard stabilizer (in simulation :class:`vehicles.cubs2.surrogate.OnboardStabilizerSurrogate`).

One tick, :func:`outer_loop_tick`, runs with zero delay inside the tick (each block uses the
values the block before it just computed), in this order:

1. :func:`estimator_step`, the mocap smoother with prediction (§4.3);
2. :func:`vehicles.cubs2.guidance.guidance_step` on the new estimate (§4.4);
3. :func:`vehicles.cubs2.tecs.tecs_step` on the new setpoints (§4.5);
4. the takeoff phase (:func:`takeoff_step`, below), which may override TECS's energy channel;
5. the attitude controller and stick mapping (:func:`course_error`, :func:`heading_step`,
   :func:`roll_step`, :func:`stick_command`; §4.6).

Takeoff phase (cubs2.md §10 decision; :class:`TakeoffParameters`). The phases and exits::

    INIT ──(first tick: measured z < liftoff_height_m, takeoff enabled)──▶ GROUND_ROLL
      └───(otherwise: an airborne start, or takeoff disabled)──────────▶ CRUISE
    GROUND_ROLL ──(estimated speed >= rotation_speed_m_s)──▶ ROTATION
    ROTATION    ──(estimated z >= liftoff_height_m)────────▶ CLIMB_OUT
    CLIMB_OUT   ──(estimated z >= climbout_altitude_m)─────▶ HANDOVER
    HANDOVER    ──(blend weight reaches 1 after handover_time_s)──▶ CRUISE

* GROUND_ROLL: full thrust; pitch command = the fuselage level (``ground_pitch_up_rad``, tail up);
  wings level (roll target 0); the yaw stick holds the runway heading (ψ error times
  ``rudder_heading_gain``; positive yaw stick yaws left, as ENU yaw increases).
* ROTATION: as GROUND_ROLL, but the pitch command moves at ``pitch_rate_rad_s`` to the fixed
  climb pitch ``rotation_pitch_up_rad`` (nose up).
* CLIMB_OUT: full thrust; the pitch command holds the climb flight-path angle
  ``climb_flight_path_angle_rad`` (a :mod:`controllers.pid` PI loop on the estimated γ adds a
  nose-up correction of at most ``climb_pitch_authority_rad`` to the climb pitch); the route's
  lateral guidance flies with the bank limited to ``climb_bank_limit_rad``; the yaw stick fades to 0
  at ``yaw_stick_rate_per_s``.
* HANDOVER: the energy-channel commands blend linearly from the climb-out law to TECS,
  ``(1 - λ) takeoff + λ TECS`` with ``λ`` rising by ``dt / handover_time_s`` per tick, so no
  command jumps; the full bank limit applies.
* CRUISE: TECS alone (the reference's outer loop exactly).

Throughout, TECS runs every tick and its "previously applied" commands are the commands in
force (the takeoff law's, the blend, or its own), so its anti-windup tracking follows what is
flown. The ``tecs_commands`` output carries those applied energy-channel commands (pitch, thrust)
with TECS's own previews; the stick throttle is always ``thrust / max_thrust``, so the
qualification's "throttle = tecs thrust / 0.30" check holds in every phase (TECS's own
commands are in ``status``).

Pitch sign (cubs2.md §3; ``tests/vehicles/test_cubs2_outer_loop.py`` and
``tests/vehicles/test_cubs2_surrogate.py`` show it in simulation): every pitch angle here is a
B321 pitch in ENU/FLU, **positive nose-down**; a positive pitch stick pushes the nose down. TECS
keeps the reference's math (it asks for positive, i.e. nose-down, pitch when it wants more
flight-path angle; benign with its tiny pitch gain). The takeoff phase is new design and uses
the physical sign: its parameters are nose-up angles and more climb pulls the nose up.

Drake: :class:`OuterLoop` runs the tick in one periodic discrete update (0.02 s, offset 0: the
first tick is at t = 0); the discrete state holds the estimator, guidance, TECS, attitude and
takeoff memory and this tick's outputs, and every output port reads its slice of it.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from controllers import pid
from geometry import checks
from systems.avionics import NAVIGATION_ESTIMATE
from systems.layouts import Field, VectorLayout

from . import guidance as gd
from . import tecs as te

wrap = gd.wrap


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


def _rate_limit(target: float, current: float, step: float) -> float:
    return current + _clip(target - current, -step, step)


def blend_weight(cutoff_hz: float, period_s: float) -> float:
    """``1 - exp(-2 pi f dt)``: the low-pass blend weight of a cutoff at ``period_s``."""
    return 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * period_s)


# --- the state estimator (mocap smoother) ----------------------------------------------------


@dataclass(frozen=True)
class EstimatorParameters:
    """The mocap smoother's settings (cubs2.md §4.3; immutable)."""

    sample_period_s: float = 0.02
    """dt (s), > 0."""
    filter_cutoff_hz: float = 10.0
    """Position, attitude and rate blend cutoff (Hz), >= 0 (alpha_f = 0.715390 at 10 Hz)."""
    velocity_cutoff_hz: float = 1.5
    """Velocity blend cutoff (Hz), >= 0 (alpha_v = 0.171796)."""
    acceleration_cutoff_hz: float = 0.4
    """Acceleration low-pass cutoff (Hz), >= 0 (alpha_a = 0.049023)."""
    freshness_distance_m: float = 1e-5
    """A sample counts as fresh (weight 1) once its motion measure reaches this (m), > 0."""
    attitude_freshness_length_m: float = 0.1
    """Length L turning angle changes into the motion measure (m), >= 0."""
    position_correction_speed_limit_m_s: float = 10.0
    """Position innovation accepted per second (m/s), >= 0 (0.2 m per tick)."""
    attitude_correction_rate_limit_rad_s: float = 4.0
    """Attitude innovation accepted per second (rad/s), >= 0 (0.08 rad per tick)."""

    def __post_init__(self):
        owner = "EstimatorParameters"
        for name, check, unit in (("sample_period_s", checks.positive, "s"),
                                  ("filter_cutoff_hz", checks.nonnegative, "Hz"),
                                  ("velocity_cutoff_hz", checks.nonnegative, "Hz"),
                                  ("acceleration_cutoff_hz", checks.nonnegative, "Hz"),
                                  ("freshness_distance_m", checks.positive, "m"),
                                  ("attitude_freshness_length_m", checks.nonnegative, "m"),
                                  ("position_correction_speed_limit_m_s", checks.nonnegative, "m/s"),
                                  ("attitude_correction_rate_limit_rad_s", checks.nonnegative, "rad/s")):
            object.__setattr__(self, name, check(f"{owner}.{name}", getattr(self, name), unit))
        dt = self.sample_period_s
        object.__setattr__(self, "_weights", (blend_weight(self.filter_cutoff_hz, dt),
                                              blend_weight(self.velocity_cutoff_hz, dt),
                                              blend_weight(self.acceleration_cutoff_hz, dt)))

    @property
    def weights(self) -> tuple[float, float, float]:
        """``(alpha_f, alpha_v, alpha_a)``."""
        return self._weights


class Measurement(NamedTuple):
    """The outer loop's inputs: the reference's ``position_m``, ``euler_rad``, ``velocity_m_s``, ``eulerRate_rad_s``."""

    position_m: tuple
    """ENU position (m)."""
    euler_rad: tuple
    """(roll, pitch, yaw), B321 (rad; pitch positive nose-down)."""
    velocity_m_s: tuple
    """ENU world velocity (m/s)."""
    rate_rad_s: tuple
    """The FLU body gyro (rad/s); the reference calls it ``eulerRate`` and integrates it as Euler rates."""


ZERO_MEASUREMENT = Measurement((0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3)


class FlightState(NamedTuple):
    """The estimate (the reference's ``FlightState``)."""

    position_m: tuple
    euler_rad: tuple
    velocity_m_s: tuple
    speed: float
    """|v| (m/s)."""
    flight_path_angle: float
    """asin(v_z / |v|) (rad), positive climbing."""
    acceleration_m_s2: float
    """Low-passed rate of change of the speed (m/s^2)."""
    euler_rate_rad_s: tuple
    """The smoothed rate input (rad/s, body gyro)."""


ZERO_FLIGHT_STATE = FlightState((0.0,) * 3, (0.0,) * 3, (0.0,) * 3, 0.0, 0.0, 0.0, (0.0,) * 3)


class EstimatorState(NamedTuple):
    estimate: FlightState
    previous: Measurement
    """The previous *measurement* (for the freshness test and the deltas)."""
    measurement_weight: float
    """w_m of the latest tick: 0 for a repeated packet, 1 for a fresh one."""


def estimator_initial_state() -> EstimatorState:
    """All zero, as in the reference (a start away from the origin converges in about 0.4-0.8 s)."""
    return EstimatorState(ZERO_FLIGHT_STATE, ZERO_MEASUREMENT, 0.0)


def _norm3(a, b, c) -> float:
    return math.sqrt(a * a + b * b + c * c)


def estimator_step(params: EstimatorParameters, state: EstimatorState, m: Measurement) -> EstimatorState:
    """One tick of the mocap smoother (cubs2.md §4.3 steps 1-8); pure.

    Freshness ``w_m = clip((|dp| + L|de| + dt|dv| + dt L|dw|) / d_fresh, 0, 1)`` against the
    previous measurement; prediction ``p + dt v`` and ``wrap(e + dt w)``; innovations capped at
    ``dt`` times the correction limits; corrections ``alpha_f w_m``; velocity and rate low-passed
    with ``alpha_v w_m`` and ``alpha_f w_m``; speed, flight-path angle and the low-passed
    acceleration from the new velocity.
    """
    p = params
    dt = p.sample_period_s
    a_f, a_v, a_a = p._weights
    est, prev = state.estimate, state.previous
    pm, em, vm, wm = m
    dp = [pm[i] - prev.position_m[i] for i in range(3)]
    de = [wrap(em[i] - prev.euler_rad[i]) for i in range(3)]
    dv = [vm[i] - prev.velocity_m_s[i] for i in range(3)]
    dw = [wm[i] - prev.rate_rad_s[i] for i in range(3)]
    length = p.attitude_freshness_length_m
    motion = _norm3(*dp) + length * _norm3(*de) + dt * _norm3(*dv) + dt * length * _norm3(*dw)
    w_m = _clip(motion / p.freshness_distance_m, 0.0, 1.0)

    p_pred = [est.position_m[i] + dt * est.velocity_m_s[i] for i in range(3)]
    e_pred = [wrap(est.euler_rad[i] + dt * est.euler_rate_rad_s[i]) for i in range(3)]
    nu_p = [pm[i] - p_pred[i] for i in range(3)]
    nu_e = [wrap(em[i] - e_pred[i]) for i in range(3)]
    w_p = _clip(p.position_correction_speed_limit_m_s * dt / max(_norm3(*nu_p), 1e-12), 0.0, 1.0)
    w_e = _clip(p.attitude_correction_rate_limit_rad_s * dt / max(_norm3(*nu_e), 1e-12), 0.0, 1.0)
    kp, ke = a_f * w_m * w_p, a_f * w_m * w_e
    position = tuple(p_pred[i] + kp * nu_p[i] for i in range(3))
    euler = tuple(wrap(e_pred[i] + ke * nu_e[i]) for i in range(3))
    kv, kw = a_v * w_m, a_f * w_m
    velocity = tuple(kv * vm[i] + (1.0 - kv) * est.velocity_m_s[i] for i in range(3))
    rate = tuple(kw * wm[i] + (1.0 - kw) * est.euler_rate_rad_s[i] for i in range(3))
    speed = _norm3(*velocity)
    gamma = math.asin(_clip(velocity[2] / max(speed, 1e-5), -1.0, 1.0))
    a_raw = (speed - est.speed) / dt
    accel = a_a * a_raw + (1.0 - a_a) * est.acceleration_m_s2
    estimate = FlightState(position, euler, velocity, speed, gamma, accel, rate)
    return EstimatorState(estimate, Measurement(tuple(pm), tuple(em), tuple(vm), tuple(wm)), w_m)


# --- attitude controller and stick mapping ---------------------------------------------------


@dataclass(frozen=True, eq=False)
class AttitudeParameters:
    """The attitude controller and stick mapping (the reference's ``AttitudeParameters`` and gains; immutable)."""

    trim_elevator: float = 0.0
    """Pitch stick offset (1)."""
    stabilizer_command_us: float = 2000.0
    """Constant stabilizer-mode PWM (us)."""
    pitch_command_to_elevator_gain: float = 1.0 / 0.5235987755982988
    """Pitch stick per rad of pitch command (1/rad): full stick assumed to be 30 deg."""
    roll_command_to_aileron_gain: float = 1.0 / 0.7853981633974483
    """Roll stick per rad of bank command (1/rad): full stick assumed to be 45 deg."""
    roll_limit_rad: float = 0.5235987755982988
    """Bank command limit (rad), >= 0 (30 deg)."""
    roll_rate_limit_rad_s: float = 2.0943951023931953
    """Bank command rate limit (rad/s), >= 0 (120 deg/s)."""
    heading_kp: float = 0.5
    """Course error to bank (1)."""
    heading_ki: float = 0.0
    """Course error integral to bank (1/s)."""
    heading_kd: float = 0.5
    """Course error rate to bank (s)."""
    heading_integral_limit_rad: float = 0.0
    """Clamp of the heading integral (rad), >= 0."""
    heading_tracking_time_s: float = 0.1
    """Back-calculation time of the heading PID (s)."""
    pitch_kp: float = 2.3
    """Pitch-attitude error to pitch stick (1/rad)."""
    pitch_stick_limit: float = 1.0
    """Limit of that feedback term (1), >= 0."""
    sample_period_s: float = 0.02
    """Tick period (s), > 0."""

    def __post_init__(self):
        owner = "AttitudeParameters"
        for name, check, unit in (("trim_elevator", checks.real, ""), ("stabilizer_command_us", checks.real, "us"),
                                  ("pitch_command_to_elevator_gain", checks.real, "1/rad"),
                                  ("roll_command_to_aileron_gain", checks.real, "1/rad"),
                                  ("roll_limit_rad", checks.nonnegative, "rad"),
                                  ("roll_rate_limit_rad_s", checks.nonnegative, "rad/s"),
                                  ("heading_kp", checks.real, ""), ("heading_ki", checks.real, "1/s"),
                                  ("heading_kd", checks.real, "s"),
                                  ("heading_integral_limit_rad", checks.nonnegative, "rad"),
                                  ("heading_tracking_time_s", checks.positive, "s"),
                                  ("pitch_kp", checks.real, "1/rad"), ("pitch_stick_limit", checks.nonnegative, ""),
                                  ("sample_period_s", checks.positive, "s")):
            object.__setattr__(self, name, check(f"{owner}.{name}", getattr(self, name), unit))
        try:
            heading = pid.PidParameters(
                kp=self.heading_kp, ki=self.heading_ki, kd=self.heading_kd, sample_period_s=self.sample_period_s,
                integral_limit=self.heading_integral_limit_rad, command_min=-self.roll_limit_rad,
                command_max=self.roll_limit_rad, tracking_time_s=self.heading_tracking_time_s)
        except ValueError as err:
            raise ValueError(f"{owner}: {err}") from None
        object.__setattr__(self, "heading_pid", heading)


class AttitudeState(NamedTuple):
    heading: pid.PidState
    applied_heading: float
    """pre(cmd_h): the heading PID's previous clipped command (rad)."""
    roll_state: float
    """pre(rollState): the rate-limited bank command (rad)."""


def attitude_initial_state() -> AttitudeState:
    return AttitudeState(pid.PidState(0.0, 0.0, 0.0), 0.0, 0.0)


def course_error(heading_sp: float, velocity_m_s) -> float:
    """``e_c = -wrap(heading_sp - atan2(v_y, v_x))`` (rad): negative when the course must increase (turn left)."""
    return -wrap(heading_sp - math.atan2(velocity_m_s[1], velocity_m_s[0]))


def heading_step(params: AttitudeParameters, state: AttitudeState, course_err: float):
    """The heading PID on ``course_err`` (setpoint e_c, measurement 0): ``(cmd_h, preview_h, heading_state)``."""
    r, s = pid.step(params.heading_pid, state.heading, course_err, 0.0, state.applied_heading)
    return r.command, r.preview, s


def roll_step(params: AttitudeParameters, roll_state: float, target: float, limit: float) -> float:
    """``clip(rateLimit(target, roll_state, roll_rate_limit dt), +-limit)`` (rad)."""
    step = params.roll_rate_limit_rad_s * params.sample_period_s
    return _clip(_rate_limit(target, roll_state, step), -limit, limit)


def pitch_feedback(params: AttitudeParameters, pitch_cmd: float, pitch_est: float) -> float:
    """``p_cmd = clip(k_p (theta_cmd - theta), +-limit)``: the pitch PID (ki = kd = 0, so memory-free)."""
    lim = params.pitch_stick_limit
    return _clip(params.pitch_kp * (pitch_cmd - pitch_est), -lim, lim)


def stick_command(params: AttitudeParameters, vehicle: te.VehicleParameters, roll_command: float, pitch_cmd: float,
                  pitch_est: float, yaw_stick: float, thrust_n: float) -> tuple[float, float, float, float]:
    """The normalised sticks ``(roll, pitch, yaw, throttle)`` (§4.6 step 5; positive pitch stick is nose-down)."""
    roll = _clip(params.roll_command_to_aileron_gain * roll_command, -1.0, 1.0)
    pitch = _clip(params.trim_elevator + params.pitch_command_to_elevator_gain * pitch_cmd
                  + pitch_feedback(params, pitch_cmd, pitch_est), -1.0, 1.0)
    return roll, pitch, _clip(yaw_stick, -1.0, 1.0), _clip(thrust_n / vehicle.max_thrust_n, 0.0, 1.0)


# --- the takeoff phase -----------------------------------------------------------------------


class Phase(enum.IntEnum):
    """The outer loop's phase (the ``status.phase`` output)."""

    INIT = 0
    GROUND_ROLL = 1
    ROTATION = 2
    CLIMB_OUT = 3
    HANDOVER = 4
    CRUISE = 5


ONE_G_STALL_SPEED_M_S = 3.44
"""The plant's 1 g stall speed (cubs2.md §2.6), m/s."""


@dataclass(frozen=True, eq=False)
class TakeoffParameters:
    """The takeoff phase (cubs2.md §10 decision; module docstring). Pitch angles are nose-up angles (rad)."""

    enabled: bool = True
    """False: start in CRUISE always (the reference's outer loop, for parity runs)."""
    rotation_speed_m_s: float = 1.2 * ONE_G_STALL_SPEED_M_S
    """Estimated speed at which the rotation starts (m/s), > 0 (1.2 x the 1 g stall speed)."""
    liftoff_height_m: float = 0.25
    """Estimated centre-of-mass height (ENU z, runway at z = 0) counted as lift-off (m), > 0.
    The first tick starts the ground roll when the *measured* z is below it."""
    climbout_altitude_m: float = 2.5
    """Estimated altitude that ends the climb-out (m), > liftoff_height_m."""
    ground_pitch_up_rad: float = 0.0
    """Nose-up pitch command during the ground roll (rad): 0 asks for a level fuselage (tail up)."""
    rotation_pitch_up_rad: float = 0.15
    """The fixed climb pitch, nose up (rad)."""
    pitch_rate_rad_s: float = 0.5
    """Rate limit of the takeoff pitch command (rad/s), > 0."""
    climb_flight_path_angle_rad: float = 0.2
    """Flight-path angle held in the climb-out (rad)."""
    climb_gamma_kp: float = 2.0
    """Nose-up correction per rad of flight-path-angle error (1)."""
    climb_gamma_ki: float = 2.0
    """... per rad s of integrated error (1/s)."""
    climb_pitch_authority_rad: float = 0.1
    """Limit of the flight-path-angle correction and of its integral (rad), >= 0."""
    climb_bank_limit_rad: float = 0.26
    """Bank limit in the climb-out (rad), >= 0."""
    runway_heading_rad: float | None = None
    """Heading held on the ground (rad, ENU yaw sense); None: the first route segment's heading."""
    rudder_heading_gain: float = 2.0
    """Yaw stick per rad of heading error on the ground (1/rad)."""
    yaw_stick_limit: float = 0.5
    """Yaw stick limit on the ground (1), in [0, 1]."""
    yaw_stick_rate_per_s: float = 1.0
    """Rate at which the yaw stick fades to 0 after lift-off (1/s), > 0."""
    handover_time_s: float = 1.0
    """Duration of the blend from the climb-out law to TECS (s), > 0."""
    sample_period_s: float = 0.02
    """Tick period (s), > 0."""
    gamma_pid: pid.PidParameters = field(init=False)
    """The climb-out flight-path-angle PI loop (derived)."""

    def __post_init__(self):
        owner = "TakeoffParameters"
        if not isinstance(self.enabled, bool):
            raise ValueError(f"{owner}.enabled must be a bool, got {self.enabled!r}")
        for name, check, unit in (("rotation_speed_m_s", checks.positive, "m/s"),
                                  ("liftoff_height_m", checks.positive, "m"),
                                  ("climbout_altitude_m", checks.real, "m"),
                                  ("ground_pitch_up_rad", checks.real, "rad"),
                                  ("rotation_pitch_up_rad", checks.real, "rad"),
                                  ("pitch_rate_rad_s", checks.positive, "rad/s"),
                                  ("climb_flight_path_angle_rad", checks.real, "rad"),
                                  ("climb_gamma_kp", checks.real, ""), ("climb_gamma_ki", checks.real, "1/s"),
                                  ("climb_pitch_authority_rad", checks.nonnegative, "rad"),
                                  ("climb_bank_limit_rad", checks.nonnegative, "rad"),
                                  ("rudder_heading_gain", checks.real, "1/rad"),
                                  ("yaw_stick_limit", checks.nonnegative, ""),
                                  ("yaw_stick_rate_per_s", checks.positive, "1/s"),
                                  ("handover_time_s", checks.positive, "s"),
                                  ("sample_period_s", checks.positive, "s")):
            object.__setattr__(self, name, check(f"{owner}.{name}", getattr(self, name), unit))
        if self.runway_heading_rad is not None:
            object.__setattr__(self, "runway_heading_rad",
                               checks.real(f"{owner}.runway_heading_rad", self.runway_heading_rad, "rad"))
        if not self.climbout_altitude_m > self.liftoff_height_m:
            raise ValueError(f"{owner}.climbout_altitude_m must be > liftoff_height_m = {self.liftoff_height_m:g} m, "
                             f"got {self.climbout_altitude_m:g}")
        if self.yaw_stick_limit > 1.0:
            raise ValueError(f"{owner}.yaw_stick_limit must be in [0, 1], got {self.yaw_stick_limit:g}")
        lim = self.climb_pitch_authority_rad
        object.__setattr__(self, "gamma_pid", pid.PidParameters(
            kp=self.climb_gamma_kp, ki=self.climb_gamma_ki, sample_period_s=self.sample_period_s,
            integral_limit=lim, command_min=-lim, command_max=lim, tracking_time_s=max(0.2, self.sample_period_s)))


class TakeoffState(NamedTuple):
    phase: Phase
    blend: float
    """λ in [0, 1]: the weight of TECS in the energy channel (1 in CRUISE)."""
    pitch_command: float
    """The rate-limited takeoff pitch command (rad, B321: negative is nose-up)."""
    gamma: pid.PidState
    runway_heading: float
    """Heading held on the ground (rad)."""


def takeoff_initial_state() -> TakeoffState:
    return TakeoffState(Phase.INIT, 0.0, 0.0, pid.PidState(0.0, 0.0, 0.0), 0.0)


class TakeoffLaw(NamedTuple):
    """What the takeoff phase asks for this tick."""

    state: TakeoffState
    pitch: float
    """Energy-channel pitch command of the phase law (rad, B321), blended with TECS's by ``state.blend``."""
    thrust: float
    """Energy-channel thrust of the phase law (N)."""
    roll_target: float | None
    """Bank target (rad); None: the heading PID's command (the route's lateral guidance)."""
    roll_limit: float
    """Bank limit of the phase (rad)."""
    yaw_target: float
    """Yaw stick target (1)."""
    yaw_step: float | None
    """Rate limit of the yaw stick per tick; None: applied directly."""


def takeoff_step(params: TakeoffParameters, attitude: AttitudeParameters, vehicle: te.VehicleParameters,
                 state: TakeoffState, estimate: FlightState, measured_z: float,
                 first_segment_heading: float) -> TakeoffLaw:
    """One tick of the takeoff phase: the transition on this tick's estimate, then the phase's law; pure."""
    p = params
    dt = p.sample_period_s
    phase, blend, pitch_cmd, gamma_state, runway = state
    z, speed = estimate.position_m[2], estimate.speed
    if phase == Phase.INIT:
        runway = first_segment_heading if p.runway_heading_rad is None else p.runway_heading_rad
        pitch_cmd = -p.ground_pitch_up_rad
        if p.enabled and measured_z < p.liftoff_height_m:
            phase, blend = Phase.GROUND_ROLL, 0.0
        else:
            phase, blend = Phase.CRUISE, 1.0
    elif phase == Phase.GROUND_ROLL and speed >= p.rotation_speed_m_s:
        phase = Phase.ROTATION
    elif phase == Phase.ROTATION and z >= p.liftoff_height_m:
        phase = Phase.CLIMB_OUT
    elif phase == Phase.CLIMB_OUT and z >= p.climbout_altitude_m:
        phase = Phase.HANDOVER
    if phase == Phase.HANDOVER:
        blend = min(1.0, blend + dt / p.handover_time_s)
        if blend >= 1.0:
            phase = Phase.CRUISE

    thrust = vehicle.max_thrust_n
    step = p.pitch_rate_rad_s * dt
    if phase == Phase.CRUISE:
        return TakeoffLaw(TakeoffState(phase, 1.0, pitch_cmd, gamma_state, runway), pitch_cmd, thrust,
                          None, attitude.roll_limit_rad, 0.0, p.yaw_stick_rate_per_s * dt)
    if phase in (Phase.GROUND_ROLL, Phase.ROTATION):
        target = -(p.ground_pitch_up_rad if phase == Phase.GROUND_ROLL else p.rotation_pitch_up_rad)
        pitch_cmd = _rate_limit(target, pitch_cmd, step)
        yaw = p.rudder_heading_gain * wrap(runway - estimate.euler_rad[2])
        yaw = _clip(yaw, -p.yaw_stick_limit, p.yaw_stick_limit)
        return TakeoffLaw(TakeoffState(phase, blend, pitch_cmd, gamma_state, runway), pitch_cmd, thrust,
                          0.0, attitude.roll_limit_rad, yaw, None)
    # CLIMB_OUT and HANDOVER: hold the climb flight-path angle with full thrust.
    r, gamma_state = pid.step(p.gamma_pid, gamma_state, p.climb_flight_path_angle_rad, estimate.flight_path_angle,
                              _clip(-pitch_cmd - p.rotation_pitch_up_rad, -p.climb_pitch_authority_rad,
                                    p.climb_pitch_authority_rad))
    pitch_cmd = _rate_limit(-(p.rotation_pitch_up_rad + r.command), pitch_cmd, step)
    limit = p.climb_bank_limit_rad if phase == Phase.CLIMB_OUT else attitude.roll_limit_rad
    return TakeoffLaw(TakeoffState(phase, blend, pitch_cmd, gamma_state, runway), pitch_cmd, thrust,
                      None, limit, 0.0, p.yaw_stick_rate_per_s * dt)


# --- the whole outer loop --------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class OuterLoopParameters:
    """Everything the outer loop needs (immutable); every record shares ``sample_period_s``."""

    route: gd.RouteParameters = field(default_factory=gd.RouteParameters)
    tecs: te.TecsParameters = field(default_factory=te.TecsParameters)
    attitude: AttitudeParameters = field(default_factory=AttitudeParameters)
    estimator: EstimatorParameters = field(default_factory=EstimatorParameters)
    takeoff: TakeoffParameters = field(default_factory=TakeoffParameters)

    def __post_init__(self):
        owner = "OuterLoopParameters"
        for name, cls in (("route", gd.RouteParameters), ("tecs", te.TecsParameters),
                          ("attitude", AttitudeParameters), ("estimator", EstimatorParameters),
                          ("takeoff", TakeoffParameters)):
            value = getattr(self, name)
            if not isinstance(value, cls):
                raise ValueError(f"{owner}.{name} must be a {cls.__name__}, got {type(value).__name__}: {value!r}")
        periods = {name: getattr(self, name).sample_period_s for name in ("tecs", "attitude", "estimator", "takeoff")}
        if len(set(periods.values())) != 1:
            raise ValueError(f"{owner}: the records' sample_period_s must agree, got {periods}")

    @property
    def sample_period_s(self) -> float:
        """The tick period (s)."""
        return self.estimator.sample_period_s

    @property
    def vehicle(self) -> te.VehicleParameters:
        return self.tecs.vehicle


class OuterLoopOutputs(NamedTuple):
    """This tick's outputs (the reference's output connectors)."""

    command: tuple
    """Sticks ``(roll, pitch, yaw, throttle)`` (:data:`PILOT_COMMAND`)."""
    setpoints: gd.GuidanceSetpoints
    tecs: te.TecsCommands
    """The energy-channel commands in force (pitch rad B321, thrust N) and TECS's previews."""
    course_error: float
    roll_command: float
    roll_command_preview: float
    tecs_pitch: float
    """TECS's own pitch command (rad), before any takeoff override."""
    tecs_thrust: float
    """TECS's own thrust command (N), before any takeoff override."""


class OuterLoopState(NamedTuple):
    estimator: EstimatorState
    waypoint: int
    """The segment flown next tick (1-based; the reference's ``currentWaypoint``)."""
    tecs: te.TecsState
    attitude: AttitudeState
    takeoff: TakeoffState
    outputs: OuterLoopOutputs


def initial_state() -> OuterLoopState:
    """The reference's start values: all zero, segment 1, phase INIT."""
    return OuterLoopState(
        estimator_initial_state(), 1, te.initial_state(), attitude_initial_state(), takeoff_initial_state(),
        OuterLoopOutputs((0.0, 0.0, 0.0, 0.0), gd.GuidanceSetpoints(0.0, 0.0, 0.0, 0.0),
                         te.TecsCommands(0.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.0, 0.0, 0.0))


def outer_loop_tick(params: OuterLoopParameters, state: OuterLoopState, measurement: Measurement) -> OuterLoopState:
    """One 50 Hz tick (module docstring): estimator, guidance, TECS, takeoff phase, attitude; pure."""
    est_state = estimator_step(params.estimator, state.estimator, measurement)
    est = est_state.estimate
    g = gd.guidance_step(params.route, state.waypoint, est.position_m, est.speed)
    sp = g.setpoints
    roll_est, pitch_est, _ = est.euler_rad
    t = te.tecs_step(params.tecs, state.tecs, sp.flight_path_angle, sp.acceleration, est.flight_path_angle,
                     est.acceleration_m_s2, roll_est)
    law = takeoff_step(params.takeoff, params.attitude, params.vehicle, state.takeoff, est, measurement.position_m[2],
                       params.route.segment_heading(state.waypoint))
    lam = law.state.blend
    pitch = (1.0 - lam) * law.pitch + lam * t.commands.pitch
    thrust = (1.0 - lam) * law.thrust + lam * t.commands.thrust
    tecs_state = t.state._replace(applied_pitch=pitch, applied_thrust=thrust)

    att = params.attitude
    e_c = course_error(sp.heading, est.velocity_m_s)
    cmd_h, preview_h, heading_state = heading_step(att, state.attitude, e_c)
    target = cmd_h if law.roll_target is None else law.roll_target
    roll_state = roll_step(att, state.attitude.roll_state, target, law.roll_limit)
    yaw_prev = state.outputs.command[2]
    yaw = law.yaw_target if law.yaw_step is None else _rate_limit(law.yaw_target, yaw_prev, law.yaw_step)
    command = stick_command(att, params.vehicle, roll_state, pitch, pitch_est, yaw, thrust)

    outputs = OuterLoopOutputs(
        command, sp, te.TecsCommands(pitch, thrust, t.commands.pitch_preview, t.commands.thrust_preview),
        e_c, roll_state, _clip(preview_h, -att.roll_limit_rad, att.roll_limit_rad),
        t.commands.pitch, t.commands.thrust)
    return OuterLoopState(est_state, g.next_waypoint, tecs_state, AttitudeState(heading_state, cmd_h, roll_state),
                          law.state, outputs)


def measurement_from_navigation(nav, previous: Measurement) -> Measurement:
    """The outer loop's :class:`Measurement` from a packed :data:`~systems.avionics.NAVIGATION_ESTIMATE`.

    An invalid sample (``valid < 0.5``) repeats ``previous``, which the estimator's freshness test
    reads as a repeated packet (prediction only).
    """
    n = NAVIGATION_ESTIMATE.unpack(nav)
    if n.valid < 0.5:
        return previous
    return Measurement(tuple(n.position_world.tolist()), tuple(n.euler_rpy.tolist()),
                       tuple(n.velocity_world.tolist()), tuple(n.angular_velocity_body.tolist()))


# --- port layouts and the Drake system -------------------------------------------------------

PILOT_COMMAND = VectorLayout("pilot_command", [
    Field("roll", 1, "1", "roll stick in [-1, 1]; positive rolls right (right wing down, B321 roll up)"),
    Field("pitch", 1, "1", "pitch stick in [-1, 1]; positive is nose DOWN (B321 pitch up, cubs2.md §3)"),
    Field("yaw", 1, "1", "yaw stick in [-1, 1]; positive yaws left (ENU yaw up)"),
    Field("throttle", 1, "1", "throttle stick in [0, 1]"),
])
"""Pilot-style normalised sticks: the outer loop's ``command`` and the surrogate's ``pilot_command``."""

SETPOINTS = VectorLayout("setpoints", [
    Field("speed", 1, "m/s", "speed setpoint"),
    Field("flight_path_angle", 1, "rad", "flight-path angle setpoint, positive climbing"),
    Field("heading", 1, "rad", "course setpoint, ENU yaw sense (counter-clockwise from East)"),
    Field("acceleration", 1, "m/s^2", "along-path acceleration setpoint"),
])
"""The guidance setpoints (the reference's ``GuidanceSetpoints``)."""

TECS_COMMANDS = VectorLayout("tecs_commands", [
    Field("pitch", 1, "rad", "energy-channel pitch command in force, B321 (positive nose-down)"),
    Field("thrust", 1, "N", "energy-channel thrust command in force; throttle stick = thrust / max thrust"),
    Field("pitch_preview", 1, "rad", "TECS's integral-free pitch command"),
    Field("thrust_preview", 1, "N", "TECS's integral-free thrust command"),
])
"""The reference's ``TecsCommands``; in the takeoff phase pitch and thrust are the phase's (module docstring)."""

FLIGHT_STATE = VectorLayout("flight_state", [
    Field("position", 3, "m", "ENU"),
    Field("euler", 3, "rad", "roll, pitch, yaw (B321; pitch positive nose-down)", labels=("roll", "pitch", "yaw")),
    Field("velocity", 3, "m/s", "ENU world velocity"),
    Field("speed", 1, "m/s", "|velocity|"),
    Field("flight_path_angle", 1, "rad", "asin(v_z / speed), positive climbing"),
    Field("acceleration", 1, "m/s^2", "low-passed rate of change of the speed"),
    Field("euler_rate", 3, "rad/s", "smoothed rate input (the FLU body gyro)"),
])
"""The estimate (the reference's ``FlightState``)."""

OUTER_LOOP_STATUS = VectorLayout("outer_loop_status", [
    Field("current_waypoint", 1, "1", "segment flown from the next tick on (1-based)"),
    Field("phase", 1, "1", "Phase: 1 ground roll, 2 rotation, 3 climb-out, 4 hand-over, 5 cruise"),
    Field("handover_weight", 1, "1", "weight of TECS in the energy channel, [0, 1]"),
    Field("course_error", 1, "rad", "-wrap(heading setpoint - course)"),
    Field("roll_command", 1, "rad", "rate-limited bank command"),
    Field("roll_command_preview", 1, "rad", "integral-free heading PID command"),
    Field("pitch_command_preview", 1, "rad", "TECS pitch preview"),
    Field("tecs_pitch", 1, "rad", "TECS's own pitch command (B321), before any takeoff override"),
    Field("tecs_thrust", 1, "N", "TECS's own thrust command, before any takeoff override"),
    Field("measurement_weight", 1, "1", "estimator freshness weight: 0 for a repeated packet"),
    Field("stabilizer_command_us", 1, "us", "constant stabilizer-mode PWM"),
])
"""Diagnostics: the reference's ``currentWaypoint``, ``courseError``, ``rollCommand``, previews, plus the phase."""

_MEMORY = VectorLayout("outer_loop_memory", [
    Field("previous_position", 3, "m"), Field("previous_euler", 3, "rad"), Field("previous_velocity", 3, "m/s"),
    Field("previous_rate", 3, "rad/s"),
    Field("thrust_pid", 3, "N, 1, 1/s"), Field("pitch_pid", 3, "rad, 1, 1/s"),
    Field("heading_pid", 3, "rad, rad, rad/s"), Field("applied_heading", 1, "rad"),
    Field("takeoff_pitch", 1, "rad"), Field("gamma_pid", 3, "rad, rad, rad/s"), Field("runway_heading", 1, "rad"),
])

_OUTPUT_LAYOUTS = (PILOT_COMMAND, SETPOINTS, TECS_COMMANDS, FLIGHT_STATE, OUTER_LOOP_STATUS)


def _offsets():
    out, start = [], 0
    for layout in _OUTPUT_LAYOUTS + (_MEMORY,):
        out.append(slice(start, start + layout.size))
        start += layout.size
    return out, start


_SLICES, STATE_SIZE = _offsets()


def pack_state(state: OuterLoopState, params: OuterLoopParameters) -> np.ndarray:
    """The flat discrete-state vector of ``state``: the five output records, then the memory."""
    e, o = state.estimator, state.outputs
    f = e.estimate
    t, a, k = state.tecs, state.attitude, state.takeoff
    return np.concatenate([
        o.command, o.setpoints, o.tecs,
        [*f.position_m, *f.euler_rad, *f.velocity_m_s, f.speed, f.flight_path_angle, f.acceleration_m_s2,
         *f.euler_rate_rad_s],
        [state.waypoint, int(k.phase), k.blend, o.course_error, o.roll_command, o.roll_command_preview,
         o.tecs.pitch_preview, o.tecs_pitch, o.tecs_thrust, e.measurement_weight,
         params.attitude.stabilizer_command_us],
        [*e.previous.position_m, *e.previous.euler_rad, *e.previous.velocity_m_s, *e.previous.rate_rad_s,
         *t.thrust, *t.pitch, *a.heading, a.applied_heading, k.pitch_command, *k.gamma, k.runway_heading],
    ]).astype(float)


def unpack_state(x) -> OuterLoopState:
    """The inverse of :func:`pack_state`."""
    v = np.asarray(x, dtype=float).tolist()
    c, s, tc, f, st, m = (v[sl] for sl in _SLICES)
    estimate = FlightState(tuple(f[0:3]), tuple(f[3:6]), tuple(f[6:9]), f[9], f[10], f[11], tuple(f[12:15]))
    previous = Measurement(tuple(m[0:3]), tuple(m[3:6]), tuple(m[6:9]), tuple(m[9:12]))
    tecs_cmd = te.TecsCommands(*tc)
    outputs = OuterLoopOutputs(tuple(c), gd.GuidanceSetpoints(*s), tecs_cmd, st[3], st[4], st[5], st[7], st[8])
    return OuterLoopState(
        EstimatorState(estimate, previous, st[9]),
        int(round(st[0])),
        te.TecsState(pid.PidState(*m[12:15]), pid.PidState(*m[15:18]), tecs_cmd.pitch, tecs_cmd.thrust),
        AttitudeState(pid.PidState(*m[18:21]), m[21], st[4]),
        TakeoffState(Phase(int(round(st[1]))), st[2], m[22], pid.PidState(*m[23:26]), m[26]),
        outputs,
    )


class OuterLoop(LeafSystem):
    """The deployable CUBS2 outer loop at 50 Hz (module docstring; float only).

    ::

                                   ┌───────────┐ ──▶ command      (4)
                                   │           │ ──▶ setpoints    (4)
        navigation_estimate (34) ─▶│ OuterLoop │ ──▶ tecs_commands (4)
                                   │           │ ──▶ estimate     (15)
                                   └───────────┘ ──▶ status       (11)

    Input ``navigation_estimate`` (:data:`systems.avionics.NAVIGATION_ESTIMATE`): the pose
    source (mocap, an estimator or the truth). The outer loop reads ``position_world`` (ENU,
    m), ``euler_rpy`` (B321 roll, pitch, yaw; rad), ``velocity_world`` (ENU, m/s) and
    ``angular_velocity_body`` (the FLU gyro, rad/s, the reference's ``eulerRate``), and treats a
    sample with ``valid = 0`` as a repeated packet; the smoothing and freshness logic is the
    outer loop's own (§4.3), so the sequence counter is not needed.

    Outputs, all read from the discrete state (no feedthrough): ``command``
    (:data:`PILOT_COMMAND`: the normalised sticks for the stabilizer;
    positive pitch stick is nose-down), ``setpoints`` (:data:`SETPOINTS`), ``tecs_commands``
    (:data:`TECS_COMMANDS`), ``estimate`` (:data:`FLIGHT_STATE`) and ``status``
    (:data:`OUTER_LOOP_STATUS`: waypoint, phase, course error, bank command, diagnostics).

    Timing: one periodic discrete update every ``params.sample_period_s`` (0.02 s) at offset 0
    runs :func:`outer_loop_tick`; the outputs change at the tick and hold until the next one.
    Before the first tick (t = 0, pre-event) the outputs show :func:`initial_state`: zero sticks,
    setpoints and estimate, waypoint 1, phase INIT (0). A ``VectorLogSink`` at the tick
    period logs pre-tick values; for post-tick rows advance to each tick time, call
    ``Simulator.AdvancePendingEvents()``, then evaluate (architecture.md §7).

    Composed with :class:`~vehicles.cubs2.surrogate.OnboardStabilizerSurrogate` as a separate
    system, the sticks reach the 200 Hz hold one hold period (5 ms) later than in the reference's
    same-instant order (see that class). Cost: about 70 us per tick (this machine).

    Not scalar-templated: a sampled controller with modes and discrete state; Drake's
    ``Linearize`` does not apply to its closed loop with the continuous plant.
    """

    def __init__(self, params: OuterLoopParameters = OuterLoopParameters()):
        super().__init__()
        if not isinstance(params, OuterLoopParameters):
            raise ValueError(f"params must be an OuterLoopParameters, got {type(params).__name__}: {params!r}")
        self.params = params
        self.navigation_port = NAVIGATION_ESTIMATE.declare_input(self)
        self._state_index = self.DeclareDiscreteState(BasicVector(pack_state(initial_state(), params)))
        self.DeclarePeriodicDiscreteUpdateEvent(params.sample_period_s, 0.0, self._update)
        state_only = {self.xd_ticket()}
        names = ("command", "setpoints", "tecs_commands", "estimate", "status")
        self._ports = {}
        for name, layout, sl in zip(names, _OUTPUT_LAYOUTS, _SLICES):
            self._ports[name] = layout.declare_output(self, self._output_calc(sl), name, state_only)
        self.command_port = self._ports["command"]
        self.setpoints_port = self._ports["setpoints"]
        self.tecs_commands_port = self._ports["tecs_commands"]
        self.estimate_port = self._ports["estimate"]
        self.status_port = self._ports["status"]

    def _output_calc(self, sl: slice):
        index = self._state_index

        def calc(context, output):
            output.SetFromVector(context.get_discrete_state(index).get_value()[sl])

        return calc

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._state_index).get_value()
        state = unpack_state(x)
        measurement = measurement_from_navigation(self.navigation_port.Eval(context), state.estimator.previous)
        new = outer_loop_tick(self.params, state, measurement)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(pack_state(new, self.params))
