"""SE(2): planar poses as 3x3 homogeneous matrices; tangent ``[v_x, v_y, omega]``.

The group vocabulary of :mod:`geometry.lie`, translation first. The heading is
not wrapped by any operation except :func:`log`, which returns the principal
angle of the rotation block.
"""

from __future__ import annotations

import numpy as np

from . import _series as series
from ._scalar import matrix, scalar_math, vector

DIM = 3
MATRIX_SIZE = 3


def _coefficients(a: np.ndarray, w):
    """``(sin w / w, (1 - cos w) / w, (1 - cos w)/w^2, (w - sin w)/w^2)`` for signed ``w``."""
    t2 = w * w
    if t2 < series.SERIES_T2:
        s = c = None
    else:
        m = scalar_math(a)
        s, c = m.sin(w), m.cos(w)
    A = series.ONE_MINUS_COS(t2, w, s, c)
    return series.SINC(t2, w, s, c), w * A, A, w * series.T_MINUS_SIN(t2, w, s, c)


def _pose(c, s, x, y) -> np.ndarray:
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def identity() -> np.ndarray:
    return np.eye(3)


def compose(a, b) -> np.ndarray:
    return matrix(a, 3, 3, "a") @ matrix(b, 3, 3, "b")


def inverse(X) -> np.ndarray:
    (c, _, x), (s, _, y), _ = matrix(X, 3, 3, "X").tolist()
    return _pose(c, -s, -(c * x + s * y), -(-s * x + c * y))


def exp(xi) -> np.ndarray:
    a = vector(xi, 3, "xi")
    vx, vy, w = a.tolist()
    sinc, b, _, _ = _coefficients(a, w)
    m = scalar_math(a)
    return _pose(m.cos(w), m.sin(w), sinc * vx - b * vy, b * vx + sinc * vy)


def log(X) -> np.ndarray:
    a = matrix(X, 3, 3, "X")
    (c, _, x), (s, _, y), _ = a.tolist()
    w = scalar_math(a).atan2(s, c)
    sinc, b, _, _ = _coefficients(a, w)
    d = sinc * sinc + b * b
    return np.array([(sinc * x + b * y) / d, (-b * x + sinc * y) / d, w])


def hat(xi) -> np.ndarray:
    vx, vy, w = vector(xi, 3, "xi").tolist()
    return np.array([[0.0, -w, vx], [w, 0.0, vy], [0.0, 0.0, 0.0]])


def vee(M) -> np.ndarray:
    a = matrix(M, 3, 3, "M")
    return np.array([a[0, 2], a[1, 2], 0.5 * (a[1, 0] - a[0, 1])])


def adjoint(X) -> np.ndarray:
    (c, _, x), (s, _, y), _ = matrix(X, 3, 3, "X").tolist()
    return np.array([[c, -s, y], [s, c, -x], [0.0, 0.0, 1.0]])


def ad(xi) -> np.ndarray:
    vx, vy, w = vector(xi, 3, "xi").tolist()
    return np.array([[0.0, -w, vy], [w, 0.0, -vx], [0.0, 0.0, 0.0]])


def act(X, p) -> np.ndarray:
    a = matrix(X, 3, 3, "X")
    return a[:2, :2] @ vector(p, 2, "p") + a[:2, 2]


def _left_jacobian_blocks(xi):
    a = vector(xi, 3, "xi")
    r1, r2, w = a.tolist()
    sinc, b, A, wB = _coefficients(a, w)
    return sinc, b, (r1 * wB + r2 * A, -r1 * A + r2 * wB)


def left_jacobian(xi) -> np.ndarray:
    sinc, b, (j1, j2) = _left_jacobian_blocks(xi)
    return np.array([[sinc, -b, j1], [b, sinc, j2], [0.0, 0.0, 1.0]])


def left_jacobian_inverse(xi) -> np.ndarray:
    sinc, b, (j1, j2) = _left_jacobian_blocks(xi)
    d = sinc * sinc + b * b
    i11, i12 = sinc / d, b / d
    return np.array(
        [[i11, i12, -(i11 * j1 + i12 * j2)], [-i12, i11, -(-i12 * j1 + i11 * j2)], [0.0, 0.0, 1.0]]
    )


def right_jacobian(xi) -> np.ndarray:
    """``J_r(xi) = J_l(-xi)``."""
    return left_jacobian(-vector(xi, 3, "xi"))


def right_jacobian_inverse(xi) -> np.ndarray:
    """``J_r(xi)^-1 = J_l(-xi)^-1``."""
    return left_jacobian_inverse(-vector(xi, 3, "xi"))
