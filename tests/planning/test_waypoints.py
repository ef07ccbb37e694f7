"""planning.waypoints: the septic waypoint trajectory and its flat reference, against independent truths.

Truths: the rdd2 §9.1 route numbers; the closed-form rest-to-rest septic
``s(b) = 35 b^4 - 84 b^5 + 70 b^6 - 20 b^7`` (peak speed ``s'(1/2) = 140/64``, peak
acceleration ``420 * 2 / (25 sqrt 20)`` at ``b = 1/2 - 1/sqrt 20``); hand-derived knot snaps;
finite differences in time; and, for the flat reference, the rotation-matrix identities written
out in the test (truths.Rz, truths.quat_to_matrix, an explicit vee).
"""

import dataclasses
import math

import numpy as np
import pytest
from truths import Rz, quat_to_matrix

from planning import bezier
from planning.waypoints import (
    STANDARD_GRAVITY_M_S2,
    TrajectorySample,
    WaypointTrajectory,
    flat_reference,
    waypoint_durations,
)

G = 9.80665
BOX = np.array(
    [(0, 0, 0), (0, 0, 2), (4, 0, 2), (4, 4, 2), (0, 4, 2), (0, 0, 2), (0, 0, 0.3), (0, 0, 0.1)], dtype=float
)
MASS = 1.5
INERTIA = np.array([[0.021, 0.001, -0.0005], [0.001, 0.023, 0.0002], [-0.0005, 0.0002, 0.04]])

# a 3-D route with non-zero commanded velocities and yaw changes
ROUTE = np.array([(0, 0, 1), (2, 1, 1.5), (3, 3, 2.5), (1, 4, 2), (-1, 2, 1)], dtype=float)
ROUTE_V = np.array([(0, 0, 0), (0.8, 0.6, 0.3), (-0.2, 0.9, 0.0), (-0.7, -0.1, -0.2), (0, 0, 0)], dtype=float)
ROUTE_YAW = np.array([0.0, 0.6, 1.9, 2.4, 1.0])
ROUTE_T = np.array([3.0, 2.5, 3.2, 2.8])


def box():
    return WaypointTrajectory(BOX, nominal_speed=1.0, minimum_duration=1.0)


def route():
    return WaypointTrajectory(ROUTE, ROUTE_V, ROUTE_YAW, ROUTE_T)


def vee(M):
    return np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]]) / 2.0


def interior_times(traj, per_segment=5, margin=0.05):
    """Times strictly inside the segments (finite-difference stencils do not cross a knot)."""
    out = []
    for start, T in zip(traj.segment_starts, traj.durations):
        out.extend(start + np.linspace(margin, T - margin, per_segment))
    return np.array(out)


# --- durations and the mission box --------------------------------------------------------------


def test_box_route_durations_and_knot_times():
    D = waypoint_durations(BOX, 1.0, 1.0)
    np.testing.assert_allclose(D, [2, 4, 4, 4, 4, 1.7, 1.0], rtol=0, atol=1e-12)
    traj = box()
    assert traj.total_duration_s == pytest.approx(20.7, abs=1e-12)
    # wall-clock starts 1, 3, 7, 11, 15, 19, 20.7 and end 21.7 with the 1 s arm delay
    np.testing.assert_allclose(1.0 + traj.knot_times, [1, 3, 7, 11, 15, 19, 20.7, 21.7], atol=1e-12)
    np.testing.assert_allclose(waypoint_durations(BOX, 2.0, 1.5), [1.5, 2, 2, 2, 2, 1.5, 1.5], atol=1e-12)


def test_box_route_peaks_match_the_spec_review_numbers():
    traj = box()
    s = traj.sample_many(np.linspace(0, traj.total_duration_s, 200_001))
    speed = np.linalg.norm(s.velocity, axis=1)
    acc = np.linalg.norm(s.acceleration, axis=1)
    side = (s.segment >= 1) & (s.segment <= 4)
    assert speed[side].max() == pytest.approx(2.1875, abs=1e-6)  # "2.19 m/s on the 4 m sides"
    assert acc[side].max() == pytest.approx(1.878, abs=1e-3)  # "1.88 m/s^2"
    assert acc[s.segment == 0].max() == pytest.approx(3.757, abs=1e-3)  # climb "3.76 m/s^2"
    assert acc[s.segment == 5].max() == pytest.approx(4.42, abs=1e-2)  # descent "4.42 m/s^2"
    assert math.degrees(math.atan(1.878 / G)) == pytest.approx(10.8, abs=0.05)


