"""A flyable planned path through a waypoint route: Dubins legs, Dubins-polynomial smoothing, envelope check.

A waypoint route (``(n + 1, 3)`` ENU waypoints, segment ``k`` from row ``k - 1`` to row ``k``,
flown cyclically as a fixed-wing outer loop flies it) becomes one closed, curvature-continuous
path that an aircraft at speed ``V`` with bank limit ``phi_max`` can fly. The path does not pass
through the corner waypoints: it rounds them, as an aircraft must.

1. **Straights and corners.** The *cycle* is the segments ``2..n`` when the route closes on its
   first corner (``wp[n] == wp[1]``: segment 1 is the entry only, as in the CUBS2 pattern and
   mission) and ``1..n`` otherwise; zero-length segments are skipped and consecutive collinear
   ones form one straight. A corner is where two straights meet.
2. **Corner arcs.** Each corner is flown as one exact arc of radius
   ``R = min(d / tan(|turn| / 2), 2.5 r_min)`` between the straights, ``d`` the straight each side
   may give to the corner (half of a straight shared by two corners, all of an open end), with
   ``r_min = V^2 / (g tan phi_max)`` (:func:`minimum_turn_radius`): the gentlest arc the route
   leaves room for. The leg runs between the arc's tangent points; straights join the corners.
3. **Merging.** When a corner's smoothed arc asks for more than the *planning* bank (``phi_max``
   minus a margin left for the path-following feedback), or its radius would be below ``r_min``,
   it merges with the neighbouring corner across the shorter straight: one Dubins leg without the
   three-turn words RLR/LRL (:func:`planning.dubins.plan`, as the reference does for aircraft),
   turning no more than the corners together (no loop, no S-bend), between setbacks on the outer
   straights chosen (of eight) to keep closest to the route, the radius searched over
   ``radius_factors x r_min`` and the natural radii (a half circle across the short side: the
   CUBS2 mission's 10 m sides).
4. **Smoothing and envelope.** Every leg is smoothed with zero curvature and zero curvature
   derivative at both ends (:func:`planning.dubins_polynomial.smooth`), so the stitched path is
   continuous in position, heading, curvature and its derivative, and checked with
   :func:`planning.envelope.check_envelope` (``|kappa| <= 1 / r_min``, ``|bank| <= phi_max``,
   ``|bank rate| <= p_max``). A route that cannot be flown raises ``ValueError`` naming the leg
   (its route segments and end poses), the measured value and the limit. With a fixed
   ``radius_m`` every corner uses that radius and nothing merges, so a radius below the minimum
   is refused.
5. **Entry and open routes.** The entry runs from ``wp[0]`` along segment 1 (through its end, the
   runway flown straight, when the cycle starts later) to the first cycle pose ahead; it may loop.
   An open route (the last segment does not end where the first begins) closes through a
   turn-around leg from its end back to its start.

The result, :class:`PlannedRoute`, is sampled every ``spacing_m`` (0.1 m) along the smooth
path: position, course, curvature, its arc-length derivative, altitude and route segment per
sample. :meth:`PlannedRoute.project` finds the reference point nearest to a position, searching
a window around the previous index (cheap at 50 Hz, and it never jumps to another branch of a
crossing path), and :meth:`PlannedRoute.curvature_ahead` previews the curvature a distance
ahead. Past the last sample the path wraps to the start of the cycle.

Frames and units: ENU (x east, y north, z up), m, rad; course counter-clockwise from east;
curvature positive for a left (counter-clockwise) turn; route segments are 1-based.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from geometry import checks

from . import dubins
from .dubins_polynomial import SmoothPath, sample, smooth
from .envelope import EnvelopeLimits, check_envelope

__all__ = ["RouteLimits", "minimum_turn_radius", "RoutePoint", "PlannedRoute", "plan_route"]

_SAME_POINT_M = 1e-6
_MERGED_SETBACKS = 8
"""Setbacks tried for merged corners: k / 8 of the straight available on each side, k = 1..8 (the
fitting leg that keeps closest to the route's corners wins)."""


def minimum_turn_radius(speed_m_s: float, bank_rad: float, g: float) -> float:
    """``V^2 / (g tan phi)`` (m): the tightest coordinated turn at speed ``V`` and bank ``phi``."""
    return float(speed_m_s) ** 2 / (float(g) * math.tan(float(bank_rad)))


@dataclass(frozen=True)
class RouteLimits:
    """What the aircraft can fly, and the margin the plan keeps (immutable)."""

    speed_m_s: float
    """Planning speed V (m/s), > 0: the speed the path is flown at."""
    maximum_bank_rad: float
    """Bank limit phi_max (rad), in (0, pi/2): sets r_min and the envelope's bank bound."""
    maximum_roll_rate_rad_s: float
    """Bank-rate limit (rad/s), > 0."""
    planning_bank_rad: float
    """Largest coordinated bank a leg may ask for (rad), in (0, phi_max]: the rest is feedback margin."""
    g: float = 9.81
    """Gravity (m/s^2), > 0."""
    radius_factors: tuple = tuple(1.0 + 0.05 * k for k in range(31))
    """Nominal leg radii searched, as multiples of r_min (each >= 1)."""

    def __post_init__(self):
        owner = "RouteLimits"
        for name, unit in (("speed_m_s", "m/s"), ("maximum_bank_rad", "rad"), ("maximum_roll_rate_rad_s", "rad/s"),
                           ("planning_bank_rad", "rad"), ("g", "m/s^2")):
            object.__setattr__(self, name, checks.positive(f"{owner}.{name}", getattr(self, name), unit))
        if not self.maximum_bank_rad < 0.5 * math.pi:
            raise ValueError(f"{owner}.maximum_bank_rad must be < pi/2 rad, got {self.maximum_bank_rad!r}")
        if not self.planning_bank_rad <= self.maximum_bank_rad:
            raise ValueError(f"{owner}.planning_bank_rad must be <= maximum_bank_rad = {self.maximum_bank_rad!r} rad, "
                             f"got {self.planning_bank_rad!r}")
        factors = checks.finite_array(f"{owner}.radius_factors", self.radius_factors)
        if factors.ndim != 1 or factors.size == 0 or np.any(factors < 1.0):
            raise ValueError(f"{owner}.radius_factors must be a non-empty list of factors >= 1, got {factors.tolist()}")
        object.__setattr__(self, "radius_factors", tuple(factors.tolist()))

    @property
    def minimum_turn_radius_m(self) -> float:
        """r_min = V^2 / (g tan phi_max) (m)."""
        return minimum_turn_radius(self.speed_m_s, self.maximum_bank_rad, self.g)

    @property
    def envelope(self) -> EnvelopeLimits:
        """The hard limits, for :func:`planning.envelope.check_envelope`."""
        return EnvelopeLimits(self.minimum_turn_radius_m, self.speed_m_s, self.maximum_bank_rad,
                              self.maximum_roll_rate_rad_s, self.g)


class RoutePoint(NamedTuple):
    """The reference point of :meth:`PlannedRoute.project`."""

    index: int
    """Sample index (pass it back as the next ``hint``)."""
    cross_track_m: float
    """Signed distance of the position from the path (m), positive left of it."""
    course_rad: float
    """Path course at the reference point (rad, wrapped)."""
    curvature_1_m: float
    """Path curvature at the reference point (1/m, positive left)."""
    altitude_m: float
    """Route altitude at the reference point (m)."""
    segment: int
    """Route segment of the reference point (1-based)."""


class _Leg(NamedTuple):
    path: SmoothPath
    first: int
    """Route segment (1-based) of the start pose."""
    last: int
    """Route segment of the goal pose."""


@dataclass(frozen=True, eq=False)
class PlannedRoute:
    """The sampled planned path of a route (module docstring; immutable, arrays read-only)."""

    waypoints_m: np.ndarray
    """The route's ``(n + 1, 3)`` waypoints (ENU, m)."""
    limits: RouteLimits
    legs: tuple
    """The smooth legs (:class:`~planning.dubins_polynomial.SmoothPath`), entry first."""
    leg_segments: tuple
    """``(first, last)`` route segment of each leg's end poses."""
    cycle_segments: tuple
    """The route segments flown cyclically, in order."""
    x: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    course: np.ndarray = field(repr=False)
    """Unwrapped per leg (rad)."""
    curvature: np.ndarray = field(repr=False)
    altitude: np.ndarray = field(repr=False)
    segment: np.ndarray = field(repr=False)
    distance: np.ndarray = field(repr=False)
    """Arc length from the start of the path (m)."""
    cycle_start: int
    """First sample of the cycle: past the last sample the path continues here."""
    spacing_m: float

    @property
    def size(self) -> int:
        return int(self.x.size)

    @property
    def cycle_length_m(self) -> float:
        """Length of one lap of the cycle (m)."""
        return float(self.distance[-1] - self.distance[self.cycle_start] + self.spacing_m)

    def _wrap(self, idx: np.ndarray) -> np.ndarray:
        c0, n = self.cycle_start, self.size
        idx = np.maximum(idx, 0)
        return np.where(idx >= n, c0 + (idx - c0) % (n - c0), idx)

    def _wrap_index(self, i: int) -> int:
        """:meth:`_wrap` of one index."""
        c0, n = self.cycle_start, self.size
        i = max(i, 0)
        return c0 + (i - c0) % (n - c0) if i >= n else i

    def project(self, x_m: float, y_m: float, hint: int = -1, back: int = 20, ahead: int = 80) -> RoutePoint:
        """The reference point nearest ``(x, y)``: among all samples when ``hint < 0``, else in
        ``[hint - back, hint + ahead]`` (wrapping into the cycle); refined on the chord to the next sample."""
        lo, hi = hint - back, hint + ahead + 1
        if hint >= 0 and lo >= 0 and hi <= self.size:  # a window inside the samples: slices, no index array
            d2 = (self.x[lo:hi] - x_m) ** 2 + (self.y[lo:hi] - y_m) ** 2
            i = lo + int(np.argmin(d2))
        else:
            idx = np.arange(self.size) if hint < 0 else self._wrap(np.arange(lo, hi))
            d2 = (self.x[idx] - x_m) ** 2 + (self.y[idx] - y_m) ** 2
            i = int(idx[int(np.argmin(d2))])
        j = self._wrap_index(i + 1)
        x0, y0 = self.x[i], self.y[i]
        dx, dy = self.x[j] - x0, self.y[j] - y0
        chord2 = dx * dx + dy * dy
        t = 0.0 if chord2 <= 0.0 else min(max(((x_m - x0) * dx + (y_m - y0) * dy) / chord2, 0.0), 1.0)
        course = self.course[i] + t * math.remainder(self.course[j] - self.course[i], 2.0 * math.pi)
        fx, fy = x0 + t * dx, y0 + t * dy
        cross = -(x_m - fx) * math.sin(course) + (y_m - fy) * math.cos(course)
        kappa = self.curvature[i] + t * (self.curvature[j] - self.curvature[i])
        z = self.altitude[i] + t * (self.altitude[j] - self.altitude[i])
        return RoutePoint(i, float(cross), float(math.remainder(course, 2.0 * math.pi)), float(kappa), float(z),
                          int(self.segment[i]))

    def curvature_ahead(self, index: int, distance_m: float) -> float:
        """The curvature (1/m) ``distance_m`` ahead of sample ``index`` along the path (wrapping)."""
        k = int(round(max(float(distance_m), 0.0) / self.spacing_m))
        return float(self.curvature[self._wrap_index(index + k)])

    def closed_path_xy(self) -> np.ndarray:
        """``(N, 2)`` the sampled path (entry and one lap), for plots."""
        return np.column_stack([self.x, self.y])


# --- planning --------------------------------------------------------------------------------


def _segments(wp: np.ndarray):
    """``{k: (start_xy, end_xy, heading, length)}`` of the non-zero-length segments (1-based)."""
    out = {}
    for k in range(1, wp.shape[0]):
        a, b = wp[k - 1, :2], wp[k, :2]
        h = b - a
        L = float(np.hypot(*h))
        if L > _SAME_POINT_M:
            out[k] = (a, b, math.atan2(h[1], h[0]), L)
    return out


def _fmt(p: dubins.Pose) -> str:
    return f"({p.x:.3g}, {p.y:.3g}, {math.degrees(p.heading):.0f} deg)"


class _Choice(NamedTuple):
    path: SmoothPath | None
    fits: bool
    """Within the planning bank and the envelope."""
    peak_bank: float
    reason: str


def _plan_leg(a: dubins.Pose, b: dubins.Pose, limits: RouteLimits, radii=None, max_turn: float | None = None) -> _Choice:
    """The shortest smooth leg ``a -> b`` over ``radii`` (default: the search grid and the natural radii)
    and its verdict; ``max_turn`` (rad) rejects Dubins words that turn more (loops, S-bends), None allows them.

    A smooth leg is as long as its Dubins path (the nominal length), so the Dubins paths are smoothed and
    checked shortest first (ties in ``radii`` order) and the first that fits is the answer; only when none
    fits are they all checked, for the one with the least peak bank (the first of ``radii`` on ties)."""
    r_min = limits.minimum_turn_radius_m
    if radii is None:
        radii = [f * r_min for f in limits.radius_factors] + [r for r in _natural_radii(a, b) if r >= r_min]
    env = limits.envelope
    paths = []
    for R in radii:
        path = dubins.plan((a.x, a.y), a.heading, (b.x, b.y), b.heading, R, allow_three_turn_paths=False)
        t, _, q = path.segment_lengths
        if max_turn is None or t + q <= max_turn + 1e-9:
            paths.append(path)
    checked = {}  # index in radii order -> (leg, check)
    for j in sorted(range(len(paths)), key=lambda i: paths[i].length):
        try:
            leg = smooth(paths[j], 0.0, 0.0, 0.0, 0.0)
        except ValueError:
            continue
        c = check_envelope(leg, env)
        if c.passed and c.max_abs_bank_angle <= limits.planning_bank_rad + 1e-12:
            return _Choice(leg, True, c.max_abs_bank_angle, "")
        checked[j] = (leg, c)
    fallback = None
    for j in sorted(checked):
        leg, c = checked[j]
        if fallback is None or c.max_abs_bank_angle < fallback[1].max_abs_bank_angle:
            fallback = (leg, c)
    if fallback is None:
        return _Choice(None, False, math.inf, "no radius gives a regular smooth path within the turn")
    c = fallback[1]
    parts = []
    if not c.curvature_ok:
        parts.append(f"curvature {c.max_abs_curvature:.4g} 1/m > {env.maximum_curvature:.4g} 1/m "
                     f"(turn radius {1.0 / c.max_abs_curvature:.3g} m < minimum {r_min:.3g} m)")
    if not c.bank_angle_ok or c.max_abs_bank_angle > limits.planning_bank_rad:
        bound = limits.planning_bank_rad if c.bank_angle_ok else env.maximum_bank_angle
        parts.append(f"bank {math.degrees(c.max_abs_bank_angle):.1f} deg > {math.degrees(bound):.1f} deg")
    if not c.bank_rate_ok:
        parts.append(f"bank rate {c.max_abs_bank_rate:.3g} rad/s > {env.maximum_roll_rate:.3g} rad/s")
    return _Choice(fallback[0], False, c.max_abs_bank_angle, "; ".join(parts))


def _verdict(leg: SmoothPath, limits: RouteLimits) -> _Choice:
    c = check_envelope(leg, limits.envelope)
    fits = c.passed and c.max_abs_bank_angle <= limits.planning_bank_rad + 1e-12
    reason = "" if fits else (f"bank {math.degrees(c.max_abs_bank_angle):.1f} deg > "
                              f"{math.degrees(limits.planning_bank_rad if c.bank_angle_ok else limits.maximum_bank_rad):.1f}"
                              f" deg" + ("" if c.curvature_ok else f"; turn radius {1.0 / c.max_abs_curvature:.3g} m < "
                                         f"minimum {limits.minimum_turn_radius_m:.3g} m"))
    return _Choice(leg, fits, c.max_abs_bank_angle, reason)


def _arc_leg(a: dubins.Pose, b: dubins.Pose, radius: float, turn: float, limits: RouteLimits) -> _Choice:
    """The corner ``a -> b`` as one exact arc of ``radius`` turning ``turn`` (rad, positive left), smoothed.

    Built as the Dubins word (LSL or RSR) with only its first turn, as :func:`planning.dubins.plan`
    would return it for poses at the arc's tangent points but without its rounding of the empty
    straight (which can turn a quarter circle into a full one)."""
    family = dubins.Family.LSL if turn > 0.0 else dubins.Family.RSR
    path = dubins.DubinsPath(a, b, radius, family, (abs(turn), 0.0, 0.0), radius * abs(turn), True)
    try:
        leg = smooth(path, 0.0, 0.0, 0.0, 0.0)
    except ValueError as err:
        return _Choice(None, False, math.inf, str(err))
    return _verdict(leg, limits)


def _deviation(leg: SmoothPath, corners, a: dubins.Pose, b: dubins.Pose) -> float:
    """Largest distance (m) of the leg from the route polyline ``a -> corners -> b``."""
    pts = sample(leg, np.linspace(0.0, 1.0, 60)).position
    poly = np.array([[a.x, a.y]] + [list(c[:2]) for c in corners] + [[b.x, b.y]])
    d = np.full(len(pts), np.inf)
    for p0, p1 in zip(poly, poly[1:]):
        h = p1 - p0
        t = np.clip(((pts - p0) @ h) / max(float(h @ h), 1e-12), 0.0, 1.0)
        d = np.minimum(d, np.hypot(*(pts - p0 - t[:, None] * h).T))
    return float(np.max(d))


def _natural_radii(a: dubins.Pose, b: dubins.Pose) -> list[float]:
    """Radii for which the leg ``a -> b`` is one pure arc between straights (the grid may miss them):
    half the distance between the lines of opposite poses, or the corner fillet that uses the
    shorter of the two distances to the corner."""
    ua = (math.cos(a.heading), math.sin(a.heading))
    ub = (math.cos(b.heading), math.sin(b.heading))
    dx, dy = b.x - a.x, b.y - a.y
    turn = abs(math.remainder(b.heading - a.heading, 2.0 * math.pi))
    cross = ua[0] * ub[1] - ua[1] * ub[0]
    if abs(math.pi - turn) < 1e-9:
        r = 0.5 * abs(ua[0] * dy - ua[1] * dx)
    elif abs(cross) > 1e-9:
        ta = (dx * ub[1] - dy * ub[0]) / cross  # corner = a + ta ua = b + tb ub
        tb = (dx * ua[1] - dy * ua[0]) / cross
        if ta <= 0.0 or tb >= 0.0:
            return []
        r = min(ta, -tb) / math.tan(0.5 * turn)
    else:
        return []
    return [r * f for f in (1.0, 0.95, 0.9)] if r > 0.0 else []


def _refuse(first: int, last: int, a: dubins.Pose, b: dubins.Pose, limits: RouteLimits, reason: str):
    what = f"segment {first}" if first == last else f"segments {first} -> {last}"
    return ValueError(
        f"route leg on {what} ({_fmt(a)} -> {_fmt(b)}) cannot be flown "
        f"at {limits.speed_m_s:g} m/s with bank limit {math.degrees(limits.maximum_bank_rad):.1f} deg "
        f"(minimum turn radius {limits.minimum_turn_radius_m:.3g} m): {reason}")


def _cycle(segs: dict, wp: np.ndarray) -> list[int]:
    keys = sorted(segs)
    n = wp.shape[0] - 1
    if n >= 3 and np.hypot(*(wp[n, :2] - wp[1, :2])) <= _SAME_POINT_M and len(keys) > 2:
        return [k for k in keys if k >= 2]
    return keys


class _Run:
    """Consecutive collinear cycle segments: one straight of the route (internal)."""

    def __init__(self, key: int, seg):
        a, b, heading, length = seg
        self.start, self.end, self.heading, self.length = a, b, heading, length
        self.parts = [(key, 0.0)]  # (segment, along-run offset of its start)

    def extend(self, key: int, seg):
        self.parts.append((key, self.length))
        self.end = seg[1]
        self.length += seg[3]

    def prepend(self, other: "_Run"):
        self.parts = other.parts + [(k, off + other.length) for k, off in self.parts]
        self.start = other.start
        self.length += other.length

    def pose(self, along: float) -> dubins.Pose:
        u = (math.cos(self.heading), math.sin(self.heading))
        return dubins.Pose(float(self.start[0] + along * u[0]), float(self.start[1] + along * u[1]), self.heading)

    def segment(self, along: float) -> int:
        return [k for k, off in self.parts if off <= along + 1e-9][-1]

    def offset(self, key: int) -> float:
        return dict(self.parts)[key]


def _collinear(h0: float, h1: float) -> bool:
    return abs(math.remainder(h1 - h0, 2.0 * math.pi)) < 1e-9


def _runs(segs: dict, cycle: list[int], closed: bool) -> list[_Run]:
    runs: list[_Run] = []
    for k in cycle:
        if runs and _collinear(runs[-1].heading, segs[k][2]) and np.hypot(*(segs[k][0] - runs[-1].end)) <= _SAME_POINT_M:
            runs[-1].extend(k, segs[k])
        else:
            runs.append(_Run(k, segs[k]))
    if closed and len(runs) > 1 and _collinear(runs[-1].heading, runs[0].heading):
        runs[0].prepend(runs.pop())
    return runs


class _Pose(NamedTuple):
    pose: dubins.Pose
    run: int
    along: float


class _Plan(NamedTuple):
    a: _Pose
    b: _Pose
    choice: _Choice


def _corner_legs(runs: list[_Run], closed: bool, limits: RouteLimits, radius_m: float | None):
    """The corner groups' legs (merging corners where no turn fits) as ``[(first, last, plan)]``."""
    m = len(runs)
    corners = list(range(m)) if closed else list(range(m - 1))
    turn = {i: math.remainder(runs[(i + 1) % m].heading - runs[i].heading, 2.0 * math.pi) for i in corners}

    def both_ends(r: int) -> bool:
        return closed or 0 < r < m - 1

    def avail(r: int) -> float:  # setback a corner may use on run r
        return 0.5 * runs[r].length if both_ends(r) else runs[r].length

    r_min, r_cap = limits.minimum_turn_radius_m, limits.radius_factors[-1] * limits.minimum_turn_radius_m

    def plan_of(g: list) -> _Plan:  # a group's leg (the same every time the merging loop meets the group)
        i0, i1 = g[0], g[-1]
        r_in, r_out = i0, (i1 + 1) % m
        total = abs(sum(turn[i] for i in g))

        def ends(s: float) -> tuple[_Pose, _Pose]:  # the leg's ends, ``s`` before and after the corner(s)
            return (_Pose(runs[r_in].pose(runs[r_in].length - s), r_in, runs[r_in].length - s),
                    _Pose(runs[r_out].pose(s), r_out, s))

        if len(g) == 1:
            half = math.tan(0.5 * abs(turn[i0]))
            d_max = min(avail(r_in), avail(r_out))
            if radius_m is not None:
                radii, setback = [radius_m], radius_m * half
            else:  # the largest radius the straights allow, up to the search's largest: the gentlest arc
                radii, setback = [min(d_max / half if half > 1e-12 else math.inf, r_cap)], None
            if setback is not None and setback > d_max + 1e-9:
                a, b = ends(d_max)
                return _Plan(a, b, _Choice(None, False, math.inf,
                                           f"a {math.degrees(abs(turn[i0])):.0f} deg corner at radius {radius_m:.3g} m "
                                           f"needs {setback:.3g} m of straight on each side, the route has {d_max:.3g} m"))
            best = None
            for R in radii:
                if R < r_min - 1e-12 and radius_m is None:
                    continue
                s = R * half if radius_m is None else setback
                a, b = ends(s)
                c = _arc_leg(a.pose, b.pose, R, turn[i0], limits)
                best = (a, b, c) if best is None or (c.fits and not best[2].fits) else best
                if c.fits:
                    break
            if best is None:
                a, b = ends(d_max)
                best = (a, b, _Choice(None, False, math.inf,
                                      f"a {math.degrees(abs(turn[i0])):.0f} deg corner with {d_max:.3g} m of "
                                      f"straight on each side needs a radius below the minimum {r_min:.3g} m"))
            return _Plan(*best)
        # merged corners: one turn between the outer straights, the closest to the route that fits
        radii = [radius_m] if radius_m is not None else None
        top = min(avail(r_in), avail(r_out))
        best, best_len = None, math.inf
        for k in range(1, _MERGED_SETBACKS + 1):
            s = top * k / _MERGED_SETBACKS
            a, b = ends(s)
            c = _plan_leg(a.pose, b.pose, limits, radii, total)
            length = (_deviation(c.path, [runs[i].end for i in g], a.pose, b.pose)
                      if c.path is not None else math.inf)
            if best is None or (c.fits and (not best[2].fits or length < best_len)) or (
                    not best[2].fits and not c.fits and c.peak_bank < best[2].peak_bank):
                best, best_len = (a, b, c), length
        return _Plan(*best)

    memo: dict = {}
    groups = [[i] for i in corners]
    while True:
        plans, bad = [], []
        for g in groups:
            key = tuple(g)
            if key not in memo:
                memo[key] = plan_of(g)
            plans.append(memo[key])
            if not plans[-1].choice.fits:
                bad.append(len(plans) - 1)
        if not bad:
            return groups, plans
        worst = max(bad, key=lambda j: plans[j].choice.peak_bank)
        if radius_m is not None or len(groups) <= (1 if not closed else 2):
            raise _Refusal(plans[worst], groups[worst])
        g = groups[worst]
        before, after = g[0], (g[-1] + 1) % m  # the runs on either side of the group
        prev_j, next_j = (worst - 1) % len(groups), (worst + 1) % len(groups)
        if not closed:
            prev_j = worst - 1 if worst > 0 else None
            next_j = worst + 1 if worst + 1 < len(groups) else None
        use_prev = next_j is None or (prev_j is not None and runs[before].length <= runs[after].length)
        j = prev_j if use_prev else next_j
        if j is None:
            raise _Refusal(plans[worst], groups[worst])
        lo, hi = sorted((worst, j))
        if closed and {lo, hi} == {0, len(groups) - 1} and len(groups) > 2:
            merged = groups[hi] + groups[lo]  # wrap: the last group runs on into the first
            groups = [merged] + groups[1:-1]
        else:
            groups = groups[:lo] + [groups[lo] + groups[hi]] + groups[hi + 1:]


class _Refusal(Exception):
    def __init__(self, plan: _Plan, group: list):
        super().__init__()
        self.plan, self.group = plan, group


def _straight(a: _Pose, b: _Pose, limits: RouteLimits) -> _Choice:
    return _plan_leg(a.pose, b.pose, limits, [limits.minimum_turn_radius_m], 0.0)


def plan_route(waypoints_m, limits: RouteLimits, radius_m: float | None = None,
               spacing_m: float = 0.1) -> PlannedRoute:
    """The planned path of a waypoint route (module docstring); ``ValueError`` names the leg it cannot fly."""
    wp = checks.finite_array("waypoints_m", waypoints_m)
    if wp.ndim != 2 or wp.shape[1] != 3 or wp.shape[0] < 2:
        raise ValueError(f"waypoints_m must be an (n + 1) x 3 array with n >= 1 (ENU, m), got shape {wp.shape}")
    checks.instance_of("limits", limits, RouteLimits)
    if radius_m is not None:
        radius_m = checks.positive("radius_m", radius_m, "m")
    spacing = checks.positive("spacing_m", spacing_m, "m")
    segs = _segments(wp)
    if not segs:
        raise ValueError("waypoints_m: every segment has zero length, there is no route to plan")
    cycle = _cycle(segs, wp)
    closed = bool(np.hypot(*(segs[cycle[-1]][1] - segs[cycle[0]][0])) <= _SAME_POINT_M)
    runs = _runs(segs, cycle, closed)
    if closed and len(runs) < 2:
        raise ValueError("waypoints_m: a closed route needs at least two straights that are not collinear")

    def seg_of(p: _Pose, into: bool) -> int:
        run = runs[p.run]
        return run.segment(min(max(p.along + (1e-6 if into else -1e-6), 0.0), run.length))

    try:
        groups, corner_plans = _corner_legs(runs, closed, limits, radius_m)
    except _Refusal as r:
        a, b = r.plan.a, r.plan.b
        raise _refuse(seg_of(a, True), seg_of(b, False), a.pose, b.pose, limits, r.plan.choice.reason) from None

    # The cycle's legs in flying order: each corner group, then the straight to the next group.
    legs: list[_Plan] = []
    leg_groups: list = []  # the corner group of each leg (None: a straight or the turn-around)
    if closed:
        for j, plan in enumerate(corner_plans):
            legs.append(plan)
            leg_groups.append(groups[j])
            nxt = corner_plans[(j + 1) % len(corner_plans)]
            if nxt.a.along - plan.b.along > 1e-6:
                legs.append(_Plan(plan.b, nxt.a, _straight(plan.b, nxt.a, limits)))
                leg_groups.append(None)
    else:
        start = _Pose(runs[0].pose(0.0), 0, 0.0)
        end = _Pose(runs[-1].pose(runs[-1].length), len(runs) - 1, runs[-1].length)
        here = start
        for j, plan in enumerate(corner_plans):
            if plan.a.along - here.along > 1e-6:
                legs.append(_Plan(here, plan.a, _straight(here, plan.a, limits)))
                leg_groups.append(None)
            legs.append(plan)
            leg_groups.append(groups[j])
            here = plan.b
        if end.along - here.along > 1e-6:
            legs.append(_Plan(here, end, _straight(here, end, limits)))
            leg_groups.append(None)
        back = _plan_leg(end.pose, start.pose, limits, None if radius_m is None else [radius_m], None)
        if not back.fits:
            raise _refuse(seg_of(end, False), seg_of(start, True), end.pose, start.pose, limits,
                          back.reason or "the turn-around back to the start does not fit")
        legs.append(_Plan(end, start, back))
        leg_groups.append(None)

    # The entry: from wp[0] along segment 1 (through its end, the runway flown straight, when the
    # cycle does not start on it) to the first cycle pose ahead on the cycle's first segment.
    first_key = min(segs)
    r0 = next(i for i, run in enumerate(runs) if cycle[0] in dict(run.parts))
    off0 = runs[r0].offset(cycle[0])
    first = next((j for j, leg in enumerate(legs) if leg.a.run == r0 and leg.a.along >= off0 - 1e-9), None)
    if first is None:
        m = len(runs)
        inside = [j for j, g in enumerate(leg_groups) if g is not None and r0 in g and (r0 - 1) % m in g]
        if inside:  # the first segment's straight lies inside merged corners: start after them
            first = (inside[0] + 1) % len(legs)
        else:  # the corner at the end of the first straight starts behind the entry: start there
            first = next(j for j, g in enumerate(leg_groups) if g is not None and g[0] == r0)
    legs = legs[first:] + legs[:first]
    a, b, heading, _ = segs[first_key]
    entry_poses = [dubins.Pose(float(a[0]), float(a[1]), heading)]
    if cycle[0] != first_key:
        entry_poses.append(dubins.Pose(float(b[0]), float(b[1]), heading))
    target = legs[0].a.pose
    entry_poses.append(target)
    out = []
    for p0, p1 in zip(entry_poses, entry_poses[1:]):
        if math.hypot(p1.x - p0.x, p1.y - p0.y) <= _SAME_POINT_M and _collinear(p0.heading, p1.heading):
            continue
        collinear_ahead = _collinear(p0.heading, p1.heading) and abs(
            -(p1.x - p0.x) * math.sin(p0.heading) + (p1.y - p0.y) * math.cos(p0.heading)) < 1e-9
        entry = _plan_leg(p0, p1, limits, [limits.minimum_turn_radius_m] if collinear_ahead and radius_m is None
                          else (None if radius_m is None else [radius_m]), None)
        if entry.path is None or not check_envelope(entry.path, limits.envelope).passed:
            raise _refuse(first_key, cycle[0], p0, p1, limits, entry.reason or "outside the envelope")
        last = first_key if p1 is not target else seg_of(legs[0].a, True)
        out.append(_Leg(entry.path, first_key, last))
    entries = len(out)
    out += [_Leg(leg.choice.path, seg_of(leg.a, True), seg_of(leg.b, False)) for leg in legs]
    return _sampled(wp, limits, segs, out, spacing, tuple(cycle), entries)


def _segment_between(first: int, last: int, segs: dict, keys: list[int]) -> list[int]:
    """The route segments from ``first`` to ``last`` in flying order (cyclic over ``keys``)."""
    if first == last:
        return [first]
    i, out = keys.index(first), []
    while True:
        out.append(keys[i])
        if keys[i] == last:
            return out
        i = (i + 1) % len(keys)


def _segment_of(px, py, candidates: list[int], segs: dict, wp: np.ndarray):
    """Per sample, the nearest of ``candidates`` (monotone along the leg) and the altitude on it."""
    dist, prog = [], []
    for k in candidates:
        a, b, _, L = segs[k]
        ux, uy = (b - a) / L
        s = np.clip((px - a[0]) * ux + (py - a[1]) * uy, 0.0, L)
        dist.append(np.hypot(px - a[0] - s * ux, py - a[1] - s * uy))
        prog.append(s / L)
    dist, prog = np.array(dist), np.array(prog)
    choice = np.argmin(dist, axis=0)
    # Monotone along the leg: never back to an earlier segment, nor backwards on one.
    key = np.maximum.accumulate(choice + 0.999 * prog[choice, np.arange(px.size)])
    choice = np.floor(key).astype(int)
    p = (key - choice) / 0.999
    seg = np.array(candidates)[choice]
    z0, z1 = wp[seg - 1, 2], wp[seg, 2]
    return seg, z0 + p * (z1 - z0)


def _sampled(wp, limits, segs, legs, spacing, cycle, entries) -> PlannedRoute:
    keys = sorted(segs)
    xs, ys, cs, ks, zs, ss, starts = [], [], [], [], [], [], []
    for leg in legs:
        n = max(int(math.ceil(leg.path.length / spacing)), 2)
        st = sample(leg.path, np.linspace(0.0, 1.0, n + 1)[:-1])
        px, py = st.position[:, 0], st.position[:, 1]
        seg, z = _segment_of(px, py, _segment_between(leg.first, leg.last, segs, keys), segs, wp)
        starts.append(sum(x.size for x in xs))
        xs.append(px), ys.append(py), cs.append(st.heading), ks.append(st.curvature), zs.append(z), ss.append(seg)
    x, y = np.concatenate(xs), np.concatenate(ys)
    step = np.hypot(np.diff(x), np.diff(y))
    distance = np.concatenate([[0.0], np.cumsum(step)])
    arrays = [x, y, np.concatenate(cs), np.concatenate(ks), np.concatenate(zs), np.concatenate(ss).astype(int),
              distance]
    for a in arrays:
        a.setflags(write=False)
    wp = wp.copy()
    wp.setflags(write=False)
    return PlannedRoute(wp, limits, tuple(leg.path for leg in legs), tuple((leg.first, leg.last) for leg in legs),
                        cycle, *arrays, cycle_start=starts[entries], spacing_m=float(np.mean(step)))
