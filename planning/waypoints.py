"""Septic waypoint trajectories and their differentially flat multirotor reference.

Frames and units: positions in m in the ENU world frame (x East, y North, z Up), time in s,
yaw in rad (counter-clockwise from East about +z, not wrapped), body frame FLU, gravity
``(0, 0, -g)`` with ``g = 9.80665 m/s^2`` unless given. Quaternions are Hamilton
``[w, x, y, z]``, body to world, ``w >= 0``.

The trajectory (the reference's ``waypointTrajectory``, CogniPilot/modelica_models
``Planning/Bezier``): segment ``i`` runs from waypoint ``i`` to ``i + 1`` in ``durations[i]``
seconds; its position is the septic (degree 7) Bezier curve with start conditions
``[W_i, V_i, 0, 0]`` and end conditions ``[W_{i+1}, V_{i+1}, 0, 0]`` (position, velocity,
acceleration, jerk), and its yaw is the cubic from ``yaw_i`` to ``yaw_{i+1}`` with zero rates
at both ends. At a query time ``t``:

1. ``tau = clamp(t, 0, sum(durations))``: before the start the trajectory holds the first
   waypoint, after the end the last one;
2. the active segment is the last ``i`` with ``tau >= start_i`` (at an exact knot time the
   *later* segment wins);
3. the local time is ``clamp(tau - start_i, 0, durations[i])``.

All outputs (including velocity, ..., snap) are the curve's values at the clamped time, as in
the reference: before the start the velocity is ``V_0`` and after the end ``V_{N-1}``
(both zero for rest-to-rest end points).

Smoothness at the knots. Position, velocity, acceleration and jerk are continuous across every
knot (they are imposed there: ``W_i``, ``V_i``, 0, 0). **Snap is not**: the four end
conditions per side fix all eight control points, and the snap that results at the two sides
of a knot differs. With ``Delta = W_{i+1} - W_i`` and ``T = durations[i]``,
``snap(0+) = 840 / T^4 (Delta - T (4 V_i + 3 V_{i+1}) / 7)`` and
``snap(T-) = -840 / T^4 (Delta - T (3 V_i + 4 V_{i+1}) / 7)``, so a rest-to-rest leg starts
with snap ``+840 Delta / T^4`` and ends with ``-840 Delta / T^4``: at a knot between two such
legs the snap jumps from ``-840 Delta_i / T_i^4`` to ``+840 Delta_{i+1} / T_{i+1}^4``
(e.g. -105 m/s^4 on z to +13.1 m/s^4 on x at the first corner of the mission box). In the
same way the yaw rate is continuous (zero at every knot) but the yaw acceleration jumps.
Consequently the flat reference's body rate is continuous across knots while its angular
acceleration and moment jump.

A rest-to-rest septic over a chord ``L`` in ``T`` seconds follows
``s(beta) = 35 beta^4 - 84 beta^5 + 70 beta^6 - 20 beta^7``; its peak speed is
``140 / 64 = 2.1875 L / T`` (at mid-leg) and its peak acceleration
``420 * 2 / (25 sqrt(20)) ~= 7.513 L / T^2`` (at ``beta = 1/2 -+ 1/sqrt(20)``).

Evaluation: at construction each segment's control polygon and its derivative polygons (the
reference's "ladder": position to snap, yaw to yaw acceleration) are computed once
(:class:`SegmentPolygons`) and, degree-elevated exactly to degree 7, packed into one
``18 x 8`` matrix per segment, so :meth:`WaypointTrajectory.sample` is one Bernstein basis
and one matrix-vector product (equal, to rounding, to De Casteljau on each polygon with
:func:`planning.bezier.evaluate`); :meth:`WaypointTrajectory.sample_many` does the same for
many times at once.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass, field

import numpy as np

from geometry import checks
from geometry import quaternion as _quaternion

from . import bezier

__all__ = [
    "STANDARD_GRAVITY_M_S2",
    "FlatReference",
    "SegmentPolygons",
    "TrajectorySample",
    "TrajectorySamples",
    "WaypointTrajectory",
    "flat_reference",
    "waypoint_durations",
]

STANDARD_GRAVITY_M_S2 = 9.80665
"""Standard gravity (m/s^2), the default magnitude of the world gravity ``(0, 0, -g)``."""

_SEPTIC_DEGREE = 7
_PACKED_ROWS = 18  # position, velocity, acceleration, jerk, snap (3 each), yaw, yaw rate, yaw accel.


# --- argument checks ------------------------------------------------------------------------


def _rows(value, name: str, columns: int | None = 3) -> np.ndarray:
    a = checks.finite_array(name, value)
    if a.ndim != 2 or (columns is not None and a.shape[1] != columns) or a.shape[1] < 1:
        want = f"(N, {columns})" if columns is not None else "(N, d)"
        raise ValueError(f"{name} must have shape {want}, got shape {a.shape}")
    return a


# --- durations ------------------------------------------------------------------------------


def waypoint_durations(waypoints, nominal_speed, minimum_duration=1.0) -> np.ndarray:
    """Segment durations (s): ``max(minimum_duration, |W_{i+1} - W_i| / nominal_speed)``.

    ``waypoints`` is ``N x d`` (``N >= 2``; m, ENU for the trajectories here),
    ``nominal_speed`` > 0 (m/s), ``minimum_duration`` > 0 (s). Returns ``(N - 1,)``. For
    the mission box of rdd2 §9.1 at 1 m/s and 1 s this is ``[2, 4, 4, 4, 4, 1.7, 1]``.
    """
    W = _rows(waypoints, "waypoints", columns=None)
    if W.shape[0] < 2:
        raise ValueError(f"waypoints must hold at least two rows, got {W.shape[0]}: {W.tolist()}")
    v = checks.positive("nominal_speed", nominal_speed, "m/s")
    T_min = checks.positive("minimum_duration", minimum_duration, "s")
    chords = np.linalg.norm(np.diff(W, axis=0), axis=1)
    return np.maximum(T_min, chords / v)


# --- records --------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False, slots=True)
class TrajectorySample:
    """The trajectory at one time (ENU world; m, s, rad)."""

    time_s: float
    """Trajectory time ``tau`` (s): the query time clamped to ``[0, total_duration_s]``."""
    segment: int
    """The active segment (0-based; the later one at an exact knot time)."""
    position: np.ndarray
    """Position (3,), m."""
    velocity: np.ndarray
    """Velocity (3,), m/s."""
    acceleration: np.ndarray
    """Acceleration (3,), m/s^2."""
    jerk: np.ndarray
    """Jerk (3,), m/s^3."""
    snap: np.ndarray
    """Snap (3,), m/s^4 (discontinuous at the knots; see the module docstring)."""
    yaw: float
    """Yaw (rad), counter-clockwise from East, not wrapped."""
    yaw_rate: float
    """Yaw rate (rad/s)."""
    yaw_acceleration: float
    """Yaw acceleration (rad/s^2)."""


@dataclass(frozen=True, eq=False)
class TrajectorySamples:
    """The trajectory at ``M`` times: the fields of :class:`TrajectorySample`, stacked."""

    time_s: np.ndarray
    """(M,) trajectory times (s), clamped to ``[0, total_duration_s]``."""
    segment: np.ndarray
    """(M,) active segments (int)."""
    position: np.ndarray
    """(M, 3), m."""
    velocity: np.ndarray
    """(M, 3), m/s."""
    acceleration: np.ndarray
    """(M, 3), m/s^2."""
    jerk: np.ndarray
    """(M, 3), m/s^3."""
    snap: np.ndarray
    """(M, 3), m/s^4."""
    yaw: np.ndarray
    """(M,), rad."""
    yaw_rate: np.ndarray
    """(M,), rad/s."""
    yaw_acceleration: np.ndarray
    """(M,), rad/s^2."""

    def __len__(self) -> int:
        return int(self.time_s.shape[0])

    def at(self, k: int) -> TrajectorySample:
        """Sample ``k`` as a :class:`TrajectorySample`."""
        return TrajectorySample(
            float(self.time_s[k]),
            int(self.segment[k]),
            self.position[k],
            self.velocity[k],
            self.acceleration[k],
            self.jerk[k],
            self.snap[k],
            float(self.yaw[k]),
            float(self.yaw_rate[k]),
            float(self.yaw_acceleration[k]),
        )


@dataclass(frozen=True, eq=False)
class SegmentPolygons:
    """One segment's cached control polygons (columns = control points, physical time)."""

    start_s: float
    """Segment start in trajectory time (s)."""
    duration_s: float
    """Segment duration (s)."""
    position: tuple[np.ndarray, ...]
    """The ladder ``(P, P', P'', P''', P'''')``: shapes ``3 x 8, 3 x 7, 3 x 6, 3 x 5, 3 x 4``
    (m, m/s, m/s^2, m/s^3, m/s^4)."""
    yaw: tuple[np.ndarray, ...]
    """The yaw ladder ``(Y, Y', Y'')``: shapes ``(4,), (3,), (2,)`` (rad, rad/s, rad/s^2)."""


