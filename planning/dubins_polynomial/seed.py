"""The septic seed (§3.9): ``P = P' = 0`` at every junction and end, the junction curvature the
mean of the adjacent nominal curvatures, ``kappa' = 0`` inside."""

from __future__ import annotations

import numpy as np

from geometry import checks

from ..dubins import DubinsPath
from ..polynomials import hermite_coefficients
from .records import _DEGREE_COUNT, ACTIVE_SEGMENT_LENGTH, OffsetFit, _check_path, _Geometry, _geometry_of


def _boundary_curvatures(start_curvature, goal_curvature, start_curvature_derivative, goal_curvature_derivative):
    return (
        checks.real("start_curvature", start_curvature, "1/m"),
        checks.real("goal_curvature", goal_curvature, "1/m"),
        checks.real("start_curvature_derivative", start_curvature_derivative, "1/m^2"),
        checks.real("goal_curvature_derivative", goal_curvature_derivative, "1/m^2"),
    )


def _seed(geo: _Geometry, ks: float, kg: float, dks: float, dkg: float) -> OffsetFit:
    C = np.zeros((3, _DEGREE_COUNT))
    accepted = geo.path.length > ACTIVE_SEGMENT_LENGTH
    act = geo.active
    k = geo.curvatures
    for j, i in enumerate(act):
        prev = act[j - 1] if j > 0 else None
        nxt = act[j + 1] if j + 1 < len(act) else None
        k_start = ks if prev is None else 0.5 * (k[prev] + k[i])
        k_end = kg if nxt is None else 0.5 * (k[i] + k[nxt])
        d_start = dks if prev is None else 0.0
        d_end = dkg if nxt is None else 0.0
        fit = hermite_coefficients((0.0, 0.0, k_start - k[i], d_start), (0.0, 0.0, k_end - k[i], d_end), geo.lengths[i])
        accepted = accepted and fit.accepted
        C[i] = fit.coefficients
    return OffsetFit(C, bool(accepted))


def smooth_offsets(
    path: DubinsPath,
    start_curvature,
    goal_curvature,
    start_curvature_derivative=0.0,
    goal_curvature_derivative=0.0,
) -> OffsetFit:
    """The septic seed (§3.9): ``P = P' = 0`` at every end and junction, exact C3 continuity.

    On each active segment ``i`` the septic Hermite interpolant of
    ``(0, 0, kappa_start - k_i, kappa'_start)`` -> ``(0, 0, kappa_end - k_i, kappa'_end)``,
    where the curvature (1/m) at a path end is the given one, at a junction the mean of the
    two nominal curvatures, and ``kappa'`` (1/m^2) is the given one at the ends, 0 inside.
    Inactive segments keep zero rows. ``accepted`` = ``length > 1e-10`` and every Hermite
    solve accepted.
    """
    _check_path(path)
    boundary = _boundary_curvatures(
        start_curvature, goal_curvature, start_curvature_derivative, goal_curvature_derivative
    )
    return _seed(_geometry_of(path), *boundary)
