"""Tests of controllers.multirotor.log_linear: error, integral, gains, outer and attitude loops, the sampled system.

Independent truths: the SE_2(3) error of a pure translation (R^T (p_ref - p), R^T (v_ref - v), 0)
and of a pure rotation (the axis-angle of R^T R_ref, from tests/truths.py), the first-order
error R^T dp to O(|theta| |dp|), the continuous algebraic Riccati equation solved by scipy
(not Drake), the ten magnitudes tabulated in rdd2.md §4.1 written out here, the outer-loop
numbers of rdd2.md §4.3 at hover (T = 19.6 N, the 5.88 N force limit, the 49 m s integral
bound) and a Rodrigues-formula attitude error.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from scipy.linalg import solve_continuous_are
from truths import autodiff_value_and_jacobian, axis_angle_quaternion, central_difference, hamilton, quat_to_matrix

from controllers.multirotor import log_linear as ll
from controllers.multirotor.log_linear import LOG_LINEAR_STATUS, LogLinearController, LogLinearParameters
from systems.avionics import navigation_estimate
from vehicles.rdd2 import gains
from vehicles.rdd2.params import RDD2

TABLE = dict(p_h=2.775042319292923, p_v=2.786485597992051, pv_h=0.4285602828231471, pv_v=0.4852813742385701,
             pa=0.339817907297276, v_h=1.9507053321251042, v_v=2.9555142930282465, va=2.2064009963856357,
             tilt=6.801601132247243, yaw=2.82842712474619)
RNG = np.random.default_rng(11)


def random_quaternion(scale=1.0):
    return axis_angle_quaternion(RNG.normal(size=3) * scale)


def conj(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


def rotvec(q):
    """Axis-angle vector of a unit quaternion, shortest path (written out)."""
    q = q if q[0] >= 0 else -q
    n = np.linalg.norm(q[1:])
    return np.zeros(3) if n == 0 else 2 * math.atan2(n, q[0]) * q[1:] / n


# --- state error --------------------------------------------------------------------------


def test_error_is_zero_on_the_reference():
    for _ in range(5):
        p, v, q = RNG.normal(size=3), RNG.normal(size=3), random_quaternion()
        np.testing.assert_allclose(ll.state_error(p, v, q, p, v, q), np.zeros(9), rtol=0, atol=1e-15)
        np.testing.assert_allclose(ll.state_error(p, v, q, p, v, -q), np.zeros(9), atol=1e-15)


def test_error_is_invariant_under_a_common_left_transformation():
    for scale in (1e-7, 0.3, 2.0):
        p, v, pr, vr = (RNG.normal(size=3) for _ in range(4))
        q = random_quaternion()
        qr = hamilton(q, random_quaternion(scale))
        zeta = ll.state_error(p, v, q, pr, vr, qr)
        for _ in range(3):
            gp, gv, gq = RNG.normal(size=3) * 5, RNG.normal(size=3) * 5, random_quaternion()
            G = quat_to_matrix(gq)
            moved = ll.state_error(gp + G @ p, gv + G @ v, hamilton(gq, q), gp + G @ pr, gv + G @ vr, hamilton(gq, qr))
            np.testing.assert_allclose(moved, zeta, rtol=1e-12, atol=1e-12)


def test_error_of_a_pure_translation_and_of_a_pure_rotation():
    p, v, pr, vr = (RNG.normal(size=3) for _ in range(4))
    q = random_quaternion()
    R = quat_to_matrix(q)
    zeta = ll.state_error(p, v, q, pr, vr, q)
    np.testing.assert_allclose(zeta, np.concatenate([R.T @ (pr - p), R.T @ (vr - v), np.zeros(3)]), atol=1e-14)
    for scale in (1e-9, 0.2, 3.0):
        qr = hamilton(q, random_quaternion(scale))
        zeta = ll.state_error(p, v, q, p, v, qr)
        np.testing.assert_allclose(zeta[:6], 0.0, atol=1e-15)
        np.testing.assert_allclose(zeta[6:], rotvec(hamilton(conj(q), qr)), rtol=1e-12, atol=1e-15)


def test_error_to_first_order_is_the_body_frame_difference():
    p, v, q = RNG.normal(size=3), RNG.normal(size=3), random_quaternion()
    R = quat_to_matrix(q)
    dp, dv, dth = (RNG.normal(size=3) * 1e-4 for _ in range(3))
    qr = hamilton(q, axis_angle_quaternion(dth))
    zeta = ll.state_error(p, v, q, p + R @ dp, v + R @ dv, qr)
    np.testing.assert_allclose(zeta, np.concatenate([dp, dv, dth]), atol=1e-7)


def test_error_agrees_with_the_se23_group():
    from geometry import se23

    for scale in (1e-6, 1.0, 3.0):
        p, v, pr, vr = (RNG.normal(size=3) for _ in range(4))
        q = random_quaternion()
        qr = hamilton(q, random_quaternion(scale))
        X = se23.from_parts(quat_to_matrix(q), p, v)
        Xr = se23.from_parts(quat_to_matrix(qr), pr, vr)
        np.testing.assert_allclose(ll.state_error(p, v, q, pr, vr, qr), se23.log(se23.inverse(X) @ Xr), atol=1e-13)


# --- gains --------------------------------------------------------------------------------


def test_lqr_gain_matches_the_table_magnitudes_and_solves_the_riccati_equation():
    K = gains.log_linear(RDD2).gain
    assert gains.log_linear(RDD2).gain_is_lqr
    t = TABLE
    magnitudes = {
        (0, 0): t["p_h"], (1, 1): t["p_h"], (2, 2): t["p_v"], (0, 3): t["pv_h"], (1, 4): t["pv_h"],
        (2, 5): t["pv_v"], (0, 7): t["pa"], (1, 6): t["pa"], (3, 3): t["v_h"], (4, 4): t["v_h"],
        (5, 5): t["v_v"], (3, 7): t["va"], (4, 6): t["va"], (6, 6): t["tilt"], (7, 7): t["tilt"],
        (8, 8): t["yaw"],
    }
    expected = np.zeros((9, 9))
    for (i, j), value in magnitudes.items():
        expected[i, j] = expected[j, i] = value
    np.testing.assert_allclose(np.abs(K), expected, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(np.abs(ll.REFERENCE_GAIN), expected, rtol=1e-15, atol=0)
    # Independently of Drake: K = -S with S the ARE solution for rho_p' = +rho_v.
    g = 9.8
    A = np.zeros((9, 9))
    A[0:3, 3:6] = np.eye(3)
    A[3:6, 6:9] = -np.array([[0, -g, 0], [g, 0, 0], [0, 0, 0]])
    S = solve_continuous_are(A, np.eye(9), 8 * np.eye(9), np.eye(9))
    np.testing.assert_allclose(K, -S, atol=1e-9)
    assert np.all(np.linalg.eigvals(A + K).real < 0)
    # The tabulated matrix is the gain of the flipped kinematics rho_p' = -rho_v: K_ref = -D S D.
    Dm = np.diag([-1.0] * 3 + [1.0] * 6)
    np.testing.assert_allclose(ll.REFERENCE_GAIN, -Dm @ S @ Dm, atol=1e-9)
    assert not np.allclose(K, ll.REFERENCE_GAIN)


def test_reference_gain_is_the_tabulated_matrix_entry_by_entry():
    K = ll.REFERENCE_GAIN
    t = TABLE
    assert K[0, 0] == -t["p_h"] and K[0, 3] == t["pv_h"] and K[0, 7] == t["pa"]
    assert K[1, 6] == -t["pa"] and K[3, 7] == -t["va"] and K[4, 6] == t["va"]
    assert K[6, 1] == -t["pa"] and K[6, 4] == t["va"] and K[7, 0] == t["pa"] and K[7, 3] == -t["va"]
    assert K[8, 8] == -t["yaw"] and np.count_nonzero(K) == 23
    assert gains.log_linear(RDD2, reference_gains=True).gain is not gains.log_linear(RDD2).gain
    np.testing.assert_array_equal(gains.log_linear(RDD2, reference_gains=True).gain, K)
    assert not gains.log_linear(RDD2, reference_gains=True).gain_is_lqr


def test_default_gain_follows_the_parameters():
    heavier_g = dataclasses.replace(gains.log_linear(RDD2), gravity_m_s2=12.0)
    assert not np.allclose(heavier_g.gain, gains.log_linear(RDD2).gain)
    np.testing.assert_allclose(heavier_g.gain, ll.lqr_gain(12.0, 8.0, 1.0))
    lighter_q = dataclasses.replace(gains.log_linear(RDD2), lqr_state_weight=2.0)
    np.testing.assert_allclose(lighter_q.gain[8, 8], -math.sqrt(2.0), rtol=1e-9)  # yaw: scalar ARE, s^2 = q


# --- outer loop, integral, attitude loop ---------------------------------------------------


def test_rdd2_parameters_are_the_spec_numbers():
    p = gains.log_linear(RDD2)
    assert (p.mass_kg, p.gravity_m_s2, p.trim_n, p.sample_period_s) == (2.0, 9.8, 19.6, 0.005)
    np.testing.assert_allclose(p.integral_limit, 49.0, rtol=1e-15)
    np.testing.assert_allclose(p.force_limit_n, 5.88, rtol=1e-15)
    np.testing.assert_allclose(ll.integral_limit(19.6, [0.1] * 3, [0.25] * 3), 49.0)


def test_outer_loop_at_hover_is_trim_and_heading():
    yaw = 0.7
    h = ll.heading_quaternion(yaw)
    out = ll.outer_loop(np.zeros(9), [0, 0, 0], h, h, [0, 0, 0], gains.log_linear(RDD2))
    assert out.thrust_n == pytest.approx(19.6, rel=1e-15)
    np.testing.assert_allclose(out.attitude_setpoint, h, atol=1e-15)
    np.testing.assert_array_equal(out.correction, np.zeros(9))
    assert ll.heading_yaw(h) == pytest.approx(yaw, rel=1e-15)


def test_outer_loop_feed_forward_limit_and_integral():
    P = gains.log_linear(RDD2)
    q = np.array([1.0, 0, 0, 0])
    # feed-forward 1 m/s^2 East: F = m a = 2 N (below the 5.88 N limit), t = (2, 0, 19.6)
    out = ll.outer_loop(np.zeros(9), [1.0, 0, 0], q, q, [0, 0, 0], P)
    assert out.thrust_n == pytest.approx(math.hypot(2.0, 19.6), rel=1e-14)
    R = quat_to_matrix(out.attitude_setpoint)
    np.testing.assert_allclose(R[:, 2], np.array([2.0, 0, 19.6]) / math.hypot(2.0, 19.6), atol=1e-15)
    np.testing.assert_allclose(R[:, 1], [0, 1, 0], atol=1e-15)  # heading East: b2 stays North
    # 10 m/s^2 asks 20 N: limited to 5.88 N before the trim is added
    out = ll.outer_loop(np.zeros(9), [10.0, 0, 0], q, q, [0, 0, 0], P)
    assert out.thrust_n == pytest.approx(math.hypot(5.88, 19.6), rel=1e-14)
    # the integral is added after the limit, in body axes: R (k_I I), here 0.1 * 20 = 2 N up
    out = ll.outer_loop(np.zeros(9), [0, 0, 0], q, q, [0, 0, 20.0], P)
    assert out.thrust_n == pytest.approx(21.6, rel=1e-14)
    # a 1 m position error straight up gives c_p + c_v = (p_v + pv_v) = 3.27 N of extra thrust (K = -P)
    zeta = np.zeros(9)
    zeta[2] = 1.0
    out = ll.outer_loop(zeta, [0, 0, 0], q, q, [0, 0, 0], P)
    assert out.thrust_n == pytest.approx(19.6 + TABLE["p_v"] + TABLE["pv_v"], rel=1e-12)


def test_heading_fallback_uses_the_least_aligned_axis():
    P = LogLinearParameters(mass_kg=1.0, gravity_m_s2=10.0, thrust_trim_n=0.0, force_limit_fraction=10.0)
    q = np.array([1.0, 0, 0, 0])
    out = ll.outer_loop(np.zeros(9), [5.0, 0, 0], q, q, [0, 0, 0], P)  # thrust axis = heading = +x
    R = quat_to_matrix(out.attitude_setpoint)
    np.testing.assert_allclose(R, np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]]), atol=1e-15)  # [y z x]
    assert out.thrust_n == pytest.approx(5.0)


def test_integral_step_and_bound():
    I = ll.integrate_position_error([1.0, -2.0, 48.99], [0.5, -1.0, 10.0], 0.005, 19.6)
    np.testing.assert_allclose(I, [1.0025, -2.005, 49.0], rtol=1e-15)
    I = ll.integrate_position_error([-48.999, 0, 0], [-1.0, 0, 0], 0.01, 19.6)
    np.testing.assert_allclose(I, [-49.0, 0, 0])
    np.testing.assert_array_equal(ll.integrate_position_error([1, 2, 3], [4, 5, 6], 0.0, 19.6), [1, 2, 3])
    with pytest.raises(ValueError, match="dt_s"):
        ll.integrate_position_error([0, 0, 0], [0, 0, 0], -0.01, 19.6)
    with pytest.raises(ValueError, match="integral_gain_n_m_s"):
        ll.integrate_position_error([0, 0, 0], [0, 0, 0], 0.01, 19.6, integral_gain_n_m_s=[0.1, 0.0, 0.1])


def test_attitude_loop():
    q = random_quaternion()
    np.testing.assert_allclose(ll.attitude_control(q, q), np.zeros(3), rtol=0, atol=1e-15)
    for angle in (1e-6, 0.4, 2.5):  # below pi, so e is the shortest path
        axis = RNG.normal(size=3)
        e = angle * axis / np.linalg.norm(axis)
        q_sp = hamilton(q, axis_angle_quaternion(e))
        # equal gains: J_l(e) e = e, so omega = k e exactly
        np.testing.assert_allclose(ll.attitude_control(q, q_sp, [3.0, 3.0, 3.0]), 3.0 * e, rtol=1e-12, atol=1e-15)
        # unequal gains: J_l(e) (k ⊙ e) with J_l = I + (1-cos t)/t^2 [e]x + (t - sin t)/t^3 [e]x^2
        k = np.array([2.0, 2.0, 1.0])
        t = np.linalg.norm(e)
        E = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])
        J = np.eye(3) + (1 - math.cos(t)) / t**2 * E + (t - math.sin(t)) / t**3 * E @ E
        np.testing.assert_allclose(ll.attitude_control(q, q_sp), J @ (k * e), rtol=1e-9, atol=1e-15)


def test_law_differentiates_through_autodiff():
    P = gains.log_linear(RDD2)
    ref = ll.flat_reference([0.3, -0.2, 2.0], [0.1, 0.0, 0.2], [0.5, -0.3, 0.1], yaw_rad=0.4)
    x0 = np.concatenate([[0.1, 0.1, 1.8], [0.2, -0.1, 0.0], axis_angle_quaternion([0.1, -0.2, 0.3]), [1.0, -2.0, 3.0]])

    def f(x):
        q = x[6:10] / np.sqrt(np.sum(x[6:10] * x[6:10]))
        out = ll.log_linear_law(x[0:3], x[3:6], q, ref, x[10:13], P)
        return np.array([out.thrust_n] + out.body_rate)

    value, J = autodiff_value_and_jacobian(f, x0)
    np.testing.assert_allclose(value, f(x0), rtol=1e-14)
    np.testing.assert_allclose(J, central_difference(f, x0, 1e-6), rtol=1e-6, atol=1e-8)


# --- the sampled LeafSystem ---------------------------------------------------------------


def test_sampled_controller_holds_the_law_and_steps_the_integral():
    P = dataclasses.replace(gains.log_linear(RDD2), sample_period_s=0.01)
    system = LogLinearController(P)
    context = system.CreateDefaultContext()
    p, v, q = np.array([0.2, -0.1, 1.7]), np.array([0.1, 0.0, -0.05]), axis_angle_quaternion([0.05, 0.1, 0.3])
    ref = ll.flat_reference([0.0, 0.0, 2.0], yaw_rad=0.2)
    system.navigation_estimate_port.FixValue(context, navigation_estimate(0.0, p, v, np.zeros(3), q, np.zeros(3)))
    system.flat_reference_port.FixValue(context, ref)
    simulator = Simulator(system, context)
    simulator.AdvanceTo(0.005)  # one tick, at t = 0
    zeta = ll.state_error(p, v, q, ref[0:3], ref[3:6], ref[9:13])
    status = LOG_LINEAR_STATUS.unpack(system.log_linear_status_port.Eval(context))
    np.testing.assert_allclose(status.position_integral, 0.01 * zeta[0:3], rtol=1e-14)
    want = ll.log_linear_law(p, v, q, ref, 0.01 * zeta[0:3], P)
    np.testing.assert_allclose(system.rate_command_port.Eval(context), [want.thrust_n] + want.body_rate, rtol=1e-13)
    np.testing.assert_allclose(status.state_error, zeta, rtol=1e-14)
    np.testing.assert_allclose(status.body_rate, np.add(status.rate_setpoint, status.rate_correction), rtol=1e-15)
    simulator.AdvanceTo(0.0351)  # ticks at 0.01, 0.02, 0.03: four in all
    status = LOG_LINEAR_STATUS.unpack(system.log_linear_status_port.Eval(context))
    np.testing.assert_allclose(status.position_integral, 0.04 * zeta[0:3], rtol=1e-13)
    system.reset_integral_port.FixValue(context, [1.0])
    simulator.AdvanceTo(0.0451)
    status = LOG_LINEAR_STATUS.unpack(system.log_linear_status_port.Eval(context))
    np.testing.assert_array_equal(status.position_integral, 0.0)


@pytest.mark.parametrize("kwargs, field", [
    (dict(feedback_gain=np.eye(6)), "feedback_gain"),
    (dict(feedback_gain=np.full((9, 9), np.nan)), "feedback_gain"),
    (dict(sample_period_s=0.0), "sample_period_s"),
    (dict(sample_period_s=-0.005), "sample_period_s"),
    (dict(mass_kg=0.0), "mass_kg"),
    (dict(gravity_m_s2=-9.8), "gravity_m_s2"),
    (dict(thrust_trim_n=-1.0), "thrust_trim_n"),
    (dict(attitude_gain_1_s=(2.0, 2.0)), "attitude_gain_1_s"),
    (dict(attitude_gain_1_s=(2.0, -2.0, 1.0)), "attitude_gain_1_s"),
    (dict(integral_gain_n_m_s=(0.1, 0.1, 0.0)), "integral_gain_n_m_s"),
    (dict(integral_fraction=(0.25, -0.1, 0.25)), "integral_fraction"),
    (dict(force_limit_fraction=-0.3), "force_limit_fraction"),
    (dict(lqr_state_weight=0.0), "lqr_state_weight"),
])
def test_bad_parameters_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(gains.log_linear(RDD2), **kwargs)


def test_bad_law_inputs_name_the_argument():
    q = np.array([1.0, 0, 0, 0])
    with pytest.raises(ValueError, match="attitude"):
        ll.state_error([0, 0, 0], [0, 0, 0], [2.0, 0, 0, 0], [0, 0, 0], [0, 0, 0], q)
    with pytest.raises(ValueError, match="zeta"):
        ll.outer_loop(np.zeros(8), [0, 0, 0], q, q, [0, 0, 0], gains.log_linear(RDD2))
    with pytest.raises(ValueError, match="params"):
        LogLinearController("gains")
