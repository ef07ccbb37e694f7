"""The deployable CUBS2 outer loop: the composition of the fixed-wing laws with the takeoff phase, and its system.

Reference: ``Vehicles/Cubs2/OuterLoop.mo`` + ``OuterLoopComponents.mo`` of CogniPilot/modelica_models
(cubs2.md §4), plus the takeoff phase the project lead decided (cubs2.md §10). A 50 Hz sampled
autopilot: pose samples in, pilot-style normalised sticks ``(roll, pitch, yaw, throttle)`` out, for
the onboard stabilizer (in simulation :class:`vehicles.cubs2.surrogate.OnboardStabilizerSurrogate`).

One tick, :func:`outer_loop_tick`, runs with zero delay inside the tick (each block uses the
values the block before it just computed), in this order:

1. :func:`controllers.fixed_wing.mocap_smoother.estimator_step`, the mocap smoother with prediction (§4.3);
2. path guidance on the new estimate: the reference point on the **planned path**
   (:meth:`planning.route_plan.PlannedRoute.project`, searched around last tick's index), the
   curvature previewed ahead of it, and from them the setpoints
   (:func:`controllers.fixed_wing.guidance.setpoints_for`: the path's altitude, the speed
   ``max(cruise, minimum_airspeed_m_s)``) and the bank command
   (:func:`controllers.fixed_wing.path_following.bank_command`: coordinated-turn bank of the
   path plus course feedback);
3. :func:`controllers.fixed_wing.tecs.tecs_step` on the new setpoints (§4.5);
4. the takeoff phase (:func:`vehicles.cubs2.takeoff.takeoff_step`), which may override TECS's
   energy channel: ``(1 - λ) takeoff + λ TECS`` with the phase's blend weight ``λ``;
5. the bank shaping and stick mapping (:mod:`controllers.fixed_wing.attitude` ``roll_step``,
   ``stick_command``; §4.6), with the bank trim
   (:func:`controllers.fixed_wing.path_following.bank_trim_step`) added to the roll stick in flight.

The planned path (:attr:`OuterLoopParameters.planned_route`, :func:`planning.route_plan.plan_route`)
is made once from the route's waypoints at the planning speed ``max(cruise, minimum_airspeed_m_s)``
with the attitude record's bank and bank-rate limits and ``planning_bank_rad`` as the largest
bank a leg may ask for; a route the aircraft cannot fly is refused with a ``ValueError`` naming
the leg when :class:`OuterLoop` is built. The reported ``current_waypoint`` is the route segment of
the reference point; when the path passes from the last segment straight to a later one (the
route's first segment is the entry only, as in the CUBS2 pattern and mission), segment 1 is shown
for one tick, as the reference's switching does, so lap counters see the wrap.

Not the reference (issue 18): the reference steers toward straight segments with a heading PD
(``heading_step``), its TECS cannot hold the speed (its energy-distribution pitch loop has the
wrong physical sign for B321 pitch and no integral, so the speed error leaves a standing
altitude offset of about 0.4 m), and its open-loop roll stick leaves a P-only stabilizer about
13 deg short of a 30 deg bank. The CUBS2 gains (:mod:`vehicles.cubs2.gains`) say what changed.

Why the bank reached about 20 of 30 deg (measured from the 4.5 m/s trim, the surrogate alone, roll
stick for 30 deg): the stick maps 30 deg to a 34.4 deg setpoint (the outer loop assumes 45 deg at
full stick, the surrogate flies 0.9 rad); in the turn the surrogate's rudder, a yaw-rate damper
with a zero setpoint, opposes the yaw rate, the aircraft slips into the turn and the dihedral
effect (Clb) rolls it out; holding the bank takes 0.44 aileron, which a proportional-only tilt
loop holds with a tilt error of 0.44 / (0.45 x 5) = 0.2 rad, so the bank settles at 22 deg. Not
saturation (aileron 0.44 of 1, roll-rate setpoint far below its 4 rad/s limit), not a sign. The
surrogate matches its specification (cubs2.md §5: proportional only, by design), so it is not
changed: the outer loop closes the bank (the trim) and feeds the turn rate to the yaw damper.

The parameters, :class:`OuterLoopParameters`, default to the CUBS2 set (:mod:`vehicles.cubs2.gains`,
the reference's route, and the default :class:`~vehicles.cubs2.takeoff.TakeoffParameters`).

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
first tick is at t = 0). Its discrete state has one group per output (this tick's outputs, so
every output port is a state output port) and one for the memory (estimator, TECS, attitude and
takeoff); :func:`pack_state` and :func:`unpack_state` convert the whole of it. The update runs
:func:`outer_loop_tick` compiled on that flat state (:meth:`OuterLoop.tick`,
:mod:`vehicles.cubs2.outer_loop_kernel`: the same arithmetic, tested against it to 1e-12); the pure function
stays the definition.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import NamedTuple

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from controllers import pid
from controllers.fixed_wing import guidance as gd
from controllers.fixed_wing import path_following as pf
from controllers.fixed_wing import tecs as te
from controllers.fixed_wing.attitude import (
    AttitudeParameters,
    course_error,
    rate_limit,
    roll_step,
    stick_command,
)
from controllers.fixed_wing.mocap_smoother import (
    EstimatorParameters,
    EstimatorState,
    FlightState,
    Measurement,
    estimator_initial_state,
    estimator_step,
)
from geometry import checks
from geometry._scalar import clip
from geometry.checks import FINITE, POSITIVE
from planning.route_plan import PlannedRoute, RouteLimits, plan_route
from systems.avionics import NAVIGATION_ESTIMATE
from systems.layouts import Field, VectorLayout

from . import gains, outer_loop_kernel
from .takeoff import Phase, TakeoffParameters, TakeoffState, takeoff_initial_state, takeoff_step


@dataclass(frozen=True, eq=False)
class OuterLoopParameters:
    """Everything the outer loop needs (immutable); every record shares ``sample_period_s``. Defaults: CUBS2."""

    route: gd.RouteParameters = gains.ROUTE
    tecs: te.TecsParameters = gains.TECS
    attitude: AttitudeParameters = gains.ATTITUDE
    estimator: EstimatorParameters = gains.ESTIMATOR
    takeoff: TakeoffParameters = TakeoffParameters()
    path_following: pf.PathFollowingParameters = gains.PATH_FOLLOWING
    minimum_airspeed_m_s: float = gains.MINIMUM_AIRSPEED_M_S
    """Lowest speed setpoint (m/s), > 0: the speed setpoint and the planning speed are ``max(cruise, this)``."""
    planning_bank_rad: float = gains.PLANNING_BANK_RAD
    """Largest coordinated bank a planned leg may ask for (rad), in (0, roll limit]: the rest is feedback margin."""
    stabilizer_command_us: float = 2000.0
    """Constant stabilizer-mode PWM (us), reported in ``status`` (the reference's ``AttitudeParameters``)."""

    def __post_init__(self):
        owner = "OuterLoopParameters"
        for name, cls in (("route", gd.RouteParameters), ("tecs", te.TecsParameters),
                          ("attitude", AttitudeParameters), ("estimator", EstimatorParameters),
                          ("takeoff", TakeoffParameters), ("path_following", pf.PathFollowingParameters)):
            checks.instance_of(f"{owner}.{name}", getattr(self, name), cls)
        checks.validate_fields(self, {"stabilizer_command_us": (FINITE, "us"), "minimum_airspeed_m_s": (POSITIVE, "m/s"),
                                      "planning_bank_rad": (POSITIVE, "rad")})
        periods = {name: getattr(self, name).sample_period_s for name in ("tecs", "attitude", "estimator", "takeoff")}
        if len(set(periods.values())) != 1:
            raise ValueError(f"{owner}: the records' sample_period_s must agree, got {periods}")

    @property
    def sample_period_s(self) -> float:
        """The tick period (s)."""
        return self.estimator.sample_period_s

    @property
    def speed_setpoint_m_s(self) -> float:
        """``max(cruise, minimum_airspeed_m_s)`` (m/s): the speed flown and planned for."""
        return max(self.route.cruise_speed_m_s, self.minimum_airspeed_m_s)

    @property
    def route_limits(self) -> RouteLimits:
        """What the path is planned for: the speed setpoint, the bank and bank-rate limits, the planning bank."""
        att = self.attitude
        return RouteLimits(self.speed_setpoint_m_s, att.roll_limit_rad, att.roll_rate_limit_rad_s,
                           min(self.planning_bank_rad, att.roll_limit_rad), self.vehicle.gravity_m_s2)

    @cached_property
    def planned_route(self) -> PlannedRoute:
        """The planned path of ``route`` (made on first use, then kept; ``ValueError`` names a leg it cannot fly)."""
        return _planned(self.route.waypoints_m.tobytes(), self.route.waypoints_m.shape, self.route_limits)

    @property
    def vehicle(self) -> te.VehicleParameters:
        """The airframe model the loop flies with (TECS's: weight, full thrust, drag)."""
        return self.tecs.vehicle


_YAW_STICK_STEP = 0.1
"""Largest change of the yaw stick per tick in flight (1): 5 per second."""


@lru_cache(maxsize=16)
def _planned(waypoints: bytes, shape: tuple, limits: RouteLimits) -> PlannedRoute:
    return plan_route(np.frombuffer(waypoints).reshape(shape), limits)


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
    """Everything the outer loop carries from one tick to the next."""

    estimator: EstimatorState
    waypoint: int
    """The segment flown next tick (1-based; the reference's ``currentWaypoint``)."""
    tecs: te.TecsState
    roll_state: float
    """pre(rollState): the rate-limited bank command (rad, B321)."""
    path_index: int
    """The planned path's sample of the last reference point (-1: none yet, search the whole path)."""
    bank_trim: float
    """The bank trim added to the roll stick's bank (rad)."""
    takeoff: TakeoffState
    outputs: OuterLoopOutputs


def initial_state() -> OuterLoopState:
    """The reference's start values: all zero, segment 1, phase INIT; no reference point yet."""
    return OuterLoopState(
        estimator_initial_state(), 1, te.initial_state(), 0.0, -1, 0.0, takeoff_initial_state(),
        OuterLoopOutputs((0.0, 0.0, 0.0, 0.0), gd.GuidanceSetpoints(0.0, 0.0, 0.0, 0.0),
                         te.TecsCommands(0.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.0, 0.0, 0.0))


def outer_loop_tick(params: OuterLoopParameters, state: OuterLoopState, measurement: Measurement) -> OuterLoopState:
    """One 50 Hz tick (module docstring): estimator, guidance, TECS, takeoff phase, attitude; pure."""
    est_state = estimator_step(params.estimator, state.estimator, measurement)
    est = est_state.estimate
    path = params.planned_route
    follow = params.path_following
    x, y, z = est.position_m
    ref = path.project(x, y, state.path_index)
    kappa_ff = path.curvature_ahead(ref.index, math.hypot(est.velocity_m_s[0], est.velocity_m_s[1])
                                    * follow.preview_time_s)
    bank_path, course_sp = pf.bank_command(follow, ref.course_rad, ref.cross_track_m, kappa_ff, est.velocity_m_s)
    sp = gd.setpoints_for(params.route, ref.altitude_m - z, course_sp, params.speed_setpoint_m_s, est.speed)
    n = params.route.n_segments
    waypoint = 1 if (state.waypoint == n and ref.segment not in (n, 1)) else ref.segment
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
    flying = law.roll_target is None
    target = bank_path if flying else law.roll_target
    roll_state = roll_step(att, state.roll_state, target, law.roll_limit)
    yaw_prev = state.outputs.command[2]
    if flying:  # the takeoff's yaw stick fades into the turn coordination
        yaw = rate_limit(pf.turn_yaw_stick(follow, roll_state, est.speed), yaw_prev, _YAW_STICK_STEP)
    else:
        yaw = law.yaw_target if law.yaw_step is None else rate_limit(law.yaw_target, yaw_prev, law.yaw_step)
    trim = state.bank_trim if flying else 0.0
    command = stick_command(att, params.vehicle, roll_state + trim, pitch, pitch_est, yaw, thrust)
    if flying:
        saturated = abs(att.roll_command_to_aileron_gain * (roll_state + trim)) >= 1.0
        trim = pf.bank_trim_step(follow, trim, roll_state, roll_est, params.sample_period_s, saturated)

    outputs = OuterLoopOutputs(
        command, sp, te.TecsCommands(pitch, thrust, t.commands.pitch_preview, t.commands.thrust_preview),
        e_c, roll_state, clip(bank_path, -att.roll_limit_rad, att.roll_limit_rad),
        t.commands.pitch, t.commands.thrust)
    return OuterLoopState(est_state, waypoint, tecs_state, roll_state, ref.index, trim, law.state, outputs)


def planned_path(mission) -> np.ndarray:
    """``(K, 3)`` the planned path (x, y and the route's altitude; ENU, m) the outer loop flies for a
    :class:`vehicles.missions.FixedWingMission`, for drawing (the registry's ``planned_path``)."""
    path = OuterLoopParameters(route=gains.mission_route(mission)).planned_route
    return np.column_stack([path.x, path.y, path.altitude])


def measurement_from_navigation(nav, previous: Measurement) -> Measurement:
    """The outer loop's :class:`Measurement` from a packed :data:`~systems.avionics.NAVIGATION_ESTIMATE`.

    An invalid sample (``valid < 0.5``) repeats ``previous``, which the estimator's freshness test
    reads as a repeated packet (prediction only).
    """
    if np.shape(nav) != (NAVIGATION_ESTIMATE.size,):
        raise ValueError(f"layout {NAVIGATION_ESTIMATE.name}: expected a vector of {NAVIGATION_ESTIMATE.size}, "
                         f"got shape {np.shape(nav)}")
    v = nav.tolist() if isinstance(nav, np.ndarray) else list(nav)
    if v[_NAV_VALID] < 0.5:
        return previous
    p, e, w, b = _NAV_FIELDS
    return Measurement(tuple(v[p]), tuple(v[e]), tuple(v[w]), tuple(v[b]))


_NAV_VALID = NAVIGATION_ESTIMATE.slice("valid").start
_NAV_FIELDS = tuple(NAVIGATION_ESTIMATE.slice(name) for name in
                    ("position_world", "euler_rpy", "velocity_world", "angular_velocity_body"))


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
    Field("roll_command", 1, "rad", "rate-limited bank command (B321; the stick adds the bank trim)"),
    Field("roll_command_preview", 1, "rad", "path-following bank command before the rate limit, clipped"),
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
    Field("path_index", 1, "1"), Field("bank_trim", 1, "rad"),
    Field("takeoff_pitch", 1, "rad"), Field("gamma_pid", 3, "rad, rad, rad/s"), Field("runway_heading", 1, "rad"),
])

