"""Vectorised manifold primitives over batches of nominal states (the UKF's sigma points).

Each function is the batch form of a single-state function elsewhere, and the
tests hold them equal to rounding: :func:`inject` and :func:`local_error` of
:mod:`estimators.error_state` (SE_2(3) ``Exp``/``Log`` through the SO(3) left
Jacobian and its inverse; the batch ``inject`` keeps the quaternion's sign, the
single-state one returns ``w >= 0``: the same rotation), :func:`predict_nominal` of
:func:`estimators.eskf.predict_nominal` (:func:`geometry.se23.exp_mixed`).
States are rows of an ``(N, 16)`` array ``[p, v, q, b_g, b_a]``; tangents rows
of ``(N, 15)``.

For 31 rows the cost is the number of numpy calls, not the arithmetic, so
every primitive is written as a few batched matrix products with constant
tensors: the skew map ``phi -> [phi]x``, quaternion products as 4x4 left or
right multiplication matrices, and ``R(q)`` as a quadratic form of ``q``
(the homogeneous Hamilton formula of :func:`geometry.quaternion.to_matrix`).
The trigonometric coefficients use a 5-term series below ``t^2 = 1e-2`` (the
reference's switch; truncation below 1e-17) and the closed forms above (their
cancellation error there is below 3e-14 relative); no branch divides by zero.
"""

from __future__ import annotations

import numpy as np

from geometry import quaternion

_SWITCH_T2 = 1e-2
_I3 = np.eye(3)
_HALF_I3 = 0.5 * np.eye(3)

# series in s = t^2 (5 terms)
_SERIES = {
    "c1": (1 / 2, -1 / 24, 1 / 720, -1 / 40320, 1 / 3628800),            # (1 - cos t)/t^2
    "c2": (1 / 6, -1 / 120, 1 / 5040, -1 / 362880, 1 / 39916800),         # (t - sin t)/t^3
    "c3": (1 / 24, -1 / 720, 1 / 40320, -1 / 3628800, 1 / 479001600),     # (t^2/2 + cos t - 1)/t^4
    "hc": (1 / 12, 1 / 720, 1 / 30240, 1 / 1209600, 1 / 47900160),        # 1/t^2 - cot(t/2)/(2t)
}


def _closed(name, t2, t, s, c):
    if name == "c1":
        return (1.0 - c) / t2
    if name == "c2":
        return (t - s) / (t2 * t)
    if name == "c3":
        return (0.5 * t2 + c - 1.0) / (t2 * t2)
    return 1.0 / t2 - s / ((1.0 - c) * 2.0 * t)


def _series(name, t2):
    a0, a1, a2, a3, a4 = _SERIES[name]
    return a0 + t2 * (a1 + t2 * (a2 + t2 * (a3 + t2 * a4)))


def coefficients(t2: np.ndarray, names):
    """The coefficients ``names`` (of ``c1``, ``c2``, ``c3``, ``hc``) at squared angles ``t2`` (1-D)."""
    small = t2 < _SWITCH_T2
    n_small = int(np.count_nonzero(small))
    if n_small == t2.size:
        return [_series(n, t2) for n in names]
    safe = np.where(small, 1.0, t2)
    t = np.sqrt(safe)
    s, c = np.sin(t), np.cos(t)
    if n_small == 0:
        return [_closed(n, safe, t, s, c) for n in names]
    return [np.where(small, _series(n, t2), _closed(n, safe, t, s, c)) for n in names]


# --- constant tensors ------------------------------------------------------------------------


def _skew_tensor() -> np.ndarray:
    T = np.zeros((3, 9))
    for k in range(3):
        e = np.zeros(3)
        e[k] = 1.0
        T[k] = np.cross(np.eye(3), e).T.ravel() * -1.0  # [e]x u = e x u; column j of [e]x is e x e_j
    return T


_SKEW = _skew_tensor()
_BASIS4 = np.eye(4)
# (a ⊗ b)_i = sum_j L(a)_ij b_j ; L(a) = sum_k a_k L(e_k)
_LEFT = np.stack([np.column_stack([quaternion.product(_BASIS4[k], _BASIS4[j]) for j in range(4)]).ravel()
                  for k in range(4)])
