"""The joint optimisation of the offsets (§3.10), its closed-form repair (§3.11), and :func:`smooth`.

One quadratic solve over the 8 free junction node values (weights on the integrated
squared 0th..3rd offset derivatives), then one repair of the junction derivatives through
:func:`invert_normal_derivatives` and a Hermite refit; every failure returns the seed.
"""

from __future__ import annotations

import math
import warnings
from functools import lru_cache
from typing import Sequence

import numpy as np
import scipy.linalg

from geometry import checks

from ..dubins import DubinsPath
from ..polynomials import derivative_cost_matrix, hermite_coefficient_map, hermite_coefficients
from .certificates import check_metric_scale
from .evaluation import _evaluate, _offset_derivatives
from .records import (
    _DEGREE_COUNT,
    DEFAULT_WEIGHTS,
    OPTIMIZER_SEGMENT_LENGTH,
    SOLVE_PIVOT_TOLERANCE,
    OffsetDerivatives,
    OffsetFit,
    SmoothPath,
    _check_path,
    _derivative_matrix,
    _geometry_of,
)
from .seed import _boundary_curvatures, _seed


# --- the inverse of the normal components (§3.11) -------------------------------------------


def invert_normal_derivatives(offset, nominal_curvature, normal_components) -> OffsetDerivatives:
    """``(P', P'', P''')`` that give the normal components ``nu = (n.T, n.T2, n.T3)`` (§3.11).

    ``offset``: ``P`` (m); ``nominal_curvature``: ``k`` (1/m); ``normal_components``: the
    nominal left normal's components of the unit tangent, of ``T2`` (1/m) and of ``T3``
    (1/m^2). The exact inverse of the forward formulas of :func:`evaluate_segment`.
    Rejected (zeros, ``accepted = False``) unless ``a = 1 - kP > 1e-8`` and ``|nu_1| < 1 - 1e-10``.
    """
    P = checks.real("offset", offset, "m")
    k = checks.real("nominal_curvature", nominal_curvature, "1/m")
    try:
        nu = np.array(normal_components, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"normal_components must be three real numbers, got {normal_components!r}") from None
    if nu.shape != (3,) or not np.all(np.isfinite(nu)):
        raise ValueError(f"normal_components must be three finite numbers, got {normal_components!r}")
    nu1, nu2, nu3 = (float(v) for v in nu)
    a = 1.0 - k * P
    if not (a > 1e-8 and abs(nu1) < 1.0 - 1e-10):
        return OffsetDerivatives(0.0, 0.0, 0.0, False)
    P1 = a * nu1 / math.sqrt(1.0 - nu1 * nu1)
    sig = math.sqrt(a * a + P1 * P1)
    sig4 = sig**4
    P2 = nu2 * sig4 / (a * a) - k * a - 2.0 * k * P1 * P1 / a
    tau1 = -2.0 * k * P1
    eta2 = k * a + P2
    ip = a * tau1 + P1 * eta2
    tau3 = -3.0 * k * P2 - k * k * a
    J = tau1 * tau1 + eta2 * eta2 + a * tau3
    sig5 = sig4 * sig
    rem = -3.0 * eta2 * ip / sig5 - P1 * J / sig5 + 4.0 * P1 * ip * ip / (sig5 * sig * sig)
    eta3 = (nu3 - rem) * sig5 / (a * a)
    P3 = eta3 + 3.0 * k * k * P1
    return OffsetDerivatives(P1, P2, P3, True)


# --- the joint optimiser (§3.10) ------------------------------------------------------------


@lru_cache(maxsize=None)
def _unit_energies() -> tuple[np.ndarray, ...]:
    """``G_k = M_1^T Q_1k M_1`` on the unit interval for the septic, ``k = 0..3``.

    With ``M(L) = diag(L^-i) M_1 diag(L^j)`` and ``Q_k(L) = L^(1-2k) diag(L^i) Q_1k diag(L^i)``
    the segment energy is ``E(L) = M^T (sum_k w_k Q_k) M = S (sum_k w_k L^(1-2k) G_k) S`` with
    ``S = diag(L^j)``: the same matrix as the reference's, without its ``L^7`` cancellations.
    """
    M1 = hermite_coefficient_map(4, 1.0).matrix
    out = []
    for k in range(4):
        G = M1.T @ derivative_cost_matrix(_DEGREE_COUNT, k, 1.0) @ M1
        G = 0.5 * (G + G.T)
        G.setflags(write=False)
        out.append(G)
    return tuple(out)