@pytest.mark.parametrize("L, T", [(4.0, 4.0), (2.0, 2.0), (1.7, 1.7), (3.0, 1.25)])
def test_rest_to_rest_peak_speed_and_acceleration(L, T):
    direction = np.array([2.0, -1.0, 2.0]) / 3.0
    traj = WaypointTrajectory([np.zeros(3), L * direction], durations=[T])
    s = traj.sample_many(np.linspace(0.0, T, 400_001))  # includes the midpoint
    peak_speed = np.linalg.norm(s.velocity, axis=1).max()
    peak_acc = np.linalg.norm(s.acceleration, axis=1).max()
    assert peak_speed == pytest.approx((140.0 / 64.0) * L / T, rel=1e-12)
    assert peak_speed * T / L == pytest.approx(2.1875, rel=1e-12)
    truth_acc = 420.0 * 2.0 / (25.0 * math.sqrt(20.0))
    assert peak_acc == pytest.approx(truth_acc * L / T**2, rel=1e-9)
    assert peak_acc * T**2 / L == pytest.approx(7.513, abs=5e-4)
    b_peak = 0.5 - 1.0 / math.sqrt(20.0)
    k = int(np.argmax(np.linalg.norm(s.acceleration, axis=1)))
    b = s.time_s[k] / T  # the peak is reached twice, at b_peak and 1 - b_peak (deceleration)
    assert min(abs(b - b_peak), abs(b - (1.0 - b_peak))) < 1e-5


# --- knots: interpolation, continuity, the snap jump --------------------------------------------


@pytest.mark.parametrize("make", [box, route], ids=["box rest-to-rest", "route with velocities"])
def test_passes_through_every_waypoint_with_its_commanded_velocity(make):
    traj = make()
    for i, t in enumerate(traj.knot_times):
        s = traj.sample(t)
        np.testing.assert_allclose(s.position, traj.waypoints[i], atol=1e-12)
        np.testing.assert_allclose(s.velocity, traj.velocities[i], atol=1e-11)
        np.testing.assert_allclose(s.acceleration, 0.0, atol=1e-10)
        np.testing.assert_allclose(s.jerk, 0.0, atol=1e-9)
        assert s.yaw == pytest.approx(traj.yaw[i], abs=1e-12)
        assert s.yaw_rate == pytest.approx(0.0, abs=1e-12)


def snap_truth(delta, T, v0, v1):
    """Hand-derived knot snaps of one septic leg with zero acceleration and jerk at both ends."""
    start = 840.0 / T**4 * (delta - T * (4 * v0 + 3 * v1) / 7.0)
    end = -840.0 / T**4 * (delta - T * (3 * v0 + 4 * v1) / 7.0)
    return start, end


