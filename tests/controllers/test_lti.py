"""The LTI tools of controllers.lti: modes, Kalman ranks, LQR, Bryson weights, gain comparison, restriction.

Independent truths: the damping ratio and natural frequency of a pole pair by hand
(|lambda| and -Re/|lambda|) and of the textbook second-order system
s^2 + 2 zeta wn s + wn^2; the Popov-Belevitch-Hautus test for pairs whose rank is known
(a repeated eigenvalue driven by a single input, a diagonal system seen through one state,
the double integrator); numpy's rank of [B AB ... A^(n-1) B] assembled here; the scalar
algebraic Riccati equation 2 a P - b^2 P^2 / r + q = 0 solved in closed form; Frobenius
norms and pseudo-inverse restrictions worked out by hand.
"""

import math

import numpy as np
import pytest

from controllers import lti


def test_mode_of_a_known_pair_by_hand():
    m = lti.mode(complex(-3.0, 4.0))  # |lambda| = 5, zeta = 3/5
    assert m["natural_frequency_rad_s"] == pytest.approx(5.0)
    assert m["damping_ratio"] == pytest.approx(0.6)
    assert m["time_constant_s"] == pytest.approx(1.0 / 3.0)
    assert m["period_s"] == pytest.approx(2.0 * math.pi / 4.0)
    real = lti.mode(-2.0)
    assert (real["damping_ratio"], real["natural_frequency_rad_s"], real["period_s"]) == (1.0, 2.0, None)
    zero = lti.mode(0.0)
    assert zero["damping_ratio"] is None and zero["time_constant_s"] is None
    unstable = lti.mode(complex(0.5, -1.0))
    assert unstable["damping_ratio"] == pytest.approx(-0.5 / math.sqrt(1.25)) and unstable["time_constant_s"] < 0


@pytest.mark.parametrize("zeta, wn", [(0.6, 5.0), (0.1, 2.0), (0.9, 30.0)])
def test_modes_of_a_second_order_system_give_its_damping_and_frequency(zeta, wn):
    # x'' + 2 zeta wn x' + wn^2 x = 0 in companion form: the pair -zeta wn +- j wn sqrt(1 - zeta^2)
    A = np.array([[0.0, 1.0], [-wn**2, -2.0 * zeta * wn]])
    ms = lti.modes(A, ["x", "x'"])
    assert len(ms) == 2
    for m in ms:
        assert m["damping_ratio"] == pytest.approx(zeta, rel=1e-12)
        assert m["natural_frequency_rad_s"] == pytest.approx(wn, rel=1e-12)
        assert m["real"] == pytest.approx(-zeta * wn, rel=1e-12)
        assert m["period_s"] == pytest.approx(2.0 * math.pi / (wn * math.sqrt(1.0 - zeta**2)), rel=1e-12)
        assert sum(s for _, s in m["dominant_states"]) == pytest.approx(1.0, abs=1e-4)
    assert ms[0]["imag"] > 0 > ms[1]["imag"]  # the pair, positive imaginary part first


def test_eigenvalues_are_sorted_slowest_first_with_round_off_snapped():
    A = np.diag([-5.0, 0.0, -1.0, 2.0]) + 1e-17 * np.ones((4, 4))
    eig = lti.eigenvalues(A)
    np.testing.assert_allclose(eig, [2.0, 0.0, -1.0, -5.0], rtol=1e-14, atol=0.0)
    assert eig[1] == 0.0  # the structural zero, not 1e-17
    assert lti.slowest(eig) == eig[0]
    assert lti.slowest(np.array([-1 - 2j, -1 + 2j, -3.0])) == complex(-1.0, 2.0)
    # participation: a diagonal system's modes are its states
    ms = lti.modes(np.diag([-1.0, -2.0]), ["a", "b"], count=1)
    assert [m["dominant_states"] for m in ms] == [[["a", 1.0]], [["b", 1.0]]]


def test_rank_helper_on_a_textbook_system():
    # a double integrator driven through its second state is controllable; through the first it is not
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    assert lti.kalman_rank(A, B=np.array([[0.0], [1.0]]))["rank"] == 2
    r = lti.kalman_rank(A, B=np.array([[1.0], [0.0]]))
    assert r["rank"] == 1 and r["uncontrollable_modes"] == [[[0.0, 0.0], 1]]
    assert lti.kalman_rank(A, C=np.array([[1.0, 0.0]]))["rank"] == 2
    assert lti.kalman_rank(A, C=np.array([[0.0, 1.0]]))["rank"] == 1
    with pytest.raises(ValueError, match="exactly one"):
        lti.kalman_rank(A)