@dataclass(frozen=True, eq=False)
class FlatReference:
    """The differentially flat multirotor reference at one time.

    ``R = [b1 b2 b3]`` (body FLU to world ENU) with ``b3`` the thrust axis, ``b2`` normal to
    ``b3`` and the heading ``h = (cos yaw, sin yaw, 0)``, ``b1 = b2 x b3``.
    """

    thrust_n: float
    """Collective thrust ``m |g e3 + a|`` (N), along body +z."""
    rotation: np.ndarray
    """Attitude ``R`` (3, 3), body to world."""
    quaternion_wxyz: np.ndarray
    """Attitude as a unit quaternion ``[w, x, y, z]`` (4,), body to world, ``w >= 0``."""
    body_rate_rad_s: np.ndarray
    """Angular velocity in the body frame (3,), rad/s: ``vee(R^T dR/dt)``."""
    body_angular_acceleration_rad_s2: np.ndarray
    """Angular acceleration in the body frame (3,), rad/s^2: ``d/dt`` of the body rate."""
    moment_n_m: np.ndarray
    """Body moment ``J alpha + omega x J omega`` (3,), N m, body frame."""
    heading_fallback: bool
    """True when ``|b3 x h| <= tol`` and the least-aligned world axis replaced the heading."""


# --- the trajectory -------------------------------------------------------------------------


