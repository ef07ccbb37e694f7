"""Dubins-polynomial smoothing: PlanningTests cases 2 and 11-15, the §4.3 example assertions on the
four paper cases of §4.4, and independent checks of the formulas.

Independent truths used here: Frenet formulas of a plane curve in an arbitrary parameter
(``kappa = r' x r'' / |r'|^3`` ...) fed with high-order finite differences of the *positions*
only; finite differences of curvature and heading across the junctions; a least-squares
solution of the optimiser's quadratic problem built from Gauss-Legendre quadrature; and
``atan(V^2 kappa / g)`` written out here.
"""

import math

import numpy as np
import pytest

from planning import dubins
from planning import dubins_polynomial as dp
from planning.polynomials import hermite_coefficients

TOL = 2e-9  # PlanningTests' tol
G = 9.80665
GRID = np.linspace(0.0, 1.0, 401)  # the examples' 0..1 at interval 0.0025

PAPER_CASES = {
    "case1": ((0.0, 0.0), -0.4, (10.0, 7.0), 1.3, 1.7),
    "case2": ((3.0, -2.0), 0.6, (2.5127, 10.1974), 2.3, 1.7),
    "case3": ((-6.0, -4.0), -0.4, (12.0, 8.6), 1.3, 3.06),
    "case4": ((-3.0, 1.0), 0.8, (-11.0, 7.0), 2.4, 1.4),
}
PLANNED = dubins.plan((0.0, 0.0), -0.4, (10.0, 7.0), 1.3, 1.7)
SIGN = {"L": 1.0, "R": -1.0, "S": 0.0}


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


def cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def curvatures_of(path):
    return [SIGN[kind] / path.radius for kind in path.family.segments]


def objective(path, C):
    """PlanningTests case 12: J = 0.3 D0 + D1 + 50 D3."""
    return 0.3 * dp.derivative_cost(path, C, 0) + dp.derivative_cost(path, C, 1) + 50.0 * dp.derivative_cost(path, C, 3)


@pytest.fixture(scope="module")
def paper():
    out = {}
    for name, (p0, th0, p1, th1, R) in PAPER_CASES.items():
        out[name] = dp.smooth(dubins.plan(p0, th0, p1, th1, R))
    return out


# --- PlanningTests ---------------------------------------------------------------------------


def test_case2_seed_with_zero_length_turns():
    straight = dubins.plan((0.0, 0.0), 0.0, (10.0, 0.0), 0.0, 1.0)
    fit = dp.smooth_offsets(straight, 0.0, 0.0, 0.0, 0.0)
    assert fit.accepted
    assert fit.coefficients.shape == (3, 8)
    assert dp.junction_continuity_residual(straight, fit.coefficients) < TOL
    smooth = dp.SmoothPath(straight, fit.coefficients)
    for k in range(11):
        st = dp.evaluate(smooth, k / 10)
        assert np.max(np.abs(st.position - (k, 0.0))) < TOL
        assert abs(st.curvature) < TOL and abs(st.curvature_derivative) < TOL
        assert st.segment_index == 2


def test_case11_seed_on_planned_path():
    fit = dp.smooth_offsets(PLANNED, 0.0, 0.0, 0.0, 0.0)
    assert fit.accepted, "zero-length segment"
    assert dp.junction_continuity_residual(PLANNED, fit.coefficients) < 2e-7


def test_case12_optimizer_does_not_increase_the_objective():
    seed = dp.smooth_offsets(PLANNED, 0.0, 0.0, 0.0, 0.0)
    opt = dp.joint_optimize_offsets(PLANNED, 0.0, 0.0, 0.0, 0.0)
    assert opt.accepted
    assert objective(PLANNED, opt.coefficients) <= objective(PLANNED, seed.coefficients) * (1.0 + 1e-7)
    assert dp.junction_continuity_residual(PLANNED, opt.coefficients) < 2e-7


def test_case13_endpoint_constraints():
    smooth = dp.SmoothPath(PLANNED, dp.joint_optimize_offsets(PLANNED, 0.0, 0.0, 0.0, 0.0).coefficients)
    a, b = dp.evaluate(smooth, 0.0), dp.evaluate(smooth, 1.0)
    assert np.max(np.abs(a.position - (0.0, 0.0))) < TOL and abs(wrap(a.heading + 0.4)) < TOL
    assert np.max(np.abs(b.position - (10.0, 7.0))) < 2e-8 and abs(wrap(b.heading - 1.3)) < 2e-8
    assert abs(a.curvature) < 2e-8 and abs(b.curvature) < 2e-8


