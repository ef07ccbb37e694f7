"""Dubins paths: the reference's PlanningTests cases 1 and 3-9, optimality against an independent
geometric (tangent-circle) construction, endpoint closure, heading continuity, length = arc length."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from planning import dubins
from planning.dubins import Family, Pose

TOL = 2e-9
CASE = ((0.0, 0.0), -0.4, (10.0, 7.0), 1.3, 1.7)  # plannedPath of PlanningTests


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


def assert_reaches(path, goal_xy, goal_heading, tol):
    end = dubins.evaluate(path, 1.0)
    assert max(abs(end.x - goal_xy[0]), abs(end.y - goal_xy[1])) < tol
    assert abs(wrap(end.heading - goal_heading)) < tol


# ---- an independent formulation: tangent lines and circles ---------------------------------


def _n(th):
    return np.array([-math.sin(th), math.cos(th)])


def _angle(v):
    return math.atan2(v[1], v[0])


def geometric_lengths(p0, th0, p1, th1, R):
    """Lengths of every constructible CSC and CCC path, from turning circles (not the alpha/beta formulas)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)

    def m2p(a):  # [0, 2 pi), a rounding error below a zero turn counted as no turn, not a full loop
        w = a % (2 * math.pi)
        return 0.0 if 2 * math.pi - w < 1e-9 else w
    L0, R0 = p0 + R * _n(th0), p0 - R * _n(th0)  # left/right circle centres at the start
    L1, R1 = p1 + R * _n(th1), p1 - R * _n(th1)
    out = {}
    v = L1 - L0
    psi = _angle(v) if np.any(v) else th0  # identical circles: any tangent; take the start heading
    out["LSL"] = R * (m2p(psi - th0) + m2p(th1 - psi)) + np.linalg.norm(v)
    v = R1 - R0
    psi = _angle(v) if np.any(v) else th0
    out["RSR"] = R * (m2p(th0 - psi) + m2p(psi - th1)) + np.linalg.norm(v)
    v = R1 - L0  # LSR: inner tangent, c2 - c1 = l t(psi) - 2R n(psi)
    D = np.linalg.norm(v)
    if D >= 2 * R:
        l = math.sqrt(D * D - 4 * R * R)
        psi = _angle(v) + math.atan2(2 * R, l)
        out["LSR"] = R * (m2p(psi - th0) + m2p(psi - th1)) + l
    v = L1 - R0  # RSL: c2 - c1 = l t(psi) + 2R n(psi)
    D = np.linalg.norm(v)
    if D >= 2 * R:
        l = math.sqrt(D * D - 4 * R * R)
        psi = _angle(v) - math.atan2(2 * R, l)
        out["RSL"] = R * (m2p(th0 - psi) + m2p(th1 - psi)) + l
    for word, c1, c3, s in (("RLR", R0, R1, -1.0), ("LRL", L0, L1, 1.0)):
        v = c3 - c1
        D = np.linalg.norm(v)
        if D > 4 * R or D < 1e-12:
            continue
        h = math.sqrt(max(0.0, 4 * R * R - D * D / 4))
        mid = (c1 + c3) / 2
        perp = np.array([-v[1], v[0]]) / D
        best = math.inf
        for c2 in (mid + h * perp, mid - h * perp):
            if s < 0:  # right, left, right
                psi1 = _angle(c2 - c1) - math.pi / 2
                psi2 = _angle(c2 - c3) - math.pi / 2
                total = m2p(th0 - psi1) + m2p(psi2 - psi1) + m2p(psi2 - th1)
            else:  # left, right, left
                psi1 = _angle(c1 - c2) - math.pi / 2
                psi2 = _angle(c3 - c2) - math.pi / 2
                total = m2p(psi1 - th0) + m2p(psi1 - psi2) + m2p(th1 - psi2)
            best = min(best, R * total)
        out[word] = best
    return out


poses = st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-4, 4))


