"""planning.bezier against independent truths: the Bernstein sum and numpy's power-basis polynomials.

The truths here are written from the textbook definitions: the Bezier curve is
``sum_i C(n, i) beta^i (1 - beta)^(n - i) P_i`` with ``beta = t / T`` (a polynomial identity,
so it also holds outside [0, T]), and its time derivatives are those of the same sum expanded
with ``numpy.polynomial.Polynomial`` in the variable t.
"""

import math

import numpy as np
import pytest
from numpy.polynomial import Polynomial

from planning import bezier

RNG = np.random.default_rng(20240611)


def bernstein_sum(P, T, t):
    """Truth: sum_i C(n, i) beta^i (1 - beta)^(n - i) P[:, i] for scalar t (P is d x (n + 1))."""
    n = P.shape[1] - 1
    beta = t / T
    return sum(math.comb(n, i) * beta**i * (1.0 - beta) ** (n - i) * P[:, i] for i in range(n + 1))


def power_polynomials(P, T):
    """Truth: each row of P as a numpy Polynomial in physical time t."""
    n = P.shape[1] - 1
    beta = Polynomial([0.0, 1.0 / T])
    one_minus = Polynomial([1.0, -1.0 / T])
    basis = [math.comb(n, i) * beta**i * one_minus ** (n - i) for i in range(n + 1)]
    return [sum((P[k, i] * basis[i] for i in range(n + 1)), Polynomial([0.0])) for k in range(P.shape[0])]


