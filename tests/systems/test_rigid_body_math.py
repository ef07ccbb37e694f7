"""Tests of systems.rigid_body: the 13-state rigid-body vector field and its energy.

Independent truths: the Hamilton product, the unit quaternion-to-matrix formula,
axis-angle quaternions, the cross-product matrix and finite differences come from
tests/truths.py; written out here are Newton's law in the world frame, the exact
central difference of the (quadratic) mechanical energy, the analytic free-fall,
principal-axis and axisymmetric torque-free solutions, and the conserved world
angular momentum.
"""

from __future__ import annotations

import dataclasses
import math
import pickle

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st
from pydrake.autodiffutils import ExtractGradient, ExtractValue
from pydrake.symbolic import Variable
from scipy.integrate import solve_ivp
from truths import autodiff, axis_angle_quaternion, central_difference, hamilton, quat_to_matrix, skew

from systems import rigid_body as rb

RTOL, ATOL = 1e-10, 1e-12  # integrator settings for the analytic trajectories


# --- independent truths -------------------------------------------------------------------


def energy(x, m, J, g):
    v, w = x[3:6], x[10:13]
    return 0.5 * m * v @ v + 0.5 * w @ J @ w + m * g * x[2]


def make_state(p=(0, 0, 0), v=(0, 0, 0), q=(1, 0, 0, 0), w=(0, 0, 0)):
    return np.concatenate([p, v, q, w]).astype(float)


def integrate(params, x0, t_end, force=(0, 0, 0), moment=(0, 0, 0), t_eval=None):
    F, M = np.asarray(force, float), np.asarray(moment, float)
    sol = solve_ivp(
        lambda t, x: rb.state_derivative(x, F, M, params),
        (0.0, t_end),
        x0,
        method="DOP853",
        rtol=RTOL,
        atol=ATOL,
        t_eval=t_eval,
    )
    assert sol.success, sol.message
    return sol


# --- strategies ---------------------------------------------------------------------------


