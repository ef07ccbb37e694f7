"""SO(3): rotations as 3x3 matrices (active, body to world), tangent = rotation vector (rad).

The group vocabulary of :mod:`geometry.lie`. Jacobians follow the standard
convention ``Exp(v + d) ~= Exp(J_l(v) d) Exp(v) ~= Exp(v) Exp(J_r(v) d)``, with
``J_r(v) = J_l(-v)`` and ``J_l(v) = R J_r(v)`` (``R = Exp(v)``, so ``Ad = R``).

``log`` goes through the quaternion (Shepperd, then ``2 atan2``), so it is
accurate over the whole range ``[0, pi]`` including the neighbourhood of pi,
where the reference's ``acos``-based DCM log was singular. It takes rotation matrices only:
``R`` is checked as :func:`geometry.rotations.matrix_to_quaternion` checks it
(:func:`geometry._scalar.rotation_matrix`: max ``|R^T R - I|`` entry within
``ROTATION_MATRIX_TOLERANCE`` = 1e-6 and ``det R > 0``, on the values of an
AutoDiffXd array), so a scaled or non-orthogonal matrix is a ``ValueError``, not a
silently wrong angle.
"""

from __future__ import annotations

import numpy as np

from . import _series as series
from . import quaternion
from ._scalar import matrix, rotation_matrix, scalar_math, vector

DIM = 3
MATRIX_SIZE = 3


def identity() -> np.ndarray:
    """The identity rotation."""
    return np.eye(3)


def compose(a, b) -> np.ndarray:
    """``a b``: apply ``b``, then ``a``."""
    return matrix(a, 3, 3, "a") @ matrix(b, 3, 3, "b")


def inverse(R) -> np.ndarray:
    """``R^T``."""
    return matrix(R, 3, 3, "R").T


def hat(v) -> np.ndarray:
    """The skew matrix ``[v]x`` with ``[v]x u = v x u``."""
    x, y, z = vector(v, 3, "v").tolist()
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def vee(M) -> np.ndarray:
    """The vector of a skew matrix (the inverse of :func:`hat`; reads the antisymmetric part)."""
    a = matrix(M, 3, 3, "M")
    (_, m12, m13), (m21, _, m23), (m31, m32, _) = a.tolist()
    return np.array([0.5 * (m32 - m23), 0.5 * (m13 - m31), 0.5 * (m21 - m12)])


def adjoint(R) -> np.ndarray:
    """``Ad(R) = R``: ``R Exp(v) = Exp(R v) R``."""
    return matrix(R, 3, 3, "R").copy()


def ad(v) -> np.ndarray:
    """The small adjoint ``ad(v) = [v]x`` (the Lie bracket ``[v, u] = v x u``)."""
    return hat(v)


def act(R, p) -> np.ndarray:
    """``R p``: rotate the point or vector ``p``."""
    return matrix(R, 3, 3, "R") @ vector(p, 3, "p")


def polynomial(v, c0, c1, c2) -> np.ndarray:
    """``c0 I + c1 [v]x + c2 [v]x^2`` for scalar coefficients (``[v]x^2 = v v^T - |v|^2 I``)."""
    x, y, z = v
    t2 = x * x + y * y + z * z
    d = c0 - c2 * t2
    cx, cy, cz = c1 * x, c1 * y, c1 * z
    xy, xz, yz = c2 * x * y, c2 * x * z, c2 * y * z
    return np.array(
        [
            [d + c2 * x * x, xy - cz, xz + cy],
            [xy + cz, d + c2 * y * y, yz - cx],
            [xz - cy, yz + cx, d + c2 * z * z],
        ]
    )


def trig(a: np.ndarray, t2):
    """``(t, sin t, cos t)`` for the closed-form branches, or Nones on the series branch."""
    if t2 < series.SERIES_T2:
        return None, None, None
    m = scalar_math(a)
    t = m.sqrt(t2)
    return t, m.sin(t), m.cos(t)


def exp(omega) -> np.ndarray:
    """Rodrigues' formula: the rotation by angle ``|omega|`` about ``omega / |omega|``."""
    a = vector(omega, 3, "omega")
    v = a.tolist()
    t2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    t, s, c = trig(a, t2)
    return polynomial(v, 1.0, series.SINC(t2, t, s, c), series.ONE_MINUS_COS(t2, t, s, c))


def log(R) -> np.ndarray:
    """The rotation vector (rad) of the rotation matrix ``R``, angle in ``[0, pi]``; ValueError for a
    matrix that is not a rotation (see the module notes for the tolerance)."""
    return quaternion.log(quaternion.from_matrix(rotation_matrix(R, "R")))


def _jacobian(omega, sign: float) -> np.ndarray:
    a = vector(omega, 3, "omega")
    v = a.tolist()
    t2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    t, s, c = trig(a, t2)
    return polynomial(v, 1.0, sign * series.ONE_MINUS_COS(t2, t, s, c), series.T_MINUS_SIN(t2, t, s, c))


def _jacobian_inverse(omega, sign: float) -> np.ndarray:
    a = vector(omega, 3, "omega")
    v = a.tolist()
    t2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    t, s, c = trig(a, t2)
    return polynomial(v, 1.0, -0.5 * sign, series.HALF_COT(t2, t, s, c))


def left_jacobian(omega) -> np.ndarray:
    """``J_l(v) = I + (1 - cos t)/t^2 [v]x + (t - sin t)/t^3 [v]x^2``."""
    return _jacobian(omega, 1.0)


def right_jacobian(omega) -> np.ndarray:
    """``J_r(v) = J_l(-v)``."""
    return _jacobian(omega, -1.0)


def left_jacobian_inverse(omega) -> np.ndarray:
    """``J_l(v)^-1 = I - [v]x / 2 + (1/t^2 - cot(t/2)/(2t)) [v]x^2`` (finite up to ``t = 2 pi``)."""
    return _jacobian_inverse(omega, 1.0)


def right_jacobian_inverse(omega) -> np.ndarray:
    """``J_r(v)^-1 = J_l(-v)^-1``."""
    return _jacobian_inverse(omega, -1.0)
