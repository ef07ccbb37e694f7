"""Hamilton unit quaternions ``[w, x, y, z]`` (scalar first), active, body to world.

``to_matrix(q)`` maps body-frame vectors to the world frame, ``v_w = R(q) v_b``;
``product(a, b)`` is ``a ⊗ b`` (apply ``b``, then ``a``); angular velocity in
:func:`kinematics` is in the body frame. Functions returning a quaternion that
is unique up to sign return the canonical sign ``w >= 0``.

The primitives here do not check unit norm (the rigid body integrates an
almost-unit quaternion and uses the raw formula); :mod:`geometry.rotations`
holds the checked public conversions.
"""

from __future__ import annotations

import numpy as np

from ._scalar import scalar_math, vector

EXP_SERIES_T2 = 1e-8
"""Squared angle below which exp uses its series (truncation error below 1e-18)."""
LOG_SERIES_N2 = 1e-16
"""Squared vector-part norm below which log uses its series."""


def product(a, b) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` of two quaternions [w, x, y, z]."""
    aw, ax, ay, az = vector(a, 4, "a").tolist()
    bw, bx, by, bz = vector(b, 4, "b").tolist()
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def conjugate(q) -> np.ndarray:
    """The conjugate ``[w, -x, -y, -z]``: the inverse of a unit quaternion."""
    w, x, y, z = vector(q, 4, "q").tolist()
    return np.array([w, -x, -y, -z])


def normalize(q) -> np.ndarray:
    """``q / |q|``; ValueError for a (near-)zero quaternion."""
    a = vector(q, 4, "q")
    w, x, y, z = a.tolist()
    n2 = w * w + x * x + y * y + z * z
    if not n2 > 1e-24:
        raise ValueError(f"q: cannot normalize a zero quaternion, got {a.tolist()}")
    n = scalar_math(a).sqrt(n2)
    return np.array([w / n, x / n, y / n, z / n])


def canonical(q) -> np.ndarray:
    """``q`` or ``-q``, whichever has ``w >= 0`` (both are the same rotation)."""
    a = vector(q, 4, "q")
    return -a if a[0] < 0 else a


def to_matrix(q) -> np.ndarray:
    """The rotation matrix of ``q`` (3x3, body to world), by the raw Hamilton formula.

    Not normalised: a non-unit ``q`` scales the entries by ``|q|^2``.
    ``to_matrix(-q) == to_matrix(q)``.
    """
    a, b, c, d = vector(q, 4, "q").tolist()
    aa, bb, cc, dd = a * a, b * b, c * c, d * d
    bc, ad, bd, ac, cd, ab = b * c, a * d, b * d, a * c, c * d, a * b
    return np.array(
        [
            [aa + bb - cc - dd, 2 * (bc - ad), 2 * (bd + ac)],
            [2 * (bc + ad), aa - bb + cc - dd, 2 * (cd - ab)],
            [2 * (bd - ac), 2 * (cd + ab), aa - bb - cc + dd],
        ]
    )


def from_matrix(R, m=None) -> np.ndarray:
    """The unit quaternion (w >= 0) of a rotation matrix, by Shepperd's method.

    The largest of ``w, x, y, z`` is recovered from the diagonal first, so the
    division is always by at least 1/2; the result is normalised. ``m``: the math
    namespace (default: by the array's type); its ``select`` takes the branches.
    """
    a = np.asarray(R)
    if a.shape != (3, 3):
        raise ValueError(f"R must have shape (3, 3), got shape {a.shape}")
    (r11, r12, r13), (r21, r22, r23), (r31, r32, r33) = a.tolist()
    m = scalar_math(a) if m is None else m
    tr = r11 + r22 + r33

    def from_w():
        w = 0.5 * m.sqrt(1.0 + tr)
        k = 0.25 / w
        return w, (r32 - r23) * k, (r13 - r31) * k, (r21 - r12) * k

    def from_x():
        x = 0.5 * m.sqrt(1.0 + r11 - r22 - r33)
        k = 0.25 / x
        return (r32 - r23) * k, x, (r12 + r21) * k, (r13 + r31) * k

    def from_y():
        y = 0.5 * m.sqrt(1.0 - r11 + r22 - r33)
        k = 0.25 / y
        return (r13 - r31) * k, (r12 + r21) * k, y, (r23 + r32) * k

    def from_z():
        z = 0.5 * m.sqrt(1.0 - r11 - r22 + r33)
        k = 0.25 / z
        return (r21 - r12) * k, (r13 + r31) * k, (r23 + r32) * k, z

    def from_y_or_z():
        return m.select(r22 >= r33, from_y, from_z)

    def from_diagonal():  # x if r11 is the largest diagonal entry, else y or z
        return m.select(r11 >= r22, lambda: m.select(r11 >= r33, from_x, from_y_or_z), from_y_or_z)

    w, x, y, z = m.select(tr > 0, from_w, from_diagonal)
    n = m.sqrt(w * w + x * x + y * y + z * z)
    n = m.select(w < 0, lambda: -n, lambda: n)
    return np.array([w / n, x / n, y / n, z / n])


def exp(v) -> np.ndarray:
    """The unit quaternion of the rotation vector ``v`` (rad): angle ``|v|`` about ``v/|v|``."""
    a = vector(v, 3, "v")
    x, y, z = a.tolist()
    t2 = x * x + y * y + z * z
    if t2 < EXP_SERIES_T2:
        w = 1.0 - t2 / 8.0
        s = 0.5 - t2 / 48.0
    else:
        m = scalar_math(a)
        t = m.sqrt(t2)
        w = m.cos(0.5 * t)
        s = m.sin(0.5 * t) / t
    return np.array([w, s * x, s * y, s * z])


def log(q) -> np.ndarray:
    """The rotation vector (rad) of a quaternion, with angle in ``[0, pi]``.

    ``q`` is normalised and flipped to ``w >= 0`` first (the shortest rotation,
    so ``log(-q) == log(q)``); at exactly pi the axis sign follows the input.
    """
    a = vector(q, 4, "q")
    w, x, y, z = a.tolist()
    m = scalar_math(a)
    q2 = w * w + x * x + y * y + z * z
    if not q2 > 1e-24:
        raise ValueError(f"q: the log of a zero quaternion is undefined, got {a.tolist()}")
    if w < 0:
        w, x, y, z = -w, -x, -y, -z
    n2 = x * x + y * y + z * z
    if n2 < LOG_SERIES_N2 * q2:
        # theta / n = 2 atan(n / w) / n = (2 / w)(1 - n^2 / (3 w^2) + ...)
        k = 2.0 / w * (1.0 - n2 / (3.0 * w * w))
    else:
        n = m.sqrt(n2)
        k = 2.0 * m.atan2(n, w) / n
    return np.array([k * x, k * y, k * z])


def rotate(q, v) -> np.ndarray:
    """``R(q) v``: the body-frame vector ``v`` expressed in the world frame."""
    return to_matrix(q) @ vector(v, 3, "v")


def kinematics(q, omega_body) -> np.ndarray:
    """``dq/dt = 1/2 q ⊗ [0, omega]`` with ``omega`` the body angular velocity (rad/s)."""
    w, x, y, z = vector(q, 4, "q").tolist()
    p, r, s = vector(omega_body, 3, "omega_body").tolist()
    return np.array(
        [
            -0.5 * (x * p + y * r + z * s),
            0.5 * (w * p - z * r + y * s),
            0.5 * (z * p + w * r - x * s),
            0.5 * (-y * p + x * r + w * s),
        ]
    )
