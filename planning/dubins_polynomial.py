"""Dubins-polynomial paths: a Dubins path smoothed by a polynomial left-normal offset.

The smooth curve is ``r(s) = c_n(s) + P(s) n(theta_n(s))``: the nominal Dubins point
``c_n`` and heading ``theta_n`` at nominal distance ``s``, displaced by ``P(s)`` (m) along
the nominal **left** normal ``n(theta) = (-sin theta, cos theta)``. ``P`` is one power-basis
polynomial per Dubins segment in the *local* nominal distance ``s`` (m, ``0 <= s <= L_i``
from the segment's start, ``L_i = radius * segment_lengths[i]``); the planners use septics
(8 coefficients, a ``3 x 8`` matrix ``C``), any count ``>= 1`` evaluates.

Frames and units: positions ``(x, y) = (east, north)`` in m; headings in rad CCW from east,
**unwrapped**; signed curvature ``kappa`` in 1/m, positive for a left (CCW) turn; ``sigma``
is the smooth curve's own arc length (m), ``dsigma/ds = |r'|`` the *metric scale*. The
unit-speed derivatives are ``T = dr/dsigma`` (unit tangent), ``T2 = d2r/dsigma2`` (1/m) and
``T3 = d3r/dsigma3`` (1/m^2); ``kappa = T x T2`` and ``dkappa/dsigma = T x T3`` (1/m^2).
Segments are numbered **1, 2, 3** as in the reference (``State.segment_index``, the
``segment_index`` arguments); row ``i - 1`` of ``C`` belongs to segment ``i``.

What is here (the reference is CogniPilot/modelica_models ``Planning/DubinsPolynomial``):

- :class:`SmoothPath` (path + coefficients), :class:`State`, :func:`evaluate`,
  :func:`evaluate_segment` and the vectorised :func:`sample`/:func:`sample_segments`.
- :func:`smooth_offsets`, the septic seed: ``P = P' = 0`` at every junction and end, the
  curvature at a junction the mean of the adjacent nominal curvatures, ``kappa' = 0``.
- :func:`joint_optimize_offsets`: one quadratic solve over the 8 free junction node values
  (weights on the integrated squared 0th..3rd offset derivatives, default
  ``(0.3, 1, 0, 50)``), then one closed-form repair of the junction derivatives through
  :func:`invert_normal_derivatives` and a Hermite refit; every failure returns the seed.
- :func:`junction_continuity_residual` (the acceptance certificate), :func:`derivative_cost`,
  :func:`check_metric_scale`, :func:`smooth_offset_coefficients` and :func:`smooth`.
- :func:`coordinated_roll_angle`, :func:`coordinated_roll_rate` (positive = bank left).

Thresholds (the reference's): a segment is *active* when ``L_i > 1e-10`` m; the joint
optimiser needs all ``L_i > 1e-8`` m; the junction slack is 1e-12 m; the metric scale must
exceed 1e-10; the free-node solve rejects a pivot ``<= 1e-11``.
"""

from __future__ import annotations

import math
import numbers
import warnings
from dataclasses import dataclass, field
from functools import lru_cache
from typing import NamedTuple, Sequence

import numpy as np
import scipy.linalg

from geometry import checks

from .dubins import DubinsPath, advance, segment_start_poses
from .polynomials import derivative_cost_matrix, hermite_coefficient_map, hermite_coefficients

__all__ = [
    "ACTIVE_SEGMENT_LENGTH",
    "OPTIMIZER_SEGMENT_LENGTH",
    "JUNCTION_SLACK",
    "METRIC_SCALE_FLOOR",
    "SOLVE_PIVOT_TOLERANCE",
    "DEFAULT_WEIGHTS",
    "STANDARD_GRAVITY",
    "SmoothPath",
    "State",
    "OffsetFit",
    "OffsetDerivatives",
    "nominal_curvature",
    "nominal_curvatures",
    "evaluate_segment",
    "evaluate",
    "sample",
    "sample_segments",
    "junction_fractions",
    "derivative_cost",
    "junction_continuity_residual",
    "check_metric_scale",
    "smooth_offsets",
    "invert_normal_derivatives",
    "joint_optimize_offsets",
    "smooth_offset_coefficients",
    "smooth",
    "coordinated_roll_angle",
    "coordinated_roll_rate",
]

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
STANDARD_GRAVITY = 9.80665
"""m/s^2."""

