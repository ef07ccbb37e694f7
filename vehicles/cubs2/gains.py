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

from controllers.fixed_wing.attitude import AttitudeParameters
from controllers.fixed_wing.guidance import RouteParameters, straight_waypoints
from controllers.fixed_wing.mocap_smoother import EstimatorParameters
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

TECS = TecsParameters(
    thrust_kp=0.05,
    thrust_ki=0.004854133294500267,  # a 10 s unit-error ramp to 10 % throttle
    thrust_integral_limit_n=0.03,
    pitch_kp=0.075,
    pitch_ki=0.0,
    pitch_integral_limit_rad=0.0,
    tracking_time_s=0.2,
    pitch_limit_rad=0.20943951023931953,  # 12 deg
    turn_thrust_gain=0.5,
    turn_pitch_gain=0.0,
    sample_period_s=SAMPLE_PERIOD_S,
    vehicle=VEHICLE,
)
"""The reference's TECS gains and limits on :data:`VEHICLE`."""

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


def route(**changes) -> RouteParameters:
    """:data:`ROUTE` with ``changes`` (e.g. ``waypoints_m``, ``cruise_speed_m_s``), validated."""
    return dataclasses.replace(ROUTE, **changes)


def straight_route(altitude_m: float, heading_rad: float = 0.0, spacing_m: float = 30.0, n_segments: int = 6,
                   start_m=(0.0, 0.0), **changes) -> RouteParameters:
    """A straight route of ``n_segments`` legs at ``altitude_m`` along ``heading_rad`` with the CUBS2 gains.

    The scenarios' 3 m routes; ``changes`` go to :func:`route` (e.g. ``cruise_speed_m_s``).
    """
    return route(waypoints_m=straight_waypoints(altitude_m, heading_rad, spacing_m, n_segments, start_m), **changes)
