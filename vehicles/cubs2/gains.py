"""The CUBS2 outer-loop parameter set: one instance of each generic fixed-wing control law's record.

Values from ``Vehicles/Cubs2/OuterLoopComponents.mo`` of CogniPilot/modelica_models (cubs2.md §4.2
defaults, §4.3 estimator). The laws and their records are in :mod:`controllers.fixed_wing`; this
module holds only the CUBS2 numbers:

* :data:`VEHICLE`, the outer loop's airframe model (:class:`~controllers.fixed_wing.tecs.VehicleParameters`);
  note its flight-tuned mass 0.063 kg, not the plant's 0.065 kg (:mod:`vehicles.cubs2.params`);
* :data:`TECS` (:class:`~controllers.fixed_wing.tecs.TecsParameters`);
* :data:`ROUTE` (:class:`~controllers.fixed_wing.guidance.RouteParameters`) on the reference's
  default route :data:`REFERENCE_WAYPOINTS_M`, with :func:`route` and :func:`straight_route` for
  other waypoints with the same gains;
* :data:`ESTIMATOR` (:class:`~controllers.fixed_wing.mocap_smoother.EstimatorParameters`);
* :data:`ATTITUDE` (:class:`~controllers.fixed_wing.attitude.AttitudeParameters`).

Every record shares the 50 Hz tick, :data:`SAMPLE_PERIOD_S`. The CUBS2 composition that uses them
is :class:`vehicles.cubs2.outer_loop.OuterLoopParameters`.
"""

from __future__ import annotations

import dataclasses
import math

from controllers.fixed_wing.attitude import AttitudeParameters
from controllers.fixed_wing.guidance import RouteParameters, straight_waypoints
from controllers.fixed_wing.mocap_smoother import EstimatorParameters
from controllers.fixed_wing.path_following import PathFollowingParameters
from controllers.fixed_wing.tecs import TecsParameters, VehicleParameters

SAMPLE_PERIOD_S = 0.02
"""The outer loop's tick (s): 50 Hz."""

VEHICLE = VehicleParameters(
    gravity_m_s2=9.81,
    mass_kg=0.063,  # flight-tuned; the plant simulates 0.065 kg
    max_thrust_n=0.30,
    trim_thrust_n=0.12,  # 40 % throttle
    envelope_drag_n=0.07,
)
"""g 9.81 m/s^2, m 0.063 kg, thrust 0.30 N at full throttle, trim thrust 0.12 N, envelope drag 0.07 N."""

TECS_THRUST_KP = 0.3
"""Thrust per unit of total-energy-rate error, times W (1): 0.19 N per rad of flight-path-angle error."""
TECS_THRUST_KI = 0.15
"""... per unit error and second, times W (1/s): 0.09 N/s."""
TECS_PITCH_KP = -1.0
"""B321 pitch per unit of energy-distribution error (rad): 1 m/s too fast gives 0.05 rad nose-up."""
TECS_PITCH_KI = -0.6
"""... per unit error and second (rad/s); negative for the same reason."""

TECS = TecsParameters(
    thrust_kp=TECS_THRUST_KP,
    thrust_ki=TECS_THRUST_KI,
    thrust_integral_limit_n=0.06,
    pitch_kp=TECS_PITCH_KP,
    pitch_ki=TECS_PITCH_KI,
    pitch_integral_limit_rad=0.2,
    tracking_time_s=0.2,
    pitch_limit_rad=0.35,  # 20 deg (the reference's 12 deg saturates in every 30 deg turn at 4.5 m/s)
    turn_thrust_gain=1.0,
    turn_pitch_gain=0.0,
    sample_period_s=SAMPLE_PERIOD_S,
    vehicle=VEHICLE,
)
"""TECS on :data:`VEHICLE`: the reference's structure and limits, with the energy-distribution (pitch)
channel given the physical sign and integral action, and a thrust integral that can reach the trim.

Why (issue 18; the reference's values are ``thrust_kp 0.05, thrust_ki 0.004854, limit 0.03 N,
pitch_kp 0.075, pitch_ki 0``): the pitch command is a B321 pitch (positive nose-down) and the
reference's positive ``pitch_kp`` asks for nose-*down* when the energy distribution wants more
climb or less speed, so the speed could only be held by the stabilizer's own trim: the closed loop
flew 5.1-6.5 m/s against a 4.0 m/s setpoint, the bounded acceleration setpoint stayed at its
lower limit (-D/m / g = -0.113) and the thrust integral balanced it with a climb setpoint, i.e.
a standing altitude error of ``d_look tan(0.113) / k_h = 0.45 m`` (measured -0.40 m). A negative
``pitch_kp``/``pitch_ki`` (nose-up for more climb, the B321 sign) closes the speed loop and the
integral removes that standing error; the thrust integral (0.003 N/s per unit error in the
reference, 330 s to absorb the 0.025 N trim-thrust mismatch) is raised so it settles in seconds.
The anti-windup is the PIDs' back-calculation on the commands in force (``tracking_time_s``)
plus the integral clamps."""

REFERENCE_WAYPOINTS_M = ((0.0, 0.0, 0.0), (-8.0, -8.0, 3.0), (-8.0, 2.0, 3.0), (18.0, 2.0, 3.0),
                         (18.0, -8.0, 3.0), (5.0, -8.0, 3.0), (-8.0, -8.0, 3.0))
"""The reference's default route (7 waypoints, 6 segments; ENU, m)."""

