"""Power-basis polynomials: PlanningTests case 10, the documented example, costs against quadrature.

Truths: numpy's own ``Polynomial.deriv`` (an independent evaluator), ``math.perm``, the
constraint matrix written out from planning.md §2, and ``scipy.integrate.quad``.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from planning import polynomials as poly

TOL = 2e-9  # PlanningTests' tol


def numpy_derivative(c, x, k):
    """p^(k)(x) by numpy's Polynomial class (independent of planning.polynomials)."""
    return np.polynomial.Polynomial(c).deriv(k)(x)


def spec_constraint_matrix(m, L):
    """planning.md §2: A[j, i] = ff(i, j) 0^(i-j), A[m + j, i] = ff(i, j) L^(i-j), with 0^0 = 1."""
    n = 2 * m
    A = np.zeros((n, n))
    for j in range(m):
        for i in range(j, n):
            A[j, i] = math.perm(i, j) * (1.0 if i == j else 0.0)
            A[m + j, i] = math.perm(i, j) * L ** (i - j)
    return A


def test_falling_factorial_matches_perm():
    for n in range(9):
        for k in range(9):
            assert poly.falling_factorial(n, k) == math.perm(n, k)
    assert poly.falling_factorial(7, 0) == 1
    np.testing.assert_array_equal(poly.falling_factorial(np.array([2.5, 4.0]), 2), [2.5 * 1.5, 12.0])


def test_derivative_factors_are_the_falling_factorials_numpy_differentiates_with():
    c = np.random.default_rng(3).normal(size=8)
    for k in range(10):
        f = poly.derivative_factors(8, k)
        assert f.tolist() == [float(math.perm(i, k)) for i in range(k, 8)] and not f.flags.writeable
        if k < 8:  # numpy's own derivative of the same coefficients (its repeated products round apart)
            np.testing.assert_allclose(c[k:] * f, np.polynomial.polynomial.polyder(c, k), rtol=1e-14, atol=0)
    with pytest.raises(ValueError, match="n must be an integer >= 0, got -1"):
        poly.derivative_factors(-1, 2)
    with pytest.raises(ValueError, match="k must be an integer >= 0, got 1.5"):
        poly.derivative_factors(4, 1.5)


def test_evaluate_derivative_against_numpy_vectorised():
    rng = np.random.default_rng(1)
    c = rng.normal(size=8)
    x = np.linspace(-1.5, 2.5, 37).reshape(37, 1) * np.ones((1, 2))
    for k in range(10):
        got = poly.evaluate_derivative(c, x, k)
        assert got.shape == x.shape
        np.testing.assert_allclose(got, numpy_derivative(c, x, k), rtol=1e-13, atol=1e-11)
    assert isinstance(poly.evaluate_derivative(c, 0.3, 2), float)
    assert poly.evaluate_derivative(c, 0.3, 8) == 0.0


def test_case10_hermite():
    start, end, L = (1.0, -0.5, 0.25), (2.0, 0.75, -0.1), 1.7
    c, accepted = poly.hermite_coefficients(start, end, L)
    assert accepted
    assert c.shape == (6,)
    for j in range(3):
        assert abs(numpy_derivative(c, 0.0, j) - start[j]) < TOL
        assert abs(numpy_derivative(c, L, j) - end[j]) < TOL
    np.testing.assert_allclose(c, [1.0, -0.5, 0.125, 1.785416, -1.377169, 0.297160], atol=1e-6)


def test_documented_cubic_example():
    c, accepted = poly.hermite_coefficients((0.0, 0.0), (1.0, 0.0), 2.0)
    assert accepted
    assert abs(poly.evaluate_derivative(c, 1.0) - 0.5) < 1e-15


def term_scale(c, x, j):
    """sum_i |c_i ff(i, j) x^(i-j)|: the size of the terms whose sum is p^(j)(x) (a rounding scale)."""
    return sum(abs(c[i]) * math.perm(i, j) * abs(x) ** (i - j) for i in range(j, len(c)))


@pytest.mark.parametrize("L", [1e-4, 1e-2, 0.37, 1.0, 12.5, 1e3])
def test_septic_hermite_matches_all_conditions(L):
    # L = 1e-4 and 1e-2 are below the reference's absolute pivot tolerance (it would reject);
    # the scaled solve matches every condition to relative rounding of the terms.
    rng = np.random.default_rng(7)
    start, end = rng.normal(size=4), rng.normal(size=4)
    c, accepted = poly.hermite_coefficients(start, end, L)
    assert accepted
    for j in range(4):
        for x, want in ((0.0, start[j]), (L, end[j])):
            got = numpy_derivative(c, x, j)
            assert abs(got - want) <= 1e-13 * term_scale(c, x, j) + 1e-13 * abs(want)