@pytest.mark.parametrize("make", [box, route], ids=["box rest-to-rest", "route with velocities"])
def test_continuity_through_jerk_and_the_snap_jump_at_each_knot(make):
    traj = make()
    W, V, D = traj.waypoints, traj.velocities, traj.durations
    for k in range(1, traj.segment_count):
        left, right = traj.segments[k - 1], traj.segments[k]
        for r in range(4):  # position, velocity, acceleration, jerk: continuous
            lim_left = bezier.evaluate(left.position[r], left.duration_s, left.duration_s)
            lim_right = bezier.evaluate(right.position[r], right.duration_s, 0.0)
            np.testing.assert_allclose(lim_left, lim_right, atol=1e-9)
        snap_left = bezier.evaluate(left.position[4], left.duration_s, left.duration_s)
        snap_right = bezier.evaluate(right.position[4], right.duration_s, 0.0)
        _, truth_left = snap_truth(W[k] - W[k - 1], D[k - 1], V[k - 1], V[k])
        truth_right, _ = snap_truth(W[k + 1] - W[k], D[k], V[k], V[k + 1])
        np.testing.assert_allclose(snap_left, truth_left, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(snap_right, truth_right, rtol=1e-9, atol=1e-9)
        # the snap is NOT continuous: the two sides differ at every knot of these routes
        assert np.max(np.abs(snap_right - snap_left)) > 1.0
        # ... which sampling across the knot shows too (jerk continuous, snap jumps)
        t = traj.knot_times[k]
        a, b = traj.sample(t - 1e-7), traj.sample(t + 1e-7)
        np.testing.assert_allclose(a.jerk, b.jerk, atol=1e-4)
        np.testing.assert_allclose(b.snap - a.snap, truth_right - truth_left, atol=1e-3)


def test_box_first_corner_snap_jump_numbers():
    traj = box()
    a, b = traj.sample(2.0 - 1e-9), traj.sample(2.0)
    np.testing.assert_allclose(a.snap, [0, 0, -840 * 2 / 2**4], atol=1e-5)  # -105 m/s^4 on z
    np.testing.assert_allclose(b.snap, [840 * 4 / 4**4, 0, 0], atol=1e-9)  # +13.125 m/s^4 on x


# --- derivatives against finite differences ----------------------------------------------------


def test_derivatives_match_finite_differences_of_position():
    traj = route()
    h = 1e-2
    for t in interior_times(traj):
        p = {j: traj.sample(t + j * h).position for j in (-2, -1, 0, 1, 2)}
        s = traj.sample(t)
        vel = (p[1] - p[-1]) / (2 * h)
        acc = (p[1] - 2 * p[0] + p[-1]) / h**2
        jerk = (p[2] - 2 * p[1] + 2 * p[-1] - p[-2]) / (2 * h**3)
        snap = (p[2] - 4 * p[1] + 6 * p[0] - 4 * p[-1] + p[-2]) / h**4
        # central-difference truncation is O(h^2) times the next derivatives (bounded here)
        np.testing.assert_allclose(s.velocity, vel, atol=2e-4)
        np.testing.assert_allclose(s.acceleration, acc, atol=2e-4)
        np.testing.assert_allclose(s.jerk, jerk, atol=5e-3)
        np.testing.assert_allclose(s.snap, snap, atol=5e-3)


def test_each_derivative_matches_the_finite_difference_of_the_one_below_and_yaw_too():
    traj = route()
    h = 1e-5
    for t in interior_times(traj):
        lo, s, hi = traj.sample(t - h), traj.sample(t), traj.sample(t + h)
        for low, high in (("position", "velocity"), ("velocity", "acceleration"), ("acceleration", "jerk"), ("jerk", "snap")):
            fd = (getattr(hi, low) - getattr(lo, low)) / (2 * h)
            np.testing.assert_allclose(getattr(s, high), fd, rtol=1e-6, atol=1e-6)
        assert s.yaw_rate == pytest.approx((hi.yaw - lo.yaw) / (2 * h), abs=1e-7)
        assert s.yaw_acceleration == pytest.approx((hi.yaw_rate - lo.yaw_rate) / (2 * h), abs=1e-6)


def test_sample_matches_a_directly_built_septic_and_sample_many():
    traj = route()
    k, local = 2, 1.234
    T = ROUTE_T[k]
    zeros = np.zeros(3)
    P = bezier.septic_control_points(
        np.column_stack([ROUTE[k], ROUTE_V[k], zeros, zeros]),
        np.column_stack([ROUTE[k + 1], ROUTE_V[k + 1], zeros, zeros]),
        T,
    )
    s = traj.sample(traj.segment_starts[k] + local)
    assert s.segment == k
    np.testing.assert_allclose(s.position, bezier.evaluate(P, T, local), atol=1e-12)
    np.testing.assert_allclose(s.snap, bezier.evaluate_derivative(P, T, local, 4), atol=1e-10)
    times = np.concatenate([[-3.0, 0.0], traj.knot_times, interior_times(traj, 7), [99.0]])
    many = traj.sample_many(times)
    assert len(many) == times.size
    for j, t in enumerate(times):
        one, other = traj.sample(t), many.at(j)
        assert one.segment == other.segment and one.time_s == other.time_s
        for name in ("position", "velocity", "acceleration", "jerk", "snap"):
            np.testing.assert_allclose(getattr(other, name), getattr(one, name), rtol=1e-12, atol=1e-11)
        for name in ("yaw", "yaw_rate", "yaw_acceleration"):
            assert getattr(other, name) == pytest.approx(getattr(one, name), rel=1e-12, abs=1e-12)


# --- clamp and boundary semantics ---------------------------------------------------------------


def test_before_the_start_it_holds_the_first_waypoint_and_after_the_end_the_last():
    traj = route()
    first, before = traj.sample(0.0), traj.sample(-5.0)
    assert before.time_s == 0.0 and before.segment == 0
    np.testing.assert_array_equal(before.position, ROUTE[0])
    np.testing.assert_array_equal(before.position, first.position)
    assert before.yaw == ROUTE_YAW[0]
    after = traj.sample(1e3)
    assert after.time_s == traj.total_duration_s and after.segment == traj.segment_count - 1
    np.testing.assert_allclose(after.position, ROUTE[-1], atol=1e-12)
    np.testing.assert_allclose(after.velocity, ROUTE_V[-1], atol=1e-12)
    assert after.yaw == pytest.approx(ROUTE_YAW[-1], abs=1e-12)
    # the clamped outputs are those at the clamp point (the reference's semantics)
    np.testing.assert_array_equal(traj.sample(-1.0).velocity, traj.sample(0.0).velocity)


def test_at_an_exact_knot_time_the_later_segment_wins():
    traj = box()
    for k, t in enumerate(traj.knot_times[1:-1], start=1):
        s = traj.sample(float(t))
        assert s.segment == k and s.time_s == t
        assert traj.sample(float(t) - 1e-9).segment == k - 1
    assert traj.sample(2.0).segment == 1 and traj.sample(np.nextafter(2.0, 0.0)).segment == 0
    np.testing.assert_array_equal(traj.sample_many([2.0, 6.0, 20.7]).segment, [1, 2, 6])


def test_records_are_immutable():
    traj = box()
    s = traj.sample(3.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.segment = 0
    with pytest.raises(ValueError):
        s.position[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        traj.durations = None
    with pytest.raises(ValueError):
        traj.waypoints[0, 0] = 1.0
    with pytest.raises(ValueError):
        traj.segments[0].position[0][0, 0] = 1.0


def test_from_knot_times_equals_the_durations_form():
    a = WaypointTrajectory.from_knot_times(ROUTE, np.concatenate([[0.0], np.cumsum(ROUTE_T)]), ROUTE_V, ROUTE_YAW)
    b = route()
    np.testing.assert_allclose(a.durations, b.durations, atol=1e-12)
    np.testing.assert_allclose(a.sample(4.2).position, b.sample(4.2).position, atol=1e-12)


# --- flat reference -----------------------------------------------------------------------------


def test_flat_reference_reproduces_the_acceleration_and_is_a_rotation():
    traj = route()
    for t in np.linspace(0, traj.total_duration_s, 41):
        s = traj.sample(t)
        ref = flat_reference(s, MASS, INERTIA)
        R = ref.rotation
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(R[:, 2] * ref.thrust_n / MASS + np.array([0, 0, -G]), s.acceleration, atol=1e-12)
        q = ref.quaternion_wxyz
        assert q[0] >= 0 and np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(quat_to_matrix(q), R, atol=1e-12)
        assert not ref.heading_fallback


def test_flat_reference_yaw_is_the_commanded_yaw():
    # b2 is normal to h = (cos yaw, sin yaw, 0), i.e. Rz(yaw)^T R = Rx(roll) Ry(pitch) (body 3-1-2),
    # whose (0, 1) entry is 0 and (0, 0) entry cos(pitch) > 0.
    traj = route()
    for t in np.linspace(0, traj.total_duration_s, 41):
        s = traj.sample(t)
        M = Rz(s.yaw).T @ flat_reference(s, MASS, INERTIA).rotation
        assert M[0, 1] == pytest.approx(0.0, abs=1e-12)
        assert M[0, 0] > 0.0
        b2 = flat_reference(s, MASS, INERTIA).rotation[:, 1]
        assert math.atan2(b2[1], b2[0]) == pytest.approx(math.remainder(s.yaw + math.pi / 2, 2 * math.pi), abs=1e-9)


def test_first_body_axis_yaw_equals_the_commanded_yaw_for_tilt_along_or_across_the_heading():
    for yaw in (0.0, 0.7, -2.0):
        h = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        across = np.array([-h[1], h[0], 0.0])
        for acc in (np.zeros(3), 3.0 * h, -2.0 * h + [0, 0, 1.0], 2.5 * across):
            s = TrajectorySample(0.0, 0, np.zeros(3), np.zeros(3), acc, np.zeros(3), np.zeros(3), yaw, 0.0, 0.0)
            b1 = flat_reference(s, MASS, INERTIA).rotation[:, 0]
            assert math.atan2(b1[1], b1[0]) == pytest.approx(yaw, abs=1e-12)
    # for a general tilt the projection of b1 is NOT at the yaw (documented in flat_reference)
    s = TrajectorySample(0.0, 0, np.zeros(3), np.zeros(3), np.array([3.0, 4.0, 0.0]), np.zeros(3), np.zeros(3), 0.0, 0.0, 0.0)
    b1 = flat_reference(s, MASS, INERTIA).rotation[:, 0]
    assert abs(math.atan2(b1[1], b1[0])) > 0.05


def test_body_rate_and_angular_acceleration_match_finite_differences_of_the_attitude():
    traj = route()
    h = 1e-5
    for t in interior_times(traj, per_segment=4):
        lo, mid, hi = (flat_reference(traj.sample(t + d), MASS, INERTIA) for d in (-h, 0.0, h))
        R = mid.rotation
        dR = (hi.rotation - lo.rotation) / (2 * h)
        omega = vee(R.T @ dR)
        np.testing.assert_allclose(mid.body_rate_rad_s, omega, rtol=1e-6, atol=1e-7)
        alpha = (hi.body_rate_rad_s - lo.body_rate_rad_s) / (2 * h)
        np.testing.assert_allclose(mid.body_angular_acceleration_rad_s2, alpha, rtol=1e-6, atol=1e-6)
        moment = INERTIA @ alpha + np.cross(omega, INERTIA @ omega)
        np.testing.assert_allclose(mid.moment_n_m, moment, rtol=1e-5, atol=1e-8)


def test_hover_gives_weight_and_identity_attitude():
    s = TrajectorySample(0.0, 0, np.ones(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), 0.0, 0.0, 0.0)
    ref = flat_reference(s, MASS, INERTIA)
    assert ref.thrust_n == pytest.approx(MASS * G, rel=1e-15)
    np.testing.assert_allclose(ref.rotation, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(ref.quaternion_wxyz, [1, 0, 0, 0], atol=1e-15)
    for v in (ref.body_rate_rad_s, ref.body_angular_acceleration_rad_s2, ref.moment_n_m):
        np.testing.assert_allclose(v, 0.0, atol=1e-15)
    assert STANDARD_GRAVITY_M_S2 == G
    # hover at a yaw: R = Rz(yaw); a yaw rate gives body rate (0, 0, yaw_rate)
    s = TrajectorySample(0.0, 0, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), 1.1, 0.3, -0.2)
    ref = flat_reference(s, MASS, INERTIA, gravity_m_s2=3.71)
    assert ref.thrust_n == pytest.approx(MASS * 3.71)
    np.testing.assert_allclose(ref.rotation, Rz(1.1), atol=1e-15)
    np.testing.assert_allclose(ref.body_rate_rad_s, [0, 0, 0.3], atol=1e-15)
    np.testing.assert_allclose(ref.body_angular_acceleration_rad_s2, [0, 0, -0.2], atol=1e-15)


def test_degenerate_heading_falls_back_to_the_least_aligned_world_axis():
    # thrust axis horizontal and along the heading: a = (5, 0, -g), yaw 0 -> b3 = e1 = h
    s = TrajectorySample(0.0, 0, np.zeros(3), np.zeros(3), np.array([5.0, 0.0, -G]), np.array([0.1, 0.2, 0.0]),
                         np.zeros(3), 0.0, 0.4, 0.0)
    ref = flat_reference(s, MASS, INERTIA)
    R = ref.rotation
    assert ref.heading_fallback
    assert np.all(np.isfinite(R)) and np.all(np.isfinite(ref.body_rate_rad_s)) and np.all(np.isfinite(ref.moment_n_m))
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(R[:, 2], [1, 0, 0], atol=1e-15)
    # the least-aligned axis of b3 = e1 is e2 (first of the tied e2, e3): b2 = e1 x e2 = e3
    np.testing.assert_allclose(R, np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], dtype=float), atol=1e-15)
    assert ref.thrust_n == pytest.approx(5.0 * MASS)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: waypoint_durations(BOX[:1], 1.0), r"waypoints must hold at least two rows, got 1"),
        (lambda: waypoint_durations(BOX, 0.0), r"nominal_speed must be > 0 m/s, got 0\.0"),
        (lambda: waypoint_durations(BOX, -1.0), r"nominal_speed must be > 0 m/s, got -1\.0"),
        (lambda: waypoint_durations(BOX, float("nan")), r"nominal_speed must be finite, got nan"),
        (lambda: waypoint_durations(BOX, 1.0, 0.0), r"minimum_duration must be > 0 s, got 0\.0"),
        (lambda: waypoint_durations(np.array([[0, 0, 0], [1, np.nan, 0]]), 1.0), r"waypoints must be finite; waypoints\[1, 1\] = nan"),
        (lambda: waypoint_durations([1.0, 2.0], 1.0), r"waypoints must have shape \(N, d\), got shape \(2,\)"),
        (lambda: WaypointTrajectory(BOX[:1], nominal_speed=1.0), r"waypoints must hold at least two rows, got 1"),
        (lambda: WaypointTrajectory(BOX[:, :2], nominal_speed=1.0), r"waypoints must have shape \(N, 3\), got shape \(8, 2\)"),
        (lambda: WaypointTrajectory(BOX, np.zeros((7, 3)), nominal_speed=1.0), r"velocities must have the shape of waypoints \(8, 3\), got \(7, 3\)"),
        (lambda: WaypointTrajectory(BOX, None, np.zeros(7), nominal_speed=1.0), r"yaw must have shape \(8,\) .* got shape \(7,\)"),
        (lambda: WaypointTrajectory(BOX, None, np.full(8, np.inf), nominal_speed=1.0), r"yaw must be finite; yaw\[0\] = inf"),
        (lambda: WaypointTrajectory(BOX, None, None, np.ones(6)), r"durations must have shape \(7,\) .* got shape \(6,\)"),
        (lambda: WaypointTrajectory(BOX, None, None, [1, 1, 1, 0, 1, 1, 1]), r"durations must be > 0 s; durations\[3\] = 0\.0"),
        (lambda: WaypointTrajectory(BOX, None, None, [1, 1, -2, 1, 1, 1, 1]), r"durations\[2\] = -2\.0"),
        (lambda: WaypointTrajectory(BOX, None, None, [1, 1, 1, 1, np.nan, 1, 1]), r"durations must be finite; durations\[4\] = nan"),
        (lambda: WaypointTrajectory(BOX), r"nominal_speed \(m/s\) is required when durations is None"),
        (lambda: WaypointTrajectory(BOX, durations=np.ones(7), nominal_speed=1.0), r"not both; got nominal_speed = 1\.0"),
        (lambda: WaypointTrajectory(BOX, nominal_speed=-0.5), r"nominal_speed must be > 0 m/s, got -0\.5"),
        (lambda: WaypointTrajectory.from_knot_times(BOX[:3], [0.0, 2.0, 2.0]), r"strictly increasing; knot_times\[1\] = 2\.0, knot_times\[2\] = 2\.0"),
        (lambda: WaypointTrajectory.from_knot_times(BOX[:3], [0.0, 3.0, 2.0]), r"strictly increasing; knot_times\[1\] = 3\.0"),
        (lambda: WaypointTrajectory.from_knot_times(BOX[:3], [0.0, np.nan, 2.0]), r"knot_times must be finite; knot_times\[1\] = nan"),
        (lambda: WaypointTrajectory.from_knot_times(BOX[:3], [1.0, 2.0, 3.0]), r"knot_times must start at 0 s, got knot_times\[0\] = 1\.0"),
        (lambda: WaypointTrajectory.from_knot_times(BOX[:3], [0.0, 2.0]), r"knot_times must have shape \(3,\)"),
        (lambda: box().sample(float("nan")), r"t must be finite, got nan"),
        (lambda: box().sample(np.float64("inf")), r"t must be finite, got inf"),
        (lambda: box().sample("soon"), r"t must be a real number s, got 'soon'"),
        (lambda: box().sample_many([0.0, np.nan]), r"times must be finite; times\[1\] = nan"),
        (lambda: box().sample_many(np.zeros((2, 2))), r"times must be 1-D, got shape \(2, 2\)"),
    ],
)
def test_bad_trajectory_input_is_rejected_with_the_argument_and_value(call, match):
    with pytest.raises(ValueError, match=match):
        call()


