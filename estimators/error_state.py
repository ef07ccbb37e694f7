"""The nominal state of an aided strapdown navigator, its right-local SE_2(3) error, and correction admission.

State and error
---------------
The nominal state is a flat 16-vector ``[p (3), v (3), q (4), b_g (3), b_a (3)]``:
position and velocity in the ENU world frame (m, m/s), the Hamilton quaternion
``[w, x, y, z]`` body (FLU) to world, gyroscope and accelerometer biases in the
body frame (rad/s, m/s^2). The error is the local right perturbation of the
extended pose ``X = (p, v, q)`` on SE_2(3), ``X = X_hat Exp(xi)`` with
``xi = [rho_p, rho_v, phi]`` (position, velocity and attitude errors in body
axes), and additive biases: tangent order (15) ``[rho_p, rho_v, phi, db_g, db_a]``.
:func:`inject` applies a tangent, :func:`local_error` reads one back; they are
inverse to each other inside the principal domain ``|phi| < pi``. Both are the
group operations of :func:`geometry.se23.over` the quaternion representation
(:data:`EXTENDED_POSE`), so an injected attitude has the canonical sign ``w >= 0``
(the propagation keeps whatever sign it is given); every consumer of the nominal
quaternion is sign-invariant (rotation matrices, ``Log``, the published attitude is
canonical), so the sign never changes a number.

Admission
---------
A scalar is "finite" iff ``|x| < 1e30`` (:data:`FINITE_LIMIT`); residuals and
measurement covariances are checked before any arithmetic (:func:`residual_finite`,
:func:`covariance_usable`), then the innovation gate (:func:`gate_passes`).
"""

from __future__ import annotations

import numpy as np

from geometry import quaternion, rotations, se23

# --- constants (estimation.md §3, §5.1) ------------------------------------------------------

FINITE_LIMIT = 1e30
"""A scalar ``x`` is "finite" iff ``|x| < 1e30`` (false for NaN and +-Inf)."""
MINIMUM_SEED_QUATERNION_NORM = 1e-3
"""A quaternion shorter than this is not usable as a seed or a measurement."""
MAX_ATTITUDE_CORRECTION_RAD = 0.15
"""Attitude trust region: the largest attitude change one correction may make (rad)."""
FLOW_BORESIGHT_BODY = np.array([0.0, 0.0, -1.0])
"""The optical-flow camera looks along body -z (nadir), from the body origin."""
RANGE_DENOMINATOR_LIMIT = 1e-6
"""``|n . ray|`` at or below this: the boresight is parallel to the plane, the range is undefined."""

TANGENT_LENGTH = 15
NOMINAL_LENGTH = 16
PROCESS_NOISE_LENGTH = 12

POSITION = slice(0, 3)
VELOCITY = slice(3, 6)
ATTITUDE = slice(6, 10)
GYRO_BIAS = slice(10, 13)
ACCEL_BIAS = slice(13, 16)
"""Slices of the 16-entry nominal vector."""

ERR_POSITION = slice(0, 3)
ERR_VELOCITY = slice(3, 6)
ERR_ATTITUDE = slice(6, 9)
ERR_POSE = slice(0, 9)
ERR_GYRO_BIAS = slice(9, 12)
ERR_ACCEL_BIAS = slice(12, 15)
ERR_BIASES = slice(9, 15)
"""Slices of the 15-entry tangent (error) vector."""

BIASES = slice(10, 16)

EXTENDED_POSE = se23.over(rotations.QUATERNION)
"""SE_2(3) with elements ``(position, velocity, quaternion)`` (:class:`geometry._sek3.OverRotation`)."""


def finite(*arrays) -> bool:
    """Every entry of every array below :data:`FINITE_LIMIT` in magnitude."""
    for a in arrays:
        if not bool((np.abs(a) < FINITE_LIMIT).all()):
            return False
    return True


# --- nominal state and manifold primitives ------------------------------------------------------


