"""Frame conversion at the edge of a flight log, and the batch attitude arithmetic of the comparison.

PX4 (and most autopilots) log in NED world axes (x North, y East, z Down) and FRD body axes
(x Forward, y Right, z Down); the project works in ENU world (x East, y North, z Up) and FLU
body axes (x Forward, y Left, z Up). Both conversions are proper rotations by 180 degrees:

* NED -> ENU: ``(e, n, u) = (y_ned, x_ned, -z_ned)``, the rotation about ``(1, 1, 0)/sqrt 2``
  (quaternion :data:`Q_ENU_FROM_NED`);
* FRD -> FLU: ``(x, -y, -z)``, the rotation about body x (:data:`Q_FRD_FROM_FLU`).

A body-FRD-to-NED attitude ``q_ned_frd`` becomes the body-FLU-to-ENU attitude
``q_enu_flu = Q_ENU_FROM_NED * q_ned_frd * Q_FRD_FROM_FLU`` (Hamilton, scalar first).

The batch helpers work on ``(n, 4)`` quaternion and ``(n, 3)`` vector arrays (the per-sample
functions of :mod:`geometry.quaternion` take one quaternion at a time): the Hamilton product,
the B321 roll/pitch/yaw angles, the rotation angle between two attitude tracks and a
normalised linear interpolation in time.
"""

from __future__ import annotations

import math

import numpy as np

_H = math.sqrt(0.5)
Q_ENU_FROM_NED = np.array([0.0, _H, _H, 0.0])
"""NED world axes to ENU world axes: 180 degrees about (1, 1, 0)/sqrt 2."""
Q_FRD_FROM_FLU = np.array([0.0, 1.0, 0.0, 0.0])
"""FLU body axes to FRD body axes: 180 degrees about body x (its own inverse up to sign)."""


def ned_to_enu(v) -> np.ndarray:
    """World vectors ``(..., 3)`` from NED to ENU."""
    v = np.asarray(v, dtype=float)
    return np.stack([v[..., 1], v[..., 0], -v[..., 2]], axis=-1)


def frd_to_flu(v) -> np.ndarray:
    """Body vectors ``(..., 3)`` from FRD to FLU."""
    v = np.asarray(v, dtype=float)
    return np.stack([v[..., 0], -v[..., 1], -v[..., 2]], axis=-1)


def product(a, b) -> np.ndarray:
    """The Hamilton product ``a * b`` of quaternion arrays (broadcast over the leading axes)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    aw, ax, ay, az = (a[..., i] for i in range(4))
    bw, bx, by, bz = (b[..., i] for i in range(4))
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def normalized(q) -> np.ndarray:
    """Unit quaternions with ``w >= 0`` (rows of zero norm give NaN)."""
    q = np.asarray(q, dtype=float)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = q / norm
    return np.where(u[..., :1] < 0.0, -u, u)


def ned_frd_to_enu_flu(q_ned_frd) -> np.ndarray:
    """Body-FRD-to-NED attitudes ``(n, 4)`` as body-FLU-to-ENU attitudes (unit, ``w >= 0``)."""
    return normalized(product(product(Q_ENU_FROM_NED, q_ned_frd), Q_FRD_FROM_FLU))


def euler_b321(q) -> np.ndarray:
    """``(n, 3)`` roll, pitch, yaw (rad; the B321 angles of :mod:`geometry.euler`) of unit quaternions ``(n, 4)``."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = (q[..., i] for i in range(4))
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def yaw_quaternion(yaw_rad: float) -> np.ndarray:
    """The attitude of a level body heading ``yaw_rad`` (ENU: from East towards North)."""
    return np.array([math.cos(0.5 * yaw_rad), 0.0, 0.0, math.sin(0.5 * yaw_rad)])


def angle_between(a, b) -> np.ndarray:
    """Rotation angle (rad, in [0, pi]) of ``a^-1 b`` for quaternion arrays: the attitude difference."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    conj = a * np.array([1.0, -1.0, -1.0, -1.0])
    d = product(conj, b)
    return 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))


def interpolate_attitude(t, q, at) -> np.ndarray:
    """Attitudes ``q`` (n, 4) sampled at increasing ``t`` evaluated at ``at`` (normalised linear interpolation
    between neighbours on one hemisphere); NaN outside ``[t[0], t[-1]]``."""
    t, q, at = np.asarray(t, dtype=float), np.asarray(q, dtype=float), np.asarray(at, dtype=float)
    out = np.full((at.size, 4), np.nan)
    if t.size == 0:
        return out
    inside = (at >= t[0]) & (at <= t[-1])
    if t.size == 1:
        out[inside] = q[0]
        return out
    k = np.clip(np.searchsorted(t, at[inside], side="right") - 1, 0, t.size - 2)
    h = (at[inside] - t[k]) / (t[k + 1] - t[k])
    q0, q1 = q[k], q[k + 1]
    sign = np.where(np.sum(q0 * q1, axis=1) < 0.0, -1.0, 1.0)
    out[inside] = normalized(q0 * (1.0 - h)[:, None] + q1 * (sign * h)[:, None])
    return out
