"""Analysis helpers against closed forms and finite differences."""

import numpy as np
import pytest
from scipy.linalg import solve_continuous_lyapunov

from geometry import analysis, so3
from geometry import _series as series


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-4, 0.7, 2.0, np.pi - 1e-7, np.pi])
def test_rotation_angle_and_potential(angle):
    R = so3.exp(angle * np.array([0.48, -0.6, 0.64]))
    assert analysis.rotation_angle(R) == pytest.approx(angle, abs=1e-12)
    assert analysis.attitude_potential(R) == pytest.approx(1.0 - np.cos(angle), abs=1e-15)


def test_principal_log_domain():
    assert analysis.in_principal_log_domain(so3.exp([0.0, 0.0, np.pi - 1e-3]))
    assert not analysis.in_principal_log_domain(so3.exp([0.0, 0.0, np.pi - 1e-7]))
    assert not analysis.in_principal_log_domain(so3.exp([0.0, 0.0, np.pi]))
    with pytest.raises(ValueError, match="margin must be in"):
        analysis.in_principal_log_domain(np.eye(3), margin=4.0)


def test_log_quadratic_potential_and_its_domain():
    v = np.array([0.3, -0.2, 0.4])
    P = np.diag([1.0, 2.0, 3.0])
    assert analysis.log_quadratic_potential(so3.exp(v), P) == pytest.approx(0.5 * v @ P @ v, abs=1e-15)
    assert analysis.log_quadratic_potential(so3.exp(v)) == pytest.approx(0.5 * v @ v, abs=1e-15)
    with pytest.raises(ValueError, match=r"R: the log potential needs .* got 3\.14159"):
        analysis.log_quadratic_potential(so3.exp([np.pi, 0.0, 0.0]))


def test_quadratic_form_derivative_along_a_trajectory():
    P0 = np.array([[2.0, 0.5, 0.0], [0.1, 1.0, 0.3], [0.0, 0.2, 3.0]])
    P1 = np.array([[0.1, 0.0, 0.2], [0.0, -0.3, 0.0], [0.1, 0.0, 0.4]])
    x = lambda t: np.array([np.sin(t), np.cos(2 * t), t**2])  # noqa: E731
    xd = lambda t: np.array([np.cos(t), -2 * np.sin(2 * t), 2 * t])  # noqa: E731
    V = lambda t: analysis.quadratic_form(x(t), P0 + t * P1)  # noqa: E731
    t, h = 0.7, 1e-6
    fd = (V(t + h) - V(t - h)) / (2 * h)
    assert analysis.quadratic_form_derivative(x(t), xd(t), P0 + t * P1, P1) == pytest.approx(fd, abs=1e-8)
    assert analysis.quadratic_tangent_potential(x(t), P0) == pytest.approx(0.5 * x(t) @ P0 @ x(t))


def test_contraction_residual_of_a_lyapunov_metric():
    A = np.array([[-1.0, 2.0], [0.0, -3.0]])
    M = solve_continuous_lyapunov(A.T, -np.eye(2))  # A^T M + M A = -I
    np.testing.assert_allclose(analysis.contraction_residual(A, M), -np.eye(2), atol=1e-14)
    rate = 0.2
    residual = analysis.contraction_residual(A, M, rate=rate)
    np.testing.assert_allclose(residual, -np.eye(2) + 2 * rate * M, atol=1e-14)
    with pytest.raises(ValueError, match="A must be a square matrix"):
        analysis.contraction_residual(np.zeros((2, 3)), M)
    with pytest.raises(ValueError, match=r"M must have shape \(2, 2\)"):
        analysis.contraction_residual(A, np.eye(3))


CLOSED_FORMS = {
    series.SINC: lambda t: np.sin(t) / t,
    series.ONE_MINUS_COS: lambda t: (1 - np.cos(t)) / t**2,
    series.T_MINUS_SIN: lambda t: (t - np.sin(t)) / t**3,
    series.COS_REMAINDER: lambda t: (t**2 / 2 + np.cos(t) - 1) / t**4,
    series.Q3: lambda t: (t * np.cos(t) + 2 * t - 3 * np.sin(t)) / (2 * t**5),
}


@pytest.mark.parametrize("coef", list(CLOSED_FORMS), ids=lambda c: c.name)
def test_series_branch_agrees_with_closed_form(coef):
    """The series (below the switch) against the textbook closed form; the branches meet at the switch."""
    closed = CLOSED_FORMS[coef]
    for t in (0.2, 0.35, 0.4999):
        assert coef(t * t) == pytest.approx(closed(t), rel=1e-9)
    for t in (0.5001, 1.0, 3.0):
        assert coef(t * t, t, np.sin(t), np.cos(t)) == pytest.approx(closed(t), rel=1e-14)
    t = np.sqrt(series.SERIES_T2)
    below, at = coef(t * t * (1 - 1e-15)), coef(t * t, t, np.sin(t), np.cos(t))
    assert below == pytest.approx(at, rel=1e-11)
    # C'(t)/t: the series branch against central differences, the closed form against the
    # (still convergent) series at 0.8 rad, where central differences lose 1e-7 to cancellation
    t, h = 0.3, 1e-6
    fd = (coef((t + h) ** 2) - coef((t - h) ** 2)) / (2 * h) / t
    assert coef.derivative_over_t(t * t) == pytest.approx(fd, rel=1e-7)
    t = 0.8
    assert coef.derivative_over_t(t * t, t, np.sin(t), np.cos(t)) == pytest.approx(
        2 * coef.series_derivative(t * t), rel=1e-9
    )


def test_half_cot_coefficient():
    for t in (0.01, 0.3, 0.7, 2.0, np.pi):
        exact = 1 / t**2 - 1 / (2 * t * np.tan(t / 2))
        assert series.HALF_COT(t * t, t, np.sin(t), np.cos(t)) == pytest.approx(exact, rel=1e-9)