def _packed_matrix(position: tuple[np.ndarray, ...], yaw: tuple[np.ndarray, ...]) -> np.ndarray:
    """The ladder elevated to degree 7 and stacked: ``18 x 8`` (rows in TrajectorySample order)."""
    rows = [bezier.elevate(P, _SEPTIC_DEGREE) for P in position]
    rows += [bezier.elevate(Y, _SEPTIC_DEGREE)[None, :] for Y in yaw]
    return np.vstack(rows)


@dataclass(frozen=True, eq=False, init=False)
class WaypointTrajectory:
    """A septic waypoint trajectory (immutable; see the module docstring for its semantics).

    ``WaypointTrajectory(waypoints, velocities=None, yaw=None, durations=None, *,
    nominal_speed=None, minimum_duration=1.0)``:

    * ``waypoints``: ``N x 3`` positions (m, ENU world), ``N >= 2``;
    * ``velocities``: ``N x 3`` commanded velocities at the waypoints (m/s); ``None`` = zeros
      (rest to rest at every waypoint);
    * ``yaw``: ``(N,)`` yaw at each waypoint (rad); ``None`` = zeros;
    * ``durations``: ``(N - 1,)`` segment durations (s, > 0); ``None`` = ``waypoint_durations(
      waypoints, nominal_speed, minimum_duration)`` (then ``nominal_speed`` is required).
    """

    waypoints: np.ndarray
    """(N, 3) waypoints, m, ENU."""
    velocities: np.ndarray
    """(N, 3) commanded velocities at the waypoints, m/s."""
    yaw: np.ndarray
    """(N,) yaw at the waypoints, rad."""
    durations: np.ndarray
    """(N - 1,) segment durations, s."""
    segment_starts: np.ndarray
    """(N - 1,) segment start times (s): the prefix sums of ``durations`` from 0."""
    total_duration_s: float
    """``sum(durations)`` (s)."""
    segments: tuple[SegmentPolygons, ...]
    """The cached ladder of each segment."""
    _packed: np.ndarray = field(repr=False)
    _starts: tuple[float, ...] = field(repr=False)
    _durations: tuple[float, ...] = field(repr=False)

    def __init__(
        self,
        waypoints,
        velocities=None,
        yaw=None,
        durations=None,
        *,
        nominal_speed=None,
        minimum_duration=1.0,
    ):
        W = _rows(waypoints, "waypoints")
        N = W.shape[0]
        if N < 2:
            raise ValueError(f"waypoints must hold at least two rows, got {N}: {W.tolist()}")
        if velocities is None:
            V = np.zeros_like(W)
        else:
            V = _rows(velocities, "velocities")
            if V.shape != W.shape:
                raise ValueError(f"velocities must have the shape of waypoints {W.shape}, got {V.shape}")
        if yaw is None:
            Y = np.zeros(N)
        else:
            Y = checks.finite_array("yaw", yaw)
            if Y.shape != (N,):
                raise ValueError(f"yaw must have shape ({N},) (one per waypoint), got shape {Y.shape}")
        if durations is None:
            if nominal_speed is None:
                raise ValueError("nominal_speed (m/s) is required when durations is None, got None")
            D = waypoint_durations(W, nominal_speed, minimum_duration)
        else:
            if nominal_speed is not None:
                raise ValueError(
                    f"give durations or nominal_speed, not both; got nominal_speed = {nominal_speed}"
                )
            D = checks.finite_array("durations", durations)
            if D.shape != (N - 1,):
                raise ValueError(
                    f"durations must have shape ({N - 1},) (one per segment), got shape {D.shape}"
                )
            if not np.all(D > 0.0):
                k = int(np.argmin(D > 0.0))
                raise ValueError(f"durations must be > 0 s; durations[{k}] = {D[k]}")
        starts = np.concatenate([[0.0], np.cumsum(D)[:-1]])
        total = float(np.sum(D))

        zeros = np.zeros((3, 2))
        segments = []
        packed = np.empty((N - 1, _PACKED_ROWS, _SEPTIC_DEGREE + 1))
        for i in range(N - 1):
            T = float(D[i])
            start = np.column_stack([W[i], V[i], zeros])
            end = np.column_stack([W[i + 1], V[i + 1], zeros])
            ladder = [bezier.septic_control_points(start, end, T)]
            for _ in range(4):
                ladder.append(bezier.derivative_control_points(ladder[-1], T))
            yaw_ladder = [bezier.cubic_control_points([Y[i], 0.0], [Y[i + 1], 0.0], T)]
            for _ in range(2):
                yaw_ladder.append(bezier.derivative_control_points(yaw_ladder[-1], T))
            position = tuple(checks.readonly(P) for P in ladder)
            yaw_polys = tuple(checks.readonly(P) for P in yaw_ladder)
            segments.append(SegmentPolygons(float(starts[i]), T, position, yaw_polys))
            packed[i] = _packed_matrix(position, yaw_polys)

        set_ = object.__setattr__
        set_(self, "waypoints", checks.readonly(W))
        set_(self, "velocities", checks.readonly(V))
        set_(self, "yaw", checks.readonly(Y))
        set_(self, "durations", checks.readonly(D))
        set_(self, "segment_starts", checks.readonly(starts))
        set_(self, "total_duration_s", total)
        set_(self, "segments", tuple(segments))
        set_(self, "_packed", checks.readonly(packed))
        set_(self, "_starts", tuple(float(s) for s in starts))
        set_(self, "_durations", tuple(float(d) for d in D))

    @classmethod
    def from_knot_times(cls, waypoints, knot_times, velocities=None, yaw=None) -> "WaypointTrajectory":
        """The trajectory reaching waypoint ``i`` at ``knot_times[i]`` (s).

        ``knot_times`` is ``(N,)``, finite, strictly increasing and starts at 0 (trajectory
        time); the durations are its differences.
        """
        K = checks.finite_array("knot_times", knot_times)
        n = np.shape(waypoints)[0] if np.ndim(waypoints) >= 1 else None
        if K.ndim != 1 or (n is not None and K.shape[0] != n):
            raise ValueError(f"knot_times must have shape ({n},) (one per waypoint), got shape {K.shape}")
        if K.shape[0] >= 1 and K[0] != 0.0:
            raise ValueError(f"knot_times must start at 0 s, got knot_times[0] = {K[0]}")
        steps = np.diff(K)
        if not np.all(steps > 0.0):
            k = int(np.argmin(steps > 0.0))
            raise ValueError(
                f"knot_times must be strictly increasing; knot_times[{k}] = {K[k]}, "
                f"knot_times[{k + 1}] = {K[k + 1]}"
            )
        return cls(waypoints, velocities, yaw, steps)

    @property
    def segment_count(self) -> int:
        """``N - 1``."""
        return len(self._durations)

    @property
    def knot_times(self) -> np.ndarray:
        """(N,) the times (s) at which the waypoints are reached: ``[0, starts[1:], total]``."""
        return np.append(self.segment_starts, self.total_duration_s)

    def _locate(self, t: float) -> tuple[float, int, float]:
        """``(tau, segment, beta)`` of one finite time."""
        tau = t
        if tau < 0.0:
            tau = 0.0
        elif tau > self.total_duration_s:
            tau = self.total_duration_s
        s = bisect_right(self._starts, tau) - 1
        T = self._durations[s]
        local = tau - self._starts[s]
        if local < 0.0:
            local = 0.0
        elif local > T:
            local = T
        return tau, s, local / T

    def sample(self, t) -> TrajectorySample:
        """The trajectory at time ``t`` (s, finite); see the module docstring for the clamping."""
        if type(t) is not float:
            t = checks.real("t", t, "s")
        elif t != t or t in (math.inf, -math.inf):
            raise ValueError(f"t must be finite, got {t!r}")
        tau, s, b = self._locate(t)
        u = 1.0 - b
        b2 = b * b
        b3 = b2 * b
        b4 = b2 * b2
        u2 = u * u
        u3 = u2 * u
        u4 = u2 * u2
        basis = (
            u4 * u3,
            7.0 * b * u3 * u3,
            21.0 * b2 * u4 * u,
            35.0 * b3 * u4,
            35.0 * b4 * u3,
            21.0 * b4 * b * u2,
            7.0 * b3 * b3 * u,
            b4 * b3,
        )
        y = self._packed[s].dot(basis)
        y.flags.writeable = False
        return TrajectorySample(
            tau,
            s,
            y[0:3],
            y[3:6],
            y[6:9],
            y[9:12],
            y[12:15],
            float(y[15]),
            float(y[16]),
            float(y[17]),
        )

    def sample_many(self, times) -> TrajectorySamples:
        """The trajectory at each of ``times`` (s, 1-D, finite, any order), vectorised."""
        t = checks.finite_array("times", times)
        if t.ndim != 1:
            raise ValueError(f"times must be 1-D, got shape {t.shape}")
        tau = np.clip(t, 0.0, self.total_duration_s)
        starts = self.segment_starts
        seg = np.searchsorted(starts, tau, side="right") - 1
        D = self.durations
        local = np.clip(tau - starts[seg], 0.0, D[seg])
        B = bezier.bernstein_basis(_SEPTIC_DEGREE, local / D[seg])
        Y = np.empty((t.shape[0], _PACKED_ROWS))
        for s in np.unique(seg):
            mask = seg == s
            Y[mask] = B[mask] @ self._packed[s].T
        Y.flags.writeable = False
        return TrajectorySamples(
            checks.readonly(tau),
            checks.readonly(seg),
            Y[:, 0:3],
            Y[:, 3:6],
            Y[:, 6:9],
            Y[:, 9:12],
            Y[:, 12:15],
            Y[:, 15],
            Y[:, 16],
            Y[:, 17],
        )


