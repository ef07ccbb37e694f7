"""Event-driven ground contact of body-fixed points (legs, wheels) against the plane ``z = ground_z``.

Pure functions give each point's height and world velocity from the rigid-body
state, the spring-damper leg force law, and the body wrench of a set of world
point forces. :class:`GroundContactEvents` declares, on any LeafSystem whose
continuous state starts with the 13-entry rigid-body state, two witness
functions per point: one for touchdown (height crossing the ground from above)
and one for lift-off (from below). The integrator therefore localises every
crossing instead of stepping across the force discontinuity, and a discrete
state counts the touchdowns and lift-offs of each point and remembers its
contact state.

A lift-off counts once the point, having crossed the ground upwards (localised
there), has risen :data:`LIFTOFF_CLEARANCE_M` above it; only then is its touchdown
armed again (a hysteresis). A point that grazes the ground (its height tangent
to it, within the integrator's error) would otherwise cross it back and forth at
every step: landing in turbulence, one RDD2 leg did so 3,880 times in 0.5 s
(173,000 integrator steps in 0.25 s). A dip back into the ground before the
clearance is neither counted nor localised (the integrator's error control steps
across it); the force law is not changed: it acts below the ground only.

Frames: points in the FLU body frame (m); heights and forces in the ENU world
frame (m, N); the returned wrench in the body frame. Everything except the
events runs on float and AutoDiffXd (the contact gate ``h < ground`` compares a
value, so symbolic Expression is not supported).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import EventStatus, UnrestrictedUpdateEvent, WitnessFunctionDirection

from geometry import checks

from . import contact_kernel


def contact_points(points_body, name: str = "points_body") -> np.ndarray:
    """``points_body`` as a read-only (n, 3) float array (m, FLU body frame)."""
    a = np.array(points_body, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] == 0 or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a non-empty (n, 3) array of finite body-frame points in m, got {points_body!r}")
    a.setflags(write=False)
    return a


def point_kinematics(R, position_world, velocity_body, angular_velocity_body, points_body):
    """``(heights, world_velocities)`` of body points: ``h_i = p_z + (R r_i)_z``, ``v_i = R (v_b + omega x r_i)``.

    ``R`` is the body-to-world matrix (3x3, nested lists or array); the other
    vectors are sequences of 3 scalars (float or AutoDiffXd). Returns lists.
    """
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = np.asarray(R).tolist()
    pz = position_world[2]
    u, v, w = velocity_body
    p, q, r = angular_velocity_body
    heights, velocities = [], []
    for x, y, z in points_body.tolist():
        heights.append(pz + r20 * x + r21 * y + r22 * z)
        bx, by, bz = u + (q * z - r * y), v + (r * x - p * z), w + (p * y - q * x)
        velocities.append(
            (r00 * bx + r01 * by + r02 * bz, r10 * bx + r11 * by + r12 * bz, r20 * bx + r21 * by + r22 * bz)
        )
    return heights, velocities


def body_wrench(R, points_body, forces_world):
    """``(F_b, M_b)`` lists: the world point forces rotated into the body and their moments ``r_i x F_b,i``."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = np.asarray(R).tolist()
    fx = fy = fz = mx = my = mz = 0.0
    for (x, y, z), (gx, gy, gz) in zip(points_body.tolist(), forces_world):
        bx = r00 * gx + r10 * gy + r20 * gz
        by = r01 * gx + r11 * gy + r21 * gz
        bz = r02 * gx + r12 * gy + r22 * gz
        fx, fy, fz = fx + bx, fy + by, fz + bz
        mx, my, mz = mx + (y * bz - z * by), my + (z * bx - x * bz), mz + (x * by - y * bx)
    return [fx, fy, fz], [mx, my, mz]