def test_case14_regularity():
    smooth = dp.SmoothPath(PLANNED, dp.joint_optimize_offsets(PLANNED, 0.0, 0.0, 0.0, 0.0).coefficients)
    for k in range(101):
        st = dp.evaluate(smooth, k / 100)
        assert st.metric_scale > 1e-6
        assert abs(st.first_derivative @ st.first_derivative - 1.0) < 2e-9
        assert np.all(np.isfinite(st.position)) and np.all(np.isfinite(st.third_derivative))
        assert abs(dp.coordinated_roll_angle(st.curvature, 7.0)) < math.pi / 2
        assert abs(dp.coordinated_roll_rate(st.curvature, st.curvature_derivative, 7.0)) < 1e100


def test_case15_cost_sign_and_cost_against_quadrature():
    C = dp.joint_optimize_offsets(PLANNED, 0.0, 0.0, 0.0, 0.0).coefficients
    assert dp.derivative_cost(PLANNED, C, 3) >= 0.0
    # the cost is the integral of the squared derivative, here by Gauss-Legendre on each segment
    x, w = np.polynomial.legendre.leggauss(10)
    for k in range(4):
        truth = 0.0
        for i, L in enumerate(PLANNED.segment_distances):
            s = 0.5 * L * (x + 1.0)
            truth += 0.5 * L * np.sum(w * np.polynomial.Polynomial(C[i]).deriv(k)(s) ** 2)
        assert abs(dp.derivative_cost(PLANNED, C, k) - truth) <= 1e-11 * truth


# --- §4.3 / §4.4: the example assertions on the four paper cases ------------------------------


@pytest.mark.parametrize("name", list(PAPER_CASES))
def test_paper_case_example_assertions(paper, name):
    p0, th0, p1, th1, _ = PAPER_CASES[name]
    smooth = paper[name]
    assert dp.junction_continuity_residual(smooth) < 2e-7
    S = dp.sample(smooth, GRID)
    assert S.position.shape == (401, 2)
    assert np.all(S.metric_scale > 1e-6)
    assert np.all(np.abs(np.sum(S.first_derivative**2, axis=1) - 1.0) < 2e-8)
    assert np.all(np.abs(S.curvature) < 1e6) and np.all(np.abs(S.curvature_derivative) < 1e8)
    assert np.max(np.abs(S.position[0] - p0)) < 2e-8 and abs(wrap(S.heading[0] - th0)) < 2e-8
    assert np.max(np.abs(S.position[-1] - p1)) < 2e-8 and abs(wrap(S.heading[-1] - th1)) < 2e-8
    # the nominal junction markers of the paper figure exist (segments 2 and 3 are sampled)
    assert set(np.unique(S.segment_index)) == {1, 2, 3}
    # the nominal columns are the Dubins path itself
    nominal = dubins.sample(smooth.path, GRID)
    np.testing.assert_allclose(S.nominal_position, np.stack([nominal.x, nominal.y], axis=1), atol=1e-12)


@pytest.mark.parametrize("name", ["case1", "case4"])
def test_sampler_equals_scalar_evaluate(paper, name):
    smooth = paper[name]
    fractions = np.concatenate([GRID, dp.junction_fractions(smooth)])
    S = dp.sample(smooth, fractions)
    for j, f in enumerate(fractions):
        st = dp.evaluate(smooth, f)
        assert st.segment_index == S.segment_index[j]
        for field in ("position", "first_derivative", "second_derivative", "third_derivative", "offset_derivatives"):
            np.testing.assert_allclose(getattr(S, field)[j], getattr(st, field), rtol=1e-12, atol=1e-12)
        for field in ("heading", "curvature", "curvature_derivative", "metric_scale", "distance"):
            assert abs(getattr(S, field)[j] - getattr(st, field)) <= 1e-12 * (1.0 + abs(getattr(st, field)))


