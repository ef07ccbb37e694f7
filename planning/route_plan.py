"""A flyable planned path through a waypoint route: Dubins legs, Dubins-polynomial smoothing, envelope check.

A waypoint route (``(n + 1, 3)`` ENU waypoints, segment ``k`` from row ``k - 1`` to row ``k``,
flown cyclically as a fixed-wing outer loop flies it) becomes one closed, curvature-continuous
path that an aircraft at speed ``V`` with bank limit ``phi_max`` can fly:

1. **Poses.** One pose per route segment, at its midpoint, heading along it (zero-length
   segments are skipped). The *cycle* is the segments ``2..n`` when the route closes on its
   first corner (``wp[n] == wp[1]``, the CUBS2 pattern and mission) and ``1..n`` otherwise;
   the *entry* leg runs from ``wp[0]`` (heading along segment 1) to the first cycle pose.
2. **Legs.** Between consecutive poses a Dubins path without the three-turn words RLR/LRL
   (:func:`planning.dubins.plan`, as the reference does for aircraft) that turns no more than
   the heading change between the poses (no loop, no S-bend), smoothed with zero
   curvature and zero curvature derivative at both ends (:func:`planning.dubins_polynomial.smooth`),
   so the stitched path is continuous in position, heading, curvature and its derivative.
   Each leg's nominal radius is searched over ``radius_factors x r_min`` with
   ``r_min = V^2 / (g tan phi_max)`` (:func:`minimum_turn_radius`): the shortest candidate
   whose coordinated bank stays within the *planning* bank (``phi_max`` minus a margin left for
   the path-following feedback) and inside the envelope wins.
3. **Merging.** When no radius fits a cycle leg (two corners too close for the turn, e.g. a
   10 m side between two 90 deg corners at 4.5 m/s), the pose of the shorter of its two
   segments is dropped and the neighbours are joined by one leg (a 180 deg turn across the
   short side instead of two 90 deg corners); the route's segments stay the reference for
   the altitude and the segment numbering.
4. **Envelope.** The whole path is checked with :func:`planning.envelope.check_envelope`
   (``|kappa| <= 1 / r_min``, ``|bank| <= phi_max``, ``|bank rate| <= p_max``); a route that
   cannot be flown raises ``ValueError`` naming the leg, its segments and poses, the measured
   value and the limit. With a fixed ``radius_m`` the search and the merging are off (the
   legs use that radius) and the same check refuses a radius below the minimum.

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

    def project(self, x_m: float, y_m: float, hint: int = -1, back: int = 20, ahead: int = 80) -> RoutePoint:
        """The reference point nearest ``(x, y)``: among all samples when ``hint < 0``, else in
        ``[hint - back, hint + ahead]`` (wrapping into the cycle); refined on the chord to the next sample."""
        if hint < 0:
            idx = np.arange(self.size)
        else:
            idx = self._wrap(np.arange(hint - back, hint + ahead + 1))
        d2 = (self.x[idx] - x_m) ** 2 + (self.y[idx] - y_m) ** 2
        i = int(idx[int(np.argmin(d2))])
        j = int(self._wrap(np.array([i + 1]))[0])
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
        return float(self.curvature[int(self._wrap(np.array([index + k]))[0])])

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


def _pose(seg) -> dubins.Pose:
    a, b, heading, _ = seg
    m = 0.5 * (a + b)
    return dubins.Pose(float(m[0]), float(m[1]), heading)


def _fmt(p: dubins.Pose) -> str:
    return f"({p.x:.3g}, {p.y:.3g}, {math.degrees(p.heading):.0f} deg)"


class _Choice(NamedTuple):
    path: SmoothPath | None
    fits: bool
    """Within the planning bank and the envelope."""
    peak_bank: float
    reason: str


def _plan_leg(a: dubins.Pose, b: dubins.Pose, limits: RouteLimits, radius_m: float | None,
              short_turns_only: bool = True) -> _Choice:
    """The shortest smooth leg ``a -> b`` over the radius search (or at ``radius_m``) and its verdict;
    ``short_turns_only`` rejects loops and S-bends (the entry leg may need them)."""
    r_min = limits.minimum_turn_radius_m
    if radius_m is not None:
        radii = [radius_m]
    else:
        radii = [f * r_min for f in limits.radius_factors]
        radii += [r for r in _natural_radii(a, b) if r >= r_min]
    env = limits.envelope
    turn = abs(math.remainder(b.heading - a.heading, 2.0 * math.pi))
    best, fallback = None, None
    for R in radii:
        path = dubins.plan((a.x, a.y), a.heading, (b.x, b.y), b.heading, R, allow_three_turn_paths=False)
        t, _, q = path.segment_lengths
        if short_turns_only and t + q > turn + 1e-9:  # a loop or an S-bend: turn the short way only
            continue
        try:
            leg = smooth(path, 0.0, 0.0, 0.0, 0.0)
        except ValueError:
            continue
        c = check_envelope(leg, env)
        fits = c.passed and c.max_abs_bank_angle <= limits.planning_bank_rad + 1e-12
        if fits and (best is None or leg.length < best[0].length):
            best = (leg, c)
        if fallback is None or c.max_abs_bank_angle < fallback[1].max_abs_bank_angle:
            fallback = (leg, c)
    if best is not None:
        return _Choice(best[0], True, best[1].max_abs_bank_angle, "")
    if fallback is None:
        return _Choice(None, False, math.inf, "no radius gives a regular smooth path")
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


def _refuse(leg_number: int, segs: tuple, a: dubins.Pose, b: dubins.Pose, limits: RouteLimits, reason: str):
    return ValueError(
        f"route leg {leg_number} (segment {segs[0]} -> segment {segs[1]}, {_fmt(a)} -> {_fmt(b)}) cannot be flown "
        f"at {limits.speed_m_s:g} m/s with bank limit {math.degrees(limits.maximum_bank_rad):.1f} deg "
        f"(minimum turn radius {limits.minimum_turn_radius_m:.3g} m): {reason}")


def _cycle(segs: dict, wp: np.ndarray) -> list[int]:
    keys = sorted(segs)
    n = wp.shape[0] - 1
    if n >= 3 and np.hypot(*(wp[n, :2] - wp[1, :2])) <= _SAME_POINT_M and len(keys) > 2:
        return [k for k in keys if k >= 2]
    return keys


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

    # The cycle's legs, merging poses where no radius fits.
    while True:
        poses = [_pose(segs[k]) for k in cycle]
        if len(cycle) == 1:  # one segment flown over and over: a leg from its midpoint back to itself
            a, b = poses[0], poses[0]
            raise _refuse(1, (cycle[0], cycle[0]), a, b, limits, "a single-segment route has no closed path; "
                          "add waypoints that close it")
        # An open route (the last segment does not end where the first begins) closes through a turn-around.
        closed = np.hypot(*(segs[cycle[-1]][1] - segs[cycle[0]][0])) <= _SAME_POINT_M
        choices = [_plan_leg(poses[i], poses[(i + 1) % len(cycle)], limits, radius_m,
                             short_turns_only=closed or i < len(cycle) - 1) for i in range(len(cycle))]
        bad = [i for i, c in enumerate(choices) if not c.fits]
        if not bad:
            break
        worst = max(bad, key=lambda i: choices[i].peak_bank)
        a_seg, b_seg = cycle[worst], cycle[(worst + 1) % len(cycle)]
        if radius_m is not None or len(cycle) <= 2:
            raise _refuse(worst + 2, (a_seg, b_seg), poses[worst], poses[(worst + 1) % len(cycle)], limits,
                          choices[worst].reason)
        cycle.remove(a_seg if segs[a_seg][3] <= segs[b_seg][3] else b_seg)

    # The entry: from wp[0] along segment 1 to the first cycle pose; through the end of segment 1
    # (the runway, flown straight) when the cycle does not start on it.
    first_key = min(segs)
    a, b, heading, _ = segs[first_key]
    start = dubins.Pose(float(a[0]), float(a[1]), heading)
    entry_poses = [start] if cycle[0] == first_key else [start, dubins.Pose(float(b[0]), float(b[1]), heading)]
    entry_poses.append(poses[0])
    legs = []
    for a_pose, b_pose in zip(entry_poses, entry_poses[1:]):
        entry = _plan_leg(a_pose, b_pose, limits, radius_m, short_turns_only=False)
        if entry.path is None or not check_envelope(entry.path, limits.envelope).passed:
            raise _refuse(1, (first_key, cycle[0]), a_pose, b_pose, limits, entry.reason or "outside the envelope")
        legs.append(_Leg(entry.path, first_key, first_key if b_pose is not poses[0] else cycle[0]))
    entries = len(legs)
    legs += [_Leg(c.path, cycle[i], cycle[(i + 1) % len(cycle)]) for i, c in enumerate(choices)]
    return _sampled(wp, limits, segs, legs, spacing, tuple(cycle), entries)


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