def nominal_vector(position_world, velocity_world, attitude, gyroscope_bias_body=(0.0, 0.0, 0.0),
                   accelerometer_bias_body=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The 16-entry nominal state ``[p, v, q, b_g, b_a]`` (``q`` normalised)."""
    x = np.empty(NOMINAL_LENGTH)
    x[POSITION] = np.asarray(position_world, dtype=float).reshape(3)
    x[VELOCITY] = np.asarray(velocity_world, dtype=float).reshape(3)
    x[ATTITUDE] = quaternion.normalize(np.asarray(attitude, dtype=float).reshape(4))
    x[GYRO_BIAS] = np.asarray(gyroscope_bias_body, dtype=float).reshape(3)
    x[ACCEL_BIAS] = np.asarray(accelerometer_bias_body, dtype=float).reshape(3)
    return x


def nominal_finite(nominal) -> bool:
    """``nominalStateFinite``: every entry of p, v, q below 1e30 in magnitude."""
    return bool((np.abs(nominal[:10]) < FINITE_LIMIT).all())


def extended_pose(nominal) -> tuple:
    """The SE_2(3) element ``(p, v, q)`` of a nominal state (an :data:`EXTENDED_POSE` element)."""
    return nominal[POSITION], nominal[VELOCITY], nominal[ATTITUDE]


def inject(nominal, delta) -> np.ndarray:
    """``X_hat Exp(delta[0:9])`` on SE_2(3) (q renormalised, ``w >= 0``) and additive biases (``inject``/``injectVector``)."""
    x = np.asarray(nominal, dtype=float)
    d = np.asarray(delta, dtype=float)
    p, v, q = EXTENDED_POSE.compose(extended_pose(x), EXTENDED_POSE.exp(d[ERR_POSE]))
    out = np.empty(NOMINAL_LENGTH)
    out[POSITION] = p
    out[VELOCITY] = v
    out[ATTITUDE] = quaternion.normalize(q)
    out[BIASES] = x[BIASES] + d[ERR_BIASES]
    return out


def local_error(reference, nominal) -> np.ndarray:
    """``[Log(X_ref^-1 X); b_g - b_g,ref; b_a - b_a,ref]`` (15): the tangent that :func:`inject` maps ``reference`` to ``nominal``."""
    r = np.asarray(reference, dtype=float)
    x = np.asarray(nominal, dtype=float)
    G = EXTENDED_POSE
    e = np.empty(TANGENT_LENGTH)
    e[ERR_POSE] = G.log(G.compose(G.inverse(extended_pose(r)), extended_pose(x)))
    e[ERR_BIASES] = x[BIASES] - r[BIASES]
    return e


def range_to_plane(position_world, attitude, normal_world=(0.0, 0.0, 1.0), offset_m: float = 0.0) -> float:
    """Slant range from the body origin along the nadir boresight ``R(q) (0, 0, -1)`` to the plane ``n . p = d``.

    ``(d - n . p) / (n . ray)``; no guard: a boresight parallel to the plane divides
    by zero (callers test ``|n . ray| > RANGE_DENOMINATOR_LIMIT``), and a plane behind
    the camera gives a negative range.
    """
    n = np.asarray(normal_world, dtype=float)
    ray = quaternion.to_matrix(np.asarray(attitude, dtype=float)) @ FLOW_BORESIGHT_BODY
    return float((offset_m - n @ np.asarray(position_world, dtype=float)) / (n @ ray))


# --- correction admission --------------------------------------------------------------------


def covariance_usable(R) -> bool:
    """Measurement covariance admission: every diagonal in (0, 1e30) and every entry below 1e30 in magnitude."""
    d = np.diagonal(R)
    return bool((d > 0.0).all() and (d < FINITE_LIMIT).all() and (np.abs(R) < FINITE_LIMIT).all())


def residual_finite(r) -> bool:
    return bool((np.abs(r) < FINITE_LIMIT).all())


def gate_passes(nis: float, dof: int, gate: float) -> bool:
    """``0 <= NIS < 1e30`` and (``gate <= 0`` or ``NIS <= gate dof``)."""
    return 0.0 <= nis < FINITE_LIMIT and (gate <= 0.0 or nis <= gate * dof)


def innovation_test_ratio(nis: float, dof: int, gate: float) -> float:
    """The innovation test ratio ``NIS / (gate m)`` (<= 1 passes); ``NIS / m`` when the gate is disabled."""
    if dof <= 0:
        return 0.0
    return nis / (gate * dof) if gate > 0.0 else nis / dof