_DEGREE_COUNT = 8  # septic
_CURVATURE_SIGN = {"L": 1.0, "R": -1.0, "S": 0.0}


# --- records --------------------------------------------------------------------------------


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


def _derivative_rows(c: np.ndarray) -> tuple[tuple[float, ...], ...]:
    """``(P, P', P'', P''')`` coefficient tuples (highest power first, for Horner) of one row."""
    rows = []
    n = c.size
    for j in range(4):
        if j >= n:
            rows.append((0.0,))
            continue
        d = [float(c[i]) * math.perm(i, j) for i in range(j, n)]
        rows.append(tuple(reversed(d)))
    return tuple(rows)


def _derivative_matrix(C: np.ndarray) -> np.ndarray:
    """``(3, n, 4)``: column ``j`` holds the coefficients of ``P^(j)`` in powers ``0..n-1``."""
    n = C.shape[1]
    D = np.zeros((3, n, 4))
    for j in range(min(4, n)):
        factors = np.array([math.perm(i, j) for i in range(j, n)], dtype=float)
        D[:, : n - j, j] = C[:, j:] * factors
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
    _rows: tuple = field(init=False, repr=False, compare=False)
    _matrix: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        _check_path(self.path)
        C = _coefficient_matrix(self.coefficients).copy()
        C.setflags(write=False)
        object.__setattr__(self, "coefficients", C)
        object.__setattr__(self, "_rows", tuple(_derivative_rows(row) for row in C))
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


def _unpack(path, coefficients) -> tuple[DubinsPath, np.ndarray]:
    """``(DubinsPath, C)`` from ``(SmoothPath, None)`` or ``(DubinsPath, C)``."""
    if isinstance(path, SmoothPath):
        if coefficients is not None:
            raise ValueError("coefficients must be omitted when path is a SmoothPath")
        return path.path, path.coefficients
    _check_path(path)
    if coefficients is None:
        raise ValueError("coefficients are required with a DubinsPath")
    return path, _coefficient_matrix(coefficients)


def _not_count(value) -> bool:
    """True unless ``value`` is a (non-bool) integer."""
    return isinstance(value, bool) or not isinstance(value, numbers.Integral)


def _segment_number(segment_index) -> int:
    if _not_count(segment_index) or not 1 <= segment_index <= 3:
        raise ValueError(f"segment_index must be 1, 2 or 3, got {segment_index!r}")
    return int(segment_index)


def _fraction(fraction) -> float:
    f = checks.real("fraction", fraction)
    if not 0.0 <= f <= 1.0:
        raise ValueError(f"fraction must be within [0, 1], got {fraction!r}")
    return f


def _require_active(geo: _Geometry) -> None:
    if not geo.active:
        raise ValueError(
            f"path has no segment longer than {ACTIVE_SEGMENT_LENGTH:g} m (length {geo.path.length!r} m): "
            "nothing to evaluate"
        )


def _singular(segment: int, scale, s) -> ValueError:
    return ValueError(
        f"offset curve is singular on segment {segment} at s = {float(s):.6g} m: metric scale dsigma/ds = "
        f"{float(scale):.3g} <= {METRIC_SCALE_FLOOR:g}; increase the nominal radius or the offset penalty"
    )


# --- the state formulas (§3.4), written once for floats and for arrays ----------------------


def _frame_components(k, a, P1, P2, P3, sig):
    """Nominal-frame ``(t, n)`` components of T, T2, T3 and ``(kappa, kappa')``.

    ``r' = a t + P' n``, ``r'' = -2kP' t + (ka + P'') n``,
    ``r''' = (-3kP'' - k^2 a) t + (P''' - 3k^2 P') n`` with ``a = 1 - kP``; then
    ``T = r'/sig``, ``T2 = r''/sig^2 - r' ip/sig^4``,
    ``T3 = r'''/sig^3 - 3 r'' ip/sig^5 - r' ip'/sig^5 + 4 r' ip^2/sig^7`` with
    ``ip = r'.r''``, ``ip' = r''.r'' + r'.r'''``. The cross products are frame invariant.
    """
    t1, n1 = a, P1
    t2, n2 = -2.0 * k * P1, k * a + P2
    t3, n3 = -3.0 * k * P2 - k * k * a, P3 - 3.0 * k * k * P1
    ip = t1 * t2 + n1 * n2
    ipd = t2 * t2 + n2 * n2 + t1 * t3 + n1 * n3
    i1 = 1.0 / sig
    i2 = i1 * i1
    i3 = i2 * i1
    i4 = i2 * i2
    i5 = i4 * i1
    i7 = i5 * i2
    Tt, Tn = t1 * i1, n1 * i1
    A2 = ip * i4
    T2t, T2n = t2 * i2 - t1 * A2, n2 * i2 - n1 * A2
    B3 = 3.0 * ip * i5
    C3 = ipd * i5 - 4.0 * ip * ip * i7
    T3t = t3 * i3 - t2 * B3 - t1 * C3
    T3n = n3 * i3 - n2 * B3 - n1 * C3
    kappa = Tt * T2n - Tn * T2t
    kappa_d = Tt * T3n - Tn * T3t
    return Tt, Tn, T2t, T2n, T3t, T3n, kappa, kappa_d


