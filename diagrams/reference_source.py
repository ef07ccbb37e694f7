"""The sampled waypoint reference of a multirotor mission: a thin LeafSystem over the planner.

:class:`WaypointReferenceSource` samples a :class:`planning.waypoints.WaypointTrajectory`
at the planner period and holds it between ticks, as the reference's planner block
does (rdd2.md §6): a 20 ms staircase in position, velocity and acceleration.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from geometry.checks import nonnegative, positive
from planning.waypoints import WaypointTrajectory
from systems.avionics import FLAT_REFERENCE
from systems.layouts import Field, VectorLayout

WAYPOINT_MISSION_STATUS = VectorLayout("waypoint_mission_status", [
    Field("armed", 1, "1", "1 from the arm time until the disarm time, 0 otherwise"),
    Field("mission_phase", 1, "1", "0 disarmed, 1 flying the plan, 2 plan complete (still armed)"),
    Field("trajectory_time_s", 1, "s", "time along the plan, held in [0, total]"),
    Field("active_segment", 1, "1", "the plan segment being flown (0-based)"),
])


class WaypointReferenceSource(LeafSystem):
    """The sampled, held waypoint reference and the arming schedule of a mission.

    ::

        ┌─────────────────────────┐ ──▶ flat_reference
        │ WaypointReferenceSource │ ──▶ armed
        └─────────────────────────┘ ──▶ mission_status

    .. pydrake_system::

        name: WaypointReferenceSource
        output_ports:
        - flat_reference
        - armed
        - mission_status

    Port attributes: ``flat_reference_port``, ``armed_port``, ``mission_status_port``.

    At every tick ``k`` (period ``period_s``, first at t = 0) with ``t_k = k P``: the
    plan starts at the first tick with ``t_k >= arm_time_s - 1e-9`` (the tick index
    decides, so a rounding of 0.99999 s cannot delay it by a tick); the trajectory time
    is ``min(t_k - t_arm, total)``; the vehicle is armed from ``t_arm`` until
    ``t_arm + total + disarm_delay_s``. Before the plan starts the reference holds the
    first waypoint. Outputs come from the discrete state, one group per record:
    ``flat_reference`` (:data:`FLAT_REFERENCE`: ENU m, m/s, m/s^2 and the yaw quaternion)
    and ``mission_status`` (:data:`WAYPOINT_MISSION_STATUS`) are state output ports of
    their groups, ``armed`` (1 entry, 1.0 or 0.0) is the status's first entry.
    """

    def __init__(self, trajectory: WaypointTrajectory, arm_time_s: float = 1.0, disarm_delay_s: float = 3.0,
                 period_s: float = 0.02):
        super().__init__()
        if not isinstance(trajectory, WaypointTrajectory):
            raise ValueError(f"trajectory must be a WaypointTrajectory, got {type(trajectory).__name__}")
        self.trajectory = trajectory
        self.period_s = positive("period_s", period_s, "s")
        self.arm_time_s = nonnegative("arm_time_s", arm_time_s, "s")
        self.disarm_delay_s = nonnegative("disarm_delay_s", disarm_delay_s, "s")
        self.total_s = float(trajectory.knot_times[-1])
        self.arm_tick = math.ceil(self.arm_time_s / self.period_s - 1e-9)
        self.disarm_time_s = self.arm_tick * self.period_s + self.total_s + self.disarm_delay_s
        n = FLAT_REFERENCE.size
        row = self._row(0, 0.0)
        self._reference_group = self.DeclareDiscreteState(BasicVector(row[:n].tolist()))
        self._status_group = self.DeclareDiscreteState(BasicVector(row[n:].tolist()))
        self.DeclarePeriodicDiscreteUpdateEvent(self.period_s, 0.0, self._update)
        status = self._status_group
        self.flat_reference_port = self.DeclareStateOutputPort(FLAT_REFERENCE.name, self._reference_group)
        self.armed_port = self.DeclareVectorOutputPort(
            "armed", 1, lambda c, o: o.SetAtIndex(0, c.get_discrete_state(status).GetAtIndex(0)),
            prerequisites_of_calc={self.discrete_state_ticket(status)})
        self.mission_status_port = self.DeclareStateOutputPort("mission_status", status)

    def _row(self, tick: int, time_s: float) -> np.ndarray:
        started = tick >= self.arm_tick
        tau = min((tick - self.arm_tick) * self.period_s, self.total_s) if started else 0.0
        s = self.trajectory.sample(tau)
        half = 0.5 * s.yaw
        armed = started and time_s < self.disarm_time_s - 1e-9
        phase = 0.0 if not armed else (2.0 if tau >= self.total_s else 1.0)
        return np.concatenate([s.position, s.velocity, s.acceleration, [math.cos(half), 0.0, 0.0, math.sin(half)],
                               [1.0 if armed else 0.0, phase, tau, float(s.segment)]])

    def _update(self, context, discrete_state):
        tick = round(context.get_time() / self.period_s)
        row = self._row(tick, tick * self.period_s)
        n = FLAT_REFERENCE.size
        discrete_state.get_mutable_vector(self._reference_group).SetFromVector(row[:n])
        discrete_state.get_mutable_vector(self._status_group).SetFromVector(row[n:])
