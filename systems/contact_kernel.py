"""The contact events' compiled float helpers: the contact points' heights (each, lowest, highest), and the
reach test (can any contact point touch the ground within a horizon?) with the phase it decides.

:func:`point_heights` gives ``h_i = p_z + (R r_i)_z`` (the heights of
:func:`systems.contact.point_kinematics`) from the state's quaternion directly, for the witnesses.

:func:`out_of_reach` reads a rigid-body state (the 13 leading entries ``[p_world, v_body, q_wxyz,
omega_body]``) and body points, and returns True when every point is surely above the ground for
the next ``horizon_s``: with ``h_i`` the point's height above the ground and ``hdot_i`` its vertical
world velocity (:func:`systems.contact.point_kinematics`),

    h_i > max(0, -hdot_i) H + (A + |omega|^2 |r_i|) H^2 / 2   for every point i,

where ``A`` bounds the vertical acceleration of a point from forces and angular acceleration and
``|omega|^2 |r_i|`` its centripetal part. :class:`systems.contact.GroundContactEvents` then offers
no witness for the step (none can trigger). Float only; numba nopython with an on-disk cache.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import F8, IN1, IN2, NONE, OUT1, kernel
from .rigid_body_kernel import rotation


@kernel()
def _vertical_row(x):
    """The third row ``(R_20, R_21, R_22)`` of the body-to-world matrix of the state's quaternion ``x[6:10]``."""
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    return 2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), qw * qw - qx * qx - qy * qy + qz * qz


@kernel((IN1, IN2, OUT1), (IN1, IN2, NONE))
def point_heights(x, points, out=None):
    """The heights ``p_z + (R r_i)_z`` (m, world z) of ``points`` ((n, 3), body FLU, m) at the rigid-body state
    ``x`` (``[p_world, v_body, q_wxyz, ...]``) into ``out``; returns it."""
    if out is None:
        out = np.empty(points.shape[0])
    r20, r21, r22 = _vertical_row(x)
    for i in range(points.shape[0]):
        out[i] = x[2] + r20 * points[i, 0] + r21 * points[i, 1] + r22 * points[i, 2]
    return out


@kernel()
def extreme_height(x, points, highest):
    """The lowest (``highest`` False) or highest height of :func:`point_heights` (m, world z), allocation-free."""
    r20, r21, r22 = _vertical_row(x)
    best = x[2] + r20 * points[0, 0] + r21 * points[0, 1] + r22 * points[0, 2]
    for i in range(1, points.shape[0]):
        h = x[2] + r20 * points[i, 0] + r21 * points[i, 1] + r22 * points[i, 2]
        if (h > best) if highest else (h < best):
            best = h
    return best


OUT_OF_REACH, ALL_ABOVE, ALL_BELOW, MIXED = 0, 1, 2, 3
"""The phases :func:`contact_phase` returns: no point can reach the ground within the horizon; every point free
and above the ground; every point in contact; anything else."""

FREE, CONTACT, LEAVING = 0, 1, 2
"""A point's contact memory (:class:`systems.contact.GroundContactEvents`): free (its touchdown armed), in contact
(since its touchdown), leaving (it crossed the ground upwards; its lift-off counts once it has risen the clearance
above the ground)."""


@kernel()
def resolved(memory, h, ground_z, clearance_m):
    """The state of a point of ``memory`` at height ``h``: a free point below the ground is in contact (a start
    or a reset there), a leaving one above the clearance free (a reset)."""
    if memory == FREE:
        return CONTACT if h < ground_z else FREE
    if memory == LEAVING and h >= ground_z + clearance_m:
        return FREE
    return int(memory)


@kernel((IN1, IN2, F8, F8, IN1, F8, F8))
def contact_phase(x, points, ground_z, clearance_m, memory, horizon_s, acceleration_m_s2):
    """The phase (:data:`OUT_OF_REACH`, :data:`ALL_ABOVE`, :data:`ALL_BELOW` or :data:`MIXED`) of ``points``
    against ``z = ground_z`` at the rigid-body state ``x`` with the points' ``memory`` (the reach test of
    :func:`out_of_reach` first; then :func:`resolved`: all free and above the ground, all in contact, or mixed)."""
    if out_of_reach(x, points, ground_z, horizon_s, acceleration_m_s2):
        return OUT_OF_REACH
    r20, r21, r22 = _vertical_row(x)
    above = touching = 0
    for i in range(points.shape[0]):
        h = x[2] + r20 * points[i, 0] + r21 * points[i, 1] + r22 * points[i, 2]
        state = resolved(memory[i], h, ground_z, clearance_m)
        if state == CONTACT:
            touching += 1
        elif state == FREE and h > ground_z:
            above += 1
    if above == points.shape[0]:
        return ALL_ABOVE
    if touching == points.shape[0]:
        return ALL_BELOW
    return MIXED


@kernel((IN1, IN2, F8, F8, F8))
def out_of_reach(x, points, ground_z, horizon_s, acceleration_m_s2):
    """True when no point of ``points`` ((n, 3), body FLU, m) can reach ``z = ground_z`` within ``horizon_s``."""
    R = rotation(x)
    pz = x[2]
    u, v, w = x[3], x[4], x[5]
    p, q, r = x[10], x[11], x[12]
    spin2 = p * p + q * q + r * r
    H = horizon_s
    for i in range(points.shape[0]):
        px, py, pzb = points[i, 0], points[i, 1], points[i, 2]
        height = pz + R[2, 0] * px + R[2, 1] * py + R[2, 2] * pzb - ground_z
        bx, by, bz = u + (q * pzb - r * py), v + (r * px - p * pzb), w + (p * py - q * px)
        rate = R[2, 0] * bx + R[2, 1] * by + R[2, 2] * bz
        reach = max(0.0, -rate) * H + 0.5 * (acceleration_m_s2 + spin2 * math.sqrt(px * px + py * py + pzb * pzb)) * H * H
        if not height > reach:
            return False
    return True
