"""The truth navigation record, compiled: :func:`systems.truth_navigation.truth_navigation` for floats.

One nopython kernel (numba, on-disk cache) writes the packed
:data:`systems.avionics.NAVIGATION_ESTIMATE` of a rigid-body state and specific force with the
same arithmetic as the generic function (a test compares the two on random states to 1e-12):
the unit quaternion and its rows for the world velocity and acceleration, then the record's
canonical quaternion (``w >= 0``), its raw Hamilton matrix, the B321 angles (Shoemake's
extraction with the gimbal-lock rule of :mod:`geometry.euler`) and the world angular velocity.
:func:`record` is the same record of :func:`systems.avionics.navigation_estimate` from its parts (the
estimators publish through it).
"""

from __future__ import annotations

import math

from geometry.euler import SINGULAR_TOLERANCE

from .jit import F8, IN1, OUT1, kernel

_SINGULAR_T2 = SINGULAR_TOLERANCE * SINGULAR_TOLERANCE


@kernel()
def _attitude(w, a, b, c, p, q, r, out):
    """Entries 12-33: the canonical unit quaternion, its raw Hamilton matrix, the B321 angles (roll, pitch,
    yaw), the body rates ``(p, q, r)`` and their world components."""
    n = math.sqrt(w * w + a * a + b * b + c * c)
    w, a, b, c = w / n, a / n, b / n, c / n
    if w < 0:
        w, a, b, c = -w, -a, -b, -c
    out[12], out[13], out[14], out[15] = w, a, b, c
    aa, bb, cc, dd = w * w, a * a, b * b, c * c
    bc, ad, bd, ac, cd, ab = a * b, w * c, a * c, w * b, b * c, w * a
    r00, r01, r02 = aa + bb - cc - dd, 2 * (bc - ad), 2 * (bd + ac)
    r10, r11, r12 = 2 * (bc + ad), aa - bb + cc - dd, 2 * (cd - ab)
    r20, r21, r22 = 2 * (bd - ac), 2 * (cd + ab), aa - bb - cc + dd
    out[16], out[17], out[18], out[19], out[20], out[21] = r00, r01, r02, r10, r11, r12
    out[22], out[23], out[24] = r20, r21, r22
    c2 = r00 * r00 + r10 * r10
    if c2 > _SINGULAR_T2:
        roll = math.atan2(r21, r22)
        pitch = math.atan2(-r20, math.sqrt(c2))
        sr, cr = math.sin(roll), math.cos(roll)  # yaw given roll, as geometry.euler.from_matrix
        yaw = math.atan2(sr * r02 - cr * r01, cr * r11 - sr * r12)
    else:
        roll = math.atan2(-r12, r11)
        pitch = math.atan2(-r20, c2)
        yaw = 0.0 * roll
    out[25], out[26], out[27] = roll, pitch, yaw
    out[28], out[29], out[30] = p, q, r
    out[31] = r00 * p + r01 * q + r02 * r
    out[32] = r10 * p + r11 * q + r12 * r
    out[33] = r20 * p + r21 * q + r22 * r


@kernel((F8, IN1, IN1, F8, F8, OUT1))
def truth_navigation(t, x, f, gravity, sequence, out):
    """The 34-entry navigation record of state ``x`` (13) and specific force ``f`` (3, FLU) into ``out``."""
    w, a, b, c = x[6], x[7], x[8], x[9]
    s = 1.0 / math.sqrt(w * w + a * a + b * b + c * c)
    w, a, b, c = w * s, a * s, b * s, c * s
    u00, u01, u02 = 1.0 - 2.0 * (b * b + c * c), 2.0 * (a * b - w * c), 2.0 * (a * c + w * b)
    u10, u11, u12 = 2.0 * (a * b + w * c), 1.0 - 2.0 * (a * a + c * c), 2.0 * (b * c - w * a)
    u20, u21, u22 = 2.0 * (a * c - w * b), 2.0 * (b * c + w * a), 1.0 - 2.0 * (a * a + b * b)
    vx, vy, vz = x[3], x[4], x[5]
    out[0], out[1], out[2] = t, 1.0, sequence
    out[3], out[4], out[5] = x[0], x[1], x[2]
    out[6] = u00 * vx + u01 * vy + u02 * vz
    out[7] = u10 * vx + u11 * vy + u12 * vz
    out[8] = u20 * vx + u21 * vy + u22 * vz
    out[9] = u00 * f[0] + u01 * f[1] + u02 * f[2]
    out[10] = u10 * f[0] + u11 * f[1] + u12 * f[2]
    out[11] = u20 * f[0] + u21 * f[1] + u22 * f[2] - gravity

    _attitude(w, a, b, c, x[10], x[11], x[12], out)


@kernel((F8, F8, F8, IN1, IN1, IN1, IN1, IN1, OUT1))
def record(t, valid, sequence, p, v, acceleration, q, omega, out):
    """The 34-entry record of :func:`systems.avionics.navigation_estimate` (position, velocity and acceleration
    in the world, quaternion ``q`` (normalised and made canonical here), body rates ``omega``) into ``out``."""
    out[0], out[1], out[2] = t, valid, sequence
    for i in range(3):
        out[3 + i], out[6 + i], out[9 + i] = p[i], v[i], acceleration[i]
    _attitude(q[0], q[1], q[2], q[3], omega[0], omega[1], omega[2], out)
