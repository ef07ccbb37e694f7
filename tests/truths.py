"""Independent reference formulas that the tests check the project against.

Each function is written out from the textbook formula, with plain numpy and math, and
imports none of the project's own geometry code, so a test that compares the project with
one of these compares two independent derivations. Conventions: Hamilton quaternions
[w, x, y, z]; active (body-to-world) rotation matrices; rotation vectors v = theta * axis.

The derivative helpers check Jacobians: `central_difference` by finite differences and
`autodiff_value_and_jacobian` through pydrake's AutoDiffXd, both with one column per
(flattened) input and one row per (flattened) output.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

# --- rotations ----------------------------------------------------------------------------


def hamilton(p, q):
    """Hamilton product p ⊗ q of quaternions [w, x, y, z]."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return np.array(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ]
    )


def quat_to_matrix(q):
    """Body-to-world matrix of a *unit* Hamilton quaternion [w, x, y, z] (the 1 - 2(..) form)."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def axis_angle_quaternion(v):
    """Unit quaternion [cos(theta/2), sin(theta/2) axis] of the rotation vector v."""
    t = float(np.linalg.norm(v))
    if t == 0.0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate([[math.cos(t / 2)], math.sin(t / 2) * np.asarray(v) / t])


def skew(w):
    """The cross-product matrix: skew(w) @ u == np.cross(w, u)."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def rodrigues(v):
    """Rodrigues' formula I + sin(t)/t K + (1 - cos(t))/t^2 K^2, K = skew(v), t = |v|."""
    v = np.asarray(v, dtype=float)
    t = float(np.linalg.norm(v))
    K = skew(v)
    if t < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + math.sin(t) / t * K + (1 - math.cos(t)) / t**2 * (K @ K)


def Rx(a):
    """Active rotation by a about x."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def Ry(a):
    """Active rotation by a about y."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def Rz(a):
    """Active rotation by a about z."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# --- derivatives --------------------------------------------------------------------------


def central_difference(f, x, h=1e-6):
    """Jacobian of f at x by central differences: column i is (f(x + h e_i) - f(x - h e_i)) / 2h.

    x is taken as a float array and stepped element by element (in flattened order); each
    output is flattened to 1-D.
    """
    x = np.asarray(x, dtype=float)
    cols = []
    for i in range(x.size):
        d = np.zeros_like(x)
        d.flat[i] = h
        cols.append((np.asarray(f(x + d)).reshape(-1) - np.asarray(f(x - d)).reshape(-1)) / (2 * h))
    return np.stack(cols, axis=1)


def autodiff(x):
    """x as a 1-D object array of AutoDiffXd seeded with the identity (one derivative per entry)."""
    return InitializeAutoDiff(np.asarray(x, dtype=float)).flatten()


def autodiff_value_and_jacobian(f, x):
    """Value (flattened) and Jacobian of f at x through AutoDiffXd (inputs flattened to 1-D)."""
    out = np.asarray(f(autodiff(x)), dtype=object).reshape(-1)
    return ExtractValue(out).reshape(-1), ExtractGradient(out)
