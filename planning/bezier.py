"""Bezier curves in physical time: evaluation, hodographs, septic and cubic boundary fits.

Layout (the reference's, CogniPilot/modelica_models ``Planning/Bezier`` after cyecca's
``bezier.py``): a curve of degree ``n`` over ``d`` signals is a ``d x (n + 1)`` array whose
*columns are control points* and whose *rows are signals*. A 1-D array of ``n + 1`` numbers
is accepted as one signal, and the results then drop the signal axis. A curve lives on
``0 <= t <= T`` (``T`` = ``duration`` in s) with Bezier parameter ``beta = t / T``; derivatives
are with respect to physical time ``t``, so the r-th derivative polygon carries ``1 / T**r``.
Positions are in whatever unit the control points are in (m in ENU world for the waypoint
trajectories of :mod:`planning.waypoints`).

* :func:`evaluate`: De Casteljau at ``beta = t / T``, **no clipping** (outside ``[0, T]`` the
  polynomial extrapolates), vectorised over any array of times.
* :func:`derivative_control_points`: the hodograph applied ``r`` times; stage ``j`` (1-based)
  maps ``P_i -> (n - j + 1) (P_{i+1} - P_i) / T``.
* :func:`septic_control_points`: the degree-7 curve meeting position, velocity, acceleration
  and jerk at both ends.
* :func:`cubic_control_points`: the degree-3 curve meeting value and rate at both ends (yaw).
* :func:`elevate`: exact degree elevation (used to pack several polygons into one
  evaluation).
"""

from __future__ import annotations

import math

import numpy as np

from geometry import checks

__all__ = [
    "bernstein_basis",
    "cubic_control_points",
    "derivative_control_points",
    "elevate",
    "elevation_matrix",
    "evaluate",
    "evaluate_derivative",
    "septic_control_points",
]


# --- argument checks ------------------------------------------------------------------------


def _control_points(control_points, name: str = "control_points") -> tuple[np.ndarray, bool]:
    """``(P, one_signal)``: ``P`` as a 2-D float array (signals x control points)."""
    P = checks.finite_array(name, control_points)
    if P.ndim == 1:
        P, one = P[None, :], True
    elif P.ndim == 2:
        one = False
    else:
        raise ValueError(f"{name} must be 1-D or 2-D (signals x control points), got shape {P.shape}")
    if P.shape[1] < 1 or P.shape[0] < 1:
        raise ValueError(f"{name} must hold at least one signal and one control point, got shape {P.shape}")
    return P, one


def _order(r, columns: int, name: str = "order") -> int:
    if isinstance(r, bool) or not isinstance(r, (int, np.integer)):
        raise ValueError(f"{name} must be an integer >= 0, got {r!r}")
    r = int(r)
    if r < 0 or r >= columns:
        raise ValueError(
            f"{name} must satisfy 0 <= {name} < number of control points ({columns}), got {r}"
        )
    return r


def _boundary(values, width: int, name: str) -> tuple[np.ndarray, bool]:
    """``values`` as ``d x width`` (one row per signal); a 1-D array of ``width`` is one signal."""
    a = checks.finite_array(name, values)
    if a.ndim == 1 and a.shape == (width,):
        return a[None, :], True
    if a.ndim == 2 and a.shape[1] == width and a.shape[0] >= 1:
        return a, False
    raise ValueError(f"{name} must have shape ({width},) or (signals, {width}), got shape {a.shape}")


def _boundaries(start, end, width: int, duration) -> tuple[np.ndarray, np.ndarray, bool, float]:
    """``(S, E, one, T)``: both boundaries as ``d x width`` (:func:`_boundary`), of one shape, and ``T > 0`` s."""
    S, one = _boundary(start, width, "start")
    E, one_end = _boundary(end, width, "end")
    if S.shape != E.shape or one != one_end:
        raise ValueError(
            f"start and end must have the same shape, got {np.shape(start)} and {np.shape(end)}"
        )
    return S, E, one, checks.positive("duration", duration, "s")


# --- evaluation -----------------------------------------------------------------------------


def evaluate(control_points, duration, t):
    """The curve at time(s) ``t`` (s) by De Casteljau at ``beta = t / duration``; no clipping.

    ``control_points`` is ``d x (n + 1)`` (columns = control points) or ``(n + 1,)``;
    ``duration`` > 0 s; ``t`` a scalar or an array of any shape (finite). Returns shape
    ``(d,) + shape(t)``, or ``shape(t)`` for a 1-D ``control_points`` (a float for scalar
    ``t`` then). Each De Casteljau stage is ``(1 - beta) Q_i + beta Q_{i+1}``, so the end
    points are reproduced exactly at ``beta = 0`` and ``beta = 1``.
    """
    P, one = _control_points(control_points)
    T = checks.positive("duration", duration, "s")
    tt = checks.finite_array("t", t)
    shape = tt.shape
    beta = (tt.reshape(-1) / T)[None, None, :]
    a = 1.0 - beta
    Q = np.repeat(P[:, :, None], beta.shape[2], axis=2)
    for _ in range(P.shape[1] - 1):
        Q = a * Q[:, :-1, :] + beta * Q[:, 1:, :]
    out = Q[:, 0, :].reshape((P.shape[0],) + shape)
    if one:
        out = out[0]
        return float(out) if out.ndim == 0 else out
    return out


