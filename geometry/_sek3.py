"""The shared core of SE(3) (K = 1) and SE_2(3) (K = 2): SE_K(3).

An element is a rotation ``R`` and ``K`` vectors ``t_1 .. t_K`` (SE(3): position;
SE_2(3): position, velocity); the tangent is ``[rho_1, .., rho_K, omega]``
(translation first). Composition ``t_i = t_i^a + R_a t_i^b``. The algebra is the
direct sum of K copies of the SE(3) translation part over one rotation, so every
formula is the SE(3) one applied to each ``rho_i``: ``Exp`` gives
``t_i = J_l(omega) rho_i``, the left Jacobian has ``J_l(omega)`` on the diagonal
and Barfoot's ``Q(rho_i, omega)`` in the last block column.

:mod:`geometry.se3` and :mod:`geometry.se23` pack these parts into their
matrices; :class:`OverRotation` builds the group over any rotation
representation of :mod:`geometry.rotations`.
"""

from __future__ import annotations

import numpy as np

from . import _series as series
from . import so3
from ._scalar import vector


def split(xi, k: int, name: str = "xi"):
    """``(rhos, omega)``: the K translation parts and the rotation part of a tangent."""
    a = vector(xi, 3 * k + 3, name)
    return [a[3 * i : 3 * i + 3] for i in range(k)], a[3 * k :]


def exp_parts(xi, k: int):
    """``(R, [t_1 .. t_K])`` of ``Exp(xi)``."""
    rhos, omega = split(xi, k)
    J = so3.left_jacobian(omega)
    return so3.exp(omega), [J @ r for r in rhos]


def log_parts(R, ts) -> np.ndarray:
    """The tangent ``[rho_1 .. rho_K, omega]`` of the element ``(R, ts)``."""
    omega = so3.log(R)
    J_inv = so3.left_jacobian_inverse(omega)
    return np.concatenate([J_inv @ t for t in ts] + [omega])


def _block_last_column(diagonal: np.ndarray, column: list[np.ndarray]) -> np.ndarray:
    """Block matrix with ``diagonal`` on the diagonal and ``column`` blocks in the last block column."""
    k = len(column)
    n = 3 * k + 3
    dtype = object if diagonal.dtype == object or any(c.dtype == object for c in column) else float
    M = np.zeros((n, n), dtype=dtype)
    for i in range(k + 1):
        M[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = diagonal
    for i, c in enumerate(column):
        M[3 * i : 3 * i + 3, 3 * k :] = c
    return M


def adjoint(R: np.ndarray, ts) -> np.ndarray:
    """``Ad``: ``R`` on the diagonal, ``[t_i]x R`` in the last block column."""
    return _block_last_column(R, [so3.hat(t) @ R for t in ts])


def ad(xi, k: int) -> np.ndarray:
    """The small adjoint: ``[omega]x`` on the diagonal, ``[rho_i]x`` in the last block column."""
    rhos, omega = split(xi, k)
    return _block_last_column(so3.hat(omega), [so3.hat(r) for r in rhos])


def q_matrix(rho, omega) -> np.ndarray:
    """Barfoot's ``Q(rho, omega)``, the coupling block of the SE(3) left Jacobian.

    ``Q = V/2 + C1 (OV + VO + OVO) + C2 (O^2 V + V O^2 - 3 OVO) + C3 (OVO^2 + O^2 VO)``
    with ``V = [rho]x``, ``O = [omega]x``, ``C1 = (t - sin t)/t^3``,
    ``C2 = (t^2 + 2 cos t - 2)/(2 t^4)``, ``C3 = (t cos t + 2t - 3 sin t)/(2 t^5)``.
    """
    w = vector(omega, 3, "omega")
    x, y, z = w.tolist()
    t2 = x * x + y * y + z * z
    t, s, c = so3.trig(w, t2)
    c1 = series.T_MINUS_SIN(t2, t, s, c)
    c2 = series.COS_REMAINDER(t2, t, s, c)
    c3 = series.Q3(t2, t, s, c)
    V = so3.hat(rho)
    O = so3.hat(w)
    OV, VO = O @ V, V @ O
    OVO = OV @ O
    return 0.5 * V + c1 * (OV + VO + OVO) + c2 * (O @ OV + VO @ O - 3.0 * OVO) + c3 * (OVO @ O + O @ OVO)


def left_jacobian(xi, k: int) -> np.ndarray:
    rhos, omega = split(xi, k)
    return _block_last_column(so3.left_jacobian(omega), [q_matrix(r, omega) for r in rhos])


def left_jacobian_inverse(xi, k: int) -> np.ndarray:
    """``J_l^-1``: ``J_l(omega)^-1`` on the diagonal, ``-J^-1 Q_i J^-1`` in the last block column."""
    rhos, omega = split(xi, k)
    J_inv = so3.left_jacobian_inverse(omega)
    return _block_last_column(J_inv, [-(J_inv @ q_matrix(r, omega) @ J_inv) for r in rhos])


class OverRotation:
    """SE_K(3) with its rotation held in any :mod:`geometry.rotations` representation.

    Elements are tuples ``(t_1, .., t_K, rotation)`` in tangent order (SE(3):
    ``(position, rotation)``; SE_2(3): ``(position, velocity, rotation)``), where
    ``rotation`` is the representation's own element (a quaternion, an MRP, a
    DCM or Euler angles). Every representation gives the same group: ``exp``,
    ``compose`` and ``log`` agree with the matrix modules through ``to_matrix``.
    """

    def __init__(self, rotation, k: int, pack, unpack):
        self.rotation = rotation
        self.k = k
        self._pack = pack
        self._unpack = unpack
        self.DIM = 3 * k + 3

    def identity(self):
        return tuple(np.zeros(3) for _ in range(self.k)) + (self.rotation.identity(),)

    def compose(self, a, b):
        Ra = self.rotation.to_matrix(a[-1])
        return tuple(ta + Ra @ tb for ta, tb in zip(a[:-1], b[:-1])) + (self.rotation.compose(a[-1], b[-1]),)

    def inverse(self, X):
        Rt = self.rotation.to_matrix(X[-1]).T
        return tuple(-(Rt @ t) for t in X[:-1]) + (self.rotation.inverse(X[-1]),)

    def exp(self, xi):
        rhos, omega = split(xi, self.k)
        J = so3.left_jacobian(omega)
        return tuple(J @ r for r in rhos) + (self.rotation.exp(omega),)

    def log(self, X):
        omega = self.rotation.log(X[-1])
        J_inv = so3.left_jacobian_inverse(omega)
        return np.concatenate([J_inv @ t for t in X[:-1]] + [omega])

    def to_matrix(self, X) -> np.ndarray:
        return self._pack(self.rotation.to_matrix(X[-1]), list(X[:-1]))

    def from_matrix(self, M):
        R, ts = self._unpack(M)
        return tuple(ts) + (self.rotation.from_matrix(R),)

    def adjoint(self, X) -> np.ndarray:
        return adjoint(self.rotation.to_matrix(X[-1]), X[:-1])

    def act(self, X, p) -> np.ndarray:
        """``R p + t_1``: the pose acting on a point (the first vector is the position)."""
        return self.rotation.to_matrix(X[-1]) @ vector(p, 3, "p") + X[0]
