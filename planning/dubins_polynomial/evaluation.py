"""Evaluation of the smooth curve (§3.4, §3.5): one evaluator for a point and for many.

:func:`_evaluate` computes the :class:`State` at 0-based segments and clipped local
distances, as a single numpy pass over arrays; a scalar call is the same pass over one
sample, returned as floats. Every public entry point goes through it: :func:`evaluate`
and :func:`sample` (fractions of the nominal length), :func:`evaluate_segment` and
:func:`sample_segments` (local distances on a segment), and the certificate and the
optimiser's repair in the sibling modules.
"""

from __future__ import annotations

import numpy as np

from geometry import checks

from ..dubins import advance
from .records import (
    _CURVATURE_SIGN,
    ACTIVE_SEGMENT_LENGTH,
    JUNCTION_SLACK,
    METRIC_SCALE_FLOOR,
    SmoothPath,
    State,
    _coefficient_matrix,
    _derivative_matrix,
    _dubins_of,
    _Geometry,
    _geometry_of,
    _not_count,
)


def _singular(segment: int, scale, s, floor: float = METRIC_SCALE_FLOOR) -> ValueError:
    return ValueError(
        f"offset curve is singular on segment {segment} at s = {float(s):.6g} m: metric scale dsigma/ds = "
        f"{float(scale):.3g} <= {floor:g}; increase the nominal radius or the offset penalty"
    )


# --- the state formulas (§3.4) --------------------------------------------------------------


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