STATE_FIELDS = (
    "position", "heading", "first_derivative", "second_derivative", "third_derivative", "curvature",
    "curvature_derivative", "offset", "offset_derivatives", "metric_scale", "segment_index", "distance",
    "nominal_position", "nominal_heading",
)


def assert_scalar_state_is_the_array_row(one, many, j):
    """A scalar State (floats, an int index, read-only (2,)/(4,) vectors) equals row ``j`` to 1e-15."""
    assert isinstance(one.segment_index, int) and one.segment_index == many.segment_index[j]
    for field in STATE_FIELDS:
        a, b = getattr(one, field), getattr(many, field)[j]
        if np.ndim(b) == 0:
            assert isinstance(a, float if field != "segment_index" else int), field
        else:
            assert a.shape == b.shape and not a.flags.writeable, field
        assert np.all(np.abs(np.subtract(a, b)) <= 1e-15 * np.maximum(1.0, np.abs(b))), (field, a, b)


def test_one_evaluator_scalar_calls_equal_array_calls(paper):
    rng = np.random.default_rng(7)
    paths = [*paper.values(), dp.smooth(PLANNED), dp.smooth(PLANNED, 0.2, -0.3, 0.05, -0.04)]
    paths.append(dp.SmoothPath(dubins.plan((0.0, 0.0), 0.0, (10.0, 0.0), 0.0, 1.0), np.zeros((3, 8))))
    for smooth in paths:
        fractions = np.concatenate([np.linspace(0.0, 1.0, 65), rng.random(64), dp.junction_fractions(smooth)])
        many = dp.sample(smooth, fractions)
        for j, f in enumerate(fractions):
            assert_scalar_state_is_the_array_row(dp.evaluate(smooth, float(f)), many, j)
        for i, L in enumerate(smooth.segment_distances, start=1):
            s = np.concatenate([np.linspace(0.0, L, 17), L * rng.random(16)])
            many = dp.evaluate_segment(smooth, None, i, s)
            also = dp.sample_segments(smooth, i, s)
            row = dp.evaluate_segment(smooth.path, smooth.coefficients[i - 1], i, s)
            for j, x in enumerate(s):
                one = dp.evaluate_segment(smooth, None, i, float(x))
                for other in (many, also, row):
                    assert_scalar_state_is_the_array_row(one, other, j)


def test_sample_curvatures_are_the_sampled_states_curvatures_exactly(paper):
    """The curvature-only pass against the full evaluator (sample and sample_segments): the same floats, sample for
    sample, at the fractions and on both sides of every interior junction between active segments."""
    rng = np.random.default_rng(11)
    straight = dp.SmoothPath(dubins.plan((0.0, 0.0), 0.0, (10.0, 0.0), 0.0, 1.0), np.zeros((3, 8)))  # one active
    paths = [*paper.values(), dp.smooth(PLANNED, 0.2, -0.3, 0.05, -0.04), straight]
    for smooth in paths:
        fractions = np.concatenate([np.linspace(0.0, 1.0, 41), rng.random(16)])
        grid = dp.sample(smooth, fractions)
        kappa, kappa_d, f = dp.sample_curvatures(smooth, fractions)
        assert np.array_equal(kappa, grid.curvature) and np.array_equal(kappa_d, grid.curvature_derivative)
        assert np.array_equal(f, fractions)
        L = smooth.segment_distances
        active = [i for i, d in enumerate(L, start=1) if d > dp.ACTIVE_SEGMENT_LENGTH]
        seg = [i for prev, nxt in zip(active, active[1:]) for i in (prev, nxt)]
        ends = [x for prev, _ in zip(active, active[1:]) for x in (L[prev - 1], 0.0)]
        kappa, kappa_d, f = dp.sample_curvatures(smooth, fractions, junction_sides=True)
        assert len(kappa) == len(fractions) + len(seg) == len(f)
        assert np.array_equal(f, np.concatenate([fractions, np.repeat(dp.junction_fractions(smooth), 2)]))
        if seg:
            sides = dp.sample_segments(smooth, np.array(seg, dtype=int), np.array(ends))
            assert np.array_equal(kappa, np.concatenate([grid.curvature, sides.curvature]))
            assert np.array_equal(kappa_d, np.concatenate([grid.curvature_derivative, sides.curvature_derivative]))
    assert dp.sample_curvatures(straight, [0.5], junction_sides=True)[0].shape == (1,)  # no junction, no sides
    with pytest.raises(ValueError, match=r"fractions must be within \[0, 1\], got \[1.5\]"):
        dp.sample_curvatures(paths[0], [0.2, 1.5])
    with pytest.raises(ValueError, match="smooth_path must be a SmoothPath"):
        dp.sample_curvatures(PLANNED, [0.2])


