"""Certificate quantities for stability and contraction analysis.

These produce numbers for Lyapunov and contraction certificates; chart validity
is part of each function's contract: a log-based potential raises outside the
principal-log domain instead of returning a value on the cut locus.
"""

from __future__ import annotations

import math

import numpy as np

from . import so3
from ._scalar import matrix, scalar_math, value_of, vector
from .linalg import symmetrize

PRINCIPAL_LOG_MARGIN = 1e-6
"""Default distance (rad) from the cut locus at pi that counts as outside the principal-log domain."""


def attitude_potential(R) -> float:
    """``(3 - tr R) / 2 = 1 - cos(angle)``: in ``[0, 2]``, independent of coordinates."""
    a = matrix(R, 3, 3, "R")
    return 0.5 * (3.0 - (a[0, 0] + a[1, 1] + a[2, 2]))


def rotation_angle(R) -> float:
    """The rotation angle (rad, in ``[0, pi]``) of ``R``.

    ``atan2(sin, cos)`` of the antisymmetric and symmetric parts, accurate near 0
    and near pi (the reference's ``acos`` of the trace loses half the digits at both ends).
    """
    a = matrix(R, 3, 3, "R")
    x, y, z = so3.vee(a).tolist()
    c = 0.5 * (a[0, 0] + a[1, 1] + a[2, 2] - 1.0)
    return scalar_math(a).atan2(scalar_math(a).sqrt(x * x + y * y + z * z), c)


def in_principal_log_domain(R, margin: float = PRINCIPAL_LOG_MARGIN) -> bool:
    """True when ``R``'s angle is below ``pi - margin`` (where ``Log`` is smooth and unique)."""
    if not 0.0 <= margin < math.pi:
        raise ValueError(f"margin must be in [0, pi) rad, got {margin}")
    return value_of(rotation_angle(R)) < math.pi - margin


def quadratic_form(x, P):
    """``x^T sym(P) x``."""
    a, M = _vector_and_square(x, P, "x", "P")
    return a @ symmetrize(M) @ a


def quadratic_form_derivative(x, x_dot, P, P_dot=None):
    """``d/dt (x^T sym(P) x) = 2 x_dot^T sym(P) x + x^T sym(P_dot) x`` (``P_dot`` defaults to 0)."""
    a, M = _vector_and_square(x, P, "x", "P")
    b = vector(x_dot, a.shape[0], "x_dot")
    out = 2.0 * (b @ symmetrize(M) @ a)
    if P_dot is not None:
        out = out + quadratic_form(a, P_dot)
    return out


def quadratic_tangent_potential(xi, P):
    """``xi^T sym(P) xi / 2`` for a tangent vector ``xi``."""
    return 0.5 * quadratic_form(xi, P)


def log_quadratic_potential(R, metric=None):
    """``Log(R)^T sym(metric) Log(R) / 2`` (metric defaults to I); ValueError outside the principal-log domain."""
    if not in_principal_log_domain(R):
        raise ValueError(
            f"R: the log potential needs a rotation angle below pi - {PRINCIPAL_LOG_MARGIN:g} rad, "
            f"got {value_of(rotation_angle(R)):.9f} rad"
        )
    return quadratic_tangent_potential(so3.log(R), np.eye(3) if metric is None else metric)


def contraction_residual(A, M, M_dot=None, rate: float = 0.0) -> np.ndarray:
    """``sym(M_dot + A^T M + M A + 2 rate M)``.

    The metric ``M`` certifies contraction of ``x_dot = A x`` at ``rate`` when this
    residual is negative semidefinite (the sign check is the caller's).
    """
    a = np.asarray(A)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"A must be a square matrix, got shape {a.shape}")
    n = a.shape[0]
    m = matrix(M, n, n, "M")
    out = a.T @ m + m @ a + 2.0 * rate * m
    if M_dot is not None:
        out = out + matrix(M_dot, n, n, "M_dot")
    return symmetrize(out)


def _vector_and_square(x, P, xname: str, pname: str):
    a = np.asarray(x)
    if a.ndim != 1:
        raise ValueError(f"{xname} must be a vector, got shape {a.shape}")
    return a, matrix(P, a.shape[0], a.shape[0], pname)