# --- flat reference -------------------------------------------------------------------------


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _lin(*terms):
    """``sum(c * v)`` over ``(c, v)`` pairs of 3-tuples."""
    x = y = z = 0.0
    for c, v in terms:
        x += c * v[0]
        y += c * v[1]
        z += c * v[2]
    return (x, y, z)


def _unit_with_derivatives(v, dv, ddv):
    """``u = v / |v|`` and its first two time derivatives, from those of ``v``."""
    n = math.sqrt(_dot(v, v))
    u = (v[0] / n, v[1] / n, v[2] / n)
    dn = _dot(u, dv)
    du = _lin((1.0 / n, dv), (-dn / n, u))
    ddn = _dot(du, dv) + _dot(u, ddv)
    ddu = _lin((1.0 / n, ddv), (-2.0 * dn / n, du), (-ddn / n, u))
    return u, du, ddu


def _vector3(value, name: str) -> tuple[float, float, float]:
    a = np.asarray(value)
    if a.shape != (3,) or a.dtype.kind not in "biuf":
        raise ValueError(f"{name} must be a real 3-vector, got {value!r}")
    x, y, z = a.tolist()
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ValueError(f"{name} must be finite, got {[x, y, z]}")
    return (float(x), float(y), float(z))


def _inertia(value) -> tuple[tuple[float, float, float], ...]:
    """The inertia as three rows of floats; ValueError unless a finite symmetric positive definite 3x3."""
    a = np.asarray(value)
    if a.dtype.kind not in "biuf" or a.shape not in ((3, 3), (3,)):
        raise ValueError(f"inertia_kg_m2 must be a real 3x3 matrix (or 3 principal moments), got {value!r}")
    J = np.diag(a.astype(float)) if a.shape == (3,) else a.astype(float)
    (j11, j12, j13), (j21, j22, j23), (j31, j32, j33) = rows = J.tolist()
    if not all(math.isfinite(x) for row in rows for x in row):
        raise ValueError(f"inertia_kg_m2 must be finite, got {rows}")
    scale = max(abs(x) for row in rows for x in row)
    if max(abs(j12 - j21), abs(j13 - j31), abs(j23 - j32)) > 1e-9 * scale:
        raise ValueError(f"inertia_kg_m2 must be symmetric, got {rows}")
    # Sylvester's criterion: the leading principal minors of a symmetric matrix are all > 0.
    minor2 = j11 * j22 - j12 * j21
    det = j11 * (j22 * j33 - j23 * j32) - j12 * (j21 * j33 - j23 * j31) + j13 * (j21 * j32 - j22 * j31)
    if not (j11 > 0.0 and minor2 > 0.0 and det > 0.0):
        raise ValueError(
            f"inertia_kg_m2 must be symmetric positive definite, got {rows} "
            f"(eigenvalues {np.linalg.eigvalsh(0.5 * (J + J.T)).tolist()})"
        )
    return tuple(tuple(row) for row in rows)