_OUTPUT_LAYOUTS = (PILOT_COMMAND, SETPOINTS, TECS_COMMANDS, FLIGHT_STATE, OUTER_LOOP_STATUS)
_OUTPUT_NAMES = ("command", "setpoints", "tecs_commands", "estimate", "status")


def _offsets():
    out, start = [], 0
    for layout in _OUTPUT_LAYOUTS + (_MEMORY,):
        out.append(slice(start, start + layout.size))
        start += layout.size
    return out, start


_SLICES, STATE_SIZE = _offsets()
_PATH_INDEX = _SLICES[-1].start + _MEMORY.slice("path_index").start
if [sl.start for sl in _SLICES] + [STATE_SIZE] != [getattr(outer_loop_kernel, name) for name in (
        "COMMAND", "SETPOINTS", "TECS_COMMANDS", "ESTIMATE", "STATUS", "MEMORY", "STATE_SIZE")]:
    raise ValueError("vehicles.cubs2.outer_loop_kernel's state offsets must be those of the outer loop's groups")


def pack_state(state: OuterLoopState, params: OuterLoopParameters) -> np.ndarray:
    """The flat discrete-state vector of ``state``: the five output records, then the memory (``_SLICES``)."""
    e, o = state.estimator, state.outputs
    f = e.estimate
    t, k = state.tecs, state.takeoff
    return np.array([
        *o.command, *o.setpoints, *o.tecs,
        *f.position_m, *f.euler_rad, *f.velocity_m_s, f.speed, f.flight_path_angle, f.acceleration_m_s2,
        *f.euler_rate_rad_s,
        state.waypoint, int(k.phase), k.blend, o.course_error, o.roll_command, o.roll_command_preview,
        o.tecs.pitch_preview, o.tecs_pitch, o.tecs_thrust, e.measurement_weight, params.stabilizer_command_us,
        *e.previous.position_m, *e.previous.euler_rad, *e.previous.velocity_m_s, *e.previous.rate_rad_s,
        *t.thrust, *t.pitch, state.path_index, state.bank_trim, k.pitch_command, *k.gamma, k.runway_heading,
    ], dtype=float)


