"""SE_2(3): extended poses (attitude, velocity, position) and the mixed exponential of inertial navigation.

Elements are 5x5 matrices ``[[R, v, p], [0, 1, 0], [0, 0, 1]]`` (column 4 the
velocity in m/s, column 5 the position in m, both world frame; ``R`` body to
world); tangents are ``[rho_p, rho_v, omega]`` (9,). The group vocabulary of
:mod:`geometry.lie`; :func:`over` builds the group over any rotation
representation.

The mixed exponential
---------------------
Strapdown propagation over a step ``dt`` with inputs held is exact on SE_2(3):
``X1 = L Psi(X0) Rb`` where ``Psi`` is the flow automorphism
``(R, [v | p]) -> (R, [v | p] (I + B))`` with the square-zero ``B = [[0, dt], [0, 0]]``
(so ``p <- p + v dt``), ``Rb = Gamma(l, B)`` is the body increment composed on
the right and ``L = Psi(Gamma(r, -B))`` the world increment composed on the
left. ``Gamma(xi, B) = (Exp(omega), N(xi, B))`` with

``N = A (I + B/2) + [omega]x A (C1 I + C2 B) + [omega]x^2 A (C2 I + C3 B)``,
``A = [rho_v | rho_p]``, ``C1 = (1 - cos t)/t^2``, ``C2 = (t - sin t)/t^3``,
``C3 = (t^2/2 + cos t - 1)/t^4``. With ``B = 0``, ``Gamma = Exp``. For the held
IMU inputs, ``l = [0, f dt, omega dt]`` and ``r = [0, g dt, 0]``.

The reference switched these coefficients to a two-term series at ``t = 0.1``
(a jump of about 1e-7 there); here the series is exact to 1e-19 and the closed
form is used only above 0.5 rad, so the map and its Jacobians are smooth.
"""

from __future__ import annotations

import numpy as np

from . import _series as series
from . import _sek3, so3
from ._scalar import matrix, value_of, values, vector

DIM = 9
MATRIX_SIZE = 5


def from_parts(R, p, v) -> np.ndarray:
    """The 5x5 element from attitude ``R``, position ``p`` (m) and velocity ``v`` (m/s)."""
    R, p, v = matrix(R, 3, 3, "R"), vector(p, 3, "p"), vector(v, 3, "v")
    obj = any(a.dtype == object for a in (R, p, v))
    X = np.zeros((5, 5), dtype=object if obj else float)
    X[:3, :3] = R
    X[:3, 3] = v
    X[:3, 4] = p
    X[3, 3] = X[4, 4] = 1.0
    return X


def parts(X):
    """``(R, p, v)`` of an element."""
    a = matrix(X, 5, 5, "X")
    return a[:3, :3], a[:3, 4], a[:3, 3]


def _pack(R, ts):
    return from_parts(R, ts[0], ts[1])


def _unpack(X):
    R, p, v = parts(X)
    return R, [p, v]


def identity() -> np.ndarray:
    return np.eye(5)


def compose(a, b) -> np.ndarray:
    return matrix(a, 5, 5, "a") @ matrix(b, 5, 5, "b")


def inverse(X) -> np.ndarray:
    R, p, v = parts(X)
    return from_parts(R.T, -(R.T @ p), -(R.T @ v))


def exp(xi) -> np.ndarray:
    """``Exp([rho_p, rho_v, omega])`` as a 5x5 matrix."""
    R, (p, v) = _sek3.exp_parts(xi, 2)
    return from_parts(R, p, v)


def log(X) -> np.ndarray:
    R, p, v = parts(X)
    return _sek3.log_parts(R, [p, v])


def hat(xi) -> np.ndarray:
    (rp, rv), omega = _sek3.split(xi, 2)
    M = from_parts(so3.hat(omega), rp, rv)
    M[3, 3] = M[4, 4] = 0.0
    return M


def vee(M) -> np.ndarray:
    a = matrix(M, 5, 5, "M")
    return np.concatenate([a[:3, 4], a[:3, 3], so3.vee(a[:3, :3])])


def adjoint(X) -> np.ndarray:
    R, p, v = parts(X)
    return _sek3.adjoint(R, [p, v])


def ad(xi) -> np.ndarray:
    return _sek3.ad(xi, 2)


def act(X, p) -> np.ndarray:
    """``R p + position``: the extended pose acting on a point (its velocity plays no part)."""
    R, pos, _ = parts(X)
    return R @ vector(p, 3, "p") + pos


