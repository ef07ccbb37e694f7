"""The records of a Dubins-polynomial path, its thresholds, and the checks of its inputs.

:class:`SmoothPath` (a Dubins path and its ``(3, n)`` offset coefficients), :class:`State`
(the smooth curve at one point or at many), :class:`OffsetFit`, :class:`OffsetDerivatives`;
the per-path constants (segment lengths, offsets, curvatures, start poses) shared by every
other module of the package, and the offset-derivative coefficient matrix.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from ..dubins import DubinsPath, segment_start_poses
from ..polynomials import derivative_factors

ACTIVE_SEGMENT_LENGTH = 1e-10
"""m: segments at most this long are skipped by evaluation, the seed and the certificate."""
OPTIMIZER_SEGMENT_LENGTH = 1e-8
"""m: the joint optimiser needs all three segments longer than this, else it returns the seed."""
JUNCTION_SLACK = 1e-12
"""m: slack of the segment selection and of the local-distance guard."""
METRIC_SCALE_FLOOR = 1e-10
"""The metric scale ``dsigma/ds`` must exceed this (else the offset curve is singular)."""
SOLVE_PIVOT_TOLERANCE = 1e-11
"""Absolute LU pivot tolerance of the joint optimiser's free-node solve (the reference's)."""
DEFAULT_WEIGHTS = (0.3, 1.0, 0.0, 50.0)
"""Weights of the integrated squared 0th, 1st, 2nd and 3rd offset derivatives."""

_DEGREE_COUNT = 8  # septic
_CURVATURE_SIGN = {"L": 1.0, "R": -1.0, "S": 0.0}


@dataclass(frozen=True, eq=False)
class State:
    """The smooth curve at one point (floats), or at many (arrays with a leading sample axis).

    Vector fields are ``(2,)`` (``(N, 2)`` when sampled), ``offset_derivatives`` is ``(4,)``
    (``(N, 4)``); the scalar fields are floats (``(N,)`` arrays). Arrays are read-only.
    """

    position: np.ndarray
    """``r = c_n + P n`` (m, east/north)."""
    heading: float
    """``theta_n + atan2(P', 1 - k P)`` (rad, unwrapped)."""
    first_derivative: np.ndarray
    """Unit tangent ``T = dr/dsigma``."""
    second_derivative: np.ndarray
    """``T2 = d2r/dsigma2`` (1/m)."""
    third_derivative: np.ndarray
    """``T3 = d3r/dsigma3`` (1/m^2)."""
    curvature: float
    """Signed curvature ``kappa = T x T2`` (1/m, positive left)."""
    curvature_derivative: float
    """``dkappa/dsigma = T x T3`` (1/m^2) along the smooth curve's own arc length."""
    offset: float
    """``P`` (m, along the nominal left normal)."""
    offset_derivatives: np.ndarray
    """``(P, P', P'', P''')`` with respect to nominal distance: (m, 1, 1/m, 1/m^2)."""
    metric_scale: float
    """``dsigma/ds = |r'|`` (smooth arc length per nominal distance)."""
    segment_index: int
    """The segment, 1..3."""
    distance: float
    """Local nominal distance ``s`` (m) from the segment's start."""
    nominal_position: np.ndarray
    """The Dubins point ``c_n`` (m)."""
    nominal_heading: float
    """The Dubins heading ``theta_n`` (rad, unwrapped)."""


class OffsetFit(NamedTuple):
    """Offset coefficients and the acceptance flag (of the seed or the optimiser)."""

    coefficients: np.ndarray
    """``(3, 8)`` power-basis coefficients of ``P`` per segment, in local nominal distance (m)."""
    accepted: bool


class OffsetDerivatives(NamedTuple):
    """Result of :func:`invert_normal_derivatives`: ``(P', P'', P''')`` and the flag (zeros if rejected)."""

    first: float
    second: float
    third: float
    accepted: bool


class _Geometry:
    """Per-path constants: segment lengths, offsets, curvatures, start poses (internal, immutable use)."""

    __slots__ = ("path", "radius", "kinds", "lengths", "offsets", "active", "curvatures", "poses")

    def __init__(self, path: DubinsPath):
        self.path = path
        self.radius = float(path.radius)
        self.kinds = path.family.segments
        self.lengths = tuple(float(d) for d in path.segment_distances)
        offsets, a = [], 0.0
        for L in self.lengths:
            offsets.append(a)
            a += L  # the accumulated length counts every segment, active or not
        self.offsets = tuple(offsets)
        self.active = tuple(i for i, L in enumerate(self.lengths) if L > ACTIVE_SEGMENT_LENGTH)
        self.curvatures = tuple(_CURVATURE_SIGN[kind] / self.radius for kind in self.kinds)
        self.poses = segment_start_poses(path)


@lru_cache(maxsize=64)
def _geometry_of(path: DubinsPath) -> _Geometry:
    return _Geometry(path)


def _derivative_matrix(C: np.ndarray) -> np.ndarray:
    """``(3, n, 4)``: column ``j`` holds the coefficients of ``P^(j)`` in powers ``0..n-1``."""
    n = C.shape[1]
    D = np.zeros((3, n, 4))
    for j in range(min(4, n)):
        D[:, : n - j, j] = C[:, j:] * derivative_factors(n, j)
    return D


@dataclass(frozen=True, eq=False)
class SmoothPath:
    """A Dubins path and its offset coefficients (immutable; ``coefficients`` is a read-only copy).

    ``coefficients[i - 1]`` are the power-basis coefficients of ``P`` on segment ``i`` in the
    local nominal distance (m); build one with :func:`smooth`.
    """

    path: DubinsPath
    coefficients: np.ndarray
    """``(3, n)``, usually ``(3, 8)``."""
    _matrix: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        _check_path(self.path)
        C = _coefficient_matrix(self.coefficients).copy()
        C.setflags(write=False)
        object.__setattr__(self, "coefficients", C)
        D = _derivative_matrix(C)
        D.setflags(write=False)
        object.__setattr__(self, "_matrix", D)

    @property
    def length(self) -> float:
        """The nominal path length (m); the fractions of :func:`evaluate` are of this."""
        return float(self.path.length)

    @property
    def segment_distances(self) -> tuple[float, float, float]:
        """Nominal segment lengths ``L_i`` (m)."""
        return _geometry_of(self.path).lengths


# --- validation -----------------------------------------------------------------------------


def _check_path(path) -> None:
    if not isinstance(path, DubinsPath):
        raise ValueError(f"path must be a planning.dubins.DubinsPath, got {type(path).__name__}")
    if not path.feasible:
        raise ValueError(f"path: the {path.family.value} word is infeasible for this boundary problem")


def _coefficient_matrix(coefficients) -> np.ndarray:
    try:
        C = np.array(coefficients, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"coefficients must be a (3, n) array of real numbers, got {coefficients!r}") from None
    if C.ndim != 2 or C.shape[0] != 3 or C.shape[1] == 0:
        raise ValueError(f"coefficients must have shape (3, n) with n >= 1, got {C.shape}")
    if not np.all(np.isfinite(C)):
        raise ValueError("coefficients must be finite")
    return C


def _unpack(path, coefficients) -> tuple[DubinsPath, np.ndarray, np.ndarray]:
    """``(DubinsPath, C, D)`` from ``(SmoothPath, None)`` or ``(DubinsPath, C)``, ``D = _derivative_matrix(C)``."""
    if isinstance(path, SmoothPath):
        if coefficients is not None:
            raise ValueError("coefficients must be omitted when path is a SmoothPath")
        return path.path, path.coefficients, path._matrix
    _check_path(path)
    if coefficients is None:
        raise ValueError("coefficients are required with a DubinsPath")
    C = _coefficient_matrix(coefficients)
    return path, C, _derivative_matrix(C)


def _dubins_of(path) -> DubinsPath:
    """The checked DubinsPath of a DubinsPath or a SmoothPath."""
    p = path.path if isinstance(path, SmoothPath) else path
    _check_path(p)
    return p


def _not_count(value) -> bool:
    """True unless ``value`` is a (non-bool) integer."""
    return isinstance(value, bool) or not isinstance(value, numbers.Integral)
