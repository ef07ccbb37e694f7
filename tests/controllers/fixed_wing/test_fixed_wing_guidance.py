"""Tests of the fixed-wing cross-track guidance (cubs2.md §4.4) on the CUBS2 gains.

Independent truths: hand-computed values of the §4.4 equations (along-track distance, cross-track
error, the altitude and heading setpoints, the segment switching).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.fixed_wing import guidance as gd
from vehicles.cubs2 import gains


def test_guidance_by_hand():
    route = gains.route(waypoints_m=[(0, 0, 0), (10, 0, 2), (10, 10, 2)], cruise_speed_m_s=4.5)
    g = gd.guidance_step(route, 1, (4.0, 1.0, 0.5), 4.0)
    # u = (1, 0), n = (0, 1): s = 4, e_ct = 1 (left of track), remaining 6, progress 0.4, z_path 0.8.
    assert g.cross_track_m == pytest.approx(1.0) and g.remaining_m == pytest.approx(6.0)
    assert g.altitude_error_m == pytest.approx(0.3)
    assert g.setpoints.heading == pytest.approx(math.atan2(-1.0, 4.25))  # steer right, back to the track
    assert g.setpoints.flight_path_angle == pytest.approx(math.atan2(0.6, 8.0))  # 0.0749 < 0.12
    assert g.setpoints.speed == 4.5 and g.setpoints.acceleration == pytest.approx(0.5)
    assert g.next_waypoint == 1
    # Far below the path the flight-path angle saturates at 0.12 rad.
    assert gd.guidance_step(route, 1, (4.0, 0.0, -5.0), 4.0).setpoints.flight_path_angle == 0.12
    # Switching: remaining 3.5 < 4 -> segment 2; after the last segment -> 1 again.
    assert gd.guidance_step(route, 1, (6.5, 0.0, 1.0), 4.0).next_waypoint == 2
    g2 = gd.guidance_step(route, 2, (10.0, 7.0, 2.0), 4.0)
    assert g2.next_waypoint == 1
    assert g2.setpoints.heading == pytest.approx(math.pi / 2)
    assert route.segment_heading(2) == pytest.approx(math.pi / 2)



@pytest.mark.parametrize("kwargs, field", [
    (dict(waypoints_m=[(0, 0, 0)]), "waypoints_m"),
    (dict(waypoints_m=[(0, 0), (1, 1)]), "waypoints_m"),
    (dict(waypoints_m=np.zeros((3, 3, 1))), "waypoints_m"),
    (dict(cruise_speed_m_s=0.0), "cruise_speed_m_s"),
    (dict(altitude_lookahead_m=-1.0), "altitude_lookahead_m"),
    (dict(cross_track_steering_m=0.0), "cross_track_steering_m"),
    (dict(switching_distance_m=-1.0), "switching_distance_m"),
])
def test_bad_route_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=rf"RouteParameters\.{field}"):
        gains.route(**kwargs)


def test_records_carry_no_vehicle_defaults():
    with pytest.raises(TypeError):
        gd.RouteParameters(waypoints_m=[(0, 0, 0), (1, 0, 0)])


def test_straight_waypoints():
    wp = gd.straight_waypoints(3.0, math.pi / 2, 10.0, 2, start_m=(1.0, -1.0))
    np.testing.assert_allclose(wp, [[1.0, -1.0, 3.0], [1.0, 9.0, 3.0], [1.0, 19.0, 3.0]], atol=1e-14)
    with pytest.raises(ValueError, match="spacing_m must be > 0"):
        gd.straight_waypoints(3.0, 0.0, 0.0, 2)
