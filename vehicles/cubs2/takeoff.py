"""The CUBS2 takeoff phase: ground roll, rotation, climb-out and a blended hand-over to TECS (cubs2.md §10).

Not in the reference's outer loop: the phase the project lead decided (cubs2.md §10 decision),
composed into :func:`vehicles.cubs2.outer_loop.outer_loop_tick` after TECS, whose energy channel
it may override. One tick, :func:`takeoff_step`, is pure.

The phases (:class:`Phase`) and exits, with :class:`TakeoffParameters`::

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

Pitch sign: this is new design and uses the physical sign: its parameters are nose-up angles and
more climb pulls the nose up; the commands it returns are B321 pitches (positive nose-down), like
every pitch of the outer loop (cubs2.md §3).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import NamedTuple

from controllers import pid
from controllers.fixed_wing.attitude import AttitudeParameters, rate_limit
from controllers.fixed_wing.mocap_smoother import FlightState
from controllers.fixed_wing.tecs import VehicleParameters
from geometry import checks
from geometry._scalar import clip, wrap_angle
from geometry.checks import FINITE, NONNEGATIVE, POSITIVE, UNIT_INTERVAL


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
        spec = {
            "rotation_speed_m_s": (POSITIVE, "m/s"), "liftoff_height_m": (POSITIVE, "m"),
            "climbout_altitude_m": (FINITE, "m"), "ground_pitch_up_rad": (FINITE, "rad"),
            "rotation_pitch_up_rad": (FINITE, "rad"), "pitch_rate_rad_s": (POSITIVE, "rad/s"),
            "climb_flight_path_angle_rad": (FINITE, "rad"), "climb_gamma_kp": FINITE, "climb_gamma_ki": (FINITE, "1/s"),
            "climb_pitch_authority_rad": (NONNEGATIVE, "rad"), "climb_bank_limit_rad": (NONNEGATIVE, "rad"),
            "rudder_heading_gain": (FINITE, "1/rad"), "yaw_stick_limit": UNIT_INTERVAL,
            "yaw_stick_rate_per_s": (POSITIVE, "1/s"), "handover_time_s": (POSITIVE, "s"),
            "sample_period_s": (POSITIVE, "s")}
        if self.runway_heading_rad is not None:
            spec["runway_heading_rad"] = (FINITE, "rad")
        checks.validate_fields(self, spec)
        if not self.climbout_altitude_m > self.liftoff_height_m:
            raise ValueError(f"{owner}.climbout_altitude_m must be > liftoff_height_m = {self.liftoff_height_m:g} m, "
                             f"got {self.climbout_altitude_m:g}")
        lim = self.climb_pitch_authority_rad
        object.__setattr__(self, "gamma_pid", pid.PidParameters(
            kp=self.climb_gamma_kp, ki=self.climb_gamma_ki, sample_period_s=self.sample_period_s,
            integral_limit=lim, command_min=-lim, command_max=lim, tracking_time_s=max(0.2, self.sample_period_s)))


class TakeoffState(NamedTuple):
    """The takeoff phase's memory between ticks."""

    phase: Phase
    blend: float
    """λ in [0, 1]: the weight of TECS in the energy channel (1 in CRUISE)."""
    pitch_command: float
    """The rate-limited takeoff pitch command (rad, B321: negative is nose-up)."""
    gamma: pid.PidState
    runway_heading: float
    """Heading held on the ground (rad)."""


def takeoff_initial_state() -> TakeoffState:
    """Phase INIT, everything else zero."""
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


def takeoff_step(params: TakeoffParameters, attitude: AttitudeParameters, vehicle: VehicleParameters,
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
        pitch_cmd = rate_limit(target, pitch_cmd, step)
        yaw = p.rudder_heading_gain * wrap_angle(runway - estimate.euler_rad[2])
        yaw = clip(yaw, -p.yaw_stick_limit, p.yaw_stick_limit)
        return TakeoffLaw(TakeoffState(phase, blend, pitch_cmd, gamma_state, runway), pitch_cmd, thrust,
                          0.0, attitude.roll_limit_rad, yaw, None)
    # CLIMB_OUT and HANDOVER: hold the climb flight-path angle with full thrust.
    r, gamma_state = pid.step(p.gamma_pid, gamma_state, p.climb_flight_path_angle_rad, estimate.flight_path_angle,
                              clip(-pitch_cmd - p.rotation_pitch_up_rad, -p.climb_pitch_authority_rad,
                                    p.climb_pitch_authority_rad))
    pitch_cmd = rate_limit(-(p.rotation_pitch_up_rad + r.command), pitch_cmd, step)
    limit = p.climb_bank_limit_rad if phase == Phase.CLIMB_OUT else attitude.roll_limit_rad
    return TakeoffLaw(TakeoffState(phase, blend, pitch_cmd, gamma_state, runway), pitch_cmd, thrust,
                      None, limit, 0.0, p.yaw_stick_rate_per_s * dt)