def derivative_control_points(control_points, duration, order: int = 1) -> np.ndarray:
    """The control points of the ``order``-th time derivative (the hodograph applied ``order`` times).

    Stage ``j = 1..order`` maps ``P_i -> (n - j + 1) (P_{i+1} - P_i) / duration`` with ``n`` the
    degree of the input, so the result (``d x (n + 1 - order)``) is a derivative in physical
    time (unit of the control points per s**order). ``0 <= order < n + 1``; ``order = 0``
    returns a copy.
    """
    P, one = _control_points(control_points)
    T = checks.positive("duration", duration, "s")
    r = _order(order, P.shape[1])
    n = P.shape[1] - 1
    Q = P.copy()
    for j in range(1, r + 1):
        Q = ((n - j + 1) / T) * (Q[:, 1:] - Q[:, :-1])
    return Q[0] if one else Q


def evaluate_derivative(control_points, duration, t, order: int = 1):
    """The ``order``-th time derivative at ``t``: :func:`evaluate` of :func:`derivative_control_points`."""
    return evaluate(derivative_control_points(control_points, duration, order), duration, t)


def bernstein_basis(degree: int, beta) -> np.ndarray:
    """The Bernstein polynomials ``C(n, i) beta**i (1 - beta)**(n - i)``, ``i = 0..n``.

    ``beta`` a scalar (returns ``(n + 1,)``) or an array (returns ``shape(beta) + (n + 1,)``).
    ``P @ bernstein_basis(n, t / T)`` equals :func:`evaluate` (up to rounding).
    """
    if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)) or degree < 0:
        raise ValueError(f"degree must be an integer >= 0, got {degree!r}")
    n = int(degree)
    b = checks.finite_array("beta", beta)[..., None]
    i = np.arange(n + 1)
    comb = np.array([math.comb(n, k) for k in range(n + 1)], dtype=float)
    return comb * b**i * (1.0 - b) ** (n - i)


# --- degree elevation -----------------------------------------------------------------------


def elevation_matrix(degree: int, target_degree: int) -> np.ndarray:
    """``E`` (``(degree + 1) x (target_degree + 1)``) with ``P @ E`` the same curve at ``target_degree``.

    One elevation step from degree ``m`` is ``Q_i = (i / (m + 1)) P_{i-1} + (1 - i / (m + 1)) P_i``.
    """
    for name, v in (("degree", degree), ("target_degree", target_degree)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise ValueError(f"{name} must be an integer >= 0, got {v!r}")
    if target_degree < degree:
        raise ValueError(f"target_degree must be >= degree ({degree}), got {target_degree}")
    E = np.eye(degree + 1)
    for m in range(degree, target_degree):
        step = np.zeros((m + 1, m + 2))
        for i in range(m + 2):
            w = i / (m + 1)
            if i >= 1:
                step[i - 1, i] = w
            if i <= m:
                step[i, i] = 1.0 - w
        E = E @ step
    return E


def elevate(control_points, target_degree: int) -> np.ndarray:
    """The same curve written with ``target_degree + 1`` control points (exact degree elevation)."""
    P, one = _control_points(control_points)
    Q = P @ elevation_matrix(P.shape[1] - 1, target_degree)
    return Q[0] if one else Q


# --- boundary-value fits --------------------------------------------------------------------


def septic_control_points(start, end, duration) -> np.ndarray:
    """The 8 control points of the degree-7 curve with given end conditions.

    ``start`` and ``end`` are ``d x 4`` (or ``(4,)`` for one signal): columns position,
    velocity (/s), acceleration (/s**2) and jerk (/s**3) at ``t = 0`` and ``t = duration``.
    With ``T = duration`` (the reference's formulas)::

        P0 = S0              P1 = P0 + T S1 / 7
        P2 = T^2 S2 / 42 + 2 P1 - P0
        P3 = T^3 S3 / 210 + 3 P2 - 3 P1 + P0
        P7 = E0              P6 = P7 - T E1 / 7
        P5 = T^2 E2 / 42 + 2 P6 - P7
        P4 = P7 - 3 P6 + 3 P5 - T^3 E3 / 210

    Returns ``d x 8`` (or ``(8,)``).
    """
    S, E, one, T = _boundaries(start, end, 4, duration)
    P0 = S[:, 0]
    P1 = P0 + T * S[:, 1] / 7.0
    P2 = T**2 * S[:, 2] / 42.0 + 2.0 * P1 - P0
    P3 = T**3 * S[:, 3] / 210.0 + 3.0 * P2 - 3.0 * P1 + P0
    P7 = E[:, 0]
    P6 = P7 - T * E[:, 1] / 7.0
    P5 = T**2 * E[:, 2] / 42.0 + 2.0 * P6 - P7
    P4 = P7 - 3.0 * P6 + 3.0 * P5 - T**3 * E[:, 3] / 210.0
    P = np.stack([P0, P1, P2, P3, P4, P5, P6, P7], axis=1)
    return P[0] if one else P


def cubic_control_points(start, end, duration) -> np.ndarray:
    """The 4 control points of the cubic with value and rate given at both ends (used for yaw).

    ``start`` and ``end`` are ``d x 2`` (or ``(2,)``): columns value and rate (/s) at
    ``t = 0`` and ``t = duration``. ``P0 = y0``, ``P1 = y0 + T y0' / 3``, ``P2 = y1 - T y1' / 3``,
    ``P3 = y1``. Returns ``d x 4`` (or ``(4,)``).
    """
    S, E, one, T = _boundaries(start, end, 2, duration)
    P = np.stack(
        [S[:, 0], S[:, 0] + T * S[:, 1] / 3.0, E[:, 0] - T * E[:, 1] / 3.0, E[:, 0]], axis=1
    )
    return P[0] if one else P
