"""Fixed-wing route guidance: the route record and the cross-track guidance law.

Reference: ``RouteParameters`` and ``CrossTrackGuidance`` in ``Vehicles/Cubs2/OuterLoopComponents.mo``
of CogniPilot/modelica_models (cubs2.md §4.2, §4.4). The record carries no defaults: an aircraft
supplies its route and gains (the CUBS2 set, with the reference's route, is
:mod:`vehicles.cubs2.gains`). The route is a closed list of straight segments between
waypoints (ENU, m); the aircraft flies segment ``k`` from ``waypoints[k-1]`` to ``waypoints[k]``
(1-based ``k`` = the reference's ``currentWaypoint``). Each tick, with ``p`` the estimated
position and ``V`` the estimated speed:

* geometry: ``h = (end - start)_xy``, ``L = max(|h|, 1e-6)``, ``psi_seg = atan2(h_y, h_x)``,
  ``u = h/L``, the left normal ``n = (-u_y, u_x)``; ``r = p_xy - start_xy``, ``s = r.u``,
  ``remaining = max(0, L - clip(s, 0, L))``, ``progress = clip(s/L, 0, 1)``;
* altitude: ``z_path = z_start + progress (z_end - z_start)``, ``e_z = z_path - p_z``;
  ``gamma_sp = clip(atan2(k_h e_z, d_look), +-gamma_max)``;
* cross-track: ``e_ct = r.n`` (positive left of the track), ``delta = atan2(-e_ct, d_ct)``,
  ``heading_sp = wrap_angle(psi_seg + delta)`` (ENU yaw sense: counter-clockwise from East);
* speed: ``speed_sp = V_cruise``, ``acceleration_sp = k_v (V_cruise - V)``;
* switching, along-track only: when ``remaining < d_switch`` the next tick flies segment
  ``k + 1`` (``1`` after the last). There is no airborne gate (the newest reference).

:func:`straight_waypoints` lays out a straight route's waypoints (the scenarios' level routes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from geometry import checks
from geometry._scalar import clip, wrap_angle
from geometry.checks import NONNEGATIVE, POSITIVE


@dataclass(frozen=True, eq=False)
class RouteParameters:
    """The route and the guidance gains (the reference's ``RouteParameters``; immutable)."""

    waypoints_m: object
    """(n + 1, 3) waypoints, ENU (m); segment k runs from row k-1 to row k (n >= 1 segments)."""
    cruise_speed_m_s: float
    """Speed setpoint (m/s), > 0."""
    altitude_to_flight_path_gain: float
    """k_h in ``atan2(k_h e_z, d_look)`` (1), >= 0."""
    altitude_lookahead_m: float
    """d_look (m), > 0."""
    flight_path_angle_limit_rad: float
    """|gamma_sp| limit (rad), >= 0."""
    speed_to_acceleration_gain: float
    """k_v (1/s), >= 0."""
    cross_track_steering_m: float
    """d_ct (m), > 0: the heading correction is 45 deg when |e_ct| = d_ct."""
    switching_distance_m: float
    """Switch to the next segment when the remaining along-track distance is below this (m), >= 0."""
    n_segments: int = field(init=False)
    """Number of segments, len(waypoints_m) - 1."""

    def __post_init__(self):
        owner = "RouteParameters"
        wp = checks.finite_array(f"{owner}.waypoints_m", self.waypoints_m)
        if wp.ndim != 2 or wp.shape[1] != 3 or wp.shape[0] < 2:
            raise ValueError(f"{owner}.waypoints_m must be an (n + 1) x 3 array with n >= 1 (ENU, m), "
                             f"got shape {wp.shape}")
        wp.setflags(write=False)
        object.__setattr__(self, "waypoints_m", wp)
        object.__setattr__(self, "n_segments", wp.shape[0] - 1)
        checks.validate_fields(self, {
            "cruise_speed_m_s": (POSITIVE, "m/s"), "altitude_to_flight_path_gain": NONNEGATIVE,
            "altitude_lookahead_m": (POSITIVE, "m"), "flight_path_angle_limit_rad": (NONNEGATIVE, "rad"),
            "speed_to_acceleration_gain": (NONNEGATIVE, "1/s"), "cross_track_steering_m": (POSITIVE, "m"),
            "switching_distance_m": (NONNEGATIVE, "m")})
        # Per-segment constants for the tick (plain floats).
        segments = []
        for k in range(self.n_segments):
            (x0, y0, z0), (x1, y1, z1) = wp[k].tolist(), wp[k + 1].tolist()
            hx, hy = x1 - x0, y1 - y0
            length = max(math.hypot(hx, hy), 1e-6)
            segments.append((x0, y0, z0, z1, length, math.atan2(hy, hx), hx / length, hy / length))
        object.__setattr__(self, "_segments", tuple(segments))

    def segment_heading(self, k: int) -> float:
        """psi_seg of segment ``k`` (1-based; rad, ENU yaw sense)."""
        return self._segments[self._index(k)][5]

    def _index(self, k) -> int:
        return min(max(int(k), 1), self.n_segments) - 1


class GuidanceSetpoints(NamedTuple):
    """The reference's ``GuidanceSetpoints``."""

    speed: float
    """Speed setpoint (m/s)."""
    flight_path_angle: float
    """gamma_sp (rad), positive climbing."""
    heading: float
    """Course setpoint (rad, ENU yaw sense, wrapped)."""
    acceleration: float
    """Along-path acceleration setpoint (m/s^2)."""


class GuidanceResult(NamedTuple):
    """One guidance tick: the setpoints, the next segment index and diagnostics."""

    setpoints: GuidanceSetpoints
    next_waypoint: int
    """Segment flown from the next tick on (1-based); the reference's ``currentWaypoint`` output."""
    cross_track_m: float
    """e_ct (m), positive left of the track."""
    altitude_error_m: float
    """e_z = z_path - z (m)."""
    remaining_m: float
    """Remaining along-track distance on the segment (m)."""


def guidance_step(route: RouteParameters, current_waypoint: int, position_m, speed_m_s: float) -> GuidanceResult:
    """One tick of the cross-track guidance (module docstring) on segment ``current_waypoint``; pure."""
    k = route._index(current_waypoint) + 1
    x0, y0, z0, z1, length, psi, ux, uy = route._segments[k - 1]
    px, py, pz = (float(c) for c in position_m)
    rx, ry = px - x0, py - y0
    s = rx * ux + ry * uy
    remaining = max(0.0, length - clip(s, 0.0, length))
    progress = clip(s / length, 0.0, 1.0)
    e_z = z0 + progress * (z1 - z0) - pz
    e_ct = -rx * uy + ry * ux
    setpoints = setpoints_for(route, e_z, wrap_angle(psi + math.atan2(-e_ct, route.cross_track_steering_m)),
                              route.cruise_speed_m_s, speed_m_s)
    if remaining < route.switching_distance_m:
        k = 1 if k >= route.n_segments else k + 1
    return GuidanceResult(setpoints, k, e_ct, e_z, remaining)


def setpoints_for(route: RouteParameters, altitude_error_m: float, course_rad: float, speed_sp_m_s: float,
                  speed_m_s: float) -> GuidanceSetpoints:
    """The setpoints for altitude error ``e_z`` (m, path minus aircraft) and course ``course_rad``:
    ``gamma_sp = clip(atan2(k_h e_z, d_look), +-gamma_max)``, ``acceleration = k_v (speed_sp - V)``."""
    gmax = route.flight_path_angle_limit_rad
    return GuidanceSetpoints(
        speed=float(speed_sp_m_s),
        flight_path_angle=clip(math.atan2(route.altitude_to_flight_path_gain * altitude_error_m,
                                          route.altitude_lookahead_m), -gmax, gmax),
        heading=course_rad,
        acceleration=route.speed_to_acceleration_gain * (float(speed_sp_m_s) - float(speed_m_s)),
    )


def straight_waypoints(altitude_m: float, heading_rad: float, spacing_m: float, n_segments: int,
                       start_m=(0.0, 0.0)) -> np.ndarray:
    """The ``(n_segments + 1, 3)`` waypoints of a straight route at ``altitude_m`` along ``heading_rad`` (ENU, m)."""
    h = checks.real("altitude_m", altitude_m, "m")
    psi = checks.real("heading_rad", heading_rad, "rad")
    d = checks.positive("spacing_m", spacing_m, "m")
    x0, y0 = (checks.real("start_m", c, "m") for c in start_m)
    rows = [(x0 + i * d * math.cos(psi), y0 + i * d * math.sin(psi), h) for i in range(int(n_segments) + 1)]
    return np.array(rows)