def floats(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def vec(n, lo, hi):
    return st.lists(floats(lo, hi), min_size=n, max_size=n).map(np.array)


@st.composite
def parameters(draw):
    moments = draw(vec(3, 0.05, 2.0))
    q = draw(vec(4, -1.0, 1.0))
    assume(q @ q > 0.1)
    R = quat_to_matrix(q / np.linalg.norm(q))
    J = R @ np.diag(moments) @ R.T
    return rb.RigidBodyParameters(
        mass_kg=draw(floats(0.1, 20.0)),
        inertia_kg_m2=(J + J.T) / 2,
        gravity_m_s2=draw(floats(0.0, 20.0)),
        quaternion_norm_gain=draw(st.sampled_from([0.0, 1.0, 3.7])),
    )


@st.composite
def states(draw, unit=False):
    q = draw(vec(4, -1.5, 1.5))
    assume(q @ q > 0.09)
    if unit:
        q = q / np.linalg.norm(q)
    return make_state(draw(vec(3, -100, 100)), draw(vec(3, -20, 20)), q, draw(vec(3, -10, 10)))


forces = vec(3, -50, 50)
moments = vec(3, -5, 5)


# --- power balance (lossless passivity) ---------------------------------------------------


def balance_scale(x, xd, F, M, P):
    """A bound on the magnitudes of the terms that cancel in the power balance."""
    m, g, J = P.mass_kg, P.gravity_m_s2, P.inertia_kg_m2
    v, w = x[3:6], x[10:13]
    nv, nw, n2 = np.linalg.norm(v), np.linalg.norm(w), x[6:10] @ x[6:10]
    return (
        nv * np.linalg.norm(F)
        + m * g * n2 * nv
        + m * g * abs(xd[2])
        + m * nv * nv * nw
        + nw * np.linalg.norm(M)
        + nw * nw * np.linalg.norm(J @ w)
    )


@settings(max_examples=300, deadline=None)
@given(states(), forces, moments, parameters())
def test_power_balance_residual_vanishes(x, F, M, P):
    xd = rb.state_derivative(x, F, M, P)
    scale = balance_scale(x, xd, F, M, P)
    assert abs(rb.power_balance_residual(x, xd, F, M, P)) <= 1e-12 * scale + 1e-300

    # Independently: E is quadratic in (v, omega) and linear in p_z (and free of q),
    # so a central difference along xd is exact up to rounding, for any step.
    m, J, g = P.mass_kg, P.inertia_kg_m2, P.gravity_m_s2
    e_plus, e_minus = energy(x + xd, m, J, g), energy(x - xd, m, J, g)
    power = F @ x[3:6] + M @ x[10:13]
    assert abs((e_plus - e_minus) / 2 - power) <= 1e-12 * (scale + abs(e_plus) + abs(e_minus))


@settings(max_examples=100, deadline=None)
@given(states(), forces, moments, parameters(), floats(0.1, 5.0))
def test_norm_stabilisation_only_moves_q_and_keeps_the_balance(x, F, M, P0, k):
    P0 = dataclasses.replace(P0, quaternion_norm_gain=0.0)
    Pk = dataclasses.replace(P0, quaternion_norm_gain=k)
    xd0, xdk = rb.state_derivative(x, F, M, P0), rb.state_derivative(x, F, M, Pk)
    q = x[6:10]
    expected = xd0.copy()
    expected[6:10] -= k * (q @ q - 1.0) * q
    np.testing.assert_allclose(xdk, expected, rtol=1e-13, atol=1e-13 * (1 + np.abs(xd0).max()))
    scale = balance_scale(x, xdk, F, M, Pk)
    assert abs(rb.power_balance_residual(x, xdk, F, M, Pk)) <= 1e-12 * scale + 1e-300


def test_energy_functions_match_their_formulas():
    J = np.array([[0.3, 0.02, -0.01], [0.02, 0.5, 0.03], [-0.01, 0.03, 0.7]])
    P = rb.RigidBodyParameters(mass_kg=2.5, inertia_kg_m2=J, gravity_m_s2=9.81)
    x = make_state((1, 2, -3.5), (4, -5, 6), (0.9, 0.1, -0.2, 0.3), (0.7, -0.8, 0.9))
    v, w = x[3:6], x[10:13]
    assert rb.kinetic_energy(x, P) == pytest.approx(0.5 * 2.5 * v @ v + 0.5 * w @ J @ w, rel=1e-15)
    assert rb.potential_energy(x, P) == pytest.approx(2.5 * 9.81 * -3.5, rel=1e-15)
    assert rb.mechanical_energy(x, P) == pytest.approx(energy(x, 2.5, J, 9.81), rel=1e-15)
    F, M = np.array([1.0, -2.0, 3.0]), np.array([0.1, 0.2, -0.3])
    assert rb.wrench_power(x, F, M) == pytest.approx(F @ v + M @ w, rel=1e-15)


# --- analytic trajectories (Tests/DynamicsTests, default qnorm_gain = 1) ------------------


def test_free_fall():
    g, t_end = 9.81, 2.0
    P = rb.RigidBodyParameters(mass_kg=2.0, inertia_kg_m2=np.eye(3), gravity_m_s2=g)
    x = integrate(P, make_state(p=(1, -2, 10)), t_end).y[:, -1]
    assert abs(x[0] - 1) < 1e-6 and abs(x[1] + 2) < 1e-6
    assert abs(x[2] - (10 - 0.5 * g * t_end**2)) < 2e-4
    v_world = quat_to_matrix(x[6:10]) @ x[3:6]
    assert abs(v_world[2] + g * t_end) < 2e-4
    assert abs(x[6:10] @ x[6:10] - 1) < 1e-8


def test_principal_axis_torque():
    P = rb.RigidBodyParameters(1.0, np.diag([0.3, 0.5, 0.7]), gravity_m_s2=0.0)
    t = np.linspace(0.0, 3.0, 301)
    X = integrate(P, make_state(), t[-1], moment=(0.6, 0, 0), t_eval=t).y
    w, q = X[10:13], X[6:10]
    assert np.max(np.abs(w[0] - 2.0 * t)) < 2e-5
    assert np.max(np.abs(w[1])) < 1e-8 and np.max(np.abs(w[2])) < 1e-8
    assert np.max(np.abs(np.sum(q * q, axis=0) - 1)) < 5e-6
    # The roll angle is the integral of 2t: q = [cos(t^2/2), sin(t^2/2), 0, 0].
    np.testing.assert_allclose(q[0], np.cos(t**2 / 2), atol=1e-7)
    np.testing.assert_allclose(q[1], np.sin(t**2 / 2), atol=1e-7)


def test_torque_free_conservation():
    J = np.diag([0.2, 0.3, 0.5])
    P = rb.RigidBodyParameters(1.0, J, gravity_m_s2=0.0)
    t = np.linspace(0.0, 5.0, 51)
    X = integrate(P, make_state(w=(0.4, -0.3, 0.2)), t[-1], t_eval=t).y
    w_end, q_end = X[10:13, -1], X[6:10, -1]
    assert abs(0.5 * w_end @ J @ w_end - 0.0395) < 2e-6
    assert abs(np.sum((J @ w_end) ** 2) - 0.0245) < 2e-6
    assert abs(q_end @ q_end - 1) < 2e-6
    # The world angular momentum R(q) J omega is constant (checks the attitude kinematics).
    h0 = J @ np.array([0.4, -0.3, 0.2])
    for k in range(len(t)):
        q = X[6:10, k] / np.linalg.norm(X[6:10, k])
        np.testing.assert_allclose(quat_to_matrix(q) @ J @ X[10:13, k], h0, atol=1e-8)


def test_axisymmetric_body_precesses_at_the_analytic_rate():
    i1, i3 = 0.4, 0.7
    a, b, wz = 0.3, -0.2, 1.5
    lam = (i3 - i1) / i1 * wz
    P = rb.RigidBodyParameters(1.0, np.diag([i1, i1, i3]), gravity_m_s2=0.0)
    t = np.linspace(0.0, 10.0, 201)
    w = integrate(P, make_state(w=(a, b, wz)), t[-1], t_eval=t).y[10:13]
    np.testing.assert_allclose(w[0], a * np.cos(lam * t) - b * np.sin(lam * t), atol=1e-8)
    np.testing.assert_allclose(w[1], a * np.sin(lam * t) + b * np.cos(lam * t), atol=1e-8)
    np.testing.assert_allclose(w[2], wz, atol=1e-10)


# --- conventions --------------------------------------------------------------------------

P_UNIT = rb.RigidBodyParameters(1.0, np.eye(3))


def test_layout_constants():
    assert rb.STATE_SIZE == 13
    slices = [rb.POSITION, rb.VELOCITY, rb.ATTITUDE, rb.ANGULAR_VELOCITY]
    assert [list(range(13))[s] for s in slices] == [[0, 1, 2], [3, 4, 5], [6, 7, 8, 9], [10, 11, 12]]


def test_identity_attitude_forward_velocity_moves_east():
    xd = rb.state_derivative(make_state(v=(1, 0, 0)), np.zeros(3), np.zeros(3), P_UNIT)
    np.testing.assert_allclose(xd[rb.POSITION], [1, 0, 0], atol=1e-15)


def test_yaw_plus_90_maps_forward_to_north():
    q = axis_angle_quaternion([0, 0, math.pi / 2])
    xd = rb.state_derivative(make_state(v=(1, 0, 0), q=q), np.zeros(3), np.zeros(3), P_UNIT)
    np.testing.assert_allclose(xd[rb.POSITION], [0, 1, 0], atol=1e-15)


def test_gravity_is_minus_g_on_world_z():
    g = rb.STANDARD_GRAVITY_M_S2
    assert P_UNIT.gravity_m_s2 == g == 9.80665
    xd = rb.state_derivative(make_state(), np.zeros(3), np.zeros(3), P_UNIT)
    np.testing.assert_allclose(xd[rb.VELOCITY], [0, 0, -g], atol=1e-15)
    # Rolled +90 deg about forward, body +y (left) points up: gravity is along body -y.
    q = axis_angle_quaternion([math.pi / 2, 0, 0])
    xd = rb.state_derivative(make_state(q=q), np.zeros(3), np.zeros(3), P_UNIT)
    np.testing.assert_allclose(xd[rb.VELOCITY], [0, -g, 0], atol=1e-14)


@settings(max_examples=200, deadline=None)
@given(states(unit=True), forces, moments, parameters())
def test_newton_in_the_world_frame(x, F, M, P):
    """d/dt (R v_b) = R (omega x v_b + v_b') must equal R F / m + (0, 0, -g)."""
    xd = rb.state_derivative(x, F, M, P)
    R, v, w = quat_to_matrix(x[6:10]), x[3:6], x[10:13]
    a_world = R @ (np.cross(w, v) + xd[3:6])
    expected = R @ F / P.mass_kg + np.array([0, 0, -P.gravity_m_s2])
    scale = np.linalg.norm(F) / P.mass_kg + P.gravity_m_s2 + np.linalg.norm(w) * np.linalg.norm(v)
    np.testing.assert_allclose(a_world, expected, rtol=0, atol=1e-12 * scale + 1e-300)
    np.testing.assert_allclose(xd[rb.POSITION], R @ v, rtol=0, atol=1e-13 * (1 + np.linalg.norm(v)))


@settings(max_examples=200, deadline=None)
@given(states(unit=True), forces, moments, parameters())
def test_euler_equation(x, F, M, P):
    J, w = P.inertia_kg_m2, x[10:13]
    wd = rb.state_derivative(x, F, M, P)[10:13]
    # max-abs, not the 2-norm: squaring a 1e-188 moment underflows to a zero scale
    scale = np.max(np.abs(M)) + np.max(np.abs(w)) * np.max(np.abs(J @ w))
    np.testing.assert_allclose(J @ wd + np.cross(w, J @ w), M, rtol=0, atol=1e-12 * scale + 1e-300)


# --- quaternion derivative ----------------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(states(unit=True), parameters())
def test_quaternion_rate_preserves_unit_norm_and_matches_exp(x, P):
    qd = rb.state_derivative(x, np.zeros(3), np.zeros(3), P)[6:10]
    q, w = x[6:10], x[10:13]
    assert abs(q @ qd) <= 1e-14 * (1 + np.linalg.norm(w))
    # Body rate: q(t + h) = q ⊗ exp(omega h).
    h = 1e-5
    fd = (hamilton(q, axis_angle_quaternion(w * h)) - hamilton(q, axis_angle_quaternion(-w * h))) / (2 * h)
    np.testing.assert_allclose(qd, fd, rtol=0, atol=1e-9 * (1 + np.linalg.norm(w) ** 3))


@settings(max_examples=100, deadline=None)
@given(states(unit=True))
def test_rotation_matrix_rate_is_R_hat_omega(x):
    """Along q', R(q) changes at R [omega]x (omega in the body frame)."""
    qd = rb.state_derivative(x, np.zeros(3), np.zeros(3), P_UNIT)[6:10]
    q, w = x[6:10], x[10:13]
    h = 1e-6
    Rd = (quat_to_matrix(q + h * qd) - quat_to_matrix(q - h * qd)) / (2 * h)
    np.testing.assert_allclose(Rd, quat_to_matrix(q) @ skew(w), rtol=0, atol=1e-8)


def test_norm_stabilisation_drives_the_norm_to_one():
    P = rb.RigidBodyParameters(1.0, np.eye(3), quaternion_norm_gain=2.0)
    q = np.array([1.2, 0.3, -0.4, 0.5])
    x = make_state(q=q, w=(0.3, 0.2, -0.1))
    qd = rb.state_derivative(x, np.zeros(3), np.zeros(3), P)[6:10]
    n2 = q @ q
    # d/dt |q|^2 = 2 q.q' = -4 (|q|^2 - 1) |q|^2 (the kinematic part is tangent).
    assert 2 * q @ qd == pytest.approx(-2 * 2.0 * (n2 - 1) * n2, rel=1e-13)


# --- scalar types -------------------------------------------------------------------------

J_FULL = np.array([[0.3, 0.02, -0.01], [0.02, 0.5, 0.03], [-0.01, 0.03, 0.7]])
P_FULL = rb.RigidBodyParameters(1.7, J_FULL, gravity_m_s2=9.81, quaternion_norm_gain=1.3)
X_FULL = make_state((1, -2, 3), (4, -1, 0.5), (0.8, 0.3, -0.45, 0.2), (0.7, -0.4, 1.1))
F_FULL, M_FULL = np.array([2.0, -1.0, 15.0]), np.array([0.1, -0.3, 0.2])


def _f(z):
    return rb.state_derivative(z[:13], z[13:16], z[16:], P_FULL)


def test_autodiff_matches_float_and_central_differences():
    z = np.concatenate([X_FULL, F_FULL, M_FULL])
    za = autodiff(z)
    out = rb.state_derivative(za[:13], za[13:16], za[16:], P_FULL)
    assert out.shape == (13,) and out.dtype == object
    np.testing.assert_array_equal(ExtractValue(out).ravel(), _f(z))
    np.testing.assert_allclose(ExtractGradient(out), central_difference(_f, z, h=1e-6), rtol=0, atol=1e-6)


def test_autodiff_energy_gradient():
    xa = autodiff(X_FULL)
    grad = ExtractGradient(np.array([rb.mechanical_energy(xa, P_FULL)])).ravel()
    expected = np.zeros(13)
    expected[2] = P_FULL.mass_kg * P_FULL.gravity_m_s2
    expected[3:6] = P_FULL.mass_kg * X_FULL[3:6]
    expected[10:13] = J_FULL @ X_FULL[10:13]
    np.testing.assert_allclose(grad, expected, rtol=1e-14, atol=1e-14)


def test_symbolic_expressions_substitute_back_to_floats():
    z = np.concatenate([X_FULL, F_FULL, M_FULL])
    names = [f"x{i}" for i in range(13)] + ["fx", "fy", "fz", "mx", "my", "mz"]
    zs = np.array([Variable(n) for n in names])
    out = rb.state_derivative(zs[:13], zs[13:16], zs[16:], P_FULL)
    env = dict(zip(zs.tolist(), z.tolist()))
    values = np.array([e.Evaluate(env) for e in out])
    np.testing.assert_allclose(values, _f(z), rtol=1e-14, atol=1e-14)
    res = rb.power_balance_residual(zs[:13], out, zs[13:16], zs[16:], P_FULL)
    assert abs(res.Evaluate(env)) < 1e-12


# --- parameters and bad input -------------------------------------------------------------


def test_parameters_cache_a_read_only_inverse():
    J = J_FULL.copy()
    P = rb.RigidBodyParameters(1.0, J)
    np.testing.assert_allclose(P.inertia_inverse_kg_m2 @ P.inertia_kg_m2, np.eye(3), atol=1e-14)
    J[0, 0] = 99.0  # the parameters hold their own copy
    assert P.inertia_kg_m2[0, 0] == 0.3
    with pytest.raises(ValueError, match="read-only"):
        P.inertia_kg_m2[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        P.inertia_inverse_kg_m2[0, 0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        P.mass_kg = 2.0
    assert P.gravity_m_s2 == 9.80665 and P.quaternion_norm_gain == 1.0
    Q = pickle.loads(pickle.dumps(P))  # campaign workers receive parameters by pickle
    np.testing.assert_array_equal(Q.inertia_inverse_kg_m2, P.inertia_inverse_kg_m2)
    assert not Q.inertia_kg_m2.flags.writeable and not Q.inertia_inverse_kg_m2.flags.writeable


@pytest.mark.parametrize("mass", [0.0, -1.0, math.nan, math.inf, "heavy"])
def test_bad_mass(mass):
    with pytest.raises(ValueError, match="mass_kg"):
        rb.RigidBodyParameters(mass, np.eye(3))


@pytest.mark.parametrize(
    "J, what",
    [
        ([[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "symmetric"),
        (np.eye(3) + 1e-11 * np.triu(np.ones((3, 3)), 1), "symmetric"),
        (np.diag([1.0, -0.5, 1.0]), "positive definite"),
        ([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "positive definite"),
        (np.zeros((3, 3)), "positive definite"),
        (np.eye(2), "3x3"),
        (np.diag([1.0, math.nan, 1.0]), "finite"),
    ],
)
def test_bad_inertia(J, what):
    with pytest.raises(ValueError, match=f"inertia_kg_m2.*{what}"):
        rb.RigidBodyParameters(1.0, J)


@pytest.mark.parametrize("field", ["gravity_m_s2", "quaternion_norm_gain"])
@pytest.mark.parametrize("value", [-1e-3, math.nan, math.inf])
def test_bad_gravity_and_gain(field, value):
    with pytest.raises(ValueError, match=field):
        rb.RigidBodyParameters(1.0, np.eye(3), **{field: value})


def test_wrong_shapes_name_the_argument():
    x, f = make_state(), np.zeros(3)
    with pytest.raises(ValueError, match=r"state must have shape \(13,\)"):
        rb.state_derivative(x[:12], f, f, P_UNIT)
    with pytest.raises(ValueError, match="force_body"):
        rb.state_derivative(x, np.zeros(4), f, P_UNIT)
    with pytest.raises(ValueError, match="moment_body"):
        rb.state_derivative(x, f, np.zeros((3, 1)), P_UNIT)
    with pytest.raises(ValueError, match="state_dot"):
        rb.power_balance_residual(x, x[:6], f, f, P_UNIT)
    with pytest.raises(ValueError, match="state"):
        rb.kinetic_energy(x.reshape(1, 13), P_UNIT)


def test_compiled_vector_field_reproduces_the_generic_one():
    """systems.rigid_body_kernel against systems.rigid_body.state_derivative on random states and wrenches
    (non-unit quaternions included): the same arithmetic, to 1e-13 relative."""
    from systems import rigid_body_kernel

    rng = np.random.default_rng(3)
    J = np.array([[0.8, 0.01, 0.1], [0.01, 1.2, 0.0], [0.1, 0.0, 1.8]]) * 1e-3
    params = rb.RigidBodyParameters(0.065, J, 9.81, 1.0)
    packed = rigid_body_kernel.pack(params)
    out = np.empty(13)
    for _ in range(300):
        x = np.concatenate([rng.normal(size=6), rng.normal(size=4) * rng.uniform(0.5, 1.5), rng.normal(size=3)])
        force, moment = rng.normal(size=3), rng.normal(size=3) * 0.01
        rigid_body_kernel.derivative(x, force, moment, packed, rigid_body_kernel.rotation(x), out)
        want = rb.state_derivative(x, force, moment, params)
        np.testing.assert_allclose(out, want, rtol=1e-13, atol=1e-13 * np.max(np.abs(want)))