HOVER = TrajectorySample(0.0, 0, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), 0.0, 0.0, 0.0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(mass_kg=0.0), r"mass_kg must be > 0 kg, got 0\.0"),
        (dict(mass_kg=-1.5), r"mass_kg must be > 0 kg, got -1\.5"),
        (dict(mass_kg=float("nan")), r"mass_kg must be finite, got nan"),
        (dict(inertia_kg_m2=np.diag([0.02, -0.01, 0.04])), r"inertia_kg_m2 must be symmetric positive definite, got .*-0\.01"),
        (dict(inertia_kg_m2=[[1.0, 2.0, 0], [2.0, 1.0, 0], [0, 0, 1.0]]), r"symmetric positive definite.*\(eigenvalues \[-1\.0"),
        (dict(inertia_kg_m2=[[1.0, 0.1, 0], [0.0, 1.0, 0], [0, 0, 1.0]]), r"inertia_kg_m2 must be symmetric, got \[\[1\.0, 0\.1"),
        (dict(inertia_kg_m2=np.eye(2)), r"inertia_kg_m2 must be a real 3x3 matrix"),
        (dict(inertia_kg_m2=np.diag([0.02, np.nan, 0.04])), r"inertia_kg_m2 must be finite"),
        (dict(gravity_m_s2=-9.8), r"gravity_m_s2 must be >= 0 .* got -9\.8"),
        (dict(tol=0.0), r"tol must be > 0, got 0\.0"),
    ],
)
def test_bad_flat_reference_input_is_rejected(kwargs, match):
    args = dict(sample=HOVER, mass_kg=MASS, inertia_kg_m2=INERTIA) | kwargs
    with pytest.raises(ValueError, match=match):
        flat_reference(**args)


