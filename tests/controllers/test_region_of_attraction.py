"""Region of attraction of the RDD2 hover attitude loop (controllers.region_of_attraction).

Independent truths: the Taylor model against the project's own nonlinear law and plant
(the remainder must shrink as |x|^(d+1)); the linearisation's eigenvalues from the per-axis
characteristic polynomial s^2 + (k_r - D/J) s + k_r k_att solved by hand; the saturation
level against a brute-force maximum over the ellipsoid; and the reported estimate against a separate simulation (written
here with scipy, not the module's simulator) from states inside it. The generic tools
(candidate, SOS programme, samples) are tested in tests/controllers/test_lyapunov.py.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controllers import lyapunov
from controllers import region_of_attraction as ra
from controllers.multirotor.log_linear import attitude_control
from truths import axis_angle_quaternion
from vehicles.rdd2 import gains
from vehicles.rdd2.params import RDD2
from vehicles.templates import quadrotor as qt


def rdd2_dynamics(x, u):
    """The RDD2 plant's time derivative (the vehicle wiring the module leaves to its caller)."""
    return qt.time_derivative(x, u, RDD2)


HOVER = qt.hover_state(RDD2, (0.0, 0.0, 1000.0))
LOOP = ra.HoverAttitudeLoop(RDD2, gains.log_linear(RDD2), gains.rate_loop(RDD2), gains.allocation(RDD2), rdd2_dynamics, HOVER)
J = np.diag(RDD2.inertia_kg_m2)
D = np.array(RDD2.rate_damping_n_m_s_rad)


@pytest.fixture(scope="module")
def estimate():
    return ra.estimate_region_of_attraction(LOOP, samples=10, validation_samples=4, seed=3)


def test_taylor_model_remainder_has_the_expected_order():
    d = np.array([0.7, -0.4, 0.5, 1.1, 0.3, -0.8])
    d /= np.linalg.norm(d)
    for degree in (1, 2, 3):
        errors = [np.linalg.norm(LOOP.polynomial_dynamics(s * d, degree) - LOOP.steady_motor_rates(s * d))
                  for s in (0.2, 0.1, 0.05)]
        ratios = [errors[0] / errors[1], errors[1] / errors[2]]
        # the remainder of a degree-d Taylor polynomial is O(|x|^(d+1)): halving x divides it by 2^(d+1)
        np.testing.assert_allclose(ratios, 2.0 ** (degree + 1), rtol=0.02)


def test_linearisation_has_the_hand_derived_attitude_modes():
    A = LOOP.linear_matrix()
    x = np.array([0.01, -0.02, 0.015, 0.03, 0.01, -0.02])
    # the model is linear to first order: its Jacobian at 0 is A (central difference of the float model)
    J_num = np.column_stack([(LOOP.polynomial_dynamics(1e-6 * e, 2) - LOOP.polynomial_dynamics(-1e-6 * e, 2)) / 2e-6
                             for e in np.eye(6)])
    np.testing.assert_allclose(J_num, A, atol=1e-8)
    assert np.linalg.norm(LOOP.polynomial_dynamics(x, 1) - A @ x) < 1e-15
    # per axis theta'' = -k_r k theta - (k_r - D/J) theta': s^2 + b s + c = 0
    expected = []
    for k, kr, d in zip((2.0, 2.0, 1.0), (20.0, 20.0, 10.0), D / J):
        b, c = kr - d, kr * k
        root = math.sqrt(b * b - 4 * c)
        expected += [(-b + root) / 2, (-b - root) / 2]
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(A).real), np.sort(expected), rtol=1e-12)
    assert np.sort(expected)[-1] == pytest.approx(-1.0919, abs=1e-4)  # yaw, the slowest


def test_saturation_level_is_where_the_moment_reaches_its_limit(estimate):
    P = estimate.P
    rho = estimate.rho_unsaturated
    assert estimate.saturation_binding == "moment limit M_z = 0.3 N m"
    # brute force: the largest first-order yaw moment J_z k_r,z (omega_sp,z - omega_z) on V = rho
    rng = np.random.default_rng(0)
    z = rng.standard_normal((200000, 6))
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    x = np.linalg.solve(np.linalg.cholesky(P).T, (math.sqrt(rho) * z).T).T
    mz = J[2] * 10.0 * (-1.0 * x[:, 2] - x[:, 5])
    assert np.max(np.abs(mz)) <= 0.3 * (1 + 1e-12)
    assert np.max(np.abs(mz)) > 0.97 * 0.3
    # and the certified level is the smallest of the SOS, saturation and chart levels
    assert estimate.certified_level == min(estimate.sos.rho, rho, estimate.rho_chart)


def _attitude_loop(_t, s):
    """The attitude loop written out here: law, rate loop, allocation and plant, level setpoint, weight thrust."""
    q = s[6:10] / np.linalg.norm(s[6:10])
    w_sp = attitude_control(q, (1.0, 0.0, 0.0, 0.0), gains.log_linear(RDD2).attitude_gain_1_s)
    u = gains.allocation(RDD2).commands(RDD2.weight_n, gains.rate_loop(RDD2).moment(w_sp.tolist(), s[10:13].tolist()))
    return qt.time_derivative(s, u, RDD2)