def left_jacobian(xi) -> np.ndarray:
    return _sek3.left_jacobian(xi, 2)


def left_jacobian_inverse(xi) -> np.ndarray:
    return _sek3.left_jacobian_inverse(xi, 2)


def right_jacobian(xi) -> np.ndarray:
    """``J_r(xi) = J_l(-xi)``."""
    return _sek3.left_jacobian(-vector(xi, 9, "xi"), 2)


def right_jacobian_inverse(xi) -> np.ndarray:
    """``J_r(xi)^-1 = J_l(-xi)^-1``."""
    return _sek3.left_jacobian_inverse(-vector(xi, 9, "xi"), 2)


def over(rotation) -> _sek3.OverRotation:
    """SE_2(3) with elements ``(position, velocity, rotation)`` in ``rotation``'s representation."""
    return _sek3.OverRotation(rotation, 2, _pack, _unpack)


# --- the mixed exponential -------------------------------------------------------------------


def _coupling(B) -> np.ndarray:
    b = matrix(B, 2, 2, "B")
    b11, b12, b21, b22 = (value_of(x) for x in b.ravel().tolist())
    square = (b11 * b11 + b12 * b21, b12 * (b11 + b22), b21 * (b11 + b22), b21 * b12 + b22 * b22)
    scale = max(1.0, b11 * b11, b12 * b12, b21 * b21, b22 * b22)
    if max(abs(x) for x in square) > 1e-12 * scale:
        raise ValueError(f"B must be a square-zero 2x2 coupling matrix (B @ B = 0), got {values(b).tolist()}")
    return b


def _flow_tangent_map(B: np.ndarray) -> np.ndarray:
    """The tangent map of ``Psi``: ``[rho_v | rho_p] -> [rho_v | rho_p] (I + B)`` in ``[rho_p, rho_v, omega]`` order."""
    (b11, b12), (b21, b22) = B.tolist()
    M = np.zeros((9, 9), dtype=B.dtype)
    I = np.eye(3)
    M[0:3, 0:3] = (1.0 + b22) * I
    M[0:3, 3:6] = b12 * I
    M[3:6, 0:3] = b21 * I
    M[3:6, 3:6] = (1.0 + b11) * I
    M[6:9, 6:9] = I
    return M


def _increment_terms(xi, B):
    (rp, rv), omega = _sek3.split(xi, 2)
    w = omega.tolist()
    t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    trig = so3.trig(omega, t2)
    c1 = series.ONE_MINUS_COS(t2, *trig)
    c2 = series.T_MINUS_SIN(t2, *trig)
    c3 = series.COS_REMAINDER(t2, *trig)
    A = np.column_stack([rv, rp])
    I2 = np.eye(2)
    K = (I2 + 0.5 * B, c1 * I2 + c2 * B, c2 * I2 + c3 * B)
    return omega, t2, trig, A, K


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _increment(xi: np.ndarray, b):
    """``(R, N)`` of ``Gamma(xi, B)`` in scalar arithmetic; ``b = (b11, b12, b21, b22)`` (the hot path)."""
    v = xi.tolist()
    rp, rv, w = v[0:3], v[3:6], v[6:9]
    t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    trig = so3.trig(xi, t2)
    c1 = series.ONE_MINUS_COS(t2, *trig)
    c2 = series.T_MINUS_SIN(t2, *trig)
    c3 = series.COS_REMAINDER(t2, *trig)
    b11, b12, b21, b22 = b
    # K0 = I + B/2, K1 = c1 I + c2 B, K2 = c2 I + c3 B; A = [rho_v | rho_p]
    K = (
        ((1.0 + 0.5 * b11, 0.5 * b12), (0.5 * b21, 1.0 + 0.5 * b22)),
        ((c1 + c2 * b11, c2 * b12), (c2 * b21, c1 + c2 * b22)),
        ((c2 + c3 * b11, c3 * b12), (c3 * b21, c2 + c3 * b22)),
    )
    columns = []
    for j in (0, 1):
        g0, g1, g2 = ([rv[i] * k[0][j] + rp[i] * k[1][j] for i in range(3)] for k in K)
        wg1 = _cross(w, g1)
        wg2 = _cross(w, g2)
        wwg2 = _cross(w, wg2)
        columns.append([g0[i] + wg1[i] + wwg2[i] for i in range(3)])
    R = so3.polynomial(w, 1.0, series.SINC(t2, *trig), c1)
    return R, np.array(columns).T