def _offset_derivatives(D: np.ndarray, seg: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``s.shape + (4,)``: ``(P, P', P'', P''')`` on 0-based segments ``seg`` at local distances ``s``.

    Horner's rule on the ``(3, n, 4)`` derivative matrix ``D``, elementwise, so a sample's
    value does not depend on the other samples of the call.
    """
    rows = D[seg]
    x = s[..., None]
    P = np.zeros(np.shape(s) + (4,))
    for c in range(D.shape[1] - 1, -1, -1):
        P *= x
        P += rows[..., c, :]
    return P


def _frozen(*values):
    out = []
    for v in values:
        a = np.asarray(v)
        a.setflags(write=False)
        out.append(a)
    return out


def _offset_frame(geo: _Geometry, D: np.ndarray, seg: np.ndarray, s: np.ndarray):
    """``(P, a, sig, _frame_components(...))`` of :func:`_evaluate` (the part the curvature needs), elementwise;
    raises ValueError at the first sample whose metric scale is ``<= 1e-10``."""
    P = _offset_derivatives(D, seg, s)
    k = np.asarray(geo.curvatures)[seg]
    P0, P1, P2, P3 = P.T
    a = 1.0 - k * P0
    sig = np.sqrt(a * a + P1 * P1)
    bad = ~(sig > METRIC_SCALE_FLOOR)
    if bad.any():
        j = int(np.argmax(bad))
        raise _singular(int(np.ravel(seg)[j]) + 1, np.ravel(sig)[j], np.ravel(s)[j])
    return P, a, sig, _frame_components(k, a, P1, P2, P3, sig)


def _evaluate(geo: _Geometry, D: np.ndarray, seg, s) -> State:
    """The one evaluator: the State on 0-based segments ``seg`` at clipped local distances ``s`` (m).

    ``seg`` (integers) and ``s`` (floats) have one shape: 1-D gives a State of arrays (a
    leading sample axis), 0-d a State of floats (an int ``segment_index``, ``(2,)`` and
    ``(4,)`` vectors). The same numpy expressions serve both, elementwise, so a scalar call
    equals the matching sample of an array call. ``D`` is the ``(3, n, 4)`` derivative
    matrix. Raises ValueError at the first sample whose metric scale is ``<= 1e-10``.
    """
    seg = np.asarray(seg, dtype=int)
    s = np.asarray(s, dtype=float)
    if seg.ndim == 0:  # one nominal pose
        x, y, th = advance(geo.poses[seg], geo.kinds[seg], s / geo.radius, geo.radius)
    else:  # the nominal poses, a pass per segment
        x, y, th = np.empty(s.shape), np.empty(s.shape), np.empty(s.shape)
        for i in range(3):
            m = seg == i
            if m.any():
                x[m], y[m], th[m] = advance(geo.poses[i], geo.kinds[i], s[m] / geo.radius, geo.radius)
    P, a, sig, (Tt, Tn, T2t, T2n, T3t, T3n, kappa, kappa_d) = _offset_frame(geo, D, seg, s)
    P0, P1 = P.T[:2]
    ct, st = np.cos(th), np.sin(th)
    tangent, normal = np.stack([ct, st], axis=-1), np.stack([-st, ct], axis=-1)
    nominal = np.stack([x, y], axis=-1)

    def world(vt, vn):
        return vt[..., None] * tangent + vn[..., None] * normal

    fields = _frozen(
        nominal + P0[..., None] * normal,
        th + np.arctan2(P1, a),
        world(Tt, Tn),
        world(T2t, T2n),
        world(T3t, T3n),
        kappa,
        kappa_d,
        P0,
        P,
        sig,
        seg + 1,
        s,
        nominal,
        th,
    )
    if s.ndim == 0:  # floats and an int, not 0-d arrays
        return State(*(v.item() if v.ndim == 0 else v for v in fields))
    return State(*fields)


# --- public evaluation ----------------------------------------------------------------------


def nominal_curvature(kind: str, radius) -> float:
    """The nominal curvature (1/m) of a segment ``kind``: ``+1/R`` for "L", ``-1/R`` for "R", 0 for "S"."""
    R = checks.positive("radius", radius, "m")
    if kind not in _CURVATURE_SIGN:
        raise ValueError(f"kind must be 'L', 'R' or 'S', got {kind!r}")
    return _CURVATURE_SIGN[kind] / R


def nominal_curvatures(path) -> tuple[float, float, float]:
    """The three segments' nominal curvatures (1/m) of a path (DubinsPath or SmoothPath)."""
    return _geometry_of(_dubins_of(path)).curvatures


def _segment_number(segment_index) -> int:
    if _not_count(segment_index) or not 1 <= segment_index <= 3:
        raise ValueError(f"segment_index must be 1, 2 or 3, got {segment_index!r}")
    return int(segment_index)


def _segment_matrix(path, coefficients, segment_index) -> tuple[_Geometry, np.ndarray, int]:
    """``(geometry, D, i)``: ``D`` the derivative matrix holding (at least) row ``i`` (0-based)."""
    i = _segment_number(segment_index) - 1
    if isinstance(path, SmoothPath) and coefficients is None:
        return _geometry_of(path.path), path._matrix, i
    p = _dubins_of(path)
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
    return _geometry_of(p), _derivative_matrix(C), i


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
    geo, D, i = _segment_matrix(path, coefficients, segment_index)
    local = _local_distance(geo, i, s)
    if local.ndim:
        local = local.ravel()
    return _evaluate(geo, D, np.full(local.shape, i), local)


def _require_smooth(smooth_path) -> None:
    if not isinstance(smooth_path, SmoothPath):
        raise ValueError(f"smooth_path must be a SmoothPath, got {type(smooth_path).__name__}")


def _active_geometry(smooth_path: SmoothPath) -> _Geometry:
    geo = _geometry_of(smooth_path.path)
    if not geo.active:
        raise ValueError(
            f"path has no segment longer than {ACTIVE_SEGMENT_LENGTH:g} m (length {geo.path.length!r} m): "
            "nothing to evaluate"
        )
    return geo


def _select(geo: _Geometry, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(0-based segments, local distances) of 1-D fractions ``f`` (§3.5: the earlier segment at a junction)."""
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
    return seg, np.clip(local, 0.0, np.asarray(geo.lengths)[seg])


def evaluate(smooth_path: SmoothPath, fraction) -> State:
    """The smooth curve at ``fraction`` in ``[0, 1]`` of the nominal length (§3.5).

    Nominal distance ``D = fraction * length``; the first active segment (``L_i > 1e-10``)
    with ``D <= A_i + L_i + 1e-12`` is taken (``A_i`` the accumulated length of the segments
    before it), so an exact junction belongs to the earlier segment; ``fraction = 1`` is the
    end of the last active segment.
    """
    _require_smooth(smooth_path)
    f = checks.real("fraction", fraction)
    if not 0.0 <= f <= 1.0:
        raise ValueError(f"fraction must be within [0, 1], got {fraction!r}")
    geo = _active_geometry(smooth_path)
    seg, local = _select(geo, np.array([f]))
    return _evaluate(geo, smooth_path._matrix, seg[0], local[0])


def sample(smooth_path: SmoothPath, fractions) -> State:
    """:func:`evaluate` at every fraction of a 1-D array (one numpy pass, no per-sample loop).

    Returns a State of arrays: ``(N,)`` scalars, ``(N, 2)`` vectors, ``(N, 4)`` offset derivatives.
    """
    _require_smooth(smooth_path)
    geo = _active_geometry(smooth_path)
    return _evaluate(geo, smooth_path._matrix, *_select(geo, _fractions(fractions)))


def _fractions(fractions) -> np.ndarray:
    """1-D fractions of the nominal length, each in [0, 1] (ValueError naming the first five that are not)."""
    try:
        f = np.array(fractions, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"fractions must be real numbers, got {fractions!r}") from None
    ok = np.isfinite(f) & (f >= 0.0) & (f <= 1.0)
    if not np.all(ok):
        raise ValueError(f"fractions must be within [0, 1], got {f[~ok][:5].tolist()}")
    return f


def sample_curvatures(smooth_path: SmoothPath, fractions, junction_sides: bool = False) -> tuple:
    """``(curvature, curvature_derivative, fractions)``: the ``curvature`` and ``curvature_derivative`` fields of
    :func:`sample` at the 1-D ``fractions`` (the same floats, without the poses and frames), and with
    ``junction_sides`` after them the fields of :func:`sample_segments` at the end of the earlier and the start of
    the later active segment of each interior junction, whose fractions (:func:`junction_fractions`, each
    twice) follow the given ones."""
    _require_smooth(smooth_path)
    f = _fractions(fractions)
    geo = _active_geometry(smooth_path)
    seg, s = _select(geo, f)
    if junction_sides:
        sides = [(i, side) for prev, nxt in zip(geo.active, geo.active[1:])
                 for i, side in ((prev, geo.lengths[prev]), (nxt, 0.0))]
        if sides:
            seg = np.concatenate([seg, [i for i, _ in sides]])
            s = np.concatenate([s, [side for _, side in sides]])
            f = np.concatenate([f, np.repeat(junction_fractions(smooth_path), 2)])
    components = _offset_frame(geo, smooth_path._matrix, seg, s)[3]
    return components[6], components[7], f


def sample_segments(smooth_path: SmoothPath, segment_indices, distances) -> State:
    """Vectorised :func:`evaluate_segment`: segments (1..3) and local distances (m), broadcast 1-D."""
    _require_smooth(smooth_path)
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
    return _evaluate(geo, smooth_path._matrix, seg, np.clip(s, 0.0, L))


def junction_fractions(path) -> tuple[float, ...]:
    """The fractions of the interior junctions between consecutive active segments."""
    p = _dubins_of(path)
    geo = _geometry_of(p)
    return tuple(geo.offsets[i] / p.length for i in geo.active[1:])