@dataclass(frozen=True)
class LegContactParameters:
    """Spring-damper contact of rigid legs on flat ground (per point)."""

    stiffness_n_m: float
    """Normal stiffness k (N/m), > 0."""
    normal_damping_n_s_m: float
    """Normal damping c (N s/m), >= 0."""
    tangential_damping_n_s_m: float
    """Viscous tangential damping c_t (N s/m), >= 0."""
    ground_z_m: float = 0.0
    """Height of the ground plane (m, world z)."""

    def __post_init__(self):
        checks.positive("stiffness_n_m", self.stiffness_n_m, "N/m")
        checks.nonnegative("normal_damping_n_s_m", self.normal_damping_n_s_m, "N s/m")
        checks.nonnegative("tangential_damping_n_s_m", self.tangential_damping_n_s_m, "N s/m")
        if not math.isfinite(float(self.ground_z_m)):
            raise ValueError(f"ground_z_m must be finite, got {self.ground_z_m!r}")


def leg_forces_world(heights, velocities_world, params: LegContactParameters):
    """World forces of each leg: zero above ground; below it ``(-c_t v_x, -c_t v_y, max(0, k d - c v_z))``.

    ``d = ground_z - h`` is the penetration; the normal force never pulls.
    """
    k, c, ct, g = params.stiffness_n_m, params.normal_damping_n_s_m, params.tangential_damping_n_s_m, params.ground_z_m
    forces = []
    for h, (vx, vy, vz) in zip(heights, velocities_world):
        if h < g:
            normal = k * (g - h) - c * vz
            forces.append((-ct * vx, -ct * vy, normal if normal > 0 else 0.0))
        else:
            forces.append((0.0, 0.0, 0.0))
    return forces


def _refresh_witnesses(context, state) -> EventStatus:
    """An unrestricted update that changes nothing: after it Drake asks again which witnesses are active."""
    return EventStatus.Succeeded()


LIFTOFF_CLEARANCE_M = 1e-6
"""How far above the ground a point leaving it must rise for its lift-off to count and its touchdown to be armed
(m): 1 um. The grazing leg of the RDD2 wind landing stays within it (its 3,882 touchdowns become 18; CPU of that
mission 22.1 -> 8.8 s), while the hops of the other missions' landings clear it (their stored touchdown counts
stand; 10 um already merged some)."""

REACH_HORIZON_S = 0.25
"""The longest integrator step the reach test covers (s): 50 missions' 5 ms steps; a simulation of contact
events with a larger ``max_step_s`` must not give ``points_body`` (systems.simulation notes it)."""
REACH_ACCELERATION_M_S2 = 50.0
"""Bound of a contact point's vertical acceleration from forces and angular acceleration used by the reach
test (m/s^2, about 5 g; the centripetal part is added from the state)."""