@settings(max_examples=200, deadline=None)
@given(a=poses, b=poses, radius=st.floats(0.3, 5.0))
def test_optimal_against_the_geometric_construction(a, b, radius):
    # Dubins distance is discontinuous at coincident positions (a heading change of 1e-12 in
    # place needs a full loop); those cases are tested explicitly, not sampled here.
    assume(math.dist(a[:2], b[:2]) > 1e-3 * radius)
    planned = dubins.plan(a[:2], a[2], b[:2], b[2], radius)
    geometric = geometric_lengths(a[:2], a[2], b[:2], b[2], radius)
    assert planned.length == pytest.approx(min(geometric.values()), rel=1e-9, abs=1e-9)
    cands = dubins.candidates(a[:2], a[2], b[:2], b[2], radius)
    for word in ("LSL", "RSR", "LSR", "RSL"):
        c = cands[Family(word)]
        if word in geometric and c.feasible:
            # equal up to whole loops: a turn of -1e-300 is a full turn in mod2pi (the reference's
            # normalisation), and the tangent construction rounds such a turn to zero
            loops = (c.length - geometric[word]) / (2 * math.pi * radius)
            assert abs(loops - round(loops)) < 1e-9 * max(1.0, c.length)
    for c in cands.values():  # endpoint closure of every feasible word
        if c.feasible:
            end = dubins.evaluate(c, 1.0)
            assert abs(end.x - b[0]) < 1e-8 and abs(end.y - b[1]) < 1e-8
            assert abs(wrap(end.heading - b[2])) < 1e-8


def test_reference_case_1_straight_path():
    path = dubins.plan((0, 0), 0, (10, 0), 0, 1.0)
    assert path.feasible and abs(path.length - 10) < TOL
    assert path.family is Family.LSL and path.segment_lengths == (0.0, 10.0, 0.0)
    assert_reaches(path, (10, 0), 0.0, TOL)


@pytest.mark.parametrize("family", list(Family))
def test_reference_case_3_every_family_reaches_the_goal(family):
    path = dubins.plan_family((0, 0), 0.0, (2, 1), 1.2, 1.0, family)
    assert path.feasible
    assert_reaches(path, (2, 1), 1.2, 2e-8)
    assert path.length == pytest.approx(path.radius * sum(path.segment_lengths))


def test_reference_cases_4_to_6_optimality_exclusion_goal():
    planned = dubins.plan(*CASE)
    feasible = [c.length for c in dubins.candidates(*CASE).values() if c.feasible]
    assert abs(planned.length - min(feasible)) < TOL
    no_ccc = dubins.plan(*CASE, allow_three_turn_paths=False)
    assert no_ccc.family not in (Family.RLR, Family.LRL)
    assert_reaches(planned, CASE[2], CASE[3], 2e-8)


def test_reference_case_7_forward_motion_and_continuity():
    planned = dubins.plan(*CASE)
    prev = dubins.evaluate(planned, 0.0)
    for k in range(1, 101):
        cur = dubins.evaluate(planned, k / 100)
        d = np.array([cur.x - prev.x, cur.y - prev.y])
        assert d @ [math.cos(prev.heading), math.sin(prev.heading)] >= -1e-10
        assert np.max(np.abs(d)) <= 0.02 * planned.length
        prev = cur


def test_reference_cases_8_9_rigid_transform_and_scaling():
    base = dubins.plan(*CASE)
    g, shift = 0.7, np.array([3.0, -2.0])
    rot = np.array([[math.cos(g), -math.sin(g)], [math.sin(g), math.cos(g)]])
    moved = dubins.plan(rot @ CASE[0] + shift, CASE[1] + g, rot @ CASE[2] + shift, CASE[3] + g, CASE[4])
    assert abs(moved.length - base.length) < 2e-8
    scaled = dubins.plan(np.multiply(CASE[0], 2.5), CASE[1], np.multiply(CASE[2], 2.5), CASE[3], 2.5 * CASE[4])
    assert abs(scaled.length - 2.5 * base.length) < 2e-8


