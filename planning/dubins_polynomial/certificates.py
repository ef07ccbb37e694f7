"""Costs and certificates of a smoothed path: derivative energy, junction continuity, metric scale."""

from __future__ import annotations

import math

import numpy as np

from geometry import checks

from ..polynomials import derivative_cost_matrix
from .evaluation import _evaluate, _offset_derivatives, _singular
from .records import METRIC_SCALE_FLOOR, _geometry_of, _not_count, _unpack


def derivative_cost(path, coefficients=None, k: int = 0) -> float:
    """``sum_i C_i^T Q_k(L_i) C_i``: the integrated squared ``k``-th offset derivative over the path.

    Units ``m^(3 - 2k)``. Zero-length segments contribute 0. ``path`` is a SmoothPath, or a
    DubinsPath with its ``(3, n)`` ``coefficients``.
    """
    p, C, _ = _unpack(path, coefficients)
    if _not_count(k) or k < 0:
        raise ValueError(f"k must be an integer >= 0, got {k!r}")
    total = 0.0
    for c, L in zip(C, p.segment_distances):
        if L > 0.0:
            total += float(c @ derivative_cost_matrix(C.shape[1], int(k), L) @ c)
    return total


def junction_continuity_residual(path, coefficients=None) -> float:
    """The acceptance certificate: max-abs jump of position, T, T2 and T3 over the junctions (§3.8).

    Compares the end (``s = L_prev``) of each active segment with the start (``s = 0``) of the
    next active one; 0 when there is at most one active segment. Mixed units (m, 1, 1/m, 1/m^2).
    """
    p, _, D = _unpack(path, coefficients)
    geo = _geometry_of(p)
    pairs = list(zip(geo.active, geo.active[1:]))
    if not pairs:
        return 0.0
    seg = np.array([i for pair in pairs for i in pair])  # (left, right) of each junction
    s = np.array([x for prev, _ in pairs for x in (geo.lengths[prev], 0.0)])
    st = _evaluate(geo, D, seg, s)
    residual = 0.0
    for name in ("position", "first_derivative", "second_derivative", "third_derivative"):
        v = getattr(st, name)
        residual = max(residual, float(np.max(np.abs(v[0::2] - v[1::2]))))
    return residual


def check_metric_scale(
    path, coefficients=None, samples_per_segment: int = 101, minimum: float = METRIC_SCALE_FLOOR
) -> float:
    """The smallest metric scale ``|r'|`` on a uniform grid over each active segment.

    Raises ValueError naming the segment, the distance and the scale when it is ``<= minimum``
    (the offset reaches the nominal centre of curvature: increase the nominal radius or the
    offset penalty). Only ``P`` and ``P'`` are needed: ``|r'|^2 = (1 - kP)^2 + P'^2``.
    """
    p, _, D = _unpack(path, coefficients)
    if _not_count(samples_per_segment) or samples_per_segment < 2:
        raise ValueError(f"samples_per_segment must be an integer >= 2, got {samples_per_segment!r}")
    floor = checks.real("minimum", minimum)
    geo = _geometry_of(p)
    unit = np.linspace(0.0, 1.0, int(samples_per_segment))
    smallest = math.inf
    for i in geo.active:
        s = geo.lengths[i] * unit
        P0, P1 = _offset_derivatives(D, i, s)[:, :2].T
        sig = np.hypot(1.0 - geo.curvatures[i] * P0, P1)
        j = int(np.argmin(sig))
        if not sig[j] > floor:
            raise _singular(i + 1, sig[j], s[j], floor)
        smallest = min(smallest, float(sig[j]))
    return smallest