def test_exact_junction_belongs_to_the_earlier_segment(paper):
    smooth = paper["case1"]
    L = smooth.segment_distances
    f1, f2 = dp.junction_fractions(smooth)
    assert f1 == pytest.approx(L[0] / smooth.length) and f2 == pytest.approx((L[0] + L[1]) / smooth.length)
    assert dp.evaluate(smooth, f1).segment_index == 1
    assert dp.evaluate(smooth, f2).segment_index == 2
    assert dp.evaluate(smooth, 1.0).segment_index == 3
    assert list(dp.sample(smooth, [f1, f2, 1.0]).segment_index) == [1, 2, 3]


# --- C3 continuity, independently of the residual --------------------------------------------


@pytest.mark.parametrize("name", list(PAPER_CASES))
def test_c3_continuity_across_junctions(paper, name):
    smooth = paper[name]
    L = smooth.segment_distances
    for j, fj in zip((1, 2), dp.junction_fractions(smooth)):
        left = dp.evaluate_segment(smooth, None, j, L[j - 1])
        right = dp.evaluate_segment(smooth, None, j + 1, 0.0)
        assert np.max(np.abs(left.position - right.position)) < 1e-12
        assert abs(wrap(left.heading - right.heading)) < 1e-12
        assert abs(left.curvature - right.curvature) < 1e-11
        assert abs(left.curvature_derivative - right.curvature_derivative) < 1e-10
        # the heading is the direction of the tangent
        assert abs(wrap(left.heading - math.atan2(left.first_derivative[1], left.first_derivative[0]))) < 1e-13
        # just left and right of the junction, the same arc length h on each side (dsigma/ds
        # jumps at a junction: the nominal parameter is not the curve's arc length)
        def across(h):
            a = dp.evaluate(smooth, fj - h / left.metric_scale / smooth.length)
            b = dp.evaluate(smooth, fj + h / right.metric_scale / smooth.length)
            chord = float(np.linalg.norm(b.position - a.position))
            assert chord == pytest.approx(2 * h, rel=1e-5)
            assert abs(b.curvature - a.curvature) <= 2 * h * (abs(left.curvature_derivative) + 1e-3)
            return (b.heading - a.heading) / chord, (b.curvature - a.curvature) / chord

        # the evaluated headings and curvatures carry about 1e-13 of round-off each, which the 4e-6 m
        # chord turns into up to ~5e-8 (seen up to 2e-8 on this machine): the tolerances allow that,
        # far below the 1e-3 jumps a curve that is not C3 at its junctions would show
        (_, fd1), (turn2, fd2) = across(2e-5), across(2e-6)
        assert turn2 == pytest.approx(left.curvature, abs=5e-8)
        # the central difference is kappa' + (kappa''_right - kappa''_left) h / 4 (the path is C3,
        # not C4): the Richardson extrapolation removes the O(h) term, leaving kappa' itself
        kappa_d = (10.0 * fd2 - fd1) / 9.0
        assert kappa_d == pytest.approx(left.curvature_derivative, abs=5e-8)
        assert kappa_d == pytest.approx(right.curvature_derivative, abs=5e-8)


def test_repair_makes_the_optimum_c3():
    pre = dp.joint_optimize_offsets(PLANNED, 0.0, 0.0, repair=False)
    post = dp.joint_optimize_offsets(PLANNED, 0.0, 0.0)
    assert pre.accepted and post.accepted
    assert dp.junction_continuity_residual(PLANNED, pre.coefficients) > 1e-3  # P'' + k is only approximate curvature
    assert dp.junction_continuity_residual(PLANNED, post.coefficients) < 1e-12