@pytest.mark.parametrize("m,L", [(1, 2.0), (2, 0.5), (3, 1.7), (4, 3.4), (4, 0.05)])
def test_coefficient_map_inverts_the_spec_matrix(m, L):
    M, accepted = poly.hermite_coefficient_map(m, L)
    assert accepted
    A = spec_constraint_matrix(m, L)
    # M A = I to rounding, relative to the magnitudes |M| |A| that each entry sums
    assert np.all(np.abs(M @ A - np.eye(2 * m)) <= 1e-12 * (np.abs(M) @ np.abs(A)))
    b = np.arange(1.0, 2 * m + 1)
    np.testing.assert_allclose(M @ b, poly.hermite_coefficients(b[:m], b[m:], L).coefficients, rtol=1e-12, atol=1e-12)


def test_rejection_only_when_the_scaled_solve_overflows():
    c, accepted = poly.hermite_coefficients((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), 1e300)
    assert not accepted and np.all(c == 0.0)
    M, accepted = poly.hermite_coefficient_map(4, 1e300)
    assert not accepted and np.all(M == 0.0)


@pytest.mark.parametrize("k", [0, 1, 2, 3, 8])
def test_derivative_cost_matrix_against_quadrature(k):
    n, L = 8, 1.7
    Q = poly.derivative_cost_matrix(n, k, L)
    assert Q.shape == (n, n)
    np.testing.assert_array_equal(Q, Q.T)
    rng = np.random.default_rng(k)
    for _ in range(3):
        c = rng.normal(size=n)
        truth, _ = quad(lambda x: numpy_derivative(c, x, k) ** 2, 0.0, L, epsabs=1e-13, epsrel=1e-13)
        assert abs(c @ Q @ c - truth) <= 1e-10 * max(1.0, truth)
    assert np.min(np.linalg.eigvalsh(Q)) >= -1e-9 * max(1.0, np.max(np.abs(Q)))


def test_bad_input():
    with pytest.raises(ValueError, match=r"length must be > 0 m, got 0\.0"):
        poly.hermite_coefficients((0.0,), (1.0,), 0.0)
    with pytest.raises(ValueError, match=r"length must be > 0 m, got -1\.0"):
        poly.hermite_coefficients((0.0,), (1.0,), -1.0)
    with pytest.raises(ValueError, match="length"):
        poly.hermite_coefficients((0.0,), (1.0,), float("nan"))
    with pytest.raises(ValueError, match="start and end must have the same number"):
        poly.hermite_coefficients((0.0, 1.0), (1.0,), 1.0)
    with pytest.raises(ValueError, match="start must be finite"):
        poly.hermite_coefficients((float("nan"),), (1.0,), 1.0)
    with pytest.raises(ValueError, match="end must be a non-empty"):
        poly.hermite_coefficients((1.0,), (), 1.0)
    with pytest.raises(ValueError, match=r"length must be > 0 m, got -3\.0"):
        poly.hermite_coefficient_map(2, -3.0)
    with pytest.raises(ValueError, match="m must be an integer >= 1"):
        poly.hermite_coefficient_map(0, 1.0)
    with pytest.raises(ValueError, match="m must be an integer"):
        poly.hermite_coefficient_map(2.5, 1.0)
    with pytest.raises(ValueError, match=r"length must be > 0 m, got 0\.0"):
        poly.derivative_cost_matrix(8, 1, 0.0)
    with pytest.raises(ValueError, match="k must be an integer >= 0"):
        poly.derivative_cost_matrix(8, -1, 1.0)
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        poly.derivative_cost_matrix(0, 1, 1.0)
    with pytest.raises(ValueError, match="k must be an integer >= 0"):
        poly.evaluate_derivative([1.0, 2.0], 0.5, -1)
    with pytest.raises(ValueError, match="x must be finite"):
        poly.evaluate_derivative([1.0, 2.0], [0.5, float("nan")])
    with pytest.raises(ValueError, match="c must be a non-empty"):
        poly.evaluate_derivative([], 0.5)
    with pytest.raises(ValueError, match="k must be an integer >= 0"):
        poly.falling_factorial(3, -2)