# (a ⊗ b)_i = sum_j Rm(b)_ij a_j
_RIGHT = np.stack([np.column_stack([quaternion.product(_BASIS4[j], _BASIS4[k]) for j in range(4)]).ravel()
                   for k in range(4)])


def _quadratic_rotation_tensor() -> np.ndarray:
    C = np.zeros((4, 4, 9))
    for a in range(4):
        for b in range(4):
            if a == b:
                C[a, b] = quaternion.to_matrix(_BASIS4[a]).ravel()
            else:
                s = quaternion.to_matrix(_BASIS4[a] + _BASIS4[b]) - quaternion.to_matrix(_BASIS4[a]) \
                    - quaternion.to_matrix(_BASIS4[b])
                C[a, b] = 0.5 * s.ravel()
    return C.reshape(16, 9)


_QUAT_TO_MATRIX = _quadratic_rotation_tensor()
_CONJ = np.array([1.0, -1.0, -1.0, -1.0])


def hat(v: np.ndarray) -> np.ndarray:
    """``[v_i]x`` for rows of ``v`` (N, 3) -> (N, 3, 3)."""
    return (v @ _SKEW).reshape(v.shape[0], 3, 3)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise ``a x b`` of (N, 3) arrays."""
    return (hat(a) @ b[:, :, None])[:, :, 0]


def left_matrix(q: np.ndarray) -> np.ndarray:
    """``L(q)`` (4x4) with ``q ⊗ p = L(q) p`` for one quaternion ``q``."""
    return (q @ _LEFT).reshape(4, 4)


def quat_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise Hamilton product ``a_i ⊗ b_i`` of (N, 4) arrays (either may be one (4,) quaternion)."""
    if a.ndim == 1:
        return b @ left_matrix(a).T
    if b.ndim == 1:
        return a @ (b @ _RIGHT).reshape(4, 4).T
    Rb = (b @ _RIGHT).reshape(b.shape[0], 4, 4)
    return (Rb @ a[:, :, None])[:, :, 0]


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    return q * _CONJ


def quat_normalize(q: np.ndarray) -> np.ndarray:
    return q / np.sqrt(np.einsum("ij,ij->i", q, q))[:, None]


def quat_exp(v: np.ndarray) -> np.ndarray:
    """Unit quaternions of the rotation vectors ``v`` (N, 3)."""
    t = np.sqrt(np.einsum("ij,ij->i", v, v))
    out = np.empty((v.shape[0], 4))
    out[:, 0] = np.cos(0.5 * t)
    h = np.where(t == 0.0, 1e-20, 0.5 * t)
    out[:, 1:] = (0.5 * np.sin(h) / h)[:, None] * v  # sin(t/2)/t, exact at 0
    return out


