"""Euler angles in all 24 conventions, and the B321 (yaw, pitch, roll) helpers.

Conventions
-----------
A convention is named like the reference: a letter and three axis digits
(1 = x, 2 = y, 3 = z), given in the order the rotations are applied.

* ``"B..."`` body-fixed (intrinsic): each rotation is about an axis of the frame
  already rotated, ``R = E(s1, a1) @ E(s2, a2) @ E(s3, a3)``.
  ``"B321"`` is ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` with angles ``(yaw, pitch, roll)``.
* ``"S..."`` space-fixed (extrinsic): each rotation is about a fixed world axis,
  ``R = E(s3, a3) @ E(s2, a2) @ E(s1, a1)``. ``"S123"`` is ``Rz(a3) @ Ry(a2) @ Rx(a1)``.

Intrinsic a-b-c with angles (al, be, ga) is extrinsic c-b-a with (ga, be, al).
``E`` are the active elementary rotations of :func:`elementary`, and ``R`` maps
body-frame vectors to the world frame (``v_world = R @ v_body``). Angles are in
radians, in the order the name gives the rotations. Proper sequences (121, 131,
212, 232, 313, 323) repeat the first axis; Tait-Bryan sequences (123, 132, 213,
231, 312, 321) use three distinct axes.

Principal ranges returned by :func:`from_matrix`
-------------------------------------------------
* Tait-Bryan: middle angle in [-pi/2, pi/2], outer angles in [-pi, pi].
* Proper: middle angle in [0, pi] for every proper sequence, outer angles in [-pi, pi].
  Deviation from the reference: its Shoemake extraction returned the middle
  angle in [-pi, 0] for the odd-parity proper sequences (B131, B212, B323, S131,
  S212, S323); here the other of the two solutions, ``(a1 + pi, -a2, a3 + pi)``,
  is returned, so all proper sequences share the textbook range and angles
  inside the principal ranges round-trip exactly. Matrices round-trip in both.
* Outer angles equal to -pi occur only on the atan2 branch cut (-pi and pi are
  the same angle).

Gimbal lock (``|sin a2|`` for proper or ``|cos a2|`` for Tait-Bryan at most
about 1e-12): the rotation that is leftmost in the matrix product takes angle 0
and the rightmost one takes the combined rotation, as in the reference. So
body-fixed results have ``angles[0] == 0`` (B321: yaw = 0, roll carries it) and
space-fixed results have ``angles[2] == 0``.

Every function runs on float arrays and on numpy object arrays of pydrake
``AutoDiffXd`` (see :mod:`geometry._scalar`); :func:`elementary` and
:func:`to_matrix` have no value branches and also take symbolic ``Expression``.
"""

from __future__ import annotations

import math

import numpy as np

from ._scalar import scalar_math, value_of, vector, matrix

__all__ = [
    "SEQUENCES",
    "PROPER_SEQUENCES",
    "TAIT_BRYAN_SEQUENCES",
    "SINGULAR_TOLERANCE",
    "parse_sequence",
    "is_proper",
    "elementary",
    "to_matrix",
    "from_matrix",
    "in_nonsingular_chart",
    "b321_to_quaternion",
    "b321_rates_matrix",
]

PROPER_SEQUENCES: tuple[str, ...] = ("121", "131", "212", "232", "313", "323")
TAIT_BRYAN_SEQUENCES: tuple[str, ...] = ("123", "132", "213", "231", "312", "321")
SEQUENCES: tuple[str, ...] = tuple(
    f"{kind}{digits}" for kind in "BS" for digits in PROPER_SEQUENCES + TAIT_BRYAN_SEQUENCES
)
"""All 24 convention names: B121 ... B321, then S121 ... S321."""

SINGULAR_TOLERANCE = 1e-12
"""Gimbal-lock threshold of :func:`from_matrix` on ``|sin a2|`` (proper) or ``|cos a2|`` (Tait-Bryan)."""

_SINGULAR_T2 = SINGULAR_TOLERANCE**2
_RATES_COS_TOLERANCE = 1e-9

# name -> (axes 0-based in the order of application, body_fixed)
_PARSED: dict[str, tuple[tuple[int, int, int], bool]] = {
    name: (tuple(int(d) - 1 for d in name[1:]), name[0] == "B") for name in SEQUENCES
}

# name -> precomputed plan of from_matrix: (i, j, k, proper, odd, body_fixed), 0-based,
# in the effective extrinsic order (seq3, seq2, seq1) for body-fixed, (seq1, seq2, seq3) else.
def _plan(name: str) -> tuple[int, int, int, bool, bool, bool]:
    axes, body = _PARSED[name]
    i, m, l = (axes[2], axes[1], axes[0]) if body else axes
    nxt, prv = (i + 1) % 3, (i + 2) % 3
    odd = m != nxt
    j, k = (prv, nxt) if odd else (nxt, prv)
    return i, j, k, i == l, odd, body