def _horner(rev: tuple[float, ...], x: float) -> float:
    p = 0.0
    for c in rev:
        p = p * x + c
    return p


def _frozen(*values):
    out = []
    for v in values:
        a = np.asarray(v, dtype=float)
        a.setflags(write=False)
        out.append(a)
    return out


def _state_scalar(geo: _Geometry, rows, i: int, s: float) -> State:
    """State on segment ``i`` (0-based) at local distance ``s`` (already clipped)."""
    k = geo.curvatures[i]
    x, y, th = advance(geo.poses[i], geo.kinds[i], s / geo.radius, geo.radius)
    x, y, th = float(x), float(y), float(th)
    P0, P1, P2, P3 = (_horner(r, s) for r in rows)
    a = 1.0 - k * P0
    sig = math.sqrt(a * a + P1 * P1)
    if not sig > METRIC_SCALE_FLOOR:
        raise _singular(i + 1, sig, s)
    Tt, Tn, T2t, T2n, T3t, T3n, kappa, kappa_d = _frame_components(k, a, P1, P2, P3, sig)
    ct, st = math.cos(th), math.sin(th)
    position, T, T2, T3, Pd, nominal = _frozen(
        (x - P0 * st, y + P0 * ct),
        (Tt * ct - Tn * st, Tt * st + Tn * ct),
        (T2t * ct - T2n * st, T2t * st + T2n * ct),
        (T3t * ct - T3n * st, T3t * st + T3n * ct),
        (P0, P1, P2, P3),
        (x, y),
    )
    return State(
        position=position,
        heading=th + math.atan2(P1, a),
        first_derivative=T,
        second_derivative=T2,
        third_derivative=T3,
        curvature=kappa,
        curvature_derivative=kappa_d,
        offset=P0,
        offset_derivatives=Pd,
        metric_scale=sig,
        segment_index=i + 1,
        distance=s,
        nominal_position=nominal,
        nominal_heading=th,
    )


def _state_arrays(geo: _Geometry, D: np.ndarray, seg: np.ndarray, s: np.ndarray) -> State:
    """States at arrays of 0-based segment indices ``seg`` and clipped local distances ``s``."""
    N = s.size
    n = D.shape[1]
    x, y, th = np.empty(N), np.empty(N), np.empty(N)
    P = np.empty((N, 4))
    powers = np.empty((N, n))
    powers[:, 0] = 1.0
    for j in range(1, n):
        powers[:, j] = powers[:, j - 1] * s
    for i in range(3):
        m = seg == i
        if not m.any():
            continue
        pose = advance(geo.poses[i], geo.kinds[i], s[m] / geo.radius, geo.radius)
        x[m], y[m], th[m] = pose
        P[m] = powers[m] @ D[i]
    k = np.asarray(geo.curvatures)[seg]
    P0, P1, P2, P3 = P.T
    a = 1.0 - k * P0
    sig = np.sqrt(a * a + P1 * P1)
    bad = ~(sig > METRIC_SCALE_FLOOR)
    if bad.any():
        j = int(np.argmax(bad))
        raise _singular(int(seg[j]) + 1, sig[j], s[j])
    Tt, Tn, T2t, T2n, T3t, T3n, kappa, kappa_d = _frame_components(k, a, P1, P2, P3, sig)
    ct, st = np.cos(th), np.sin(th)

    def world(vt, vn):
        return np.stack([vt * ct - vn * st, vt * st + vn * ct], axis=-1)

    fields = _frozen(
        np.stack([x - P0 * st, y + P0 * ct], axis=-1),
        th + np.arctan2(P1, a),
        world(Tt, Tn),
        world(T2t, T2n),
        world(T3t, T3n),
        kappa,
        kappa_d,
        P0,
        P,
        sig,
        s,
        np.stack([x, y], axis=-1),
        th,
    )
    index = seg + 1
    index.setflags(write=False)
    position, heading, T, T2, T3, kappa, kappa_d, P0, P, sig, s, nominal, th = fields
    return State(position, heading, T, T2, T3, kappa, kappa_d, P0, P, sig, index, s, nominal, th)