def quat_log(q: np.ndarray) -> np.ndarray:
    """Rotation vectors (angle in [0, pi]) of unit quaternions ``q`` (N, 4); ``-q`` gives the same.

    ``log(q) = log(-q)``, so with ``w`` replaced by ``|w|`` the vector part takes the sign of ``w``.
    """
    w = q[:, 0]
    v = q[:, 1:]
    aw = np.abs(w)
    n2 = np.einsum("ij,ij->i", v, v)
    if np.all(n2 >= 1e-16):
        n = np.sqrt(n2)
        return (np.copysign(2.0, w) * np.arctan2(n, aw) / n)[:, None] * v
    small = n2 < 1e-16
    n = np.sqrt(np.where(small, 1.0, n2))
    ws = np.where(small, aw, 1.0)  # |w| ~ 1 on the series branch; never divide by a zero w elsewhere
    k = np.where(small, 2.0 / ws * (1.0 - n2 / (3.0 * ws * ws)), 2.0 * np.arctan2(n, aw) / n)
    return (np.copysign(1.0, w) * k)[:, None] * v


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) of quaternions (N, 4), body to world (homogeneous Hamilton formula)."""
    n = q.shape[0]
    return ((q[:, :, None] * q[:, None, :]).reshape(n, 16) @ _QUAT_TO_MATRIX).reshape(n, 3, 3)


def _polynomial(K, c0, c1, c2):
    """``c0 I + c1 K + c2 K^2`` per row (c1, c2 arrays (N,), c0 a scalar)."""
    return c0 * _I3 + c1[:, None, None] * K + c2[:, None, None] * (K @ K)


# --- manifold operations ---------------------------------------------------------------------


def inject(nominal: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Rows ``x_hat Exp(delta_i[0:9])`` with additive biases (``nominal`` one (16,) state, ``delta`` (N, 15))."""
    x = np.asarray(nominal, dtype=float)
    n = delta.shape[0]
    phi = delta[:, 6:9]
    c1, c2 = coefficients(np.einsum("ij,ij->i", phi, phi), ("c1", "c2"))
    K = hat(phi)
    Jt = _polynomial(K, 1.0, -c1, c2)  # J_l(phi)^T
    R = quaternion.to_matrix(x[6:10])
    V = (delta[:, 0:6].reshape(n, 2, 3) @ Jt) @ R.T  # rows (R J rho)^T
    out = np.empty((n, 16))
    out[:, 0:6] = x[0:6] + V.reshape(n, 6)
    out[:, 6:10] = quat_normalize(quat_exp(phi) @ left_matrix(x[6:10]).T)
    out[:, 10:16] = x[10:16] + delta[:, 9:15]
    return out


def local_error(reference: np.ndarray, nominal: np.ndarray) -> np.ndarray:
    """Rows ``[Log(X_ref^-1 X_i); db_g; db_a]`` (``reference`` (16,), ``nominal`` (N, 16))."""
    r = np.asarray(reference, dtype=float)
    n = nominal.shape[0]
    phi = quat_log(nominal[:, 6:10] @ left_matrix(r[6:10] * _CONJ).T)
    (hc,) = coefficients(np.einsum("ij,ij->i", phi, phi), ("hc",))
    K = hat(phi)
    Jit = _polynomial(K, 1.0, np.full(n, 0.5), hc)  # J_l(phi)^-1 transposed: I + K/2 + hc K^2
    D = (nominal[:, 0:6] - r[0:6]).reshape(n, 2, 3) @ quaternion.to_matrix(r[6:10])  # rows (R^T d)^T
    out = np.empty((n, 15))
    out[:, 0:6] = (D @ Jit).reshape(n, 6)
    out[:, 6:9] = phi
    out[:, 9:15] = nominal[:, 10:16] - r[10:16]
    return out


def predict_nominal(nominal: np.ndarray, angular_velocity_measured, specific_force_measured, gravity_world,
                    dt: float) -> np.ndarray:
    """The held-input strapdown step of every row of ``nominal`` (N, 16); each row uses its own biases."""
    x = nominal
    wd = (np.asarray(angular_velocity_measured, dtype=float) - x[:, 10:13]) * dt
    f = (np.asarray(specific_force_measured, dtype=float) - x[:, 13:16])[:, :, None]
    g = np.asarray(gravity_world, dtype=float)
    c1, c2, c3 = coefficients(np.einsum("ij,ij->i", wd, wd), ("c1", "c2", "c3"))
    K = hat(wd)
    Kf = K @ f
    KKf = K @ Kf
    c1, c2, c3 = c1[:, None, None], c2[:, None, None], c3[:, None, None]
    G = np.concatenate([(f + c1 * Kf + c2 * KKf) * dt, (0.5 * f + c2 * Kf + c3 * KKf) * (dt * dt)], axis=2)
    q = x[:, 6:10]
    D = quat_to_matrix(q) @ G  # (N, 3, 2): velocity and position increments of the specific force
    out = np.empty_like(x)
    out[:, 0:3] = x[:, 0:3] + x[:, 3:6] * dt + (0.5 * dt * dt) * g + D[:, :, 1]
    out[:, 3:6] = x[:, 3:6] + g * dt + D[:, :, 0]
    out[:, 6:10] = quat_normalize(quat_product(q, quat_exp(wd)))
    out[:, 10:16] = x[:, 10:16]
    return out
