"""Flight-envelope check of smooth Dubins-polynomial paths, and the figure-eight flight plan.

A planned path is *flyable* (the reference's ``DubinsAircraftTrajectory`` assertions) when,
flown at constant speed ``V`` in coordinated turns, at every point

- ``|kappa| <= 1 / minimum_turn_radius + 1e-8`` (1/m),
- ``|bank| <= maximum_bank_angle + 1e-8`` (rad), ``bank = atan(V^2 kappa / g)``,
- ``|bank rate| <= maximum_roll_rate + 1e-8`` (rad/s),
  ``bank rate = V^3 (dkappa/dsigma) / (g (1 + (V^2 kappa / g)^2))``.

:func:`check_envelope` samples each leg densely (401 uniform fractions, like the
reference's 0..1 experiment at interval 0.0025, plus both sides of every exact junction)
and returns an :class:`EnvelopeCheck` with the measured maxima, where they occur, the limits
and the verdicts. The minimum turn radius is the aircraft's hard limit, distinct from (and
smaller than) the conservative radius a path is planned with.

:data:`FIGURE_EIGHT_WAYPOINTS` and :func:`figure_eight_flight_plan` are the reference's
``DubinsAircraftFlightPlan``: seven poses (the centre three times), six legs planned with
radius 2.5 m without three-turn words and smoothed with zero curvature and zero curvature
derivative at every waypoint, checked against :data:`FIGURE_EIGHT_LIMITS`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Sequence

import numpy as np

from geometry import checks

from . import dubins
from .dubins import Pose
from .dubins_polynomial import (
    STANDARD_GRAVITY,
    SmoothPath,
    coordinated_roll_angle,
    coordinated_roll_rate,
    sample_curvatures,
    smooth,
)

__all__ = [
    "ENVELOPE_SLACK",
    "EnvelopeLimits",
    "EnvelopeCheck",
    "check_envelope",
    "FIGURE_EIGHT_WAYPOINTS",
    "FIGURE_EIGHT_PLANNING_RADIUS",
    "FIGURE_EIGHT_LIMITS",
    "smooth_flight_plan",
    "figure_eight_flight_plan",
]

ENVELOPE_SLACK = 1e-8
"""Slack added to every limit (the reference's)."""


@dataclass(frozen=True)
class EnvelopeLimits:
    """An aircraft's flight-envelope limits for a planned path flown at constant speed."""

    minimum_turn_radius: float
    """m (> 0): the hard curvature limit is its inverse."""
    speed: float
    """Flight speed V (m/s, > 0)."""
    maximum_bank_angle: float
    """rad, in (0, pi/2)."""
    maximum_roll_rate: float
    """rad/s (> 0)."""
    g: float = STANDARD_GRAVITY
    """m/s^2 (> 0)."""

    def __post_init__(self):
        units = {
            "minimum_turn_radius": "m",
            "speed": "m/s",
            "maximum_bank_angle": "rad",
            "maximum_roll_rate": "rad/s",
            "g": "m/s^2",
        }
        for name, unit in units.items():
            object.__setattr__(self, name, checks.positive(name, getattr(self, name), unit))
        if not self.maximum_bank_angle < 0.5 * math.pi:
            raise ValueError(f"maximum_bank_angle must be < pi/2 rad, got {self.maximum_bank_angle!r}")

    @property
    def maximum_curvature(self) -> float:
        """``1 / minimum_turn_radius`` (1/m)."""
        return 1.0 / self.minimum_turn_radius


@dataclass(frozen=True)
class EnvelopeCheck:
    """Measured maxima over a planned path, the limits and the verdicts (immutable)."""

    limits: EnvelopeLimits
    max_abs_curvature: float
    """1/m."""
    max_abs_bank_angle: float
    """rad."""
    max_abs_bank_rate: float
    """rad/s."""
    curvature_at: tuple[int, float]
    """``(leg, fraction)`` of the largest ``|kappa|`` (leg counted from 0)."""
    bank_angle_at: tuple[int, float]
    bank_rate_at: tuple[int, float]
    curvature_ok: bool
    bank_angle_ok: bool
    bank_rate_ok: bool
    samples: int
    """Number of states checked (all legs)."""
    slack: float = ENVELOPE_SLACK

    @property
    def passed(self) -> bool:
        """The verdict: every criterion holds."""
        return self.curvature_ok and self.bank_angle_ok and self.bank_rate_ok

    @property
    def failed_criteria(self) -> tuple[str, ...]:
        """Names of the violated criteria: ``"curvature"``, ``"bank_angle"``, ``"bank_rate"``."""
        flags = (("curvature", self.curvature_ok), ("bank_angle", self.bank_angle_ok), ("bank_rate", self.bank_rate_ok))
        return tuple(name for name, ok in flags if not ok)


def _legs(plan) -> tuple[SmoothPath, ...]:
    if isinstance(plan, SmoothPath):
        return (plan,)
    try:
        legs = tuple(plan)
    except TypeError:
        raise ValueError(f"plan must be a SmoothPath or a sequence of them, got {type(plan).__name__}") from None
    if not legs:
        raise ValueError("plan must hold at least one leg, got an empty sequence")
    for i, leg in enumerate(legs):
        if not isinstance(leg, SmoothPath):
            raise ValueError(f"plan[{i}] must be a SmoothPath, got {type(leg).__name__}")
    return legs


def check_envelope(plan, limits: EnvelopeLimits, samples_per_leg: int = 401) -> EnvelopeCheck:
    """Check a smooth path (or a sequence of legs) against ``limits``.

    Each leg is sampled at ``samples_per_leg`` uniform fractions of its nominal length and on
    both sides of each interior junction; the maxima of ``|kappa|``, ``|bank|`` and
    ``|bank rate|`` over all legs are compared with the limits plus a 1e-8 slack.
    """
    legs = _legs(plan)
    if not isinstance(limits, EnvelopeLimits):
        raise ValueError(f"limits must be an EnvelopeLimits, got {type(limits).__name__}")
    if isinstance(samples_per_leg, bool) or not isinstance(samples_per_leg, int) or samples_per_leg < 2:
        raise ValueError(f"samples_per_leg must be an integer >= 2, got {samples_per_leg!r}")
    V, g = limits.speed, limits.g
    kappa, kappa_d, leg_of, frac_of = [], [], [], []
    for n, leg in enumerate(legs):
        k, kd, fr = sample_curvatures(leg, np.linspace(0.0, 1.0, samples_per_leg), junction_sides=True)
        kappa.append(k)
        kappa_d.append(kd)
        leg_of.append(np.full(fr.size, n))
        frac_of.append(fr)
    kappa = np.concatenate(kappa)
    kappa_d = np.concatenate(kappa_d)
    leg_of = np.concatenate(leg_of)
    frac_of = np.concatenate(frac_of)
    measures = (
        np.abs(kappa),
        np.abs(coordinated_roll_angle(kappa, V, g)),
        np.abs(coordinated_roll_rate(kappa, kappa_d, V, g)),
    )
    maxima, where = [], []
    for m in measures:
        j = int(np.argmax(m))
        maxima.append(float(m[j]))
        where.append((int(leg_of[j]), float(frac_of[j])))
    bounds = (limits.maximum_curvature, limits.maximum_bank_angle, limits.maximum_roll_rate)
    ok = [mx <= b + ENVELOPE_SLACK for mx, b in zip(maxima, bounds)]
    return EnvelopeCheck(
        limits=limits,
        max_abs_curvature=maxima[0],
        max_abs_bank_angle=maxima[1],
        max_abs_bank_rate=maxima[2],
        curvature_at=where[0],
        bank_angle_at=where[1],
        bank_rate_at=where[2],
        curvature_ok=ok[0],
        bank_angle_ok=ok[1],
        bank_rate_ok=ok[2],
        samples=int(kappa.size),
    )


# --- flight plans ---------------------------------------------------------------------------

FIGURE_EIGHT_WAYPOINTS: tuple[Pose, ...] = (
    Pose(0.0, 0.0, math.pi / 4),
    Pose(12.0, 7.0, 0.0),
    Pose(12.0, -7.0, math.pi),
    Pose(0.0, 0.0, 3 * math.pi / 4),
    Pose(-12.0, 7.0, math.pi),
    Pose(-12.0, -7.0, 0.0),
    Pose(0.0, 0.0, math.pi / 4),
)
"""WP1..WP7 (m, m, rad): a closed figure eight, right lobe clockwise, left lobe counter-clockwise."""

FIGURE_EIGHT_PLANNING_RADIUS = 2.5
"""m: the conservative radius the legs are planned with."""

FIGURE_EIGHT_LIMITS = EnvelopeLimits(minimum_turn_radius=1.0, speed=1.5, maximum_bank_angle=0.5, maximum_roll_rate=3.0)
"""The aircraft of the figure-eight plan: 1 m minimum turn radius, 1.5 m/s, 0.5 rad, 3 rad/s."""


def smooth_flight_plan(
    waypoints: Sequence[Pose], radius, allow_three_turn_paths: bool = False
) -> tuple[SmoothPath, ...]:
    """One smoothed Dubins leg per consecutive waypoint pair.

    ``waypoints``: at least two poses ``(x m, y m, heading rad)``; ``radius`` (m) the
    planning turn radius. Every leg starts and ends with zero curvature and zero curvature
    derivative, so the stitched plan is continuous in position, heading, curvature and its
    derivative across the waypoints.
    """
    try:
        poses = [Pose(*(float(v) for v in w)) for w in waypoints]
    except (TypeError, ValueError):
        raise ValueError(f"waypoints must be (x, y, heading) triples, got {waypoints!r}") from None
    if len(poses) < 2:
        raise ValueError(f"waypoints must hold at least 2 poses, got {len(poses)}")
    legs = []
    for i, (a, b) in enumerate(zip(poses, poses[1:])):
        path = dubins.plan((a.x, a.y), a.heading, (b.x, b.y), b.heading, radius, allow_three_turn_paths)
        if not path.length > 1e-10:
            raise ValueError(f"waypoints[{i}] and waypoints[{i + 1}] are the same pose: coalesce them first")
        legs.append(smooth(path, 0.0, 0.0, 0.0, 0.0))
    return tuple(legs)


@lru_cache(maxsize=1)
def figure_eight_flight_plan() -> tuple[SmoothPath, ...]:
    """The six smoothed legs of the figure eight (radius 2.5 m, no RLR/LRL, zero waypoint curvature)."""
    return smooth_flight_plan(FIGURE_EIGHT_WAYPOINTS, FIGURE_EIGHT_PLANNING_RADIUS, allow_three_turn_paths=False)
