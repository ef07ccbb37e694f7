"""The flight-envelope check and the figure-eight flight plan of planning.md §4.5-4.6.

Truths: the waypoint table of §4.6 written out here, the bank angle ``atan(V^2 kappa / g)``
and the bank rate recomputed here from the sampled curvature, and limits tightened below the
measured maxima.
"""

import math

import numpy as np
import pytest

from planning import dubins
from planning import dubins_polynomial as dp
from planning import envelope as ev

G = 9.80665
WAYPOINTS = [
    (0.0, 0.0, math.pi / 4),
    (12.0, 7.0, 0.0),
    (12.0, -7.0, math.pi),
    (0.0, 0.0, 3 * math.pi / 4),
    (-12.0, 7.0, math.pi),
    (-12.0, -7.0, 0.0),
    (0.0, 0.0, math.pi / 4),
]
LIMITS = dict(minimum_turn_radius=1.0, speed=1.5, maximum_bank_angle=0.5, maximum_roll_rate=3.0)


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


@pytest.fixture(scope="module")
def legs():
    return ev.figure_eight_flight_plan()


def test_figure_eight_data():
    assert len(ev.FIGURE_EIGHT_WAYPOINTS) == 7
    np.testing.assert_allclose(np.array(ev.FIGURE_EIGHT_WAYPOINTS), np.array(WAYPOINTS), atol=0.0)
    assert ev.FIGURE_EIGHT_PLANNING_RADIUS == 2.5
    assert ev.FIGURE_EIGHT_LIMITS == ev.EnvelopeLimits(**LIMITS)


def test_figure_eight_legs(legs):
    assert len(legs) == 6
    for i, leg in enumerate(legs):
        assert leg.path.radius == 2.5
        assert leg.path.family.value not in ("RLR", "LRL")
        assert dp.junction_continuity_residual(leg) < 2e-7
        a, b = dp.evaluate(leg, 0.0), dp.evaluate(leg, 1.0)
        for st, (x, y, heading) in ((a, WAYPOINTS[i]), (b, WAYPOINTS[i + 1])):
            assert np.max(np.abs(st.position - (x, y))) < 2e-8
            assert abs(wrap(st.heading - heading)) < 2e-8
            assert abs(st.curvature) < 2e-8 and abs(st.curvature_derivative) < 2e-8
            assert abs(dp.coordinated_roll_angle(st.curvature, 1.5)) < 2e-8
            assert abs(dp.coordinated_roll_rate(st.curvature, st.curvature_derivative, 1.5)) < 2e-8
    # the right lobe (legs 1-3) is flown clockwise, the left lobe (legs 4-6) counter-clockwise
    assert all(leg.path.family.value == "RSR" for leg in legs[:3])
    assert all(leg.path.family.value == "LSL" for leg in legs[3:])
    # the stitched plan is closed and continuous in pose, curvature and its derivative
    for prev, nxt in zip(legs, legs[1:]):
        a, b = dp.evaluate(prev, 1.0), dp.evaluate(nxt, 0.0)
        assert np.max(np.abs(a.position - b.position)) < 2e-8 and abs(wrap(a.heading - b.heading)) < 2e-8
        assert abs(a.curvature - b.curvature) < 4e-8 and abs(a.curvature_derivative - b.curvature_derivative) < 4e-8
    assert np.linalg.norm(dp.evaluate(legs[-1], 1.0).position - dp.evaluate(legs[0], 0.0).position) < 1e-8


def test_every_leg_is_flyable(legs):
    limits = ev.EnvelopeLimits(**LIMITS)
    for leg in legs:
        check = ev.check_envelope(leg, limits)
        assert check.passed and check.failed_criteria == ()
        assert check.max_abs_curvature <= 1.0 and check.max_abs_bank_angle <= 0.5 and check.max_abs_bank_rate <= 3.0
    check = ev.check_envelope(legs, limits)
    assert check.passed
    assert check.samples == 6 * (401 + 4)  # 401 grid points and both sides of two junctions per leg


def test_envelope_maxima_against_an_independent_sweep(legs):
    check = ev.check_envelope(legs, ev.FIGURE_EIGHT_LIMITS)
    V = 1.5
    kmax = bmax = rmax = 0.0
    for leg in legs:
        fractions = list(np.linspace(0.0, 1.0, 401)) + list(dp.junction_fractions(leg))
        for f in fractions:
            st = dp.evaluate(leg, f)
            q = V * V * st.curvature / G
            kmax = max(kmax, abs(st.curvature))
            bmax = max(bmax, abs(math.atan(q)))
            rmax = max(rmax, abs(V**3 * st.curvature_derivative / (G * (1.0 + q * q))))
    # the junctions are C3, so their right-hand states add nothing beyond rounding
    assert check.max_abs_curvature == pytest.approx(kmax, abs=1e-12)
    assert check.max_abs_bank_angle == pytest.approx(bmax, abs=1e-12)
    assert check.max_abs_bank_rate == pytest.approx(rmax, abs=1e-12)
    leg, f = check.curvature_at
    assert abs(dp.evaluate(legs[leg], f).curvature) == pytest.approx(kmax, abs=1e-12)
    # the planning radius 2.5 m keeps the curvature well inside the 1 m aircraft limit
    assert 1 / 2.5 * 0.5 < check.max_abs_curvature < 1.0