def test_ties_keep_the_earlier_word_and_coincident_poses():
    # a straight line ties LSL (0, d, 0) with RSR (0, d, 0): LSL wins
    assert dubins.plan((0, 0), 0.3, (5 * math.cos(0.3), 5 * math.sin(0.3)), 0.3, 1.0).family is Family.LSL
    same = dubins.plan((1, 2), 0.5, (1, 2), 0.5, 1.0)
    assert same.length == pytest.approx(0.0, abs=1e-12)
    turn = dubins.plan((1, 2), 0.0, (1, 2), math.pi, 1.0)
    assert turn.feasible and np.isfinite(turn.length)
    assert_reaches(turn, (1, 2), math.pi, 1e-9)
    # a heading change in place needs a loop: just under one turn of the circle, not zero
    tiny = dubins.plan((0, 0), 0.0, (0, 0), 1e-12, 1.0)
    assert tiny.length == pytest.approx(2 * math.pi, abs=1e-9)
    assert_reaches(tiny, (0, 0), 1e-12, 1e-9)


def test_length_is_the_integral_of_speed_and_heading_is_the_tangent():
    path = dubins.plan(*CASE)
    f = np.linspace(0.0, 1.0, 200001)
    x, y, th = dubins.sample(path, f)
    dx, dy = np.diff(x), np.diff(y)
    assert np.sum(np.hypot(dx, dy)) == pytest.approx(path.length, rel=1e-9)
    mid = th[:-1] + 0.5 * np.diff(th)  # a circular arc's chord points along its middle heading
    junctions = np.cumsum(path.segment_lengths)[:2] / sum(path.segment_lengths)
    smooth = ~np.any((f[:-1, None] < junctions) & (f[1:, None] > junctions), axis=1)
    assert np.count_nonzero(~smooth) == 2
    chord = np.arctan2(dy, dx)[smooth]
    np.testing.assert_allclose(chord, np.arctan2(np.sin(mid), np.cos(mid))[smooth], atol=1e-9)
    assert np.max(np.abs(np.diff(th))) < 1e-4  # no heading jumps: the path is G1
    for k in (0, 1234, 200000):
        single = dubins.evaluate(path, f[k])
        assert (single.x, single.y, single.heading) == pytest.approx((x[k], y[k], th[k]), abs=1e-12)


def test_advance_formulas():
    start = Pose(1.0, 2.0, 0.3)
    left = dubins.advance(start, "L", math.pi, 2.0)  # half circle to the left: opposite side of the circle
    centre = np.array([1.0, 2.0]) + 2.0 * _n(0.3)
    assert np.hypot(left.x - centre[0], left.y - centre[1]) == pytest.approx(2.0)
    assert (left.x, left.y) == pytest.approx(tuple(2 * centre - [1.0, 2.0]))
    assert left.heading == pytest.approx(0.3 + math.pi)
    right = dubins.advance(start, "R", 0.5, 1.0)
    assert right.heading == pytest.approx(-0.2)
    straight = dubins.advance(start, "S", 2.0, 1.5)
    assert (straight.x, straight.y) == pytest.approx((1 + 3 * math.cos(0.3), 2 + 3 * math.sin(0.3)))


def test_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="radius must be > 0 m, got 0"):
        dubins.plan((0, 0), 0, (1, 1), 0, 0)
    with pytest.raises(ValueError, match="radius must be > 0 m, got -1"):
        dubins.plan((0, 0), 0, (1, 1), 0, -1)
    with pytest.raises(ValueError, match=r"start_xy\[0\] must be finite, got nan"):
        dubins.plan((float("nan"), 0), 0, (1, 1), 0, 1)
    with pytest.raises(ValueError, match="goal_heading must be finite"):
        dubins.plan((0, 0), 0, (1, 1), float("inf"), 1)
    with pytest.raises(ValueError, match=r"goal_xy must be an \(x, y\) pair"):
        dubins.plan((0, 0), 0, (1, 1, 1), 0, 1)
    with pytest.raises(ValueError, match="family must be one of"):
        dubins.plan_family((0, 0), 0, (1, 1), 0, 1, "SLS")
    path = dubins.plan(*CASE)
    with pytest.raises(ValueError, match="fraction must be within"):
        dubins.evaluate(path, 1.5)
    with pytest.raises(ValueError, match="fractions must be within"):
        dubins.sample(path, [0.5, -0.1])
    infeasible = dubins.plan_family((0, 0), 0, (20, 0), 0, 1.0, "RLR")
    assert not infeasible.feasible and infeasible.length == dubins.INFEASIBLE_LENGTH
    with pytest.raises(ValueError, match="RLR word is infeasible"):
        dubins.evaluate(infeasible, 0.5)
