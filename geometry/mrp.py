"""Modified Rodrigues parameters (MRP) of SO(3).

``r = tan(theta / 4) * axis`` for the active rotation (body to world) by
``theta`` [rad] about the unit ``axis``. It is the stereographic projection of the
unit quaternion ``q = [w, v]`` (Hamilton, scalar first): ``r = v / (1 + w)`` and
``q = [(1 - |r|^2), 2 r] / (1 + |r|^2)``. ``r`` and its shadow ``-r / |r|^2`` are the
same rotation (``q`` and ``-q``). The principal chart is ``|r| <= 1``
(``theta`` in [0, pi]); every function here that returns an MRP returns it in
the principal chart.

Improvements over the reference (documented deviations):

* :func:`product` picks the principal result from the two denominators
  ``1 + |a|^2 |b|^2 - 2 a.b`` and ``|a + b|^2`` (whose sum ``(1+|a|^2)(1+|b|^2)`` is
  at least 1), dividing by the larger one. The result is exact and finite for
  every input, including the 360-degree composite (e.g. ``a = b`` with ``|a| = 1``)
  where the reference's denominator vanishes and it floored it at 1e-10; there
  the identity ``0`` is returned. The result equals the reference's
  product-then-shadow-switch wherever the latter is well conditioned.
* :func:`exp` reduces the rotation angle to [-pi, pi] before taking
  ``tan(theta / 4)``, so it is finite for every ``|v|`` (the reference hit
  ``tan(pi/2)`` at ``|v| = 2 pi``) and lands in the principal chart directly.
* :func:`log` maps a non-principal ``r`` (``|r| > 1``) to its shadow first, so
  the rotation vector has angle in [0, pi] like the quaternion logarithm.
* :func:`from_quaternion` flips ``q`` to ``w >= 0`` so ``1 + w >= 1``; the
  reference's floor ``max(1 + w, 1e-10)`` is never needed.

Every function runs on float arrays and on numpy object arrays of pydrake
``AutoDiffXd`` (see :mod:`geometry._scalar`); series branches compare squared
norms and never take ``sqrt(0)``. :func:`inverse`, :func:`to_matrix` and
:func:`to_quaternion` have no value branches and also take symbolic ``Expression``.
"""

from __future__ import annotations

import math

import numpy as np

from ._scalar import scalar_math, unit_quaternion, value_of, vector

__all__ = [
    "exp",
    "log",
    "shadow",
    "inverse",
    "product",
    "to_matrix",
    "to_quaternion",
    "from_quaternion",
    "in_principal_chart",
]

_EXP_SERIES_T2 = 1e-8  # tan(t/4)/t = 1/4 + t^2/192 + O(t^4) below this t^2 [rad^2]
_LOG_SERIES_N2 = 1e-10  # 4 atan(n)/n = 4 - 4 n^2/3 + O(n^4) below this |r|^2
_SHADOW_FLOOR = 1e-10  # shadow(0) would be the point at infinity
_TWO_PI = 2.0 * math.pi


def exp(v) -> np.ndarray:
    """MRP (3,) of the rotation vector ``v`` (3,) [rad]: ``tan(|v|/4) v/|v|``, in the principal chart.

    The angle is first reduced by whole turns to [-pi, pi], so the result is
    finite for every ``v`` and satisfies ``|r| <= 1`` (a shadow switch catches
    rounding at exactly pi).
    """
    a = vector(v, 3, "v")
    m = scalar_math(a)
    x, y, z = a.tolist()
    t2 = x * x + y * y + z * z
    if t2 < _EXP_SERIES_T2:
        k = 0.25 + t2 / 192.0
    else:
        t = m.sqrt(t2)
        tw = t
        if t > math.pi:
            tw = t - _TWO_PI * math.floor((value_of(t) + math.pi) / _TWO_PI)
        k = m.tan(0.25 * tw) / t
    x, y, z = k * x, k * y, k * z
    n2 = x * x + y * y + z * z
    if n2 > 1.0:
        f = -1.0 / n2
        x, y, z = f * x, f * y, f * z
    return np.array([x, y, z])


def log(r) -> np.ndarray:
    """Rotation vector (3,) [rad] of MRP ``r`` (3,): ``4 atan(|r|) r/|r|``, angle in [0, pi].

    A non-principal ``r`` (``|r| > 1``) is replaced by its shadow first.
    """
    a = vector(r, 3, "r")
    m = scalar_math(a)
    x, y, z = a.tolist()
    n2 = x * x + y * y + z * z
    if n2 > 1.0:
        f = -1.0 / n2
        x, y, z = f * x, f * y, f * z
        n2 = 1.0 / n2
    if n2 < _LOG_SERIES_N2:
        k = 4.0 - (4.0 / 3.0) * n2
    else:
        n = m.sqrt(n2)
        k = 4.0 * m.atan(n) / n
    return np.array([k * x, k * y, k * z])


def shadow(r) -> np.ndarray:
    """Shadow MRP ``-r / |r|^2`` (3,), the same rotation; ``|r|^2`` is floored at 1e-10 as in the reference."""
    a = vector(r, 3, "r")
    x, y, z = a.tolist()
    n2 = x * x + y * y + z * z
    if n2 < _SHADOW_FLOOR:
        n2 = _SHADOW_FLOOR + 0.0 * n2
    f = -1.0 / n2
    return np.array([f * x, f * y, f * z])