def test_seed_is_c3_with_mean_junction_curvature():
    fit = dp.smooth_offsets(PLANNED, 0.0, 0.0)
    smooth = dp.SmoothPath(PLANNED, fit.coefficients)
    k = curvatures_of(PLANNED)
    L = PLANNED.segment_distances
    for j in (1, 2):
        for st in (dp.evaluate_segment(smooth, None, j, L[j - 1]), dp.evaluate_segment(smooth, None, j + 1, 0.0)):
            assert st.curvature == pytest.approx(0.5 * (k[j - 1] + k[j]), abs=1e-12)
            assert abs(st.curvature_derivative) < 1e-12 and abs(st.offset) < 1e-13
            assert np.max(np.abs(st.position - st.nominal_position)) < 1e-13


# --- §3.4 against finite differences of the positions ----------------------------------------


def fd_derivatives(smooth, i, s0, h=0.01, m=6, degree=8):
    """r', r'', r''' at s0 by a degree-8 least-squares fit of positions at s0 + h j, |j| <= 6."""
    j = np.arange(-m, m + 1)
    pos = dp.evaluate_segment(smooth, None, i, s0 + h * j).position
    c = np.polynomial.polynomial.polyfit(j, pos, degree)  # (degree + 1, 2)
    return c[1] / h, 2 * c[2] / h**2, 6 * c[3] / h**3


@pytest.mark.parametrize("name", list(PAPER_CASES))
def test_true_derivatives_against_position_finite_differences(paper, name):
    smooth = paper[name]
    for i, L in enumerate(smooth.segment_distances, start=1):
        if L < 0.3:
            continue
        for s0 in (0.3 * L, 0.7 * L):
            r1, r2, r3 = fd_derivatives(smooth, i, s0)
            v = np.linalg.norm(r1)
            T = r1 / v
            kappa = cross(r1, r2) / v**3
            kappa_s = cross(r1, r3) / v**3 - 3.0 * cross(r1, r2) * (r1 @ r2) / v**5
            kappa_d = kappa_s / v
            N = np.array([-T[1], T[0]])
            T2 = kappa * N
            T3 = kappa_d * N - kappa**2 * T
            st = dp.evaluate_segment(smooth, None, i, s0)
            assert abs(st.metric_scale - v) < 1e-10
            assert np.max(np.abs(st.first_derivative - T)) < 1e-10
            assert np.max(np.abs(st.second_derivative - T2)) < 1e-9
            assert abs(st.curvature - kappa) < 1e-9
            assert np.max(np.abs(st.third_derivative - T3)) < 1e-7
            assert abs(st.curvature_derivative - kappa_d) < 1e-7
            assert abs(wrap(st.heading - math.atan2(T[1], T[0]))) < 1e-10


# --- §3.11 ------------------------------------------------------------------------------------


@pytest.mark.parametrize("family", ["LSR", "RSL"])
def test_invert_normal_derivatives_round_trips(family):
    path = dubins.plan_family((0.0, 0.0), 0.3, (9.0, 4.0), -0.8, 1.5, family)
    assert path.feasible
    rng = np.random.default_rng(3)
    for i in (1, 2, 3):
        k = curvatures_of(path)[i - 1]
        for _ in range(20):
            P, P1, P2, P3 = rng.uniform(-0.6, 0.6), rng.normal(), rng.normal(), rng.normal()
            row = [P, P1, P2 / 2.0, P3 / 6.0, 0.0, 0.0, 0.0, 0.0]
            st = dp.evaluate_segment(path, row, i, 0.0)
            n = np.array([-math.sin(st.nominal_heading), math.cos(st.nominal_heading)])
            nu = [n @ st.first_derivative, n @ st.second_derivative, n @ st.third_derivative]
            inv = dp.invert_normal_derivatives(P, k, nu)
            assert inv.accepted
            np.testing.assert_allclose([inv.first, inv.second, inv.third], [P1, P2, P3], rtol=1e-9, atol=1e-9)


def test_invert_normal_derivatives_rejections():
    assert dp.invert_normal_derivatives(0.5, 2.0, [0.1, 0.0, 0.0]) == (0.0, 0.0, 0.0, False)  # a = 0
    assert not dp.invert_normal_derivatives(0.0, 0.5, [1.0, 0.0, 0.0]).accepted  # tangent along the normal
    assert not dp.invert_normal_derivatives(0.0, 0.5, [1.0 - 1e-11, 0.0, 0.0]).accepted
    assert dp.invert_normal_derivatives(0.0, 0.5, [1.0 - 1e-9, 0.0, 0.0]).accepted


