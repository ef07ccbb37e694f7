"""SO(2): planar rotations as 2x2 matrices; tangent = ``[omega]`` (rad), shape (1,).

The group vocabulary of :mod:`geometry.lie`. SO(2) is abelian: ``Ad = [[1]]``,
``ad = [[0]]`` and every Jacobian is ``[[1]]``. ``log`` returns the principal
angle in ``(-pi, pi]``; use :func:`from_angle`/:func:`angle` to work in angles.
"""

from __future__ import annotations

import numpy as np

from ._scalar import matrix, scalar_math, vector

DIM = 1
MATRIX_SIZE = 2


def from_angle(theta) -> np.ndarray:
    """``[[cos, -sin], [sin, cos]]`` of ``theta`` (rad)."""
    a = np.asarray(theta)
    if a.shape != ():
        raise ValueError(f"theta must be a scalar angle in rad, got shape {a.shape}")
    m = scalar_math(a)
    t = a.item() if a.dtype != object else a[()]
    c, s = m.cos(t), m.sin(t)
    return np.array([[c, -s], [s, c]])


def angle(R) -> float:
    """The principal angle (rad, in ``(-pi, pi]``) of a 2x2 rotation."""
    a = matrix(R, 2, 2, "R")
    return scalar_math(a).atan2(a[1, 0], a[0, 0])


def identity() -> np.ndarray:
    return np.eye(2)


def compose(a, b) -> np.ndarray:
    return matrix(a, 2, 2, "a") @ matrix(b, 2, 2, "b")


def inverse(R) -> np.ndarray:
    return matrix(R, 2, 2, "R").T


def exp(xi) -> np.ndarray:
    return from_angle(vector(xi, 1, "xi")[0])


def log(R) -> np.ndarray:
    return np.array([angle(R)])


def hat(xi) -> np.ndarray:
    (w,) = vector(xi, 1, "xi").tolist()
    return np.array([[0.0, -w], [w, 0.0]])


def vee(M) -> np.ndarray:
    a = matrix(M, 2, 2, "M")
    return np.array([0.5 * (a[1, 0] - a[0, 1])])


def adjoint(R) -> np.ndarray:
    matrix(R, 2, 2, "R")
    return np.ones((1, 1))


def ad(xi) -> np.ndarray:
    vector(xi, 1, "xi")
    return np.zeros((1, 1))


def act(R, p) -> np.ndarray:
    return matrix(R, 2, 2, "R") @ vector(p, 2, "p")


def left_jacobian(xi) -> np.ndarray:
    vector(xi, 1, "xi")
    return np.ones((1, 1))


right_jacobian = left_jacobian_inverse = right_jacobian_inverse = left_jacobian
