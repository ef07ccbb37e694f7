"""Small dense linear algebra for filters and certificates (dimension-generic, float).

Inverses are done as solves. :func:`solve_spd` fails closed: an input that is
not symmetric positive definite to working precision gives ``ok = False`` and a
zero solution, never a silently wrong one.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import LinAlgError, cho_solve, cholesky


_EPS = float(np.finfo(float).eps)


def _square(A, name: str) -> np.ndarray:
    a = np.asarray(A, dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] == 0:
        raise ValueError(f"{name} must be a non-empty square matrix, got shape {a.shape}")
    return a


def symmetrize(A) -> np.ndarray:
    """``(A + A^T) / 2`` of a square matrix (also for object arrays of AutoDiffXd)."""
    a = np.asarray(A)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"A must be a square matrix, got shape {a.shape}")
    return 0.5 * (a + a.T)


def solve_spd(A, B, relative_tolerance: float = 0.0):
    """``(X, ok)`` with ``sym(A) X = B`` by Cholesky.

    A pivot ``L_ii^2`` at or below ``max(relative_tolerance, n eps) max_i |A_ii|``
    rejects the matrix (``ok = False``, ``X = 0``): ``eps`` is the float64 machine
    epsilon, so the default tolerance follows the working precision. A non-finite ``A`` or
    ``B`` is rejected the same way (checked once here, so LAPACK is called without
    SciPy's per-call finiteness checks: this runs on every filter correction).
    """
    a = symmetrize(_square(A, "A"))
    n = a.shape[0]
    b = np.asarray(B, dtype=float)
    if b.shape[:1] != (n,):
        raise ValueError(f"B must have {n} rows to match A, got shape {b.shape}")
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        return np.zeros_like(b), False
    threshold = max(relative_tolerance, n * _EPS) * max(float(np.max(np.abs(np.diag(a)))), 1e-30)
    try:
        L = cholesky(a, lower=True, check_finite=False)
    except LinAlgError:
        return np.zeros_like(b), False
    if not np.all(np.diag(L) ** 2 > threshold):
        return np.zeros_like(b), False
    return cho_solve((L, True), b, check_finite=False), True


def transform_covariance(T, P) -> np.ndarray:
    """``T P T^T``."""
    t = np.asarray(T)
    return t @ np.asarray(P) @ t.T


def joseph_update(F, P, K, R) -> np.ndarray:
    """The Joseph-form covariance update ``F P F^T + K R K^T`` with ``F = I - K H``."""
    k = np.asarray(K)
    return transform_covariance(F, P) + k @ np.asarray(R) @ k.T