def test_free_fall_thrust_axis_is_rejected():
    s = TrajectorySample(0.0, 0, np.zeros(3), np.zeros(3), np.array([0.0, 0.0, -G]), np.zeros(3), np.zeros(3), 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match=r"thrust axis g e3 \+ acceleration has norm 0 <= tol = 1e-06"):
        flat_reference(s, MASS, INERTIA)
    bad = dataclasses.replace(HOVER, acceleration=np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match=r"sample\.acceleration must be finite, got \[0\.0, nan, 0\.0\]"):
        flat_reference(bad, MASS, INERTIA)


def test_body_rate_is_continuous_across_knots_while_angular_acceleration_jumps():
    # the body rate depends on acceleration, jerk, yaw and yaw rate (continuous at the knots);
    # the angular acceleration also on snap and yaw acceleration, which jump there.
    traj = route()
    for t in traj.knot_times[1:-1]:
        a = flat_reference(traj.sample(t - 1e-9), MASS, INERTIA)
        b = flat_reference(traj.sample(t), MASS, INERTIA)
        np.testing.assert_allclose(a.body_rate_rad_s, b.body_rate_rad_s, atol=1e-6)
        assert np.max(np.abs(a.body_angular_acceleration_rad_s2 - b.body_angular_acceleration_rad_s2)) > 1e-2
