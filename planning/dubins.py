"""Dubins paths: the shortest curvature-bounded planar paths between two poses.

Frames and units: planar positions ``(x, y) = (east, north)`` in m, heading in
rad counter-clockwise from +x (east), turn radius in m. A path is three segments
of one of the six words LSL, RSR, LSR, RSL, RLR, LRL (L = left turn, R = right
turn, S = straight). Segment lengths are *normalised*: a turn's is its turn angle
(rad), a straight's its distance over the radius; the physical length is
``radius * sum(segment_lengths)``.

:func:`plan` picks the globally shortest feasible word. Ties keep the earlier
word in the order above (a candidate replaces the incumbent only when strictly
shorter), so a straight-line problem gives LSL ``(0, d, 0)``. The family
formulas, the thresholds (1e-14 for a coincident start and goal, 1e-12 for
feasibility) and the tie rule are those of the reference (CogniPilot/
modelica_models, ``Planning/Dubins``). Headings along a path are not wrapped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import NamedTuple

import numpy as np

from geometry import checks

TWO_PI = 2.0 * math.pi
INFEASIBLE_LENGTH = 1e100
"""The length of an infeasible candidate (the reference's sentinel)."""


class Family(str, Enum):
    """The six Dubins words, in the tie-breaking order."""

    LSL = "LSL"
    RSR = "RSR"
    LSR = "LSR"
    RSL = "RSL"
    RLR = "RLR"
    LRL = "LRL"

    @property
    def segments(self) -> tuple[str, str, str]:
        """The segment kinds, e.g. ``("L", "S", "L")``."""
        return tuple(self.value)  # type: ignore[return-value]


THREE_TURN = (Family.RLR, Family.LRL)


class Pose(NamedTuple):
    """A planar pose: ``x`` east (m), ``y`` north (m), ``heading`` (rad, CCW from east, unwrapped)."""

    x: float
    y: float
    heading: float


@dataclass(frozen=True)
class DubinsPath:
    """A Dubins path of one family between two poses (immutable)."""

    start: Pose
    goal: Pose
    radius: float
    """Turn radius (m)."""
    family: Family
    segment_lengths: tuple[float, float, float]
    """Normalised segment lengths: turn angles (rad) and straight distance / radius."""
    length: float
    """Physical length (m); ``INFEASIBLE_LENGTH`` when not feasible."""
    feasible: bool

    @property
    def segment_distances(self) -> tuple[float, float, float]:
        """Physical segment lengths (m)."""
        return tuple(self.radius * u for u in self.segment_lengths)  # type: ignore[return-value]


def mod2pi(a: float) -> float:
    """``a`` in ``[0, 2 pi)``."""
    w = math.atan2(math.sin(a), math.cos(a))
    return w + TWO_PI if w < 0.0 else w


def wrap_angle(a: float) -> float:
    """``a`` in ``[-pi, pi]`` (``atan2(sin a, cos a)``)."""
    return math.atan2(math.sin(a), math.cos(a))


def _point(name: str, xy) -> tuple[float, float]:
    a = np.asarray(xy, dtype=float) if not isinstance(xy, np.ndarray) else xy.astype(float)
    if a.shape != (2,):
        raise ValueError(f"{name} must be an (x, y) pair in m, got {xy!r}")
    return checks.real(f"{name}[0]", a[0], "m"), checks.real(f"{name}[1]", a[1], "m")


def _word(family: Family, alpha: float, beta: float, d: float):
    """``(t, p, q, feasible)`` of one word in the normalised frame."""
    sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
    cab = math.cos(alpha - beta)
    if family is Family.LSL:
        p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
        if p2 < -1e-12:
            return 0.0, 0.0, 0.0, False
        psi = math.atan2(cb - ca, d + sa - sb)
        return mod2pi(psi - alpha), math.sqrt(max(0.0, p2)), mod2pi(beta - psi), True
    if family is Family.RSR:
        p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
        if p2 < -1e-12:
            return 0.0, 0.0, 0.0, False
        psi = math.atan2(ca - cb, d - sa + sb)
        return mod2pi(alpha - psi), math.sqrt(max(0.0, p2)), mod2pi(psi - beta), True
    if family is Family.LSR:
        p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
        if p2 < -1e-12:
            return 0.0, 0.0, 0.0, False
        p = math.sqrt(max(0.0, p2))
        tau = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        return mod2pi(tau - alpha), p, mod2pi(tau - beta), True
    if family is Family.RSL:
        p2 = d * d - 2.0 + 2.0 * cab - 2.0 * d * (sa + sb)
        if p2 < -1e-12:
            return 0.0, 0.0, 0.0, False
        p = math.sqrt(max(0.0, p2))
        tau = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        return mod2pi(alpha - tau), p, mod2pi(beta - tau), True
    if family is Family.RLR:
        c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
        if abs(c) > 1.0 + 1e-12:
            return 0.0, 0.0, 0.0, False
        p = mod2pi(TWO_PI - math.acos(min(1.0, max(-1.0, c))))
        t = mod2pi(alpha - math.atan2(ca - cb, d - sa + sb) + p / 2.0)
        return t, p, mod2pi(alpha - beta - t + p), True
    # LRL
    c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
    if abs(c) > 1.0 + 1e-12:
        return 0.0, 0.0, 0.0, False
    p = mod2pi(TWO_PI - math.acos(min(1.0, max(-1.0, c))))
    t = mod2pi(-alpha - math.atan2(ca - cb, d + sa - sb) + p / 2.0)
    return t, p, mod2pi(beta - alpha - t + p), True


def _boundary(start_xy, start_heading, goal_xy, goal_heading, radius):
    x0, y0 = _point("start_xy", start_xy)
    x1, y1 = _point("goal_xy", goal_xy)
    th0 = checks.real("start_heading", start_heading, "rad")
    th1 = checks.real("goal_heading", goal_heading, "rad")
    return Pose(x0, y0, th0), Pose(x1, y1, th1), checks.positive("radius", radius, "m")


def _candidate(start: Pose, goal: Pose, radius: float, family: Family) -> DubinsPath:
    dx, dy = (goal.x - start.x) / radius, (goal.y - start.y) / radius
    d = math.hypot(dx, dy)
    phi = math.atan2(dy, dx) if d > 1e-14 else 0.0
    t, p, q, ok = _word(family, mod2pi(start.heading - phi), mod2pi(goal.heading - phi), d)
    length = radius * (t + p + q) if ok else INFEASIBLE_LENGTH
    return DubinsPath(start, goal, radius, family, (t, p, q), length, ok)


def plan_family(start_xy, start_heading, goal_xy, goal_heading, radius, family) -> DubinsPath:
    """The path of one requested ``family`` (check ``feasible``: RLR/LRL may not exist)."""
    try:
        fam = Family(family)
    except ValueError:
        raise ValueError(f"family must be one of {', '.join(f.value for f in Family)}, got {family!r}") from None
    return _candidate(*_boundary(start_xy, start_heading, goal_xy, goal_heading, radius), fam)


def candidates(start_xy, start_heading, goal_xy, goal_heading, radius) -> dict[Family, DubinsPath]:
    """All six words for one boundary problem, feasible or not."""
    boundary = _boundary(start_xy, start_heading, goal_xy, goal_heading, radius)
    return {f: _candidate(*boundary, f) for f in Family}


def plan(start_xy, start_heading, goal_xy, goal_heading, radius, allow_three_turn_paths: bool = True) -> DubinsPath:
    """The globally shortest Dubins path (ties keep the earlier word of LSL, RSR, LSR, RSL, RLR, LRL)."""
    boundary = _boundary(start_xy, start_heading, goal_xy, goal_heading, radius)
    best = None
    for family in Family:
        if family in THREE_TURN and not allow_three_turn_paths:
            continue
        path = _candidate(*boundary, family)
        if path.feasible and (best is None or path.length < best.length):
            best = path
    return best  # LSL is always feasible


_TURN_SIGN = {"L": 1.0, "R": -1.0}


def advance(pose: Pose, kind: str, u, radius: float) -> Pose:
    """The pose after normalised length ``u >= 0`` of a segment of ``kind`` ("L", "R" or "S").

    ``pose`` and ``u`` may hold numpy arrays (broadcast); the heading is not wrapped.
    """
    x, y, th = pose
    if kind == "S":
        return Pose(x + radius * u * np.cos(th), y + radius * u * np.sin(th), th)
    if kind not in _TURN_SIGN:
        raise ValueError(f"kind must be 'L', 'R' or 'S', got {kind!r}")
    s = _TURN_SIGN[kind]
    return Pose(
        x + s * radius * (np.sin(th + s * u) - np.sin(th)),
        y + s * radius * (np.cos(th) - np.cos(th + s * u)),
        th + s * u,
    )


def segment_start_poses(path: DubinsPath) -> tuple[Pose, Pose, Pose]:
    """The pose at the start of each of the three segments."""
    poses = [path.start]
    for kind, u in zip(path.family.segments[:2], path.segment_lengths[:2]):
        poses.append(Pose(*(float(c) for c in advance(poses[-1], kind, u, path.radius))))
    return tuple(poses)  # type: ignore[return-value]


def _check_path(path: DubinsPath) -> None:
    if not path.feasible:
        raise ValueError(f"path: the {path.family.value} word is infeasible for this boundary problem")


def _walk(path: DubinsPath, start: Pose, r, clip) -> Pose:
    """Advance from ``start`` by normalised distance ``r`` along the three segments."""
    pose = start
    for kind, seg in zip(path.family.segments, path.segment_lengths):
        u = clip(r, 0.0, seg)
        pose = advance(pose, kind, u, path.radius)
        r = r - u
    return pose


def evaluate(path: DubinsPath, fraction: float) -> Pose:
    """The pose at ``fraction`` in ``[0, 1]`` of the path's length."""
    _check_path(path)
    f = checks.real("fraction", fraction)
    if not 0.0 <= f <= 1.0:
        raise ValueError(f"fraction must be within [0, 1], got {fraction!r}")
    pose = _walk(path, path.start, f * path.length / path.radius, lambda r, lo, hi: min(max(r, lo), hi))
    return Pose(*(float(c) for c in pose))


def sample(path: DubinsPath, fractions) -> Pose:
    """Vectorised :func:`evaluate`: a :class:`Pose` of arrays at every fraction in ``[0, 1]``."""
    _check_path(path)
    f = np.asarray(fractions, dtype=float)
    ok = np.isfinite(f) & (f >= 0.0) & (f <= 1.0)
    if not np.all(ok):
        raise ValueError(f"fractions must be within [0, 1], got {f[~ok].ravel()[:5].tolist()}")
    start = Pose(*(np.full(f.shape, c) for c in path.start))
    return _walk(path, start, f * (path.length / path.radius), np.clip)