# --- §3.10: the optimum itself and every fallback ---------------------------------------------


def independent_optimum(path, weights):
    """The quadratic problem of §3.10 solved as linear least squares over the 8 junction values."""
    L, k = path.segment_distances, curvatures_of(path)
    x, w = np.polynomial.legendre.leggauss(8)  # exact for the degree-14 integrands

    def coefficients(u):
        nodes = [np.zeros(4), u[:4], u[4:], np.zeros(4)]  # (P, P', P'' + k_side, P''')
        out = []
        for i in range(3):
            a, b = nodes[i].copy(), nodes[i + 1].copy()
            a[2] -= k[i]
            b[2] -= k[i]
            out.append(hermite_coefficients(a, b, L[i]).coefficients)
        return np.array(out)

    def residuals(u):
        C = coefficients(u)
        r = []
        for i in range(3):
            s = 0.5 * L[i] * (x + 1.0)
            for order, weight in enumerate(weights):
                r.append(np.sqrt(weight * 0.5 * L[i] * w) * np.polynomial.Polynomial(C[i]).deriv(order)(s))
        return np.concatenate(r)

    r0 = residuals(np.zeros(8))
    B = np.column_stack([residuals(e) - r0 for e in np.eye(8)])
    u, *_ = np.linalg.lstsq(B, -r0, rcond=None)
    return coefficients(u)


def test_quadratic_solve_against_independent_least_squares():
    pre = dp.joint_optimize_offsets(PLANNED, 0.0, 0.0, repair=False)
    truth = independent_optimum(PLANNED, dp.DEFAULT_WEIGHTS)
    np.testing.assert_allclose(pre.coefficients, truth, rtol=1e-7, atol=1e-9)
    assert objective(PLANNED, pre.coefficients) == pytest.approx(objective(PLANNED, truth), rel=1e-10)


def test_fallbacks_return_the_seed(monkeypatch):
    straight = dubins.plan((0.0, 0.0), 0.0, (10.0, 0.0), 0.0, 1.0)  # zero-length turns
    seed = dp.smooth_offsets(straight, 0.0, 0.0)
    fit = dp.joint_optimize_offsets(straight, 0.0, 0.0)
    assert fit.accepted and np.array_equal(fit.coefficients, seed.coefficients)

    seed = dp.smooth_offsets(PLANNED, 0.1, -0.2, 0.01, 0.02)
    fit = dp.joint_optimize_offsets(PLANNED, 0.1, -0.2, 0.01, 0.02, weights=(0.0, 0.0, 0.0, 0.0))  # singular solve
    assert fit.accepted and np.array_equal(fit.coefficients, seed.coefficients)

    monkeypatch.setattr("planning.dubins_polynomial.optimizer.invert_normal_derivatives",
                        lambda *a: dp.OffsetDerivatives(0.0, 0.0, 0.0, False))
    fit = dp.joint_optimize_offsets(PLANNED, 0.1, -0.2, 0.01, 0.02)
    assert fit.accepted and np.array_equal(fit.coefficients, seed.coefficients)


def test_boundary_curvatures_are_honoured():
    smooth = dp.smooth(PLANNED, 0.2, -0.3, 0.05, -0.04)
    a, b = dp.evaluate(smooth, 0.0), dp.evaluate(smooth, 1.0)
    assert a.curvature == pytest.approx(0.2, abs=1e-12) and a.curvature_derivative == pytest.approx(0.05, abs=1e-12)
    assert b.curvature == pytest.approx(-0.3, abs=1e-12) and b.curvature_derivative == pytest.approx(-0.04, abs=1e-12)
    assert dp.junction_continuity_residual(smooth) < 1e-12


# --- coordinated flight -----------------------------------------------------------------------