@pytest.mark.parametrize("degree", [0, 1, 3, 7, 9])
def test_evaluate_equals_bernstein_sum_inside_and_outside(degree):
    P = RNG.normal(size=(3, degree + 1))
    T = 2.5
    times = np.array([-0.7, 0.0, 0.3, 1.25, 2.4, 2.5, 3.1])  # outside [0, T]: no clipping
    got = bezier.evaluate(P, T, times)
    assert got.shape == (3, times.size)
    for k, t in enumerate(times):
        np.testing.assert_allclose(got[:, k], bernstein_sum(P, T, t), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(bezier.evaluate(P, T, t), bernstein_sum(P, T, t), rtol=1e-12, atol=1e-12)


def test_evaluate_shapes_and_exact_end_points():
    P = RNG.normal(size=(2, 6))
    assert bezier.evaluate(P, 1.5, 0.2).shape == (2,)
    assert bezier.evaluate(P, 1.5, np.zeros((4, 5))).shape == (2, 4, 5)
    one = bezier.evaluate(P[0], 1.5, 0.2)
    assert isinstance(one, float) and one == pytest.approx(bernstein_sum(P, 1.5, 0.2)[0], rel=1e-12)
    assert bezier.evaluate(P[0], 1.5, [0.1, 0.2]).shape == (2,)
    np.testing.assert_array_equal(bezier.evaluate(P, 1.5, 0.0), P[:, 0])
    np.testing.assert_array_equal(bezier.evaluate(P, 1.5, 1.5), P[:, -1])


@pytest.mark.parametrize("order", [0, 1, 2, 3, 4, 7])
def test_derivative_control_points_match_the_polynomial_derivative(order):
    P = RNG.normal(size=(3, 8))
    T = 1.7
    D = bezier.derivative_control_points(P, T, order)
    assert D.shape == (3, 8 - order)
    polys = power_polynomials(P, T)
    for t in (-0.2, 0.0, 0.4, 1.1, 1.7, 2.0):
        truth = np.array([p.deriv(order)(t) if order else p(t) for p in polys])
        np.testing.assert_allclose(bezier.evaluate(D, T, t), truth, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(bezier.evaluate_derivative(P, T, t, order), truth, rtol=1e-9, atol=1e-9)


def test_first_derivative_against_finite_differences():
    P = RNG.normal(size=(3, 8))
    T, h = 3.0, 1e-6
    for t in (0.3, 1.5, 2.9):
        fd = (bezier.evaluate(P, T, t + h) - bezier.evaluate(P, T, t - h)) / (2 * h)
        np.testing.assert_allclose(bezier.evaluate_derivative(P, T, t, 1), fd, rtol=1e-7, atol=1e-7)


def test_septic_control_points_reproduce_the_end_conditions():
    T = 2.3
    S = RNG.normal(size=(3, 4))
    E = RNG.normal(size=(3, 4))
    P = bezier.septic_control_points(S, E, T)
    assert P.shape == (3, 8)
    polys = power_polynomials(P, T)
    for r in range(4):
        at0 = np.array([p.deriv(r)(0.0) if r else p(0.0) for p in polys])
        atT = np.array([p.deriv(r)(T) if r else p(T) for p in polys])
        np.testing.assert_allclose(at0, S[:, r], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(atT, E[:, r], rtol=1e-9, atol=1e-9)
    # one signal as a 1-D array
    p1 = bezier.septic_control_points(S[0], E[0], T)
    np.testing.assert_allclose(p1, P[0], rtol=0, atol=0)


def test_rest_to_rest_septic_is_the_smoothstep_polynomial():
    # s(beta) = 35 b^4 - 84 b^5 + 70 b^6 - 20 b^7 (the unique septic with zero v, a, j at both ends)
    P = bezier.septic_control_points([[0.0, 0, 0, 0]], [[1.0, 0, 0, 0]], 1.0)
    np.testing.assert_allclose(P[0], [0, 0, 0, 0, 1, 1, 1, 1], atol=1e-15)
    for b in np.linspace(0, 1, 11):
        s = 35 * b**4 - 84 * b**5 + 70 * b**6 - 20 * b**7
        assert bezier.evaluate(P, 1.0, b)[0] == pytest.approx(s, abs=1e-14)


def test_cubic_control_points_reproduce_value_and_rate():
    T = 1.3
    S = RNG.normal(size=(2, 2))
    E = RNG.normal(size=(2, 2))
    P = bezier.cubic_control_points(S, E, T)
    polys = power_polynomials(P, T)
    for k, p in enumerate(polys):
        assert p(0.0) == pytest.approx(S[k, 0], abs=1e-12)
        assert p.deriv()(0.0) == pytest.approx(S[k, 1], abs=1e-12)
        assert p(T) == pytest.approx(E[k, 0], abs=1e-12)
        assert p.deriv()(T) == pytest.approx(E[k, 1], abs=1e-12)
    np.testing.assert_allclose(bezier.cubic_control_points([1.0, 0.0], [2.0, 0.0], 3.0), [1, 1, 2, 2])


def test_elevation_keeps_the_curve_and_the_basis_sums_to_one():
    P = RNG.normal(size=(3, 4))
    Q = bezier.elevate(P, 7)
    assert Q.shape == (3, 8)
    for t in (-0.5, 0.0, 0.33, 1.0, 1.4):
        np.testing.assert_allclose(bezier.evaluate(Q, 1.0, t), bernstein_sum(P, 1.0, t), atol=1e-12)
    B = bezier.bernstein_basis(7, np.linspace(0, 1, 9))
    np.testing.assert_allclose(B.sum(axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(B @ P[0, [0, 0, 0, 0, 0, 0, 0, 0]], P[0, 0], atol=1e-14)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: bezier.evaluate(np.ones((2, 3)), 0.0, 0.1), r"duration must be > 0 s, got 0\.0"),
        (lambda: bezier.evaluate(np.ones((2, 3)), -1.0, 0.1), r"duration .* got -1\.0"),
        (lambda: bezier.evaluate(np.ones((2, 3)), float("nan"), 0.1), r"duration .* got nan"),
        (lambda: bezier.evaluate(np.ones((2, 3)), "long", 0.1), r"duration must be a real number .* 'long'"),
        (lambda: bezier.evaluate(np.ones((2, 0)), 1.0, 0.1), r"control_points must hold at least one .* \(2, 0\)"),
        (lambda: bezier.evaluate(np.ones((2, 3, 1)), 1.0, 0.1), r"control_points must be 1-D or 2-D"),
        (lambda: bezier.evaluate([[1.0, np.nan]], 1.0, 0.1), r"control_points must be finite; control_points\[0, 1\] = nan"),
        (lambda: bezier.evaluate(np.ones((2, 3)), 1.0, [0.1, np.nan]), r"t must be finite; t\[1\] = nan"),
        (lambda: bezier.derivative_control_points(np.ones((2, 3)), 1.0, 3), r"order must satisfy .* \(3\), got 3"),
        (lambda: bezier.derivative_control_points(np.ones((2, 3)), 1.0, -1), r"order .* got -1"),
        (lambda: bezier.derivative_control_points(np.ones((2, 3)), 1.0, 1.0), r"order must be an integer >= 0, got 1\.0"),
        (lambda: bezier.derivative_control_points(np.ones((2, 3)), 0.0, 1), r"duration .* got 0\.0"),
        (lambda: bezier.septic_control_points(np.ones((3, 4)), np.ones((2, 4)), 1.0), r"same shape, got \(3, 4\) and \(2, 4\)"),
        (lambda: bezier.septic_control_points(np.ones((3, 3)), np.ones((3, 3)), 1.0), r"start must have shape \(4,\) or \(signals, 4\), got shape \(3, 3\)"),
        (lambda: bezier.septic_control_points(np.ones(4), np.ones(4), -2.0), r"duration .* got -2\.0"),
        (lambda: bezier.septic_control_points(np.ones(4), [1, 2, np.inf, 4], 1.0), r"end must be finite; end\[2\] = inf"),
        (lambda: bezier.cubic_control_points(np.ones(2), np.ones(3), 1.0), r"end must have shape \(2,\)"),
        (lambda: bezier.cubic_control_points(np.ones(2), np.ones(2), 0), r"duration .* got 0"),
        (lambda: bezier.elevate(np.ones((1, 5)), 3), r"target_degree must be >= degree \(4\), got 3"),
        (lambda: bezier.bernstein_basis(-1, 0.5), r"degree must be an integer >= 0, got -1"),
    ],
)
def test_bad_input_is_rejected_with_the_argument_and_value(call, match):
    with pytest.raises(ValueError, match=match):
        call()
