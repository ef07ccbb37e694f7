"""Power-basis polynomials: evaluation, two-point Hermite interpolation, derivative costs.

A polynomial is its coefficient vector ``c = (c0, c1, ...)`` in increasing powers,
``p(x) = sum_i c_i x**i``. The abscissa ``x`` is **physical** (in the planners, the
nominal path distance in m along one Dubins segment), never a normalised phase, so
the ``k``-th derivative is per ``m**k``.

Functions (the reference is CogniPilot/modelica_models ``Polynomials``):

- :func:`falling_factorial` ``n (n-1) ... (n-k+1)`` (1 for ``k = 0``); :func:`derivative_factors` those
  factors for the coefficients of a ``k``-th derivative.
- :func:`evaluate_derivative` ``p^(k)(x)`` by Horner's rule, vectorised over ``x``.
- :func:`hermite_coefficients` the minimum-degree (``2m - 1``) polynomial matching value
  and ``m - 1`` derivatives at ``x = 0`` and ``x = L``; :func:`hermite_coefficient_map`
  the inverse constraint matrix ``M`` with ``c = M [start; end]``.
- :func:`derivative_cost_matrix` ``Q`` with ``c^T Q c = integral_0^L (p^(k))^2 dx``.

Acceptance. The reference solves the ``2m x 2m`` constraint system ``A c = b`` by Gaussian
elimination with an *absolute* pivot tolerance of 1e-12 and reports ``accepted = False``
(with zero coefficients) when a pivot falls below it. For ``L > 0`` the system is never
singular: ``A`` factors as ``A = S_b A_1 S_c`` with the ``L``-free unit-interval matrix
``A_1`` (``det A_1 != 0``), ``S_c = diag(L**i)`` and ``S_b = diag(L**-j)``, so
``det A = det A_1 * L**(m*m)``. The reference's rejections are therefore a scaling artefact
of its absolute tolerance: for ``m = 4`` its smallest pivot is about ``L**4 / 20000``,
so it rejects every ``L`` below about 0.012 m (for ``m = 2``, below about 1e-4 m). Here
the solve is done in the scaled form (``A_1`` is inverted once per ``m`` with LAPACK and
cached), which is exact to rounding for every ``L > 0``; ``accepted`` is False only when the result is not finite (``L``
so large or so small that ``L**(2m-1)`` leaves the float range), and the coefficients are
then zeros, as in the reference. ``A_1`` itself grows ill-conditioned with ``m``
(condition number about 5e4 for ``m = 4``, the septic used by the planners, and 2e13
for ``m = 8``), which bounds the attainable accuracy for large ``m``.
"""

from __future__ import annotations

import math
import numbers
from functools import lru_cache
from typing import NamedTuple

import numpy as np
import scipy.linalg

from geometry import checks

__all__ = [
    "HermiteFit",
    "HermiteMap",
    "falling_factorial",
    "derivative_factors",
    "evaluate_derivative",
    "hermite_coefficients",
    "hermite_coefficient_map",
    "derivative_cost_matrix",
]


class HermiteFit(NamedTuple):
    """Result of :func:`hermite_coefficients`."""

    coefficients: np.ndarray
    """``(2m,)`` power-basis coefficients (zeros when not accepted)."""
    accepted: bool


class HermiteMap(NamedTuple):
    """Result of :func:`hermite_coefficient_map`."""

    matrix: np.ndarray
    """``(2m, 2m)`` inverse constraint matrix ``M``: ``c = M @ concatenate([start, end])``."""
    accepted: bool


# --- validation -------------------------------------------------------------------------


def _count(name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    v = int(value)
    if v < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return v


def _vector(name: str, value) -> np.ndarray:
    # Not checks.finite_array: this casts anything numpy can (naming the argument for ragged
    # input) and its finiteness message shows the value as given (e.g. None, not nan).
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a 1-D sequence of real numbers, got {value!r}") from None
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return a


# --- basics -------------------------------------------------------------------------------


def falling_factorial(n, k: int):
    """``n (n - 1) ... (n - k + 1)``; 1 for ``k = 0``.

    ``n`` may be an integer (exact integer result) or an array (float result, elementwise).
    For an integer ``0 <= n < k`` the product contains 0, so it is 0 (the derivative
    ``d^k/dx^k x^n`` vanishes).
    """
    k = _count("k", k, 0)
    if isinstance(n, numbers.Integral) and not isinstance(n, bool):
        result = 1
        for j in range(k):
            result *= int(n) - j
        return result
    a = np.asarray(n, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"n must be finite, got {n!r}")
    result = np.ones_like(a)
    for j in range(k):
        result = result * (a - j)
    return result


@lru_cache(maxsize=None)
def derivative_factors(n: int, k: int) -> np.ndarray:
    """``ff(i, k)`` for ``i = k .. n-1`` (read-only, cached): the factors that turn the coefficients ``c_k ..
    c_{n-1}`` of a polynomial with ``n`` coefficients into those of its ``k``-th derivative (empty for
    ``k >= n``)."""
    n, k = _count("n", n, 0), _count("k", k, 0)
    f = np.array([float(falling_factorial(i, k)) for i in range(k, n)])
    f.setflags(write=False)
    return f


def derivative_coefficients(c, k: int = 0) -> np.ndarray:
    """Power-basis coefficients of ``p^(k)``: ``(c_i ff(i, k))_{i >= k}`` (``[0.]`` if ``k >= len(c)``)."""
    coeffs = _vector("c", c)
    k = _count("k", k, 0)
    if k >= coeffs.size:
        return np.zeros(1)
    return coeffs[k:] * derivative_factors(coeffs.size, k)


def evaluate_derivative(c, x, k: int = 0):
    """``p^(k)(x) = sum_{i >= k} c_i ff(i, k) x**(i - k)``, by Horner's rule.

    ``c``: power-basis coefficients (units of ``p`` per ``x**i``); ``x``: abscissa (a float
    or an array of any shape, same unit as the polynomial's, e.g. m); ``k >= 0``: derivative
    order. Returns a float for a scalar ``x``, otherwise an array shaped like ``x``.
    """
    d = derivative_coefficients(c, k)
    xs = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(xs)):
        raise ValueError(f"x must be finite, got {x!r}")
    result = np.full(xs.shape, d[-1])
    for coefficient in d[-2::-1]:
        result = result * xs + coefficient
    return float(result) if result.ndim == 0 else result


