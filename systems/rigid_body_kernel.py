"""The rigid body's vector field, compiled: :func:`systems.rigid_body.state_derivative` for floats.

One nopython kernel (numba, on-disk cache) with the same arithmetic, operation for
operation, as the generic function (which stays the definition and the AutoDiffXd /
Expression path); the compiled plants call it with the body wrench they computed.
:func:`pack` turns a :class:`~systems.rigid_body.RigidBodyParameters` into its array once.
"""

from __future__ import annotations

import numpy as np

from .jit import IN1, IN2, OUT1, kernel

SIZE = 21
"""``[1/m, g, k_q, J (9, row-major), J^-1 (9)]``."""


def pack(params) -> np.ndarray:
    """The kernel's parameter array of a :class:`~systems.rigid_body.RigidBodyParameters`."""
    _m, inv_m, g, k, J, J_inv = params._hot
    return np.array([inv_m, g, k, *J, *J_inv], dtype=float)


@kernel((IN1,))
def rotation(x):
    """The raw Hamilton matrix of the state's quaternion (as :func:`geometry.quaternion.to_matrix`)."""
    a, b, c, d = x[6], x[7], x[8], x[9]
    aa, bb, cc, dd = a * a, b * b, c * c, d * d
    bc, ad, bd, ac, cd, ab = b * c, a * d, b * d, a * c, c * d, a * b
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = aa + bb - cc - dd, 2 * (bc - ad), 2 * (bd + ac)
    R[1, 0], R[1, 1], R[1, 2] = 2 * (bc + ad), aa - bb + cc - dd, 2 * (cd - ab)
    R[2, 0], R[2, 1], R[2, 2] = 2 * (bd - ac), 2 * (cd + ab), aa - bb - cc + dd
    return R


@kernel((IN1, IN1, IN1, IN1, IN2, OUT1))
def derivative(x, force, moment, rb, R, out):
    """The 13 rigid-body derivatives of state ``x`` under the body wrench (gravity excluded) into ``out[:13]``."""
    u, v, w = x[3], x[4], x[5]
    qw, qx, qy, qz, wx, wy, wz = x[6], x[7], x[8], x[9], x[10], x[11], x[12]
    fx, fy, fz = force[0], force[1], force[2]
    mx, my, mz = moment[0], moment[1], moment[2]
    inv_m, g, k = rb[0], rb[1], rb[2]

    out[0] = R[0, 0] * u + R[0, 1] * v + R[0, 2] * w
    out[1] = R[1, 0] * u + R[1, 1] * v + R[1, 2] * w
    out[2] = R[2, 0] * u + R[2, 1] * v + R[2, 2] * w
    out[3] = fx * inv_m - g * R[2, 0] - (wy * w - wz * v)
    out[4] = fy * inv_m - g * R[2, 1] - (wz * u - wx * w)
    out[5] = fz * inv_m - g * R[2, 2] - (wx * v - wy * u)

    c = k * (qw * qw + qx * qx + qy * qy + qz * qz - 1.0)
    out[6] = -0.5 * (qx * wx + qy * wy + qz * wz) - c * qw
    out[7] = 0.5 * (qw * wx - qz * wy + qy * wz) - c * qx
    out[8] = 0.5 * (qz * wx + qw * wy - qx * wz) - c * qy
    out[9] = 0.5 * (-qy * wx + qx * wy + qw * wz) - c * qz

    hx = rb[3] * wx + rb[4] * wy + rb[5] * wz
    hy = rb[6] * wx + rb[7] * wy + rb[8] * wz
    hz = rb[9] * wx + rb[10] * wy + rb[11] * wz
    tx = mx - (wy * hz - wz * hy)
    ty = my - (wz * hx - wx * hz)
    tz = mz - (wx * hy - wy * hx)
    out[10] = rb[12] * tx + rb[13] * ty + rb[14] * tz
    out[11] = rb[15] * tx + rb[16] * ty + rb[17] * tz
    out[12] = rb[18] * tx + rb[19] * ty + rb[20] * tz