def _segment_energy(weights, L: float) -> np.ndarray:
    G = _unit_energies()
    inner = np.zeros((8, 8))
    for k, w in enumerate(weights):
        if w != 0.0:
            inner = inner + (w * L ** (1 - 2 * k)) * G[k]
    S = np.tile(L ** np.arange(4, dtype=float), 2)
    return S[:, None] * inner * S[None, :]


def _solve_pivoted(A: np.ndarray, b: np.ndarray, tolerance: float) -> tuple[np.ndarray, bool]:
    """LU with partial pivoting (LAPACK); rejected when a pivot magnitude is ``<= tolerance``."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", scipy.linalg.LinAlgWarning)
        lu, piv = scipy.linalg.lu_factor(A, check_finite=True)
    if not np.all(np.abs(np.diag(lu)) > tolerance):
        return np.zeros_like(b), False
    return scipy.linalg.lu_solve((lu, piv), b), True


def _weights(weights) -> tuple[float, float, float, float]:
    try:
        w = np.array(weights, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"weights must be four real numbers, got {weights!r}") from None
    if w.shape != (4,) or not np.all(np.isfinite(w)) or np.any(w < 0.0):
        raise ValueError(f"weights must be four finite numbers >= 0 (for derivatives 0..3), got {weights!r}")
    return tuple(float(v) for v in w)  # type: ignore[return-value]


def joint_optimize_offsets(
    path: DubinsPath,
    start_curvature,
    goal_curvature,
    start_curvature_derivative=0.0,
    goal_curvature_derivative=0.0,
    weights: Sequence[float] = DEFAULT_WEIGHTS,
    *,
    repair: bool = True,
) -> OffsetFit:
    """Jointly optimised septic offsets (§3.10): one quadratic solve, one closed-form repair.

    Node values ``y = (P, P', P'' + k, P''')`` at the start, the two junctions and the goal;
    the ends are fixed at ``(0, 0, kappa, kappa')`` (curvatures in 1/m, derivatives in
    1/m^2), the 8 junction values minimise ``sum_k w_k integral (P^(k))^2 ds`` over the path
    (``weights`` ``>= 0`` for ``k = 0..3``). The junction derivatives are then repaired so that
    the true curve's T, T2, T3 agree across each junction (:func:`invert_normal_derivatives`
    on the averaged normal components) and each segment is refitted.

    Returns the seed (:func:`smooth_offsets`) and its flag when any segment is ``<= 1e-8`` m,
    when the free-node solve meets a pivot ``<= 1e-11`` (e.g. all weights zero), when an
    inversion or a refit is rejected. ``repair=False`` (a diagnostic) returns the coefficients
    of the quadratic solve itself, before the repair: continuous in ``P``, ``P'``, ``P'''`` and
    ``P'' + k`` at the junctions, which is only approximately C3 for the true curve.
    """
    _check_path(path)
    ks, kg, dks, dkg = _boundary_curvatures(
        start_curvature, goal_curvature, start_curvature_derivative, goal_curvature_derivative
    )
    w = _weights(weights)
    geo = _geometry_of(path)
    L, k = geo.lengths, geo.curvatures
    if not all(length > OPTIMIZER_SEGMENT_LENGTH for length in L):
        return _seed(geo, ks, kg, dks, dkg)

    H = np.zeros((16, 16))
    g = np.zeros(16)
    maps, shifts = [], []
    for i in range(3):
        M, ok = hermite_coefficient_map(4, L[i])
        if not ok:
            return _seed(geo, ks, kg, dks, dkg)
        E = _segment_energy(w, L[i])
        o = np.zeros(8)
        o[2] = o[6] = -k[i]
        H[4 * i : 4 * i + 8, 4 * i : 4 * i + 8] += E
        g[4 * i : 4 * i + 8] += E @ o
        maps.append(M)
        shifts.append(o)
    Y = np.zeros(16)
    Y[0:4] = (0.0, 0.0, ks, dks)
    Y[12:16] = (0.0, 0.0, kg, dkg)
    free, fixed = slice(4, 12), np.r_[0:4, 12:16]
    rhs = -g[free] - H[free][:, fixed] @ Y[fixed]
    Yf, ok = _solve_pivoted(H[free, free], rhs, SOLVE_PIVOT_TOLERANCE)
    if not ok:
        return _seed(geo, ks, kg, dks, dkg)
    Y[free] = Yf

    C = np.array([maps[i] @ (Y[4 * i : 4 * i + 8] + shifts[i]) for i in range(3)])
    if not repair:
        return OffsetFit(C, True)
    D = _derivative_matrix(C)
    segments = np.arange(3)
    starts = _offset_derivatives(D, segments, np.zeros(3))  # (P, P', P'', P''') per segment
    ends = _offset_derivatives(D, segments, np.array(L))

    # Repair (once): make n.T, n.T2, n.T3 of the true curve agree at each interior junction.
    sides = _evaluate(geo, D, np.array([0, 1, 1, 2]), np.array([L[0], 0.0, L[1], 0.0]))  # (left, right) of each
    repaired = []
    for j in (1, 2):
        left, right = 2 * j - 2, 2 * j - 1
        th = geo.poses[j].heading
        n = np.array([-math.sin(th), math.cos(th)])
        nu = [
            float(n @ (0.5 * (getattr(sides, name)[left] + getattr(sides, name)[right])))
            for name in ("first_derivative", "second_derivative", "third_derivative")
        ]
        Pj = 0.5 * (sides.offset[left] + sides.offset[right])
        inv_left = invert_normal_derivatives(Pj, k[j - 1], nu)
        inv_right = invert_normal_derivatives(Pj, k[j], nu)
        if not (inv_left.accepted and inv_right.accepted):
            return _seed(geo, ks, kg, dks, dkg)
        repaired.append((j, Pj, inv_left, inv_right))
    for j, Pj, inv_left, inv_right in repaired:
        ends[j - 1] = (Pj, inv_left.first, inv_left.second, inv_left.third)
        starts[j] = (Pj, inv_right.first, inv_right.second, inv_right.third)

    out = np.zeros((3, _DEGREE_COUNT))
    for i in range(3):
        fit = hermite_coefficients(starts[i], ends[i], L[i])
        if not fit.accepted:
            return _seed(geo, ks, kg, dks, dkg)
        out[i] = fit.coefficients
    return OffsetFit(out, True)


def smooth_offset_coefficients(
    path: DubinsPath,
    start_curvature,
    goal_curvature,
    start_curvature_derivative=0.0,
    goal_curvature_derivative=0.0,
) -> np.ndarray:
    """:func:`joint_optimize_offsets` with the default weights; raises ValueError unless accepted."""
    fit = joint_optimize_offsets(
        path, start_curvature, goal_curvature, start_curvature_derivative, goal_curvature_derivative
    )
    if not fit.accepted:
        raise ValueError(
            f"smooth_offset_coefficients requires a positive-length nominal path (length {path.length!r} m)"
        )
    return fit.coefficients


def smooth(
    path: DubinsPath,
    start_curvature=0.0,
    goal_curvature=0.0,
    start_curvature_derivative=0.0,
    goal_curvature_derivative=0.0,
    weights: Sequence[float] = DEFAULT_WEIGHTS,
) -> SmoothPath:
    """The jointly optimised smooth path of a Dubins path (curvatures 1/m, derivatives 1/m^2).

    Raises ValueError when the optimiser (or its seed fallback) is not accepted ("requires a
    positive-length nominal path") and when the metric scale falls to ``<= 1e-10`` on a
    101-point grid per segment (:func:`check_metric_scale`).
    """
    fit = joint_optimize_offsets(
        path, start_curvature, goal_curvature, start_curvature_derivative, goal_curvature_derivative, weights
    )
    if not fit.accepted:
        raise ValueError(f"smooth requires a positive-length nominal path (length {path.length!r} m)")
    result = SmoothPath(path, fit.coefficients)
    check_metric_scale(result)
    return result
