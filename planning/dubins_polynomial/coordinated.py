"""Coordinated flight along a smoothed path (§3.6): bank angle and roll rate (positive = bank left)."""

from __future__ import annotations

import numpy as np

from geometry import checks


STANDARD_GRAVITY = 9.80665
"""m/s^2."""


def _real_array(name: str, value):
    # Not checks.finite_array: scalars or arrays, cast as numpy casts (ragged input named), and a
    # whole-value message (finite_array's index form reads "kappa[] = nan" for a scalar).
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be real, got {value!r}") from None
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return a


def _out(a):
    return float(a) if np.ndim(a) == 0 else a


def coordinated_roll_angle(kappa, speed, g=STANDARD_GRAVITY):
    """Bank angle (rad, positive = bank left) of a coordinated turn: ``atan(V^2 kappa / g)``.

    ``kappa``: signed curvature (1/m, float or array); ``speed`` V > 0 (m/s); ``g`` > 0 (m/s^2).
    """
    k = _real_array("kappa", kappa)
    V = checks.positive("speed", speed, "m/s")
    gg = checks.positive("g", g, "m/s^2")
    return _out(np.arctan(V * V * k / gg))


def coordinated_roll_rate(kappa, kappa_dot, speed, g=STANDARD_GRAVITY):
    """Roll rate (rad/s, positive = rolling left) of a coordinated turn flown at constant speed.

    ``V^3 kappa_dot / (g (1 + (V^2 kappa / g)^2))``: the time derivative of
    :func:`coordinated_roll_angle` along the path. ``kappa_dot`` is the curvature derivative
    **along arc length** ``dkappa/dsigma`` (1/m^2, ``State.curvature_derivative``), not per
    second; ``kappa`` (1/m), ``speed`` > 0 (m/s), ``g`` > 0 (m/s^2); floats or arrays.
    """
    k = _real_array("kappa", kappa)
    kd = _real_array("kappa_dot", kappa_dot)
    V = checks.positive("speed", speed, "m/s")
    gg = checks.positive("g", g, "m/s^2")
    q = V * V * k / gg
    return _out(V**3 * kd / (gg * (1.0 + q * q)))