ROUTE = RouteParameters(
    waypoints_m=REFERENCE_WAYPOINTS_M,
    cruise_speed_m_s=4.5,
    altitude_to_flight_path_gain=2.0,
    altitude_lookahead_m=8.0,
    flight_path_angle_limit_rad=0.12,
    speed_to_acceleration_gain=1.0,
    cross_track_steering_m=4.25,
    switching_distance_m=4.0,
)
"""The reference's route and guidance gains: cruise 4.5 m/s, k_h 2, d_look 8 m, |gamma| <= 0.12 rad, k_v 1 1/s,
d_ct 4.25 m, switching at 4 m."""

ESTIMATOR = EstimatorParameters(
    sample_period_s=SAMPLE_PERIOD_S,
    filter_cutoff_hz=10.0,  # alpha_f = 0.715390
    velocity_cutoff_hz=1.5,  # alpha_v = 0.171796
    acceleration_cutoff_hz=0.4,  # alpha_a = 0.049023
    freshness_distance_m=1e-5,
    attitude_freshness_length_m=0.1,
    position_correction_speed_limit_m_s=10.0,  # 0.2 m per tick
    attitude_correction_rate_limit_rad_s=4.0,  # 0.08 rad per tick
)
"""The mocap smoother's cutoffs (10, 1.5, 0.4 Hz), freshness and correction limits."""

ATTITUDE = AttitudeParameters(
    trim_elevator=0.0,
    pitch_command_to_elevator_gain=1.0 / 0.5235987755982988,  # full pitch stick assumed to be 30 deg
    roll_command_to_aileron_gain=1.0 / 0.7853981633974483,  # full roll stick assumed to be 45 deg
    roll_limit_rad=0.5235987755982988,  # 30 deg
    roll_rate_limit_rad_s=2.0943951023931953,  # 120 deg/s
    heading_kp=0.5,
    heading_ki=0.0,
    heading_kd=0.5,
    heading_integral_limit_rad=0.0,
    heading_tracking_time_s=0.1,
    pitch_kp=2.3,
    pitch_stick_limit=1.0,
    sample_period_s=SAMPLE_PERIOD_S,
)
"""The reference's attitude controller and stick mapping: bank limit 30 deg at 120 deg/s, heading PD 0.5/0.5."""


MINIMUM_AIRSPEED_M_S = 4.5
"""Lowest speed setpoint (m/s). From the plant's level trim (cubs2.md §2.6): the elevator saturates at
3.91 m/s in level flight, and a 30 deg bank (load factor 1.155) raises that to 3.91 sqrt(1.155) =
4.2 m/s; at 4.0 m/s the level trim alone needs a B321 pitch command of about -0.22 rad through the
P-only stabilizer, beyond TECS's 0.209 rad limit. 4.5 m/s keeps about 7 % margin in a 30 deg turn.
The pattern's 4.0 m/s cruise is therefore flown at 4.5 m/s."""

PLANNING_BANK_RAD = math.radians(26.0)
"""Largest coordinated bank a planned leg may ask for (rad): 4 deg of the 30 deg limit stay for feedback."""

PATH_FOLLOWING = PathFollowingParameters(
    course_gain_1_s=1.6,
    cross_track_distance_m=6.0,
    preview_time_s=0.3,
    bank_trim_gain_1_s=2.0,
    bank_trim_limit_rad=0.2,
    turn_yaw_gain_s=2.0,
    gravity_m_s2=VEHICLE.gravity_m_s2,
)
"""The CUBS2 path follower: k_chi 1.6 1/s and d_ct 6 m give, at 4.5 m/s, a cross-track natural frequency
sqrt(1.6 x 4.5 / 6) = 1.10 rad/s with damping 0.73, below the bank loop's measured response (bank trim
included, time constant about 0.35 s, 2.9 rad/s); the curvature is previewed 0.3 s ahead (that lag).
The bank trim (2 1/s, at most 0.2 rad) removes the stabilizer's standing bank error: the P-only
surrogate holds a 34 deg bank setpoint at about 21 deg, needing 0.44 aileron against the roll-out
moment of the sideslip its yaw-rate damper and the weathercock stability leave in a turn; a P-only
loop holds that aileron with a tilt error of 0.44 / (0.45 x 5) = 0.2 rad. The turn yaw gain (2 s/rad: twice
the coordinated yaw rate, with the surrogate's 1 rad/s full yaw stick) keeps its yaw-rate damper from
opposing the turn; measured with a 34 deg bank setpoint from the 4.5 m/s trim (3 s): yaw gain 0, 1, 2, 3
give bank 22.0, 24.3, 26.9, 29.8 deg with aileron -0.44, -0.34, -0.23, -0.10."""


def mission_route(mission) -> RouteParameters:
    """The route of a :class:`vehicles.missions.FixedWingMission`: its waypoints, cruise speed and switching
    distance on the CUBS2 gains."""
    return route(waypoints_m=mission.waypoints_enu_m, cruise_speed_m_s=mission.cruise_speed_m_s,
                 switching_distance_m=mission.switching_distance_m)


def route(**changes) -> RouteParameters:
    """:data:`ROUTE` with ``changes`` (e.g. ``waypoints_m``, ``cruise_speed_m_s``), validated."""
    return dataclasses.replace(ROUTE, **changes)


def straight_route(altitude_m: float, heading_rad: float = 0.0, spacing_m: float = 30.0, n_segments: int = 6,
                   start_m=(0.0, 0.0), **changes) -> RouteParameters:
    """A straight route of ``n_segments`` legs at ``altitude_m`` along ``heading_rad`` with the CUBS2 gains.

    The scenarios' 3 m routes; ``changes`` go to :func:`route` (e.g. ``cruise_speed_m_s``).
    """
    return route(waypoints_m=straight_waypoints(altitude_m, heading_rad, spacing_m, n_segments, start_m), **changes)