def test_coordinated_roll_angle_formula():
    for kappa in (-0.7, -0.1, 0.0, 0.05, 0.4):
        for V in (1.5, 7.0, 25.0):
            assert dp.coordinated_roll_angle(kappa, V) == pytest.approx(math.atan(V * V * kappa / G), abs=1e-15)
    assert dp.coordinated_roll_angle(0.3, 2.0) > 0.0  # left turn, bank left
    assert dp.coordinated_roll_angle(0.3, 2.0, g=3.71) == pytest.approx(math.atan(4.0 * 0.3 / 3.71), abs=1e-15)
    got = dp.coordinated_roll_angle(np.array([0.1, -0.2]), 3.0)
    np.testing.assert_allclose(got, np.arctan(9.0 * np.array([0.1, -0.2]) / G), atol=1e-15)


@pytest.mark.parametrize("V", [1.5, 7.0])
def test_coordinated_roll_rate_is_the_time_derivative_of_the_roll_angle(paper, V):
    smooth = paper["case4"]
    h = 1e-5
    for f in np.linspace(0.02, 0.98, 25):
        a, b, st = dp.evaluate(smooth, f - h), dp.evaluate(smooth, f + h), dp.evaluate(smooth, f)
        dt = np.linalg.norm(b.position - a.position) / V  # constant speed along the curve
        rate_fd = (math.atan(V * V * b.curvature / G) - math.atan(V * V * a.curvature / G)) / dt
        rate = dp.coordinated_roll_rate(st.curvature, st.curvature_derivative, V)
        assert rate == pytest.approx(rate_fd, abs=1e-7 * max(1.0, V**3))


# --- timing-free vectorisation, errors ---------------------------------------------------------


def test_sample_shapes_and_read_only(paper):
    S = dp.sample(paper["case1"], np.linspace(0.0, 1.0, 7))
    assert S.offset_derivatives.shape == (7, 4) and S.third_derivative.shape == (7, 2) and S.curvature.shape == (7,)
    with pytest.raises(ValueError):
        S.curvature[0] = 1.0
    with pytest.raises(ValueError):
        paper["case1"].coefficients[0, 0] = 1.0
    S = dp.sample_segments(paper["case1"], [1, 2, 3], [0.0, 0.5, 0.1])
    assert list(S.segment_index) == [1, 2, 3]


def test_zero_length_path_is_rejected():
    point = dubins.plan((1.0, 1.0), 0.0, (1.0, 1.0), 0.0, 1.0)
    assert point.length == 0.0
    fit = dp.smooth_offsets(point, 0.0, 0.0)
    assert not fit.accepted
    with pytest.raises(ValueError, match="requires a positive-length nominal path"):
        dp.smooth(point)
    with pytest.raises(ValueError, match="requires a positive-length nominal path"):
        dp.smooth_offset_coefficients(point, 0.0, 0.0)
    with pytest.raises(ValueError, match="no segment longer than"):
        dp.evaluate(dp.SmoothPath(point, np.zeros((3, 8))), 0.5)


def test_singular_offset_names_segment_and_scale():
    C = np.zeros((3, 8))
    C[0, 0] = PLANNED.radius  # the offset reaches the centre of the first (left) turn
    bad = dp.SmoothPath(PLANNED, C)
    pattern = r"segment 1 .*metric scale dsigma/ds = 0 .*increase the nominal radius or the offset penalty"
    with pytest.raises(ValueError, match=pattern):
        dp.evaluate(bad, 0.05)
    with pytest.raises(ValueError, match=pattern):
        dp.sample(bad, GRID)
    with pytest.raises(ValueError, match=pattern):
        dp.check_metric_scale(bad)
    with pytest.raises(ValueError, match="segment 1"):
        dp.junction_continuity_residual(bad)
    assert dp.check_metric_scale(dp.smooth(PLANNED)) > 0.5


