"""The planned path of a waypoint route (planning.route_plan): geometry, envelope, projection, refusal.

Truths: the route geometry written out here (a 30 m x 20 m rectangle, the CUBS2 mission's
26 m x 10 m loop, a straight line), the coordinated-turn bank ``atan(V^2 kappa / g)`` and the
curvature recomputed here from the sampled positions by finite differences (independent of
the polynomial evaluator), point-to-line distances for the projection, and the minimum turn
radius ``V^2 / (g tan phi)``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from planning import route_plan as rp

G = 9.81
LIMITS = rp.RouteLimits(4.5, math.radians(30.0), 2.094, math.radians(26.0), G)
PATTERN = [(0, 0, 3), (12, 0, 3), (30, 0, 3), (30, 20, 3), (0, 20, 3), (0, 0, 3), (12, 0, 3)]
MISSION = [(0, 0, 0), (-8, -8, 3), (-8, 2, 3), (18, 2, 3), (18, -8, 3), (5, -8, 3), (-8, -8, 3)]
STRAIGHT = [(30.0 * i, 0.0, 3.0) for i in range(7)]


@pytest.fixture(scope="module")
def pattern():
    return rp.plan_route(PATTERN, LIMITS)


@pytest.fixture(scope="module")
def mission():
    return rp.plan_route(MISSION, LIMITS)


def finite_difference_curvature(x, y):
    """Menger curvature of consecutive sample triples (1/m, positive left)."""
    a = np.column_stack([x[:-2], y[:-2]])
    b = np.column_stack([x[1:-1], y[1:-1]])
    c = np.column_stack([x[2:], y[2:]])
    ab, bc, ca = b - a, c - b, a - c
    cross = ab[:, 0] * bc[:, 1] - ab[:, 1] * bc[:, 0]
    return 2.0 * cross / (np.linalg.norm(ab, axis=1) * np.linalg.norm(bc, axis=1) * np.linalg.norm(ca, axis=1))


def test_minimum_turn_radius():
    assert rp.minimum_turn_radius(4.5, math.radians(30.0), G) == pytest.approx(4.5 ** 2 / (G * math.tan(math.pi / 6)))
    assert LIMITS.minimum_turn_radius_m == pytest.approx(3.5753, abs=1e-4)


@pytest.mark.parametrize("route", ["pattern", "mission"])
def test_the_path_is_continuous_closed_and_inside_the_envelope(route, request):
    p = request.getfixturevalue(route)
    # no jump between samples, nor across the wrap from the last sample to the cycle's start
    steps = np.hypot(np.diff(p.x), np.diff(p.y))
    wrap = math.hypot(p.x[p.cycle_start] - p.x[-1], p.y[p.cycle_start] - p.y[-1])
    assert steps.max() < 1.5 * p.spacing_m and wrap < 1.5 * p.spacing_m
    course_steps = np.abs(np.remainder(np.diff(p.course) + math.pi, 2 * math.pi) - math.pi)
    assert course_steps.max() < 0.05  # rad per 0.1 m: continuous course
    # curvature from the positions alone: within 1 / r_min and the coordinated bank within the limits
    kappa = finite_difference_curvature(p.x, p.y)
    assert np.abs(kappa).max() <= 1.0 / LIMITS.minimum_turn_radius_m
    np.testing.assert_allclose(kappa, p.curvature[1:-1], atol=2e-3)
    bank = np.arctan(LIMITS.speed_m_s ** 2 * np.abs(p.curvature) / G)
    assert bank.max() <= LIMITS.planning_bank_rad + 1e-9
    # curvature is continuous: its finite-difference rate stays within what the bank-rate limit allows,
    # dkappa/ds <= p_max g / V^3 (small-bank form of the coordinated bank rate)
    dkds = np.abs(np.diff(p.curvature)) / np.hypot(np.diff(p.x), np.diff(p.y))
    assert dkds.max() <= 1.05 * LIMITS.maximum_roll_rate_rad_s * G / LIMITS.speed_m_s ** 3


def test_pattern_is_the_rectangle_with_rounded_corners(pattern):
    p = pattern
    cyc = slice(p.cycle_start, None)
    x, y = p.x[cyc], p.y[cyc]
    # stays inside the rectangle (a little bulge of the smoothing allowed), reaches its sides
    assert x.min() > -0.5 and x.max() < 30.5 and y.min() > -0.5 and y.max() < 20.5
    for side in (x.min(), 30.0 - x.max(), y.min(), 20.0 - y.max()):
        assert abs(side) < 0.3
    # corners cut by at most the arc's sqrt(2) - 1 times its radius (the largest searched, 2.5 r_min)
    corner = min(math.hypot(xi - 30.0, yi - 20.0) for xi, yi in zip(x, y))
    assert corner < (math.sqrt(2.0) - 1.0) * 2.5 * LIMITS.minimum_turn_radius_m + 0.5
    # the laps: segments 2..6 in flying order (segment 1 is the entry only), ~ the perimeter
    order = [int(s) for i, s in enumerate(p.segment[cyc]) if i == 0 or s != p.segment[cyc][i - 1]]
    assert order == [2, 3, 4, 5, 6, 2]
    assert 80.0 < p.cycle_length_m < 100.0
    np.testing.assert_allclose(p.altitude, 3.0)


def test_mission_merges_the_short_sides_into_half_circles(mission):
    p = mission
    cyc = slice(p.cycle_start, None)
    # the 10 m sides between two 90 deg corners cannot hold two corners at 4.5 m/s: each becomes one
    # 180 deg turn; the long sides are flown on the route
    on_top = (np.abs(p.y[cyc] - 2.0) < 0.05) & (p.x[cyc] > 0.0) & (p.x[cyc] < 10.0)
    on_bottom = (np.abs(p.y[cyc] + 8.0) < 0.05) & (p.x[cyc] > 0.0) & (p.x[cyc] < 10.0)
    assert on_top.any() and on_bottom.any()
    # ... and each half circle spans the 10 m side: it reaches about the short side, not far beyond
    assert p.x[cyc].min() == pytest.approx(-8.0, abs=1.0) and p.x[cyc].max() == pytest.approx(18.0, abs=1.0)
    assert p.y[cyc].min() == pytest.approx(-8.0, abs=1e-6) and p.y[cyc].max() == pytest.approx(2.0, abs=1e-6)
    # the entry climbs along segment 1, monotone from the runway to 3 m
    entry = p.altitude[: p.cycle_start]
    assert entry[0] == pytest.approx(0.0) and np.all(np.diff(entry) >= -1e-12) and entry[-1] == pytest.approx(3.0)


@pytest.mark.parametrize("waypoints, cycle", [
    ([(0, 0, 3), (30, 0, 3), (30, 30, 3), (0, 30, 3), (0, 0, 3)], (1, 2, 3, 4)),  # closed at its start
    ([(0, 0, 3), (40, 0, 3), (20, 30, 3), (0, 0, 3)], (1, 2, 3)),  # 124 deg corners
    ([(0, 0, 3), (20, 0, 3), (20, 20, 3), (40, 20, 3), (40, 40, 3)], (1, 2, 3, 4)),  # open: a turn-around closes it
])
def test_other_routes_are_planned_continuous_and_flyable(waypoints, cycle):
    p = rp.plan_route(waypoints, LIMITS)
    assert p.cycle_segments == cycle
    steps = np.hypot(np.diff(p.x), np.diff(p.y))
    assert steps.max() < 1.5 * p.spacing_m
    assert math.hypot(p.x[p.cycle_start] - p.x[-1], p.y[p.cycle_start] - p.y[-1]) < 1.5 * p.spacing_m
    assert np.abs(finite_difference_curvature(p.x, p.y)).max() <= 1.0 / LIMITS.minimum_turn_radius_m
    wp = np.asarray(waypoints, dtype=float)
    assert p.x[0] == pytest.approx(wp[0, 0]) and p.y[0] == pytest.approx(wp[0, 1])  # starts at wp[0]


def test_an_out_and_back_route_is_refused():
    with pytest.raises(ValueError, match=r"a 180 deg corner with 15 m of straight on each side needs a radius "
                                         r"below the minimum 3.58 m"):
        rp.plan_route([(0, 0, 3), (30, 0, 3), (0, 0, 3)], LIMITS)


def test_projection_measures_the_signed_distance(pattern):
    p = pattern
    for i in (p.cycle_start + 17, p.cycle_start + 300, p.size - 5):
        n = np.array([-math.sin(p.course[i]), math.cos(p.course[i])])  # left normal
        for d in (-1.3, 0.0, 0.8):
            x, y = np.array([p.x[i], p.y[i]]) + d * n
            r = p.project(x, y, i)
            assert r.cross_track_m == pytest.approx(d, abs=2e-3)
            assert abs(r.index - i) <= 1
    straight = rp.plan_route(STRAIGHT, LIMITS)
    r = straight.project(40.0, 1.5)
    assert r.cross_track_m == pytest.approx(1.5, abs=1e-9) and r.course_rad == pytest.approx(0.0, abs=1e-9)
    assert r.segment == 2 and r.altitude_m == pytest.approx(3.0)
    assert straight.curvature_ahead(r.index, 5.0) == 0.0


def test_windowed_projection_is_the_nearest_sample_of_the_wrapped_window(pattern):
    """The window search (slices inside the samples, an index array across the wrap) against a brute
    force over the window's wrapped indices, at hints on both sides of the cycle's end."""
    p = pattern
    rng = np.random.default_rng(3)
    c0, n = p.cycle_start, p.size
    for hint in (0, 5, 21, n // 2, n - 81, n - 80, n - 30, n - 1):
        window = [max(i, 0) for i in range(hint - 20, hint + 81)]
        window = [i if i < n else c0 + (i - c0) % (n - c0) for i in window]
        for _ in range(5):
            k = window[rng.integers(len(window))]
            x, y = p.x[k] + rng.normal(scale=0.3), p.y[k] + rng.normal(scale=0.3)
            d2 = [(p.x[i] - x) ** 2 + (p.y[i] - y) ** 2 for i in window]
            want = window[int(np.argmin(d2))]
            assert p.project(x, y, hint).index == want
    for i in (-3, 0, c0, n - 1, n, n + 7, 3 * n):
        assert p._wrap_index(i) == int(p._wrap(np.array([i]))[0])


def test_a_corner_below_the_minimum_radius_is_refused_naming_the_leg():
    square = [(0, 0, 3), (20, 0, 3), (20, 20, 3), (0, 20, 3), (0, 0, 3)]
    with pytest.raises(ValueError, match=r"route leg on segments 1 -> 2 .*cannot be flown at 4.5 m/s .*"
                                         r"turn radius 1.25 m < minimum 3.58 m"):
        rp.plan_route(square, LIMITS, radius_m=2.0)
    # the same corner planned freely is flown with a radius the envelope allows
    free = rp.plan_route(square, LIMITS)
    assert np.abs(free.curvature).max() <= 1.0 / LIMITS.minimum_turn_radius_m


def test_a_route_too_small_to_turn_in_is_refused():
    tiny = [(0, 0, 3), (2, 0, 3), (2, 2, 3), (0, 2, 3), (0, 0, 3)]
    with pytest.raises(ValueError, match=r"route leg on segment.* cannot be flown .*minimum turn radius 3.58 m"):
        rp.plan_route(tiny, LIMITS)


@pytest.mark.parametrize("kwargs, field", [
    (dict(speed_m_s=0.0), "RouteLimits.speed_m_s"),
    (dict(planning_bank_rad=0.7), "RouteLimits.planning_bank_rad"),
    (dict(maximum_bank_rad=1.6), "RouteLimits.maximum_bank_rad"),
    (dict(radius_factors=(0.5,)), "RouteLimits.radius_factors"),
])
def test_bad_limits_name_the_field(kwargs, field):
    base = dict(speed_m_s=4.5, maximum_bank_rad=0.52, maximum_roll_rate_rad_s=2.0, planning_bank_rad=0.45)
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        rp.RouteLimits(**{**base, **kwargs})


def test_bad_waypoints_are_refused():
    with pytest.raises(ValueError, match="waypoints_m must be an"):
        rp.plan_route([(0, 0), (1, 1)], LIMITS)
    with pytest.raises(ValueError, match="every segment has zero length"):
        rp.plan_route([(1, 1, 3), (1, 1, 3)], LIMITS)


def exhaustive_leg(a, b, limits, radii, max_turn):
    """The leg search written out: every radius's Dubins path smoothed and checked; the shortest that fits,
    else the least peak bank (first in radius order on ties)."""
    best = fallback = None
    for R in radii:
        path = rp.dubins.plan((a.x, a.y), a.heading, (b.x, b.y), b.heading, R, allow_three_turn_paths=False)
        t, _, q = path.segment_lengths
        if max_turn is not None and t + q > max_turn + 1e-9:
            continue
        try:
            leg = rp.smooth(path, 0.0, 0.0, 0.0, 0.0)
        except ValueError:
            continue
        c = rp.check_envelope(leg, limits.envelope)
        if c.passed and c.max_abs_bank_angle <= limits.planning_bank_rad + 1e-12 and (
                best is None or leg.length < best[0].length):
            best = (leg, c)
        if fallback is None or c.max_abs_bank_angle < fallback[1].max_abs_bank_angle:
            fallback = (leg, c)
    return (best or fallback), best is not None


@pytest.mark.parametrize("a, b, max_turn", [
    ((-4.75, -8.0, math.pi), (-4.75, 2.0, 0.0), math.pi),  # the mission's half circle: fits
    ((0.0, 0.0, 0.0), (4.0, 4.0, math.pi / 2), math.pi / 2),  # too tight for every radius: the least bank
    ((0.0, 0.0, 0.0), (25.0, 9.0, 0.0), None),  # an S-bend
    ((0.0, 0.0, 0.0), (3.0, 4.0, math.pi), None),
])
def test_the_leg_search_stops_at_the_shortest_fit_with_the_exhaustive_answer(a, b, max_turn):
    """The shortest-first search (stopping at the first leg that fits) against the exhaustive search over every
    radius: the same leg (coefficients to the bit) and verdict."""
    a, b = rp.dubins.Pose(*a), rp.dubins.Pose(*b)
    r_min = LIMITS.minimum_turn_radius_m
    radii = [f * r_min for f in LIMITS.radius_factors] + [r for r in rp._natural_radii(a, b) if r >= r_min]
    (leg, check), fits = exhaustive_leg(a, b, LIMITS, radii, max_turn)
    choice = rp._plan_leg(a, b, LIMITS, None, max_turn)
    assert choice.fits == fits
    assert choice.path.path == leg.path and np.array_equal(choice.path.coefficients, leg.coefficients)
    assert choice.peak_bank == check.max_abs_bank_angle


@pytest.mark.parametrize("waypoints", [MISSION, PATTERN])
def test_the_planned_route_is_the_exhaustive_searchs(waypoints, monkeypatch):
    """The whole route planned with the exhaustive leg search (every radius smoothed and checked) in place of the
    shortest-first one: the same samples to 1e-12."""
    fast = rp.plan_route(waypoints, LIMITS)

    def exhaustive(a, b, limits, radii=None, max_turn=None):
        r_min = limits.minimum_turn_radius_m
        if radii is None:
            radii = [f * r_min for f in limits.radius_factors] + [r for r in rp._natural_radii(a, b) if r >= r_min]
        found, fits = exhaustive_leg(a, b, limits, radii, max_turn)
        if found is None:
            return rp._Choice(None, False, math.inf, "none")
        return rp._Choice(found[0], fits, found[1].max_abs_bank_angle, "" if fits else "outside")

    monkeypatch.setattr(rp, "_plan_leg", exhaustive)
    slow = rp.plan_route(waypoints, LIMITS)
    assert fast.size == slow.size and fast.cycle_start == slow.cycle_start
    for name in ("x", "y", "course", "curvature", "altitude", "distance"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=0, atol=1e-12)
    assert np.array_equal(fast.segment, slow.segment)