def _converges(theta, omega, horizon=12.0):
    s0 = qt.hover_state(RDD2, (0.0, 0.0, 1000.0))
    s0[6:10] = axis_angle_quaternion(theta)
    s0[10:13] = omega
    sol = solve_ivp(_attitude_loop, (0.0, horizon), s0, rtol=1e-6, atol=1e-8)
    q = sol.y[6:10, -1] / np.linalg.norm(sol.y[6:10, -1])
    angle = 2.0 * math.atan2(np.linalg.norm(q[1:]), abs(q[0]))
    return angle < 1e-2 and np.linalg.norm(sol.y[10:13, -1]) < 1e-2


def test_the_estimate_contains_a_ball_from_which_the_loop_converges(estimate):
    r = estimate.to_dict()
    assert r["method"] == "sos+sampled" and r["sos"]["status"] == "solved"
    assert r["sampled"]["converged"] + len(r["sampled"]["failures"]) == r["sampled"]["samples"] == 10
    assert r["validation"]["converged"] == r["validation"]["samples"] == 4
    level = estimate.level
    assert 0 < estimate.certified_level < level <= estimate.rho_chart
    # the ball of the reported radius lies in {V <= level}
    radius = estimate.inner_ball_radius()
    assert radius > 1.0  # measured 2.8 (mixed rad and rad/s)
    for e in np.eye(6):
        assert e @ estimate.P @ e * radius**2 <= level * (1 + 1e-12)
    # fresh states inside the reported sublevel set (other seed) converge in an independent simulation
    x0s, _ = lyapunov.sample_initial_states(estimate.P, 5, 0.9 * level, seed=11)
    for x0 in x0s:
        assert _converges(x0[0:3], x0[3:6]), x0
    # and points on the small reported ball, along each axis
    for e in (np.eye(6)[0], -np.eye(6)[2], np.eye(6)[4]):
        x0 = 0.95 * radius * e
        assert _converges(x0[0:3], x0[3:6]), x0


def test_sampled_estimate_reports_failures_beyond_the_horizon():
    # a 0.3 s horizon is too short for any large sample: the estimate must say so, honestly
    short = ra.estimate_region_of_attraction(LOOP, samples=4, validation_samples=0, sos=None, horizon_s=0.3)
    d = short.to_dict()
    assert d["method"] == "sampled" and d["certified_level"] is None and d["sos"]["status"] == "skipped"
    assert d["sampled"]["limited_by"] == "failure" and d["sampled"]["failures"]
    assert d["level"] == d["sampled"]["failures"][0]["V0"] == min(f["V0"] for f in d["sampled"]["failures"])
    assert "horizon" in d["sampled"]["failures"][0]["reason"]


def test_bad_inputs_name_the_problem():
    import dataclasses

    with pytest.raises(ValueError, match="inertia"):
        ra.HoverAttitudeLoop(RDD2, gains.log_linear(RDD2),
                             dataclasses.replace(gains.rate_loop(RDD2), inertia_kg_m2=(0.03, 0.03, 0.04)), gains.allocation(RDD2),
                             rdd2_dynamics, HOVER)
    with pytest.raises(ValueError, match="rate_loop must be RateLoopParameters"):
        ra.HoverAttitudeLoop(RDD2, gains.log_linear(RDD2), gains.allocation(RDD2), gains.allocation(RDD2), rdd2_dynamics, HOVER)
    with pytest.raises(ValueError, match="dynamics must be a callable"):
        ra.HoverAttitudeLoop(RDD2, gains.log_linear(RDD2), gains.rate_loop(RDD2), gains.allocation(RDD2), None, HOVER)
    with pytest.raises(ValueError, match="hover_state must have 17 entries"):
        ra.HoverAttitudeLoop(RDD2, gains.log_linear(RDD2), gains.rate_loop(RDD2), gains.allocation(RDD2), rdd2_dynamics, HOVER[:13])
    with pytest.raises(ValueError, match="degree"):
        LOOP.polynomial_dynamics(np.zeros(6), 4)
    with pytest.raises(ValueError, match="sos"):
        ra.estimate_region_of_attraction(LOOP, samples=1, sos="mosek")


def test_a_failed_sos_programme_falls_back_to_the_sampled_estimate(monkeypatch):
    import pydrake.solvers

    def no_solver(prog):
        raise RuntimeError("no SDP solver available")

    monkeypatch.setattr(pydrake.solvers, "Solve", no_solver)
    d = ra.estimate_region_of_attraction(LOOP, samples=2, validation_samples=2).to_dict()
    assert d["sos"]["status"] == "failed" and d["sos"]["reason"] == "no SDP solver available"
    assert d["method"] == "sampled" and d["certified_level"] is None and d["validation"]["samples"] == 0
    assert d["sampled"]["samples"] == 2 and d["level"] > 0