def unpack_state(x) -> OuterLoopState:
    """The inverse of :func:`pack_state`."""
    v = x if isinstance(x, list) else np.asarray(x, dtype=float).tolist()
    c, s, tc, f, st, m = (v[sl] for sl in _SLICES)
    estimate = FlightState(tuple(f[0:3]), tuple(f[3:6]), tuple(f[6:9]), f[9], f[10], f[11], tuple(f[12:15]))
    previous = Measurement(tuple(m[0:3]), tuple(m[3:6]), tuple(m[6:9]), tuple(m[9:12]))
    tecs_cmd = te.TecsCommands(*tc)
    outputs = OuterLoopOutputs(tuple(c), gd.GuidanceSetpoints(*s), tecs_cmd, st[3], st[4], st[5], st[7], st[8])
    return OuterLoopState(
        EstimatorState(estimate, previous, st[9]),
        int(round(st[0])),
        te.TecsState(pid.PidState(*m[12:15]), pid.PidState(*m[15:18]), tecs_cmd.pitch, tecs_cmd.thrust),
        st[4], int(round(m[18])), m[19],
        TakeoffState(Phase(int(round(st[1]))), st[2], m[20], pid.PidState(*m[21:24]), m[24]),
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

    .. pydrake_system::

        name: OuterLoop
        input_ports:
        - navigation_estimate
        output_ports:
        - command
        - setpoints
        - tecs_commands
        - estimate
        - status

    Port attributes: ``navigation_estimate_port``, ``command_port``, ``setpoints_port``,
    ``tecs_commands_port``, ``estimate_port``, ``status_port``.

    Input ``navigation_estimate`` (:data:`systems.avionics.NAVIGATION_ESTIMATE`): the pose
    source (mocap, an estimator or the truth). The outer loop reads ``position_world`` (ENU,
    m), ``euler_rpy`` (B321 roll, pitch, yaw; rad), ``velocity_world`` (ENU, m/s) and
    ``angular_velocity_body`` (the FLU gyro, rad/s, the reference's ``eulerRate``), and treats a
    sample with ``valid = 0`` as a repeated packet; the smoothing and freshness logic is the
    outer loop's own (§4.3), so the sequence counter is not needed.

    Outputs, each a state output port of its own discrete-state group (no feedthrough): ``command``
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
    same-instant order (see that class). Cost (this machine, inside a mission): about 60 us per tick, of which
    the compiled tick about 5 us and the path projection about 12 us; the rest is the port and state access (the
    navigation record's evaluation, six state groups read and written).

    Not scalar-templated: a sampled controller with modes and discrete state; Drake's
    ``Linearize`` does not apply to its closed loop with the continuous plant.
    """

    def __init__(self, params: OuterLoopParameters = OuterLoopParameters()):
        super().__init__()
        self.params = checks.instance_of("params", params, OuterLoopParameters)
        params.planned_route  # plan now: a route the aircraft cannot fly is refused here, naming the leg
        self.navigation_estimate_port = NAVIGATION_ESTIMATE.declare_input(self)
        x0 = pack_state(initial_state(), params)
        self._groups = tuple(self.DeclareDiscreteState(BasicVector(x0[sl])) for sl in _SLICES)
        assert [int(index) for index in self._groups] == list(range(len(_SLICES)))
        self.DeclarePeriodicDiscreteUpdateEvent(params.sample_period_s, 0.0, self._update)
        self._packed, self._headings = outer_loop_kernel.pack(params)
        self._preview_time_s = params.path_following.preview_time_s
        self._work, self._new = np.empty(outer_loop_kernel.WORK_SIZE), np.empty(STATE_SIZE)
        ports = [layout.declare_state_output(self, index, name)
                 for layout, name, index in zip(_OUTPUT_LAYOUTS, _OUTPUT_NAMES, self._groups)]
        self.command_port, self.setpoints_port, self.tecs_commands_port, self.estimate_port, self.status_port = ports

    def tick(self, x: np.ndarray, nav: np.ndarray) -> np.ndarray:
        """The next flat state (:func:`pack_state`) of the tick from the flat state ``x`` and the navigation record
        ``nav``: :func:`outer_loop_tick` compiled (:mod:`vehicles.cubs2.outer_loop_kernel`, tested against it)
        around the path projection. The returned array is reused by the next call."""
        work, new = self._work, self._new
        outer_loop_kernel.estimate(x, nav, self._packed, work)
        path = self.params.planned_route
        ref = path.project(float(work[0]), float(work[1]), int(round(x[_PATH_INDEX])))
        kappa_ff = path.curvature_ahead(ref.index, math.hypot(work[6], work[7]) * self._preview_time_s)
        outer_loop_kernel.law(x, work, self._packed, self._headings, ref.cross_track_m, ref.course_rad, ref.altitude_m,
                              kappa_ff, ref.segment, ref.index, new)
        return new

    def _update(self, context, discrete_state):
        x = np.concatenate([group.get_value() for group in context.get_discrete_state().get_data()])  # _SLICES order
        new = self.tick(x, self.navigation_estimate_port.Eval(context))
        for index, sl in zip(self._groups, _SLICES):
            discrete_state.set_value(index, new[sl])