def test_rank_of_known_uncontrollable_and_unobservable_pairs():
    # PBH: a single input cannot control an eigenvalue of geometric multiplicity 2 (rank [A - lambda I, B] <= 1 + 0)
    r = lti.kalman_rank(-np.eye(2), B=np.array([[1.0], [1.0]]))
    assert (r["rank"], r["of"]) == (1, 2)
    [[(re, im), multiplicity]] = r["uncontrollable_modes"]  # -1 up to the SVD basis's round-off
    assert (re, im, multiplicity) == (pytest.approx(-1.0, abs=1e-12), 0.0, 1)
    assert r["drake_is_controllable"] is False and r["sigma_next_over_max"] < 1e-12
    # a diagonal system seen through its first state: the other two modes are unobservable
    r = lti.kalman_rank(np.diag([-1.0, -2.0, -3.0]), C=np.array([[1.0, 0.0, 0.0]]))
    assert r["rank"] == 1
    assert [[pytest.approx(re, abs=1e-12), im, k] for (re, im), k in r["unobservable_modes"]] == [[-2.0, 0.0, 1], [-3.0, 0.0, 1]]
    assert r["drake_is_observable"] is False
    # distinct eigenvalues and every mode excited: controllable (PBH), whatever the scale of A and B
    A, B = np.diag([-1.0, -2.0, -3.0]), np.ones((3, 1))
    for a, b in ((1.0, 1.0), (1e4, 1.0), (1.0, 1e-9), (1e-4, 1e6)):
        r = lti.kalman_rank(a * A, B=b * B)
        assert r["rank"] == 3 and r["uncontrollable_modes"] == [] and r["drake_is_controllable"], (a, b)


def test_rank_matches_numpy_on_a_random_pair_with_a_lost_block():
    rng = np.random.default_rng(4)
    # block-triangular: the last two states are driven by nothing (a known 2-dimensional uncontrollable block)
    A = rng.standard_normal((5, 5))
    A[3:, :3] = 0.0
    B = np.vstack([rng.standard_normal((3, 2)), np.zeros((2, 2))])
    K = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(5)])
    r = lti.kalman_rank(A, B=B)
    assert r["rank"] == np.linalg.matrix_rank(K) == 3
    lost = np.sort_complex([complex(*e[0]) for e in r["uncontrollable_modes"] for _ in range(e[1])])
    truth = np.sort_complex(np.linalg.eigvals(A[3:, 3:]))
    np.testing.assert_allclose(lost, truth, atol=1e-9)


def test_controllability_and_observability_name_their_sets():
    A = np.diag([-1.0, -2.0])
    ctrb = lti.controllability(A, np.eye(2), {"both": range(2), "first": (0,), "sum": np.ones((2, 1))})
    assert [(r["inputs"], r["rank"]) for r in ctrb] == [("both", 2), ("first", 1), ("sum", 2)]
    obsv = lti.observability(A, {"second": [0.0, 1.0], "both": np.eye(2)})
    assert [(r["outputs"], r["rank"]) for r in obsv] == [("second", 1), ("both", 2)]


@pytest.mark.parametrize("a, b, q, r", [(1.0, 1.0, 1.0, 1.0), (-2.0, 0.5, 3.0, 0.1)])
def test_lqr_solves_the_scalar_riccati_equation(a, b, q, r):
    # 2 a P - b^2 P^2 / r + q = 0, P > 0: P = r (a + sqrt(a^2 + b^2 q / r)) / b^2; u = -b P / r x
    P = r * (a + math.sqrt(a * a + b * b * q / r)) / (b * b)
    K = lti.lqr(np.array([[a]]), np.array([[b]]), np.array([[q]]), np.array([[r]]))
    assert K.shape == (1, 1) and K[0, 0] == pytest.approx(-b * P / r, rel=1e-9)
    assert a + b * K[0, 0] < 0.0  # du = K dx closes a stable loop


def test_bryson_weights():
    Q, text = lti.bryson([("p", 2, 0.5), ("free", 1, None), ("w", 1, 10.0)])
    np.testing.assert_array_equal(Q, np.diag([4.0, 4.0, 0.0, 0.01]))
    assert text[1] == {"states": "free", "count": 1, "max_deviation": None, "weight": 0.0}


def test_gain_comparison_norms_by_hand():
    K_lqr, K_shipped = np.array([[3.0, 0.0], [0.0, 4.0]]), np.array([[0.0, 0.0], [0.0, 1.0]])
    c = lti.gain_comparison(K_lqr, K_shipped, {"a": [0], "b": [1]})
    assert (c["norm_lqr"], c["norm_shipped"]) == (5.0, 1.0)
    assert c["norm_difference"] == pytest.approx(math.sqrt(18.0))  # [[3, 0], [0, 3]]
    assert c["relative_difference"] == pytest.approx(math.sqrt(18.0))
    assert c["by_state_group"] == {"a": {"norm_lqr": 3.0, "norm_shipped": 0.0, "norm_difference": 3.0},
                                   "b": {"norm_lqr": 4.0, "norm_shipped": 1.0, "norm_difference": 3.0}}
    assert lti.gain_comparison(K_lqr, np.zeros((2, 2)), {})["relative_difference"] is None


def test_restrict_to_an_invariant_and_a_non_invariant_subspace():
    A, B = np.diag([-1.0, -2.0]), np.array([[1.0], [3.0]])
    A_r, B_r, residual = lti.restrict(np.array([[1.0], [0.0]]), A, B)  # the first axis: invariant
    assert (A_r.tolist(), B_r.tolist(), residual) == ([[-1.0]], [[1.0]], 0.0)
    T = np.array([[1.0], [1.0]]) / math.sqrt(2.0)  # the diagonal: not invariant
    A_r, B_r, residual = lti.restrict(T, A)
    assert B_r is None and A_r[0, 0] == pytest.approx(-1.5)  # T' A T
    assert residual == pytest.approx(0.5 / math.sqrt(2.0))  # |A T - T A_r| = |(-1, -2) + (1.5, 1.5)| / sqrt 2