def inverse(r) -> np.ndarray:
    """MRP (3,) of the inverse rotation: ``-r``."""
    a = vector(r, 3, "r")
    x, y, z = a.tolist()
    return np.array([-x, -y, -z])


def product(a, b) -> np.ndarray:
    """MRP (3,) of the composition ``R(a) R(b)`` ("apply b, then a"), i.e. ``q_a (x) q_b``; principal chart.

    With ``N = (1 - |a|^2) b + (1 - |b|^2) a + 2 a x b``, the product is ``N / d+`` with
    ``d+ = 1 + |a|^2 |b|^2 - 2 a.b`` or, equivalently as a rotation, its shadow
    ``-N / d-`` with ``d- = |a + b|^2``. The one with the larger denominator is
    returned: it is the principal one, and since ``d+ + d- = (1+|a|^2)(1+|b|^2)``
    that denominator is at least 1/2, so no floor is needed (the reference floored
    ``d+`` at 1e-10 and then applied the shadow switch).
    """
    va = vector(a, 3, "a")
    vb = vector(b, 3, "b")
    a1, a2, a3 = va.tolist()
    b1, b2, b3 = vb.tolist()
    na = a1 * a1 + a2 * a2 + a3 * a3
    nb = b1 * b1 + b2 * b2 + b3 * b3
    dot = a1 * b1 + a2 * b2 + a3 * b3
    fa = 1.0 - nb
    fb = 1.0 - na
    n1 = fb * b1 + fa * a1 + 2.0 * (a2 * b3 - a3 * b2)
    n2 = fb * b2 + fa * a2 + 2.0 * (a3 * b1 - a1 * b3)
    n3 = fb * b3 + fa * a3 + 2.0 * (a1 * b2 - a2 * b1)
    d_plus = 1.0 + na * nb - 2.0 * dot
    d_minus = na + nb + 2.0 * dot
    f = 1.0 / d_plus if d_plus >= d_minus else -1.0 / d_minus
    return np.array([f * n1, f * n2, f * n3])


def to_matrix(r) -> np.ndarray:
    """Rotation matrix (body to world) of MRP ``r``: ``I + (8 [r]x^2 + 4 (1 - |r|^2) [r]x) / (1 + |r|^2)^2``.

    The active form (+4), consistent with :func:`to_quaternion`; valid for any ``r``.
    """
    a = vector(r, 3, "r")
    x, y, z = a.tolist()
    n2 = x * x + y * y + z * z
    d = 1.0 / ((1.0 + n2) * (1.0 + n2))
    e = 8.0 * d  # coefficient of [r]x^2 = r r^T - |r|^2 I
    g = 4.0 * (1.0 - n2) * d  # coefficient of [r]x
    xx, yy, zz = e * x * x, e * y * y, e * z * z
    xy, xz, yz = e * x * y, e * x * z, e * y * z
    gx, gy, gz = g * x, g * y, g * z
    en2 = e * n2
    return np.array(
        [
            [1.0 + xx - en2, xy - gz, xz + gy],
            [xy + gz, 1.0 + yy - en2, yz - gx],
            [xz - gy, yz + gx, 1.0 + zz - en2],
        ]
    )


def to_quaternion(r) -> np.ndarray:
    """Unit quaternion [w, x, y, z] of MRP ``r``: ``[(1 - |r|^2), 2 r] / (1 + |r|^2)``.

    The inverse stereographic projection, so ``w >= 0`` exactly when ``r`` is in the
    principal chart (``|r| <= 1``); a shadow ``r`` gives the negated quaternion.
    """
    a = vector(r, 3, "r")
    x, y, z = a.tolist()
    n2 = x * x + y * y + z * z
    f = 1.0 / (1.0 + n2)
    g = 2.0 * f
    return np.array([(1.0 - n2) * f, g * x, g * y, g * z])


def from_quaternion(q) -> np.ndarray:
    """MRP (3,) of the unit quaternion ``q = [w, x, y, z]``, in the principal chart.

    ``q`` is flipped to ``w >= 0`` first, then ``r = q_vec / (1 + w)`` (``1 + w >= 1``).
    Raises ValueError naming ``q`` when ``| |q|^2 - 1 | > 1e-6``.
    """
    a = unit_quaternion(q, "q")
    w, x, y, z = a.tolist()
    f = 1.0 / (1.0 + w) if w >= 0.0 else -1.0 / (1.0 - w)
    return np.array([f * x, f * y, f * z])


def in_principal_chart(r, margin: float = 1e-6) -> bool:
    """True when ``|r|^2 < (1 - margin)^2``: ``r`` is strictly inside the principal chart.

    The reference returned False for ``margin >= 1``; here a margin outside [0, 1)
    raises ValueError naming it.
    """
    a = vector(r, 3, "r")
    margin = float(margin)
    if not 0.0 <= margin < 1.0:
        raise ValueError(f"margin must be in [0, 1), got {margin!r}")
    x, y, z = (value_of(c) for c in a.tolist())
    return x * x + y * y + z * z < (1.0 - margin) ** 2
