"""The SE_2(3) mixed exponential: reference values, an ODE truth, and its Jacobians (foundations.md §6.10)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from geometry import rotations, se23, so3

MAGNITUDES = [1e-6, 1e-5, 1e-4, 1e-3, 0.01, 0.03, 0.05, 0.07, 0.08, 0.085, 0.09, 0.092, 0.095, 0.097,
              0.099, 0.0999, 0.1, 0.1001, 0.102, 0.105, 0.11, 0.3, 0.49999, 0.5, 0.50001, 1.0, 1.5, 3.0]
DT = 0.05
B = np.array([[0.0, DT], [0.0, 0.0]])
H = 1e-6


def central_difference(f, x):
    X = f(x)
    Xi = se23.inverse(X)
    cols = [(se23.log(Xi @ f(x + H * e)) - se23.log(Xi @ f(x - H * e))) / (2 * H) for e in np.eye(len(x))]
    return np.array(cols).T


def test_reference_zero_increment_moves_position_by_velocity():
    X0 = se23.from_parts(np.eye(3), [1.0, 2.0, -0.5], [0.2, -0.1, 0.3])
    R, p, v = se23.parts(se23.exp_mixed(X0, np.zeros(9), np.zeros(9), [[0.0, 0.25], [0.0, 0.0]]))
    np.testing.assert_allclose(p, [1.05, 1.975, -0.425], atol=1e-15)
    np.testing.assert_allclose(v, [0.2, -0.1, 0.3], atol=0)
    np.testing.assert_allclose(R, np.eye(3), atol=0)


def test_quaternion_and_mrp_representations_agree():
    xi = np.array([0.3, -0.1, 0.2, -0.05, 0.08, 0.12, 0.06, -0.03, 0.04])
    mats = []
    for rep in (rotations.QUATERNION, rotations.MRP):
        G = se23.over(rep)
        X = G.to_matrix(G.exp(xi))
        mats.append(se23.exp_mixed(X, np.zeros(9), np.zeros(9), [[0.0, 0.25], [0.0, 0.0]]))
    np.testing.assert_allclose(mats[0], mats[1], atol=1e-8)


@pytest.mark.parametrize("angle", [1e-4, 0.05, 0.3, 1.2])
def test_held_input_strapdown_matches_ode_integration(angle):
    """exp_mixed with l = [0, f dt, w dt], r = [0, g dt, 0] is the exact held-input strapdown step."""
    dt = 0.3
    w = np.array([0.3, -0.5, 0.8]) * angle / np.linalg.norm([0.3, -0.5, 0.8]) / dt
    f = np.array([0.4, -1.2, 9.9])
    g = np.array([0.0, 0.0, -9.81])
    R0 = so3.exp([0.2, -0.4, 1.0])
    p0, v0 = np.array([3.0, -2.0, 10.0]), np.array([1.0, 0.5, -0.2])

    def rhs(_, y):
        R = y[6:].reshape(3, 3)
        return np.concatenate([y[3:6], R @ f + g, (R @ so3.hat(w)).ravel()])

    sol = solve_ivp(rhs, (0, dt), np.concatenate([p0, v0, R0.ravel()]), rtol=1e-12, atol=1e-13, method="DOP853")
    y = sol.y[:, -1]
    l = np.concatenate([np.zeros(3), f * dt, w * dt])
    r = np.concatenate([np.zeros(3), g * dt, np.zeros(3)])
    R1, p1, v1 = se23.parts(se23.exp_mixed(se23.from_parts(R0, p0, v0), l, r, [[0.0, dt], [0.0, 0.0]]))
    np.testing.assert_allclose(p1, y[:3], atol=1e-10)
    np.testing.assert_allclose(v1, y[3:6], atol=1e-10)
    np.testing.assert_allclose(R1, y[6:].reshape(3, 3), atol=1e-10)


def test_increment_block_reproduces_exp_mixed():
    rng = np.random.default_rng(3)
    for _ in range(4):
        l = rng.normal(size=9)
        R, N = se23.mixed_increment(l, B)
        X = se23.exp_mixed(se23.identity(), l, np.zeros(9), B)
        np.testing.assert_allclose(X[:3, 3:5], N, atol=1e-12)
        np.testing.assert_allclose(X[:3, :3], R, atol=1e-12)


def test_increment_with_zero_coupling_is_the_group_exponential():
    rng = np.random.default_rng(4)
    xi = rng.normal(size=9)
    R, N = se23.mixed_increment(xi, np.zeros((2, 2)))
    X = se23.exp(xi)
    np.testing.assert_allclose(N, X[:3, 3:5], atol=1e-14)
    np.testing.assert_allclose(se23.mixed_increment_jacobian(xi, np.zeros((2, 2))), se23.right_jacobian(xi), atol=1e-14)


@pytest.mark.parametrize("arm,tol", [(50.0, 1.1e-7), (200.0, 4.4e-7)])
@pytest.mark.parametrize("magnitude", MAGNITUDES)
def test_jacobians_against_central_differences(magnitude, arm, tol):
    """State, left-increment and right-increment Jacobians; unlike the reference, 0.1 rad is not skipped."""
    rng = np.random.default_rng(int(magnitude * 1e7) + int(arm))
    for _ in range(4):
        axis_l, axis_r = rng.normal(size=3), rng.normal(size=3)
        X0 = se23.exp(np.concatenate([rng.normal(size=3) * arm, rng.normal(size=3) * 3, rng.normal(size=3)]))
        l = np.concatenate([rng.normal(size=6), magnitude * axis_l / np.linalg.norm(axis_l)])
        r = np.concatenate([rng.normal(size=6), magnitude * axis_r / np.linalg.norm(axis_r)])
        J_state, J_left, J_right = se23.exp_mixed_jacobians(X0, l, r, B)
        np.testing.assert_allclose(
            J_state, central_difference(lambda d: se23.exp_mixed(X0 @ se23.exp(d), l, r, B), np.zeros(9)), atol=tol
        )
        np.testing.assert_allclose(J_left, central_difference(lambda x: se23.exp_mixed(X0, x, r, B), l), atol=tol)
        np.testing.assert_allclose(J_right, central_difference(lambda x: se23.exp_mixed(X0, l, x, B), r), atol=tol)


def test_coupling_must_be_square_zero():
    with pytest.raises(ValueError, match="B must be a square-zero"):
        se23.exp_mixed(se23.identity(), np.zeros(9), np.zeros(9), np.eye(2))
    with pytest.raises(ValueError, match=r"B must have shape \(2, 2\)"):
        se23.exp_mixed(se23.identity(), np.zeros(9), np.zeros(9), np.zeros(3))