def mixed_increment(xi, B):
    """``Gamma(xi, B) = (Exp(omega), N)``: the increment's rotation and its 3x2 ``[v | p]`` block."""
    B = _coupling(B)
    return _increment(vector(xi, 9, "xi"), B.ravel().tolist())


def _increment_element(xi, B) -> np.ndarray:
    R, N = mixed_increment(xi, B)
    return from_parts(R, N[:, 1], N[:, 0])


def mixed_increment_jacobian(xi, B) -> np.ndarray:
    """The right-trivialised derivative of ``Gamma``: ``Gamma(xi)^-1 Gamma(xi + d) ~= Exp(J d)`` (9x9).

    With ``B = 0`` it is the SE_2(3) right Jacobian.
    """
    B = _coupling(B)
    omega, t2, trig, A, (K0, K1, K2) = _increment_terms(xi, B)
    d1 = series.ONE_MINUS_COS.derivative_over_t(t2, *trig)
    d2 = series.T_MINUS_SIN.derivative_over_t(t2, *trig)
    d3 = series.COS_REMAINDER.derivative_over_t(t2, *trig)
    I2 = np.eye(2)
    O = so3.hat(omega)
    O2 = O @ O
    Rt = so3.exp(omega).T
    U, W = A @ K1, A @ K2
    dU, dW = A @ (d1 * I2 + d2 * B), A @ (d2 * I2 + d3 * B)
    w_row = omega.reshape(1, 3)
    J = np.zeros((9, 9), dtype=object if (A.dtype == object or B.dtype == object) else float)
    column = (1, 0)  # tangent block 0 (rho_p) is column 1 of [v | p]; block 1 (rho_v) is column 0
    for row_block, j in enumerate(column):
        rows = slice(3 * row_block, 3 * row_block + 3)
        for col_block, i in enumerate(column):
            J[rows, 3 * col_block : 3 * col_block + 3] = Rt @ (K0[i, j] * np.eye(3) + K1[i, j] * O + K2[i, j] * O2)
        dN_domega = (
            -so3.hat(U[:, j])
            - so3.hat(O @ W[:, j])
            - O @ so3.hat(W[:, j])
            + (O @ dU[:, j]).reshape(3, 1) @ w_row
            + (O2 @ dW[:, j]).reshape(3, 1) @ w_row
        )
        J[rows, 6:9] = Rt @ dN_domega
    J[6:9, 6:9] = so3.right_jacobian(omega)
    return J


def _flow(X, B: np.ndarray) -> np.ndarray:
    R, p, v = parts(X)
    (b11, b12), (b21, b22) = B.tolist()
    return from_parts(R, b12 * v + (1.0 + b22) * p, (1.0 + b11) * v + b21 * p)


def exp_mixed(X0, left, right, B) -> np.ndarray:
    """``L Psi(X0) Rb``: the mixed left/right update of an extended pose (see the module docstring).

    ``left`` is the body-frame increment (composed on the right), ``right`` the
    world-frame increment (composed on the left), ``B`` the square-zero 2x2 time
    coupling, ``[[0, dt], [0, 0]]`` for a step of ``dt`` seconds. In parts:
    ``R1 = R_r R0 R_l`` and ``[v1 | p1] = R_r R0 N_l + (R_r [v0 | p0] + N_r)(I + B)``.
    """
    B = _coupling(B)
    b = B.ravel().tolist()
    R0, p0, v0 = parts(X0)
    R_l, N_l = _increment(vector(left, 9, "left"), b)
    R_r, N_r = _increment(vector(right, 9, "right"), [-x for x in b])
    R_r0 = R_r @ R0
    P1 = R_r0 @ N_l + (R_r @ np.column_stack([v0, p0]) + N_r) @ (np.eye(2) + B)
    return from_parts(R_r0 @ R_l, P1[:, 1], P1[:, 0])


def exp_mixed_jacobians(X0, left, right, B):
    """``(J_state, J_left, J_right)``: right-trivialised derivatives of :func:`exp_mixed`.

    ``X1(X0 Exp(d)) ~= X1 Exp(J_state d)``, and likewise for ``left + d`` and ``right + d``.
    """
    B = _coupling(B)
    M = _flow_tangent_map(B)
    Rb = _increment_element(left, B)
    J_state = adjoint(inverse(Rb)) @ M
    J_left = mixed_increment_jacobian(left, B)
    tail = _flow(matrix(X0, 5, 5, "X0"), B) @ Rb
    J_right = adjoint(inverse(tail)) @ M @ mixed_increment_jacobian(right, -B)
    return J_state, J_left, J_right