# --- public evaluation ----------------------------------------------------------------------


def nominal_curvature(kind: str, radius) -> float:
    """The nominal curvature (1/m) of a segment ``kind``: ``+1/R`` for "L", ``-1/R`` for "R", 0 for "S"."""
    R = checks.positive("radius", radius, "m")
    if kind not in _CURVATURE_SIGN:
        raise ValueError(f"kind must be 'L', 'R' or 'S', got {kind!r}")
    return _CURVATURE_SIGN[kind] / R


def nominal_curvatures(path) -> tuple[float, float, float]:
    """The three segments' nominal curvatures (1/m) of a path (DubinsPath or SmoothPath)."""
    p = path.path if isinstance(path, SmoothPath) else path
    _check_path(p)
    return _geometry_of(p).curvatures


def _row_and_geometry(path, coefficients, segment_index):
    i = _segment_number(segment_index) - 1
    if isinstance(path, SmoothPath) and coefficients is None:
        return _geometry_of(path.path), path._rows[i], path._matrix[i], i
    _check_path(path.path if isinstance(path, SmoothPath) else path)
    p = path.path if isinstance(path, SmoothPath) else path
    try:
        c = np.array(coefficients, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"coefficients must be a real array, got {coefficients!r}") from None
    if c.ndim == 2:
        c = _coefficient_matrix(c)[i]
    elif c.ndim != 1 or c.size == 0 or not np.all(np.isfinite(c)):
        raise ValueError(f"coefficients must be one finite row (n,) or a (3, n) matrix, got shape {c.shape}")
    C = np.zeros((3, c.size))
    C[i] = c
    return _geometry_of(p), _derivative_rows(c), _derivative_matrix(C)[i], i


def _local_distance(geo: _Geometry, i: int, s):
    L = geo.lengths[i]
    a = np.asarray(s, dtype=float)
    ok = np.isfinite(a) & (a >= -JUNCTION_SLACK) & (a <= L + JUNCTION_SLACK)
    if not np.all(ok):
        bad = a[~ok] if a.ndim else a
        raise ValueError(
            f"s must be within [0, {L!r}] m (segment {i + 1}'s nominal length, slack {JUNCTION_SLACK:g}), "
            f"got {np.ravel(bad)[:5].tolist()}"
        )
    return np.clip(a, 0.0, L)


def evaluate_segment(path, coefficients, segment_index: int, s) -> State:
    """The smooth curve on one segment at local nominal distance ``s`` (m) (§3.4).

    ``path``: a DubinsPath with ``coefficients`` the segment's row ``(n,)`` or the whole
    ``(3, n)`` matrix, or a SmoothPath with ``coefficients=None``. ``segment_index``: 1..3.
    ``s`` must lie in ``[-1e-12, L_i + 1e-12]`` and is clipped to ``[0, L_i]``; a float gives a
    scalar State, an array a State of arrays. Raises ValueError if the metric scale is
    ``<= 1e-10`` (a singular offset: increase the nominal radius or the offset penalty).
    """
    geo, rows, Dcol, i = _row_and_geometry(path, coefficients, segment_index)
    local = _local_distance(geo, i, s)
    if local.ndim == 0:
        return _state_scalar(geo, rows, i, float(local))
    flat = local.ravel()
    D = np.zeros((3,) + Dcol.shape)
    D[i] = Dcol
    return _state_arrays(geo, D, np.full(flat.size, i), flat)


