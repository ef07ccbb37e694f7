"""Ground contact: point kinematics and wrench against numpy, the leg force law, and the
touchdown/lift-off witness events on a bouncing body (counts and localisation)."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, LeafSystem

from geometry import quaternion
from systems import contact, contact_kernel
from systems import rigid_body as rb

LEGS = contact.contact_points([(0.17, -0.17, -0.1), (-0.17, 0.17, -0.1), (0.17, 0.17, -0.1), (-0.17, -0.17, -0.1)])


def test_point_kinematics_and_body_wrench_against_numpy():
    rng = np.random.default_rng(0)
    q = quaternion.exp(rng.normal(size=3))
    R = quaternion.to_matrix(q)
    p, v, w = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    h, vel = contact.point_kinematics(R, p, v, w, LEGS)
    for i, r in enumerate(LEGS):
        assert h[i] == pytest.approx((p + R @ r)[2], abs=1e-15)
        np.testing.assert_allclose(vel[i], R @ (v + np.cross(w, r)), atol=1e-15)
    forces = rng.normal(size=(4, 3))
    F, M = contact.body_wrench(R, LEGS, forces)
    np.testing.assert_allclose(F, R.T @ forces.sum(axis=0), atol=1e-14)
    np.testing.assert_allclose(M, sum(np.cross(r, R.T @ f) for r, f in zip(LEGS, forces)), atol=1e-14)


def test_compiled_point_heights_are_the_generic_heights():
    rng = np.random.default_rng(3)
    points = rng.normal(size=(5, 3))
    for _ in range(50):
        x = np.zeros(13)
        x[0:3], x[6:10] = rng.normal(scale=10.0, size=3), quaternion.exp(rng.normal(size=3))
        h, _ = contact.point_kinematics(quaternion.to_matrix(x[6:10]), x[0:3], (0.0,) * 3, (0.0,) * 3, points)
        np.testing.assert_allclose(contact_kernel.point_heights(x, points), h, rtol=1e-12, atol=1e-12)
        assert contact_kernel.extreme_height(x, points, False) == pytest.approx(min(h), rel=1e-12, abs=1e-12)
        assert contact_kernel.extreme_height(x, points, True) == pytest.approx(max(h), rel=1e-12, abs=1e-12)


def test_contact_phase_classifies_by_the_generic_heights_and_the_memory():
    # in contact: below the ground, or within the clearance above it with memory 1 (the hysteresis band)
    rng = np.random.default_rng(5)
    H, A, clearance = contact.REACH_HORIZON_S, contact.REACH_ACCELERATION_M_S2, 0.05
    seen, banded = set(), 0
    for _ in range(600):
        x = rb.initial_state(position_world=(0.0, 0.0, rng.uniform(-0.3, 2.5)), velocity_body=rng.normal(0, 1, 3),
                             attitude=quaternion.exp(rng.normal(scale=0.3, size=3)))
        memory = rng.integers(0, 3, size=4).astype(float)  # free, contact, leaving
        h, _ = contact.point_kinematics(quaternion.to_matrix(x[6:10]), x[0:3], (0.0,) * 3, (0.0,) * 3, LEGS)
        # free below the ground is in contact; leaving above the clearance is free; otherwise the memory
        states = [(1 if hi < 0.0 else 0) if m == 0 else (0 if m == 2 and hi >= clearance else m)
                  for hi, m in zip(h, memory)]
        banded += any(0.0 <= hi < clearance and m == 2 for hi, m in zip(h, memory))
        if contact_kernel.out_of_reach(x, LEGS, 0.0, H, A):
            want = contact_kernel.OUT_OF_REACH
        elif all(s == 0 and hi > 0.0 for s, hi in zip(states, h)):
            want = contact_kernel.ALL_ABOVE
        elif all(s == 1 for s in states):
            want = contact_kernel.ALL_BELOW
        else:
            want = contact_kernel.MIXED
        assert contact_kernel.contact_phase(x, LEGS, 0.0, clearance, memory, H, A) == want
        seen.add(want)
    assert banded > 10  # the band was exercised
    assert seen == {contact_kernel.OUT_OF_REACH, contact_kernel.ALL_ABOVE, contact_kernel.ALL_BELOW,
                    contact_kernel.MIXED}


def test_leg_force_law_never_pulls():
    params = contact.LegContactParameters(3000.0, 150.0, 25.0)
    forces = contact.leg_forces_world([0.1, -0.01, -0.01, -0.001], [(1, 2, -1), (1, 2, -1), (0.5, 0, 2.0), (0, 0, 0)], params)
    assert forces[0] == (0.0, 0.0, 0.0)
    assert forces[1] == pytest.approx((-25.0, -50.0, 3000 * 0.01 + 150.0))
    assert forces[2][2] == 0.0  # leaving the ground fast: the damper would pull, the clamp holds it at zero
    assert forces[3] == pytest.approx((0.0, 0.0, 3.0))


class BouncingBody(LeafSystem):
    """A rigid body on four legs: the leg law plus the events, the smallest user of the module (no lift-off
    clearance: the lean witnesses must then count what all 2 n per-leg witnesses count)."""

    def __init__(self, params, contact_params, z0, active=False, x0=None):
        super().__init__()
        self.params, self.contact_params = params, contact_params
        x0 = rb.initial_state(position_world=(0, 0, z0)) if x0 is None else x0
        self.DeclareContinuousState(BasicVector(list(x0)), 3, 3, 7)
        self.events = contact.GroundContactEvents(self, [f"leg{i}" for i in range(4)], self.heights,
                                                  points_body=LEGS if active else None, liftoff_clearance_m=0.0)
        self.active = active

    def heights(self, context):
        x = context.get_continuous_state_vector().CopyToVector()
        return contact.point_kinematics(quaternion.to_matrix(x[6:10]), x[0:3], x[3:6], x[10:13], LEGS)[0]

    def DoGetWitnessFunctions(self, context):
        return self.events.active(context) if self.active else self.events.witnesses

    def DoCalcTimeDerivatives(self, context, derivatives):
        x = context.get_continuous_state_vector().CopyToVector()
        R = quaternion.to_matrix(x[6:10])
        h, vel = contact.point_kinematics(R, x[0:3], x[3:6], x[10:13], LEGS)
        F, M = contact.body_wrench(R, LEGS, contact.leg_forces_world(h, vel, self.contact_params))
        derivatives.get_mutable_vector().SetFromVector(rb.state_derivative(x, F, M, self.params))


def drop(damping, z0=1.1, t_end=3.0, active=False, x0=None):
    params = rb.RigidBodyParameters(2.0, np.diag([0.0217, 0.0217, 0.04]))
    system = BouncingBody(params, contact.LegContactParameters(3000.0, damping, 25.0), z0, active, x0)
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    context.SetAccuracy(1e-7)
    simulator.get_mutable_integrator().set_maximum_step_size(1e-3)
    lowest = [np.inf]

    def monitor(ctx):
        lowest[0] = min(lowest[0], min(system.heights(ctx)))

    simulator.set_monitor(monitor)
    simulator.AdvanceTo(t_end)
    return system, context, lowest[0]


def test_landing_settles_at_static_deflection_with_one_touchdown_per_leg():
    system, context, lowest = drop(damping=150.0)
    z = context.get_continuous_state_vector().GetAtIndex(2)
    assert z == pytest.approx(0.1 - 2.0 * 9.80665 / (4 * 3000.0), abs=1e-9)
    touchdowns, liftoffs = system.events.counts(context)
    assert touchdowns.tolist() == [1, 1, 1, 1] and liftoffs.tolist() == [0, 0, 0, 0]
    assert lowest > -0.05


def test_bounces_are_counted_and_localised():
    system, context, _ = drop(damping=2.0, t_end=1.5)
    touchdowns, liftoffs = system.events.counts(context)
    assert np.all(touchdowns >= 2)  # an underdamped gear bounces
    assert np.all((touchdowns - liftoffs >= 0) & (touchdowns - liftoffs <= 1))
    assert len(set(touchdowns.tolist())) == 1  # a level drop: the four legs together


def test_reach_test_is_the_documented_bound():
    rng = np.random.default_rng(4)
    H, A = contact.REACH_HORIZON_S, contact.REACH_ACCELERATION_M_S2
    verdicts = set()
    for _ in range(500):
        x = rb.initial_state(position_world=rng.normal(0, 1.5, 3), velocity_body=rng.normal(0, 3, 3),
                             attitude=quaternion.exp(rng.normal(size=3)), angular_velocity_body=rng.normal(0, 2, 3))
        h, vel = contact.point_kinematics(quaternion.to_matrix(x[6:10]), x[0:3], x[3:6], x[10:13], LEGS)
        spin2 = float(x[10:13] @ x[10:13])
        want = all(hi - 0.25 > max(0.0, -v[2]) * H + 0.5 * (A + spin2 * np.linalg.norm(r)) * H * H
                   for hi, v, r in zip(h, vel, LEGS))
        assert contact_kernel.out_of_reach(x, LEGS, 0.25, H, A) == want
        verdicts.add(want)
    assert verdicts == {True, False}


def test_no_ballistic_point_reaches_the_ground_within_the_horizon_when_out_of_reach():
    rng = np.random.default_rng(8)
    t = np.linspace(0.0, contact.REACH_HORIZON_S, 201)
    tested = 0
    for _ in range(2000):
        x = rb.initial_state(position_world=(0.0, 0.0, rng.uniform(0.0, 4.0)), velocity_body=rng.normal(0, 4, 3),
                             attitude=quaternion.exp(rng.normal(size=3)))  # no spin: a ballistic fall
        if not contact_kernel.out_of_reach(x, LEGS, 0.0, contact.REACH_HORIZON_S, contact.REACH_ACCELERATION_M_S2):
            continue
        tested += 1
        h, vel = contact.point_kinematics(quaternion.to_matrix(x[6:10]), x[0:3], x[3:6], x[10:13], LEGS)
        for hi, v in zip(h, vel):
            assert np.all(hi + v[2] * t - 0.5 * 9.80665 * t * t > 0.0)
    assert tested > 100


def test_offering_no_witness_out_of_reach_finds_the_same_contacts():
    x0 = rb.initial_state(position_world=(0.0, 0.0, 1.6), velocity_body=(0.3, -0.2, 0.5),
                          attitude=quaternion.exp([0.05, -0.08, 0.3]), angular_velocity_body=(0.4, -0.3, 0.2))
    full, full_context, _ = drop(damping=2.0, t_end=2.5, x0=x0)
    lean, lean_context, _ = drop(damping=2.0, t_end=2.5, active=True, x0=x0)
    for a, b in zip(full.events.counts(full_context), lean.events.counts(lean_context)):
        assert a.tolist() == b.tolist()
    assert full.events.counts(full_context)[0].sum() >= 8  # it bounced: every leg touched down at least twice
    np.testing.assert_allclose(lean_context.get_continuous_state_vector().CopyToVector(),
                               full_context.get_continuous_state_vector().CopyToVector(), atol=1e-6)
    high = lean.CreateDefaultContext()
    high.SetContinuousState(rb.initial_state(position_world=(0.0, 0.0, 3.0)))
    assert lean.GetWitnessFunctions(high) == []  # 3 m up at rest: nothing can trigger in a step
    high.SetContinuousState(x0)
    assert lean.GetWitnessFunctions(high) == [lean.events.first_touchdown]  # 1.6 m: within reach
    with pytest.raises(ValueError, match="points_body must have one row per contact point"):
        contact.GroundContactEvents(LeafSystem(), ["a", "b"], lambda c: [0.0, 0.0], points_body=LEGS)


def test_a_level_bounce_from_out_of_reach_in_one_advance_finds_every_contact():
    # Dropped from 3 m (out of reach: no witness offered at the start) in a single AdvanceTo, the lean
    # events must still be re-asked within the reach horizon (their periodic refresh) and then count,
    # with the first-touchdown and first-lift-off witnesses of a level body, what the 2 n per-leg
    # witnesses count.
    full, full_context, _ = drop(damping=2.0, z0=3.0, t_end=2.5)
    lean, lean_context, lowest = drop(damping=2.0, z0=3.0, t_end=2.5, active=True)
    full_counts, lean_counts = full.events.counts(full_context), lean.events.counts(lean_context)
    assert full_counts[0].sum() >= 8 and full_counts[1].sum() >= 4  # it bounced: touchdowns and lift-offs
    for a, b in zip(full_counts, lean_counts):
        assert a.tolist() == b.tolist()
    # never fell through the ground: the deepest penetration is the impact's, v sqrt(m / 4 k) = 0.097 m at 7.5 m/s
    assert -0.15 < lowest < -0.05
    np.testing.assert_allclose(lean_context.get_continuous_state_vector().CopyToVector(),
                               full_context.get_continuous_state_vector().CopyToVector(), atol=1e-6)
    resting = lean.CreateDefaultContext()
    resting.SetContinuousState(rb.initial_state(position_world=(0.0, 0.0, 0.099)))  # every leg 1 mm in
    assert lean.GetWitnessFunctions(resting) == [lean.events.first_liftoff]


def test_bad_points_and_parameters():
    with pytest.raises(ValueError, match="points_body must be a non-empty \\(n, 3\\) array"):
        contact.contact_points([(0, 0)])
    with pytest.raises(ValueError, match=r"stiffness_n_m must be > 0 N/m, got 0\.0"):
        contact.LegContactParameters(0.0, 1.0, 1.0)
    with pytest.raises(ValueError, match=r"normal_damping_n_s_m must be >= 0 N s/m, got -1\.0"):
        contact.LegContactParameters(1.0, -1.0, 1.0)


class SinePoint(LeafSystem):
    """One contact point whose height is the continuous state h(t) = a sin(w t): a point grazing the ground."""

    def __init__(self, amplitude, omega, clearance):
        super().__init__()
        self.amplitude, self.omega = amplitude, omega
        self.DeclareContinuousState(1)
        self.events = contact.GroundContactEvents(self, ["p"], lambda c: [c.get_continuous_state_vector()[0]],
                                                  liftoff_clearance_m=clearance)
        self.liftoff_times = []

    def DoGetWitnessFunctions(self, context):
        return self.events.active(context)

    def DoCalcTimeDerivatives(self, context, derivatives):
        t = context.get_time()
        derivatives.get_mutable_vector().SetAtIndex(0, self.amplitude * self.omega * math.cos(self.omega * t))


def fly_sine(amplitude, clearance, periods=10):
    system = SinePoint(amplitude, 2 * math.pi, clearance)
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    context.SetAccuracy(1e-10)
    simulator.get_mutable_integrator().set_maximum_step_size(1e-3)
    lift = []
    simulator.set_monitor(lambda c: lift.append((c.get_time(), system.events.counts(c)[1][0])))
    simulator.AdvanceTo(periods + 0.25)  # ends at a crest
    return system.events.counts(context), lift


@pytest.mark.parametrize("clearance", [1e-3, 1e-5])
def test_a_point_grazing_within_the_clearance_touches_down_once_and_never_lifts_off(clearance):
    # h = a sin(2 pi t), a below the clearance: it crosses the ground twice a period, but it never rises the
    # clearance above it, so after its touchdown (t = 1/2) it stays in contact (the hysteresis); with no
    # clearance every crossing counts.
    (touchdowns, liftoffs), _ = fly_sine(0.5 * clearance, clearance)
    assert (touchdowns.tolist(), liftoffs.tolist()) == ([1], [0])
    (touchdowns, liftoffs), _ = fly_sine(0.5 * clearance, 0.0)
    assert (touchdowns.tolist(), liftoffs.tolist()) == ([10], [10])  # down at t = k + 1/2, up at t = k + 1


def test_a_lift_off_counts_when_the_point_rises_the_clearance_above_the_ground():
    # a = 2 d: the lift-off counts where a sin(2 pi t) = d, at t = k + 1/12 (sin = 1/2), once per period
    clearance = 1e-3
    (touchdowns, liftoffs), lift = fly_sine(2 * clearance, clearance)
    assert (touchdowns.tolist(), liftoffs.tolist()) == ([10], [10])
    # the step that localises a crossing ends at it; the count changes in the event handled after it
    times = [t for (t, m), (_, n) in zip(lift[:-1], lift[1:]) if n > m]
    np.testing.assert_allclose(times, np.arange(1, 11) + 1.0 / 12.0, atol=1e-6)


def test_a_negative_lift_off_clearance_is_refused():
    with pytest.raises(ValueError, match=r"liftoff_clearance_m must be >= 0 m, got -1e-06"):
        contact.GroundContactEvents(LeafSystem(), ["a"], lambda c: [0.0], liftoff_clearance_m=-1e-6)