def test_bad_input(paper):
    smooth = paper["case1"]
    infeasible = dubins.plan_family((0.0, 0.0), 0.0, (30.0, 0.0), 0.0, 1.0, "RLR")
    assert not infeasible.feasible
    for f in (-0.1, 1.0 + 1e-9, float("nan")):
        with pytest.raises(ValueError, match="fraction"):
            dp.evaluate(smooth, f)
    with pytest.raises(ValueError, match="fractions must be within"):
        dp.sample(smooth, [0.2, 1.5])
    with pytest.raises(ValueError, match="smooth_path must be a SmoothPath"):
        dp.evaluate(PLANNED, 0.5)
    with pytest.raises(ValueError, match="segment_index must be 1, 2 or 3"):
        dp.evaluate_segment(smooth, None, 0, 0.0)
    with pytest.raises(ValueError, match="s must be within"):
        dp.evaluate_segment(smooth, None, 1, smooth.segment_distances[0] + 1e-9)
    with pytest.raises(ValueError, match="s must be within"):
        dp.evaluate_segment(smooth, None, 2, -1e-9)
    with pytest.raises(ValueError, match="coefficients must"):
        dp.evaluate_segment(PLANNED, [float("nan")], 1, 0.0)
    with pytest.raises(ValueError, match="segment_indices"):
        dp.sample_segments(smooth, [4], [0.0])
    with pytest.raises(ValueError, match="distances must be within"):
        dp.sample_segments(smooth, [1], [-1.0])
    with pytest.raises(ValueError, match=r"coefficients must have shape \(3, n\)"):
        dp.SmoothPath(PLANNED, np.zeros((2, 8)))
    with pytest.raises(ValueError, match="coefficients must be finite"):
        dp.SmoothPath(PLANNED, np.full((3, 8), np.inf))
    with pytest.raises(ValueError, match="path: the RLR word is infeasible"):
        dp.SmoothPath(infeasible, np.zeros((3, 8)))
    with pytest.raises(ValueError, match="path: the RLR word is infeasible"):
        dp.smooth(infeasible)
    with pytest.raises(ValueError, match="path must be a planning.dubins.DubinsPath"):
        dp.smooth_offsets("LSL", 0.0, 0.0)
    with pytest.raises(ValueError, match="start_curvature must be finite"):
        dp.smooth_offsets(PLANNED, float("nan"), 0.0)
    with pytest.raises(ValueError, match="goal_curvature_derivative must be finite"):
        dp.joint_optimize_offsets(PLANNED, 0.0, 0.0, 0.0, float("inf"))
    with pytest.raises(ValueError, match="weights must be four finite numbers >= 0"):
        dp.joint_optimize_offsets(PLANNED, 0.0, 0.0, weights=(0.3, -1.0, 0.0, 50.0))
    with pytest.raises(ValueError, match="weights must be four"):
        dp.smooth(PLANNED, weights=(1.0, 2.0))
    with pytest.raises(ValueError, match="k must be an integer >= 0"):
        dp.derivative_cost(smooth, None, -1)
    with pytest.raises(ValueError, match="coefficients are required"):
        dp.derivative_cost(PLANNED)
    with pytest.raises(ValueError, match="coefficients must be omitted"):
        dp.junction_continuity_residual(smooth, np.zeros((3, 8)))
    with pytest.raises(ValueError, match="samples_per_segment"):
        dp.check_metric_scale(smooth, samples_per_segment=1)
    with pytest.raises(ValueError, match="offset must be finite"):
        dp.invert_normal_derivatives(float("nan"), 0.5, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="normal_components must be three"):
        dp.invert_normal_derivatives(0.0, 0.5, [0.0, 0.0])
    with pytest.raises(ValueError, match="kind must be"):
        dp.nominal_curvature("X", 1.0)
    with pytest.raises(ValueError, match="radius must be > 0"):
        dp.nominal_curvature("L", 0.0)
    for fn, args in ((dp.coordinated_roll_angle, (0.1,)), (dp.coordinated_roll_rate, (0.1, 0.01))):
        with pytest.raises(ValueError, match="speed must be > 0"):
            fn(*args, 0.0)
        with pytest.raises(ValueError, match="speed must be > 0"):
            fn(*args, -2.0)
        with pytest.raises(ValueError, match="g must be > 0"):
            fn(*args, 2.0, g=0.0)
        with pytest.raises(ValueError, match="speed must be finite"):
            fn(*args, float("nan"))
    with pytest.raises(ValueError, match="kappa must be finite"):
        dp.coordinated_roll_angle(float("nan"), 2.0)
    with pytest.raises(ValueError, match="kappa_dot must be finite"):
        dp.coordinated_roll_rate(0.1, [0.0, float("nan")], 2.0)


def test_nominal_curvatures():
    assert dp.nominal_curvatures(PLANNED) == pytest.approx((1 / 1.7, 0.0, 1 / 1.7))
    assert dp.nominal_curvature("R", 2.0) == -0.5