def flat_reference(
    sample,
    mass_kg,
    inertia_kg_m2,
    gravity_m_s2=STANDARD_GRAVITY_M_S2,
    tol=1e-6,
) -> FlatReference:
    """Thrust, attitude, body rate, angular acceleration and moment that fly ``sample``.

    ``sample`` is a :class:`TrajectorySample` (its ``acceleration``, ``jerk``, ``snap``,
    ``yaw``, ``yaw_rate``, ``yaw_acceleration`` are used); ``mass_kg`` > 0; ``inertia_kg_m2``
    a symmetric positive definite 3x3 body inertia (kg m^2, FLU body frame; 3 numbers = its
    diagonal); ``gravity_m_s2`` >= 0 the magnitude of the world gravity ``(0, 0, -g)``;
    ``tol`` > 0.

    The reference's ``flatReference``: thrust axis ``a_t = g e3 + a`` (its derivatives are
    jerk and snap), ``|a_t| > tol`` required, ``b3 = a_t / |a_t|`` with ``db3``, ``ddb3``
    differentiated analytically. Heading ``h = (cos yaw, sin yaw, 0)`` with its derivatives; if
    ``|b3 x h| <= tol`` the world axis along which ``b3`` has its smallest absolute component
    (the first on ties) replaces ``h``, with zero derivatives (``heading_fallback``).
    ``b2 = (b3 x h) / |b3 x h|``, ``b1 = b2 x b3``, ``R = [b1 b2 b3]``,
    ``omega = vee(R^T dR)``, ``alpha = vee(R^T (ddR - dR hat(omega)))`` (``= vee(R^T ddR)``,
    the dropped ``hat(omega)^2`` being symmetric), moment ``J alpha + omega x J omega``,
    thrust ``m |a_t|``.

    Because ``b2`` is normal to ``h``, the yaw is that of the body-3-1-2 Euler sequence
    (``R = Rz(yaw) Rx(roll) Ry(pitch)``): the horizontal projection of ``b2`` points to
    ``yaw + pi/2``. The horizontal projection of ``b1`` points to ``yaw`` only when ``b3``
    is tilted along or across the heading (or not at all), not for a general tilt.
    """
    m = checks.positive("mass_kg", mass_kg, "kg")
    J = _inertia(inertia_kg_m2)
    g = checks.real("gravity_m_s2", gravity_m_s2, "m/s^2")
    if g < 0.0:
        raise ValueError(f"gravity_m_s2 must be >= 0 (the magnitude of (0, 0, -g)), got {g}")
    tol = checks.positive("tol", tol)
    acc = _vector3(sample.acceleration, "sample.acceleration")
    jerk = _vector3(sample.jerk, "sample.jerk")
    snap = _vector3(sample.snap, "sample.snap")
    psi = checks.real("sample.yaw", sample.yaw, "rad")
    dpsi = checks.real("sample.yaw_rate", sample.yaw_rate, "rad/s")
    ddpsi = checks.real("sample.yaw_acceleration", sample.yaw_acceleration, "rad/s^2")

    a_t = (acc[0], acc[1], acc[2] + g)
    norm = math.sqrt(_dot(a_t, a_t))
    if not norm > tol:
        raise ValueError(
            f"the thrust axis g e3 + acceleration has norm {norm:.6g} <= tol = {tol:g} "
            f"(sample.acceleration = {list(acc)}, gravity_m_s2 = {g})"
        )
    b3, db3, ddb3 = _unit_with_derivatives(a_t, jerk, snap)

    c, s = math.cos(psi), math.sin(psi)
    h = (c, s, 0.0)
    dh = (-s * dpsi, c * dpsi, 0.0)
    ddh = (-s * ddpsi - c * dpsi * dpsi, c * ddpsi - s * dpsi * dpsi, 0.0)
    v = _cross(b3, h)
    fallback = not math.sqrt(_dot(v, v)) > tol
    if fallback:
        k = min(range(3), key=lambda i: abs(b3[i]))
        h = tuple(1.0 if i == k else 0.0 for i in range(3))
        dh = ddh = (0.0, 0.0, 0.0)
        v = _cross(b3, h)
    dv = _lin((1.0, _cross(db3, h)), (1.0, _cross(b3, dh)))
    ddv = _lin((1.0, _cross(ddb3, h)), (2.0, _cross(db3, dh)), (1.0, _cross(b3, ddh)))
    b2, db2, ddb2 = _unit_with_derivatives(v, dv, ddv)
    b1 = _cross(b2, b3)
    db1 = _lin((1.0, _cross(db2, b3)), (1.0, _cross(b2, db3)))
    ddb1 = _lin((1.0, _cross(ddb2, b3)), (2.0, _cross(db2, db3)), (1.0, _cross(b2, ddb3)))

    # (R^T X)_ij = b_i . x_j for X = [x1 x2 x3]; vee reads the antisymmetric part.
    omega = (
        0.5 * (_dot(b3, db2) - _dot(b2, db3)),
        0.5 * (_dot(b1, db3) - _dot(b3, db1)),
        0.5 * (_dot(b2, db1) - _dot(b1, db2)),
    )
    alpha = (
        0.5 * (_dot(b3, ddb2) - _dot(b2, ddb3)),
        0.5 * (_dot(b1, ddb3) - _dot(b3, ddb1)),
        0.5 * (_dot(b2, ddb1) - _dot(b1, ddb2)),
    )
    Jw = (_dot(J[0], omega), _dot(J[1], omega), _dot(J[2], omega))
    moment = _lin((1.0, (_dot(J[0], alpha), _dot(J[1], alpha), _dot(J[2], alpha))), (1.0, _cross(omega, Jw)))
    R = np.array([b1, b2, b3]).T
    q = _quaternion.from_matrix(R)
    return FlatReference(
        thrust_n=m * norm,
        rotation=checks.readonly(R),
        quaternion_wxyz=checks.readonly(q),
        body_rate_rad_s=checks.readonly(np.array(omega)),
        body_angular_acceleration_rad_s2=checks.readonly(np.array(alpha)),
        moment_n_m=checks.readonly(np.array(moment)),
        heading_fallback=fallback,
    )