# --- Hermite interpolation ----------------------------------------------------------------


def _unit_constraint_matrix(m: int) -> np.ndarray:
    """The reference's constraint matrix ``A`` at ``L = 1`` (rows: derivatives 0..m-1 at 0, then at 1)."""
    n = 2 * m
    A = np.zeros((n, n))
    for j in range(m):
        A[j, j] = math.factorial(j)
        for i in range(j, n):
            A[m + j, i] = falling_factorial(i, j)
    return A


@lru_cache(maxsize=None)
def _unit_inverse(m: int) -> np.ndarray:
    """``A_1^-1`` for the unit interval, by LAPACK (``A_1`` is nonsingular for every ``m >= 1``)."""
    M = scipy.linalg.solve(_unit_constraint_matrix(m), np.eye(2 * m))
    M.setflags(write=False)
    return M


@lru_cache(maxsize=None)
def _exponents(m: int) -> tuple[np.ndarray, np.ndarray]:
    """``(-(0 .. 2m-1), (0 .. m-1) twice)`` as floats (read-only): the exponents of :func:`_scales`."""
    out = (-np.arange(2 * m, dtype=float), np.tile(np.arange(m, dtype=float), 2))
    for a in out:
        a.setflags(write=False)
    return out


def _scales(m: int, L: float) -> tuple[np.ndarray, np.ndarray]:
    """``(1 / L**i for i < 2m, L**j for the 2m boundary rows)`` of the scaled form."""
    inverse, boundary = _exponents(m)
    with np.errstate(over="ignore", under="ignore", divide="ignore", invalid="ignore"):
        return L ** inverse, L ** boundary


def hermite_coefficient_map(m: int, length) -> HermiteMap:
    """The inverse ``M = A^-1`` of the two-point Hermite constraint matrix over ``[0, length]``.

    ``m >= 1`` conditions per end (value and ``m - 1`` derivatives), ``length > 0`` (m).
    ``c = M @ [start; end]`` is then the degree ``2m - 1`` interpolant. Computed as
    ``diag(L**-i) A_1^-1 diag(L**j)`` (see the module docstring), so it is accepted for
    every finite ``length > 0`` unless the scaled entries overflow.
    """
    m = _count("m", m, 1)
    L = checks.positive("length", length, "m")
    inverse_powers, row_scale = _scales(m, L)
    with np.errstate(over="ignore", invalid="ignore"):
        M = inverse_powers[:, None] * _unit_inverse(m) * row_scale[None, :]
    if not np.all(np.isfinite(M)):
        return HermiteMap(np.zeros((2 * m, 2 * m)), False)
    return HermiteMap(M, True)


def hermite_coefficients(start, end, length) -> HermiteFit:
    """The minimum-degree polynomial with the given derivatives at ``x = 0`` and ``x = length``.

    ``start`` and ``end`` are ``(p, p', ..., p^(m-1))`` at ``0`` and at ``length`` (m > 0);
    both must have the same ``m >= 1`` entries. Returns ``(c, accepted)`` with ``2m``
    coefficients; ``accepted`` is False (and ``c`` zeros) only when the scaled solve
    overflows (see the module docstring: a nonsingular system for every ``length > 0``).
    """
    a = _vector("start", start)
    b = _vector("end", end)
    if a.size != b.size:
        raise ValueError(f"start and end must have the same number of conditions, got {a.size} and {b.size}")
    L = checks.positive("length", length, "m")
    m = a.size
    inverse_powers, row_scale = _scales(m, L)
    with np.errstate(over="ignore", invalid="ignore"):
        c = inverse_powers * (_unit_inverse(m) @ (row_scale * np.concatenate([a, b])))
    if not np.all(np.isfinite(c)):
        return HermiteFit(np.zeros(2 * m), False)
    return HermiteFit(c, True)


# --- costs --------------------------------------------------------------------------------


def derivative_cost_matrix(n: int, k: int, length) -> np.ndarray:
    """``Q`` (``n x n``) with ``c^T Q c = integral_0^length (p^(k)(x))**2 dx`` for ``n`` coefficients.

    ``Q[p, q] = ff(p, k) ff(q, k) L**e / e`` with ``e = p + q - 2k + 1`` for ``p, q >= k``,
    zero elsewhere. Units: ``[p]**2 m**(1 - 2k)`` per unit coefficient product.
    """
    n = _count("n", n, 1)
    k = _count("k", k, 0)
    L = checks.positive("length", length, "m")
    Q = np.zeros((n, n))
    if k >= n:
        return Q
    i = np.arange(k, n)
    f = derivative_factors(n, k)
    e = (i[:, None] + i[None, :] - 2 * k + 1).astype(float)
    Q[k:, k:] = f[:, None] * f[None, :] * L**e / e
    return Q