@pytest.mark.parametrize("criterion", ["curvature", "bank_angle", "bank_rate"])
def test_tightened_limit_is_flagged(legs, criterion):
    base = ev.check_envelope(legs, ev.FIGURE_EIGHT_LIMITS)
    limits = dict(LIMITS)
    if criterion == "curvature":
        limits["minimum_turn_radius"] = 1.0 / (base.max_abs_curvature * 0.999)
    elif criterion == "bank_angle":
        limits["maximum_bank_angle"] = base.max_abs_bank_angle * 0.999
    else:
        limits["maximum_roll_rate"] = base.max_abs_bank_rate * 0.999
    check = ev.check_envelope(legs, ev.EnvelopeLimits(**limits))
    assert not check.passed
    assert check.failed_criteria == (criterion,)
    assert check.max_abs_curvature == base.max_abs_curvature  # the measurement does not depend on the limits


def test_slack_is_1e_8(legs):
    base = ev.check_envelope(legs[0], ev.FIGURE_EIGHT_LIMITS)
    inside = dict(LIMITS, maximum_bank_angle=base.max_abs_bank_angle - 0.5e-8)
    outside = dict(LIMITS, maximum_bank_angle=base.max_abs_bank_angle - 2e-8)
    assert ev.check_envelope(legs[0], ev.EnvelopeLimits(**inside)).bank_angle_ok
    assert not ev.check_envelope(legs[0], ev.EnvelopeLimits(**outside)).bank_angle_ok


def test_faster_flight_violates_the_roll_limits(legs):
    fast = ev.check_envelope(legs, ev.EnvelopeLimits(**dict(LIMITS, speed=12.0)))
    # bank = atan(144 kappa / g) ~ 1.38 rad at kappa ~ 0.36
    assert not fast.bank_angle_ok and fast.curvature_ok
    assert fast.max_abs_bank_angle == pytest.approx(math.atan(144.0 * fast.max_abs_curvature / G), abs=1e-12)


def test_smooth_flight_plan_general():
    legs = ev.smooth_flight_plan([(0.0, 0.0, 0.0), (10.0, 5.0, 1.0), (0.0, 12.0, math.pi)], 2.0)
    assert len(legs) == 2
    assert np.max(np.abs(dp.evaluate(legs[1], 1.0).position - (0.0, 12.0))) < 2e-8


def test_bad_input(legs):
    limits = ev.EnvelopeLimits(**LIMITS)
    for name, value in (
        ("minimum_turn_radius", 0.0),
        ("speed", -1.0),
        ("maximum_bank_angle", 0.0),
        ("maximum_roll_rate", -3.0),
        ("g", 0.0),
    ):
        with pytest.raises(ValueError, match=f"{name} must be > 0"):
            ev.EnvelopeLimits(**dict(LIMITS, **{name: value}))
    with pytest.raises(ValueError, match="speed must be finite"):
        ev.EnvelopeLimits(**dict(LIMITS, speed=float("nan")))
    with pytest.raises(ValueError, match="maximum_bank_angle must be < pi/2"):
        ev.EnvelopeLimits(**dict(LIMITS, maximum_bank_angle=2.0))
    with pytest.raises(ValueError, match="plan must hold at least one leg"):
        ev.check_envelope([], limits)
    with pytest.raises(ValueError, match=r"plan\[1\] must be a SmoothPath"):
        ev.check_envelope([legs[0], legs[1].path], limits)
    with pytest.raises(ValueError, match="plan must be a SmoothPath or a sequence"):
        ev.check_envelope(3.0, limits)
    with pytest.raises(ValueError, match="limits must be an EnvelopeLimits"):
        ev.check_envelope(legs, LIMITS)
    with pytest.raises(ValueError, match="samples_per_leg must be an integer >= 2"):
        ev.check_envelope(legs, limits, samples_per_leg=1)
    with pytest.raises(ValueError, match="waypoints must hold at least 2 poses"):
        ev.smooth_flight_plan([(0.0, 0.0, 0.0)], 2.5)
    with pytest.raises(ValueError, match=r"waypoints\[1\] and waypoints\[2\] are the same pose"):
        ev.smooth_flight_plan([(0.0, 0.0, 0.0), (5.0, 0.0, 0.0), (5.0, 0.0, 0.0)], 2.5)
    with pytest.raises(ValueError, match="waypoints must be"):
        ev.smooth_flight_plan([(0.0, 0.0), (5.0, 0.0)], 2.5)
    with pytest.raises(ValueError, match="radius must be > 0"):
        ev.smooth_flight_plan(WAYPOINTS, 0.0)
    assert isinstance(dubins.Pose(*WAYPOINTS[0]), tuple)