class GroundContactEvents:
    """Touchdown and lift-off witness functions and counters for the contact points of a LeafSystem.

    Construct it inside the system's constructor (float systems only: events
    with Python callbacks are float-only in Drake); return :meth:`active` from
    ``DoGetWitnessFunctions``. ``heights(context)`` must return the point heights (m). The
    counts live in a discrete state group of ``3 n`` entries: touchdowns of each point, then
    lift-offs (:meth:`counts`), then each point's contact memory (:data:`~systems.contact_kernel.FREE`,
    ``CONTACT`` or ``LEAVING``). Declare the same group in every scalar type with
    :meth:`declare_counters` so that scalar conversion keeps the state layout.

    A free point's touchdown witness ``h_i - ground`` (positive then non-positive) counts its
    touchdown and puts it in contact; a point in contact has its leaving witness ``h_i - ground``
    (negative then non-negative, no count: it localises the crossing) and is leaving after it; a
    leaving point has its lift-off witness ``h_i - ground - clearance`` (negative then
    non-negative), whose event counts the lift-off and frees it (module docstring: the
    hysteresis). A free point below the ground is in contact (a body that starts resting on its
    gear), a leaving one above the clearance free (:func:`systems.contact_kernel.resolved`).
    :meth:`active` offers each point's witness; while every point is free and above the ground,
    one :attr:`first_touchdown` witness instead of ``n``: ``min_i h_i - ground``, continuous,
    crossing zero exactly when the first point touches; and while every point is in contact
    (resting on the gear), one :attr:`first_liftoff` witness: ``max_i h_i - ground``, crossing
    zero when the first point leaves. Their events count a touchdown (leave) for the lowest
    (highest) point and for every other point already across the ground (two points crossing
    within one localisation), so the counts are the per-point witnesses' counts at a quarter of
    the witness evaluations in flight and at rest. :attr:`witnesses` holds the ``2 n`` touchdown
    and leaving witnesses, :attr:`liftoff_witnesses` the ``n`` lift-off ones; with
    ``liftoff_clearance_m=0`` a leaving event counts the lift-off at once and frees the point
    (every crossing counts, as when all ``2 n`` witnesses are offered at once).

    Drake asks for the active witnesses only after an unrestricted update and at the start
    of each ``AdvanceTo``; the counters therefore declare a periodic unrestricted update every
    :data:`REACH_HORIZON_S` (it changes nothing), so that the offered set is never older than
    the horizon it was chosen for, however long a caller's ``AdvanceTo`` is.

    Given ``points_body`` (the same points, (n, 3) FLU body frame, m) of a system whose continuous state
    starts with the rigid-body state, :meth:`active` offers no witness at all while no point can reach the
    ground within :data:`REACH_HORIZON_S` (:func:`systems.contact_kernel.out_of_reach`, with
    :data:`REACH_ACCELERATION_M_S2`): a witness that cannot trigger in the step is not evaluated, so high
    flight costs no witness calls. The bound must cover the integrator's steps (``max_step_s`` at most
    :data:`REACH_HORIZON_S`).
    """

    def __init__(self, system, names, heights, ground_z_m: float = 0.0, declare_events: bool = True,
                 points_body=None, liftoff_clearance_m: float = LIFTOFF_CLEARANCE_M):
        self.names = tuple(names)
        self.group = self.declare_counters(system, len(self.names))
        self.witnesses = []
        self.liftoff_witnesses = []
        self.first_touchdown = None
        self.first_liftoff = None
        self._heights = heights
        self._ground = float(ground_z_m)
        self.liftoff_clearance_m = checks.nonnegative("liftoff_clearance_m", liftoff_clearance_m, "m")
        self._points = None if points_body is None else contact_points(points_body)
        if self._points is not None and self._points.shape[0] != len(self.names):
            raise ValueError(f"points_body must have one row per contact point ({len(self.names)}), "
                             f"got {self._points.shape[0]}")
        if not declare_events:
            return
        top = self._ground + self.liftoff_clearance_m
        for i, name in enumerate(self.names):
            for kind, direction, touchdown in (
                ("touchdown", WitnessFunctionDirection.kPositiveThenNonPositive, True),
                ("leaving", WitnessFunctionDirection.kNegativeThenNonNegative, False),
            ):
                event = UnrestrictedUpdateEvent(
                    lambda context, e, state, i=i, touchdown=touchdown: self._cross(state, i, touchdown))
                self.witnesses.append(
                    system.MakeWitnessFunction(
                        f"{name} {kind}", direction, lambda context, i=i: heights(context)[i] - ground_z_m, event
                    )
                )
            self.liftoff_witnesses.append(system.MakeWitnessFunction(
                f"{name} lift-off", WitnessFunctionDirection.kNegativeThenNonNegative,
                lambda context, i=i: heights(context)[i] - top,
                UnrestrictedUpdateEvent(lambda context, e, state, i=i: self._lift_off(state, i))))
        if self._points is None:
            def lowest(context):
                return min(heights(context)) - ground_z_m

            def highest(context):
                return max(heights(context)) - ground_z_m
        else:  # straight from the state (one compiled call, no list of heights)
            points, extreme = self._points, contact_kernel.extreme_height

            def lowest(context):
                return extreme(context.get_continuous_state_vector().CopyToVector(), points, False) - ground_z_m

            def highest(context):
                return extreme(context.get_continuous_state_vector().CopyToVector(), points, True) - ground_z_m
        self.first_touchdown = system.MakeWitnessFunction(
            "first touchdown", WitnessFunctionDirection.kPositiveThenNonPositive, lowest,
            UnrestrictedUpdateEvent(lambda context, e, state: self._count_first(context, state, touchdown=True)))
        self.first_liftoff = system.MakeWitnessFunction(
            "first lift-off", WitnessFunctionDirection.kNegativeThenNonNegative, highest,
            UnrestrictedUpdateEvent(lambda context, e, state: self._count_first(context, state, touchdown=False)))
        self._by_phase = {contact_kernel.OUT_OF_REACH: [], contact_kernel.ALL_ABOVE: [self.first_touchdown],
                          contact_kernel.ALL_BELOW: [self.first_liftoff]}
        system.DeclarePeriodicUnrestrictedUpdateEvent(REACH_HORIZON_S, 0.0, _refresh_witnesses)

    def active(self, context) -> list:
        """The witnesses that can trigger from the context's state and contact memory (class docstring)."""
        if not self.witnesses:
            return []
        n = len(self.names)
        memory = context.get_discrete_state(self.group).get_value()[2 * n:]
        if self._points is not None:
            phase = contact_kernel.contact_phase(context.get_continuous_state_vector().CopyToVector(), self._points,
                                                 self._ground, self.liftoff_clearance_m, memory, REACH_HORIZON_S,
                                                 REACH_ACCELERATION_M_S2)
            if phase != contact_kernel.MIXED:
                return self._by_phase[phase]
        heights, ground = self._heights(context), self._ground
        states = [contact_kernel.resolved(m, h, ground, self.liftoff_clearance_m) for m, h in zip(memory, heights)]
        if all(s == contact_kernel.FREE and h > ground for s, h in zip(states, heights)):
            return [self.first_touchdown]
        if all(s == contact_kernel.CONTACT for s in states):
            return [self.first_liftoff]
        offered = []
        for i, (s, h) in enumerate(zip(states, heights)):
            if s == contact_kernel.CONTACT:
                offered.append(self.witnesses[2 * i + 1])
            elif s == contact_kernel.LEAVING:
                offered.append(self.liftoff_witnesses[i])
            elif h > ground:
                offered.append(self.witnesses[2 * i])
        return offered

    def _count_first(self, context, state, touchdown: bool) -> None:
        """Count the crossing of the first point (lowest for a touchdown, highest for a lift-off) and of every
        other point already across the ground: the first-crossing witnesses are offered only while every point
        is free (in contact)."""
        heights = self._heights(context)
        first = (min if touchdown else max)(range(len(heights)), key=heights.__getitem__)
        for i, h in enumerate(heights):
            if i == first or (h <= self._ground if touchdown else h >= self._ground):
                self._cross(state, i, touchdown)

    @staticmethod
    def declare_counters(system, n: int) -> int:
        """The discrete group of ``3 n`` zeros: touchdowns, lift-offs and contact memory (free) of the ``n`` points."""
        return system.DeclareDiscreteState(3 * n)

    def _cross(self, state, i: int, touchdown: bool) -> None:
        """Point ``i`` crossed the ground: a touchdown counts (it is in contact), an upward crossing leaves (or,
        without a clearance, counts the lift-off)."""
        if touchdown:
            self._add(state, i, contact_kernel.CONTACT)
        elif self.liftoff_clearance_m > 0.0:
            state.get_mutable_discrete_state(self.group).SetAtIndex(2 * len(self.names) + i, contact_kernel.LEAVING)
        else:
            self._lift_off(state, i)

    def _lift_off(self, state, i: int) -> None:
        self._add(state, i, contact_kernel.FREE)

    def _add(self, state, i: int, memory: int) -> None:
        """Count a touchdown (``memory`` CONTACT) or a lift-off (FREE) of point ``i`` and set its memory."""
        counters = state.get_mutable_discrete_state(self.group)
        n = len(self.names)
        slot = i if memory == contact_kernel.CONTACT else n + i
        counters.SetAtIndex(slot, counters.GetAtIndex(slot) + 1.0)
        counters.SetAtIndex(2 * n + i, float(memory))

    def counts(self, context) -> tuple[np.ndarray, np.ndarray]:
        """``(touchdowns, liftoffs)`` per point so far."""
        v = context.get_discrete_state(self.group).CopyToVector()
        n = len(self.names)
        return v[:n].astype(int), v[n:2 * n].astype(int)
