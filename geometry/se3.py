"""SE(3): rigid poses as 4x4 homogeneous matrices ``[[R, p], [0, 1]]``; tangent ``[rho, omega]``.

The group vocabulary of :mod:`geometry.lie` (translation first, rotation last):
``Exp([rho, omega]) = [[Exp(omega), J_l(omega) rho], [0, 1]]``,
``Ad = [[R, [p]x R], [0, R]]``, ``J_l = [[J_l(omega), Q(rho, omega)], [0, J_l(omega)]]``
with Barfoot's ``Q`` (:func:`left_q`). :func:`over` builds the same group over any
rotation representation of :mod:`geometry.rotations`.
"""

from __future__ import annotations

import numpy as np

from . import _sek3, so3
from ._scalar import matrix, vector

DIM = 6
MATRIX_SIZE = 4


def from_parts(R, p) -> np.ndarray:
    """``[[R, p], [0, 1]]`` from a rotation and a position (m)."""
    T = np.zeros((4, 4), dtype=object if (np.asarray(R).dtype == object or np.asarray(p).dtype == object) else float)
    T[:3, :3] = matrix(R, 3, 3, "R")
    T[:3, 3] = vector(p, 3, "p")
    T[3, 3] = 1.0
    return T


def parts(T):
    """``(R, p)`` of a pose matrix."""
    a = matrix(T, 4, 4, "T")
    return a[:3, :3], a[:3, 3]


def _pack(R, ts):
    return from_parts(R, ts[0])


def _unpack(T):
    R, p = parts(T)
    return R, [p]


def identity() -> np.ndarray:
    return np.eye(4)


def compose(a, b) -> np.ndarray:
    return matrix(a, 4, 4, "a") @ matrix(b, 4, 4, "b")


def inverse(T) -> np.ndarray:
    R, p = parts(T)
    return from_parts(R.T, -(R.T @ p))


def exp(xi) -> np.ndarray:
    """``Exp([rho, omega])`` as a 4x4 matrix."""
    R, (p,) = _sek3.exp_parts(xi, 1)
    return from_parts(R, p)


def log(T) -> np.ndarray:
    """The tangent ``[rho, omega]`` (6,) of a pose."""
    R, p = parts(T)
    return _sek3.log_parts(R, [p])


def hat(xi) -> np.ndarray:
    (rho,), omega = _sek3.split(xi, 1)
    M = from_parts(so3.hat(omega), rho)
    M[3, 3] = 0.0
    return M


def vee(M) -> np.ndarray:
    a = matrix(M, 4, 4, "M")
    return np.concatenate([a[:3, 3], so3.vee(a[:3, :3])])


def adjoint(T) -> np.ndarray:
    R, p = parts(T)
    return _sek3.adjoint(R, [p])


def ad(xi) -> np.ndarray:
    return _sek3.ad(xi, 1)


def act(T, p) -> np.ndarray:
    """``R p + t``: the pose acting on a point (m)."""
    R, t = parts(T)
    return R @ vector(p, 3, "p") + t


def left_q(rho, omega) -> np.ndarray:
    """Barfoot's ``Q(rho, omega)``: the coupling block of the left Jacobian."""
    return _sek3.q_matrix(vector(rho, 3, "rho"), omega)


def left_jacobian(xi) -> np.ndarray:
    return _sek3.left_jacobian(xi, 1)


def left_jacobian_inverse(xi) -> np.ndarray:
    return _sek3.left_jacobian_inverse(xi, 1)


def right_jacobian(xi) -> np.ndarray:
    """``J_r(xi) = J_l(-xi)``."""
    return _sek3.left_jacobian(-vector(xi, 6, "xi"), 1)


def right_jacobian_inverse(xi) -> np.ndarray:
    """``J_r(xi)^-1 = J_l(-xi)^-1``."""
    return _sek3.left_jacobian_inverse(-vector(xi, 6, "xi"), 1)


def over(rotation) -> _sek3.OverRotation:
    """SE(3) with elements ``(position, rotation)``, the rotation in ``rotation``'s representation."""
    return _sek3.OverRotation(rotation, 1, _pack, _unpack)