def _select(geo: _Geometry, f: float) -> tuple[int, float]:
    """(0-based segment, local distance) of fraction ``f`` (§3.5: the earlier segment at a junction)."""
    D = f * geo.path.length
    last = geo.active[-1]
    if f < 1.0:
        for i in geo.active:
            A, L = geo.offsets[i], geo.lengths[i]
            if D <= A + L + JUNCTION_SLACK:
                return i, min(max(D - A, 0.0), L)
    return last, geo.lengths[last]


def evaluate(smooth_path: SmoothPath, fraction) -> State:
    """The smooth curve at ``fraction`` in ``[0, 1]`` of the nominal length (§3.5).

    Nominal distance ``D = fraction * length``; the first active segment (``L_i > 1e-10``)
    with ``D <= A_i + L_i + 1e-12`` is taken (``A_i`` the accumulated length of the segments
    before it), so an exact junction belongs to the earlier segment; ``fraction = 1`` is the
    end of the last active segment.
    """
    if not isinstance(smooth_path, SmoothPath):
        raise ValueError(f"smooth_path must be a SmoothPath, got {type(smooth_path).__name__}")
    f = _fraction(fraction)
    geo = _geometry_of(smooth_path.path)
    _require_active(geo)
    i, s = _select(geo, f)
    return _state_scalar(geo, smooth_path._rows[i], i, s)


def sample(smooth_path: SmoothPath, fractions) -> State:
    """:func:`evaluate` at every fraction of a 1-D array (one numpy pass, no per-sample loop).

    Returns a State of arrays: ``(N,)`` scalars, ``(N, 2)`` vectors, ``(N, 4)`` offset derivatives.
    """
    if not isinstance(smooth_path, SmoothPath):
        raise ValueError(f"smooth_path must be a SmoothPath, got {type(smooth_path).__name__}")
    try:
        f = np.array(fractions, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"fractions must be real numbers, got {fractions!r}") from None
    ok = np.isfinite(f) & (f >= 0.0) & (f <= 1.0)
    if not np.all(ok):
        raise ValueError(f"fractions must be within [0, 1], got {f[~ok][:5].tolist()}")
    geo = _geometry_of(smooth_path.path)
    _require_active(geo)
    D = f * geo.path.length
    seg = np.full(f.size, -1)
    local = np.zeros(f.size)
    for i in geo.active:
        take = (seg < 0) & (D <= geo.offsets[i] + geo.lengths[i] + JUNCTION_SLACK) & (f < 1.0)
        seg[take] = i
        local[take] = D[take] - geo.offsets[i]
    last = geo.active[-1]
    rest = seg < 0
    seg[rest] = last
    local[rest] = geo.lengths[last]
    local = np.clip(local, 0.0, np.asarray(geo.lengths)[seg])
    return _state_arrays(geo, smooth_path._matrix, seg, local)


def sample_segments(smooth_path: SmoothPath, segment_indices, distances) -> State:
    """Vectorised :func:`evaluate_segment`: segments (1..3) and local distances (m), broadcast 1-D."""
    if not isinstance(smooth_path, SmoothPath):
        raise ValueError(f"smooth_path must be a SmoothPath, got {type(smooth_path).__name__}")
    idx = np.asarray(segment_indices)
    if idx.dtype.kind not in "iu" or not np.all((idx >= 1) & (idx <= 3)):
        raise ValueError(f"segment_indices must be integers in 1..3, got {segment_indices!r}")
    try:
        s = np.array(distances, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"distances must be real numbers, got {distances!r}") from None
    idx, s = (np.ravel(a) for a in np.broadcast_arrays(idx, s))
    geo = _geometry_of(smooth_path.path)
    seg = idx.astype(int) - 1
    L = np.asarray(geo.lengths)[seg]
    ok = np.isfinite(s) & (s >= -JUNCTION_SLACK) & (s <= L + JUNCTION_SLACK)
    if not np.all(ok):
        raise ValueError(f"distances must be within [0, L_i] m of their segments, got {s[~ok][:5].tolist()}")
    return _state_arrays(geo, smooth_path._matrix, seg, np.clip(s, 0.0, L))


def junction_fractions(path) -> tuple[float, ...]:
    """The fractions of the interior junctions between consecutive active segments."""
    p = path.path if isinstance(path, SmoothPath) else path
    _check_path(p)
    geo = _geometry_of(p)
    return tuple(geo.offsets[i] / p.length for i in geo.active[1:])


# --- costs and certificates -----------------------------------------------------------------


