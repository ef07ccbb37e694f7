"""The sampled waypoint reference: arming schedule, held staircase, the plan it samples, its ports."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from diagrams.reference_source import WAYPOINT_MISSION_STATUS, WaypointReferenceSource
from planning.waypoints import WaypointTrajectory

BOX = np.array([(0, 0, 0), (0, 0, 2), (4, 0, 2), (4, 4, 2), (0, 4, 2), (0, 0, 2), (0, 0, 0.3), (0, 0, 0.1)], float)


def run_to(source, t):
    simulator = Simulator(source)
    simulator.AdvanceTo(t)
    simulator.AdvancePendingEvents()
    context = simulator.get_context()
    return (source.flat_reference_port.Eval(context), source.armed_port.Eval(context)[0],
            source.mission_status_port.Eval(context))


def test_schedule_of_the_box_mission():
    trajectory = WaypointTrajectory(BOX, nominal_speed=1.0)
    source = WaypointReferenceSource(trajectory, arm_time_s=1.0, disarm_delay_s=3.0)
    assert source.total_s == pytest.approx(20.7) and source.disarm_time_s == pytest.approx(24.7)
    ref, armed, status = run_to(source, 0.5)
    assert armed == 0.0 and status[1] == 0.0 and ref[:3].tolist() == [0.0, 0.0, 0.0]
    ref, armed, status = run_to(source, 1.0)
    assert armed == 1.0 and status[1] == 1.0 and status[2] == 0.0  # the plan starts on the tick at 1.0 s
    ref, armed, status = run_to(source, 5.01)  # held at the 5.00 s tick: 4 s into the plan
    s = trajectory.sample(4.0)
    np.testing.assert_allclose(ref[:9], np.concatenate([s.position, s.velocity, s.acceleration]), atol=1e-12)
    assert status[2] == pytest.approx(4.0) and status[3] == s.segment
    _, armed, status = run_to(source, 22.0)
    assert armed == 1.0 and status[1] == 2.0  # complete, still armed
    _, armed, status = run_to(source, 24.72)
    assert armed == 0.0 and status[1] == 0.0  # disarmed after the delay


def test_bad_input():
    trajectory = WaypointTrajectory(BOX, nominal_speed=1.0)
    with pytest.raises(ValueError, match="period_s must be > 0 s"):
        WaypointReferenceSource(trajectory, period_s=0.0)
    with pytest.raises(ValueError, match="trajectory must be a WaypointTrajectory"):
        WaypointReferenceSource(BOX)


def test_ports_keep_the_mission_status_name():
    # (the docstring's pydrake_system block is checked for every system in tests/test_system_docs.py)
    source = WaypointReferenceSource(WaypointTrajectory(BOX, nominal_speed=1.0))
    ports = [source.get_output_port(i).get_name() for i in range(source.num_output_ports())]
    assert ports == ["flat_reference", "armed", "mission_status"] and source.num_input_ports() == 0
    assert WAYPOINT_MISSION_STATUS.name == "waypoint_mission_status"
    assert source.mission_status_port.get_name() == "mission_status"
    assert source.mission_status_port.size() == WAYPOINT_MISSION_STATUS.size