_PLANS = {name: _plan(name) for name in SEQUENCES}


def parse_sequence(sequence: str) -> tuple[tuple[int, int, int], bool]:
    """``(axes, body_fixed)`` of a convention name; axes 0-based (0 = x) in order of application.

    Raises ValueError naming ``sequence`` and the bad value for unknown names.
    """
    try:
        return _PARSED[sequence]
    except (KeyError, TypeError):
        raise ValueError(
            f"sequence must be one of {', '.join(SEQUENCES)}, got {sequence!r}"
        ) from None


def is_proper(sequence: str) -> bool:
    """True for proper Euler sequences (first axis repeated), False for Tait-Bryan."""
    axes, _ = parse_sequence(sequence)
    return axes[0] == axes[2]


_AXES = {1: 0, 2: 1, 3: 2, "x": 0, "y": 1, "z": 2}


def elementary(axis, angle) -> np.ndarray:
    """Active rotation matrix by ``angle`` [rad] about ``axis`` (1, 2, 3 or "x", "y", "z").

    ``Rx = [[1,0,0],[0,c,-s],[0,s,c]]``, ``Ry = [[c,0,s],[0,1,0],[-s,0,c]]``,
    ``Rz = [[c,-s,0],[s,c,0],[0,0,1]]``.
    """
    try:
        a = _AXES[axis]
    except (KeyError, TypeError):
        raise ValueError(f"axis must be one of 1, 2, 3, 'x', 'y', 'z', got {axis!r}") from None
    arr = np.asarray(angle)
    if arr.size != 1 or arr.ndim > 1:
        raise ValueError(f"angle must be a scalar [rad], got shape {arr.shape}: {angle!r}")
    (angle,) = vector(arr.reshape(1), 1, "angle").tolist()
    m = scalar_math(arr)
    c, s = m.cos(angle), m.sin(angle)
    if a == 0:
        rows = [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
    elif a == 1:
        rows = [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
    else:
        rows = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    return np.array(rows)


def to_matrix(angles, sequence: str = "B321") -> np.ndarray:
    """Rotation matrix (body to world) of Euler ``angles`` [rad] (3,) in convention ``sequence``."""
    a = vector(angles, 3, "angles")
    axes, body = parse_sequence(sequence)
    m = scalar_math(a)
    ang = a.tolist()
    if not body:  # extrinsic s1-s2-s3 with (a1, a2, a3) is intrinsic s3-s2-s1 with (a3, a2, a1)
        axes = (axes[2], axes[1], axes[0])
        ang = [ang[2], ang[1], ang[0]]
    # R = E(axes0) E(axes1) E(axes2): start from E(axes0), then right-multiply, which
    # rotates two columns: col_j <- c col_j + s col_k, col_k <- c col_k - s col_j,
    # with (j, k) the cyclic successors of the axis.
    c, s = m.cos(ang[0]), m.sin(ang[0])
    R = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    ax = axes[0]
    j, k = (ax + 1) % 3, (ax + 2) % 3
    R[j][j] = c
    R[k][j] = s
    R[j][k] = -s
    R[k][k] = c
    for n in (1, 2):
        ax = axes[n]
        c, s = m.cos(ang[n]), m.sin(ang[n])
        j, k = (ax + 1) % 3, (ax + 2) % 3
        for row in R:
            rj, rk = row[j], row[k]
            row[j] = c * rj + s * rk
            row[k] = c * rk - s * rj
    return np.array(R)


def from_matrix(R, sequence: str = "B321") -> np.ndarray:
    """Euler angles [rad] (3,) of rotation matrix ``R`` (body to world) in convention ``sequence``.

    Shoemake's extraction on the effective extrinsic axis order, except that the third angle is
    computed from the order-1 entries given the first (Day's form): near gimbal lock the first and
    third angles each come from entries of size ``|cos a2|`` (``|sin a2|``), whose rounding would
    make them err by 1e-16 over that size, while their combination is fixed by the order-1 entries;
    so the angles rebuild ``R`` to rounding everywhere (Shoemake's own: 4e-6 at ``|cos a2|`` 1e-10).
    Angles lie in the principal ranges of the module docstring, and the gimbal-lock rule there
    applies below :data:`SINGULAR_TOLERANCE`. ``R`` is not checked for orthonormality.
    """
    M = matrix(R, 3, 3, "R")
    plan = _PLANS.get(sequence) if isinstance(sequence, str) else None
    if plan is None:
        parse_sequence(sequence)  # raises the ValueError naming the value
    i, j, k, proper, odd, body = plan
    m = scalar_math(M)
    r = M.tolist()
    atan2 = m.atan2
    if proper:
        rij, rik = r[i][j], r[i][k]
        s2 = rij * rij + rik * rik
        if s2 > _SINGULAR_T2:
            sg = -1.0 if odd else 1.0  # odd parity: the solution with middle angle in [0, pi]
            a1 = atan2(sg * rij, sg * rik)
            a2 = atan2(m.sqrt(s2), r[i][i])
            s1, c1 = m.sin(a1), m.cos(a1)  # a3 from the order-1 entries, given a1 (robust near the lock)
            a3 = atan2(c1 * r[k][j] - s1 * r[k][k], c1 * r[j][j] - s1 * r[j][k])
        else:
            a1 = atan2(-r[j][k], r[j][j])
            a2 = atan2(s2, r[i][i])  # 0 or pi; s2 (not its sqrt) keeps derivatives finite
            a3 = 0.0 * a1
        if odd:
            a1, a3 = -a1, -a3
    else:
        rii, rji = r[i][i], r[j][i]
        c2 = rii * rii + rji * rji
        if c2 > _SINGULAR_T2:
            a1 = atan2(r[k][j], r[k][k])
            a2 = atan2(-r[k][i], m.sqrt(c2))
            s1, c1 = m.sin(a1), m.cos(a1)  # a3 from the order-1 entries, given a1 (robust near the lock)
            a3 = atan2(s1 * r[i][k] - c1 * r[i][j], c1 * r[j][j] - s1 * r[j][k])
        else:
            a1 = atan2(-r[j][k], r[j][j])
            a2 = atan2(-r[k][i], c2)  # +-pi/2
            a3 = 0.0 * a1
        if odd:
            a1, a2, a3 = -a1, -a2, -a3
    if body:
        return np.array([a3, a2, a1])
    return np.array([a1, a2, a3])


def _check_margin(margin) -> float:
    margin = float(margin)
    if not 0.0 <= margin < 1.0:
        raise ValueError(f"margin must be in [0, 1), got {margin!r}")
    return margin


def in_nonsingular_chart(angles, sequence: str = "B321", margin: float = 1e-6) -> bool:
    """True when ``angles`` are away from gimbal lock by more than ``margin``.

    Proper sequences need ``|sin a2| > margin``, Tait-Bryan ``|cos a2| > margin``.
    The reference returned False for ``margin >= 1``; here a margin outside [0, 1)
    raises ValueError naming it.
    """
    a = vector(angles, 3, "angles")
    margin = _check_margin(margin)
    a2 = value_of(a.tolist()[1])
    g = math.sin(a2) if is_proper(sequence) else math.cos(a2)
    return abs(g) > margin


def b321_to_quaternion(angles) -> np.ndarray:
    """Unit quaternion [w, x, y, z] of B321 ``angles = (yaw, pitch, roll)`` [rad].

    Closed half-angle form of ``qz(yaw) (x) qy(pitch) (x) qx(roll)``, the same
    rotation as ``to_matrix(angles, "B321")``. The sign is made canonical
    (``w >= 0``, the project convention); the reference returned the raw product.
    The flip is a value branch, so symbolic ``Expression`` is not supported here.
    """
    a = vector(angles, 3, "angles")
    m = scalar_math(a)
    yaw, pitch, roll = a.tolist()
    cy, sy = m.cos(0.5 * yaw), m.sin(0.5 * yaw)
    cp, sp = m.cos(0.5 * pitch), m.sin(0.5 * pitch)
    cr, sr = m.cos(0.5 * roll), m.sin(0.5 * roll)
    w = cy * cp * cr + sy * sp * sr
    x = cy * cp * sr - sy * sp * cr
    y = cy * sp * cr + sy * cp * sr
    z = sy * cp * cr - cy * sp * sr
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    return np.array([w, x, y, z])


def b321_rates_matrix(angles) -> np.ndarray:
    """The 3x3 ``J`` with ``[yaw_dot, pitch_dot, roll_dot] = J @ omega_body`` for B321 angles.

    ``angles = (yaw, pitch, roll)`` [rad]; ``omega_body`` [rad/s] is the body-frame
    angular velocity (FLU). ``J = [[0, sr/cp, cr/cp], [0, cr, -sr], [1, sr tp, cr tp]]``
    (the reference's ``right_jacobian``). It is singular at ``cos(pitch) = 0``: raises
    ValueError when ``|cos(pitch)| < 1e-9`` (the reference had no guard).
    """
    a = vector(angles, 3, "angles")
    m = scalar_math(a)
    _, pitch, roll = a.tolist()
    cp = m.cos(pitch)
    if abs(value_of(cp)) < _RATES_COS_TOLERANCE:
        raise ValueError(
            f"b321_rates_matrix is singular at pitch = {value_of(pitch)!r} rad "
            f"(|cos(pitch)| < {_RATES_COS_TOLERANCE:g}, gimbal lock)"
        )
    sp = m.sin(pitch)
    cr, sr = m.cos(roll), m.sin(roll)
    inv = 1.0 / cp
    tp = sp * inv
    return np.array(
        [
            [0.0, sr * inv, cr * inv],
            [0.0, cr, -sr],
            [1.0, sr * tp, cr * tp],
        ]
    )