def derivative_cost(path, coefficients=None, k: int = 0) -> float:
    """``sum_i C_i^T Q_k(L_i) C_i``: the integrated squared ``k``-th offset derivative over the path.

    Units ``m^(3 - 2k)``. Zero-length segments contribute 0. ``path`` is a SmoothPath, or a
    DubinsPath with its ``(3, n)`` ``coefficients``.
    """
    p, C = _unpack(path, coefficients)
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
    p, C = _unpack(path, coefficients)
    geo = _geometry_of(p)
    rows = [_derivative_rows(c) for c in C]
    residual = 0.0
    for prev, i in zip(geo.active, geo.active[1:]):
        left = _state_scalar(geo, rows[prev], prev, geo.lengths[prev])
        right = _state_scalar(geo, rows[i], i, 0.0)
        for name in ("position", "first_derivative", "second_derivative", "third_derivative"):
            residual = max(residual, float(np.max(np.abs(getattr(left, name) - getattr(right, name)))))
    return residual


def check_metric_scale(
    path, coefficients=None, samples_per_segment: int = 101, minimum: float = METRIC_SCALE_FLOOR
) -> float:
    """The smallest metric scale ``|r'|`` on a uniform grid over each active segment.

    Raises ValueError naming the segment, the distance and the scale when it is ``<= minimum``
    (the offset reaches the nominal centre of curvature: increase the nominal radius or the
    offset penalty). Only ``P`` and ``P'`` are needed: ``|r'|^2 = (1 - kP)^2 + P'^2``.
    """
    p, C = _unpack(path, coefficients)
    if _not_count(samples_per_segment) or samples_per_segment < 2:
        raise ValueError(f"samples_per_segment must be an integer >= 2, got {samples_per_segment!r}")
    floor = checks.real("minimum", minimum)
    geo = _geometry_of(p)
    D = path._matrix if isinstance(path, SmoothPath) else _derivative_matrix(C)
    unit = np.linspace(0.0, 1.0, int(samples_per_segment))
    smallest = math.inf
    for i in geo.active:
        s = geo.lengths[i] * unit
        P0, P1 = (np.vander(s, D.shape[1], increasing=True) @ D[i][:, :2]).T
        sig = np.hypot(1.0 - geo.curvatures[i] * P0, P1)
        j = int(np.argmin(sig))
        if not sig[j] > floor:
            raise ValueError(
                f"offset curve is singular on segment {i + 1} at s = {s[j]:.6g} m: metric scale dsigma/ds = "
                f"{sig[j]:.3g} <= {floor:g}; increase the nominal radius or the offset penalty"
            )
        smallest = min(smallest, float(sig[j]))
    return smallest


# --- the septic seed (§3.9) -----------------------------------------------------------------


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
    rows = [_derivative_rows(c) for c in C]  # (P, P', P'', P''') per segment, for Horner
    starts = [[_horner(r, 0.0) for r in rows[i]] for i in range(3)]
    ends = [[_horner(r, L[i]) for r in rows[i]] for i in range(3)]

    # Repair (once): make n.T, n.T2, n.T3 of the true curve agree at each interior junction.
    repaired = []
    for j in (1, 2):
        left = _state_scalar(geo, rows[j - 1], j - 1, L[j - 1])
        right = _state_scalar(geo, rows[j], j, 0.0)
        th = geo.poses[j].heading
        n = np.array([-math.sin(th), math.cos(th)])
        nu = [
            float(n @ (0.5 * (left.first_derivative + right.first_derivative))),
            float(n @ (0.5 * (left.second_derivative + right.second_derivative))),
            float(n @ (0.5 * (left.third_derivative + right.third_derivative))),
        ]
        Pj = 0.5 * (left.offset + right.offset)
        inv_left = invert_normal_derivatives(Pj, k[j - 1], nu)
        inv_right = invert_normal_derivatives(Pj, k[j], nu)
        if not (inv_left.accepted and inv_right.accepted):
            return _seed(geo, ks, kg, dks, dkg)
        repaired.append((j, Pj, inv_left, inv_right))
    for j, Pj, inv_left, inv_right in repaired:
        ends[j - 1] = [Pj, inv_left.first, inv_left.second, inv_left.third]
        starts[j] = [Pj, inv_right.first, inv_right.second, inv_right.third]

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


# --- coordinated flight (§3.6) --------------------------------------------------------------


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
