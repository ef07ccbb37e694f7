"""Group identities of SO(2), SE(2), SO(3), SE(3), SE_2(3): properties at random points,
at the identity, at 1e-8-scaled tangents and near pi; Jacobians against central differences."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from truths import central_difference

from geometry import lie, se2, se3, se23, so2, so3

GROUPS = [so2, se2, so3, se3, se23]
IDS = ["SO2", "SE2", "SO3", "SE3", "SE23"]
ROTATION_DIM = {so2: 1, se2: 1, so3: 3, se3: 3, se23: 3}


def rotation_part(G, xi):
    return xi[-ROTATION_DIM[G] :]


def tangent(G, scale: float, seed: int, max_angle: float = 3.0) -> np.ndarray:
    """A deterministic tangent of the given scale whose rotation angle stays below max_angle."""
    rng = np.random.default_rng(seed)
    xi = rng.normal(size=G.DIM) * scale
    w = rotation_part(G, xi)
    n = np.linalg.norm(w)
    if n > max_angle:
        xi[-ROTATION_DIM[G] :] = w * (max_angle / n)
    return xi


def close(a, b, tol):
    np.testing.assert_allclose(np.asarray(a, float), np.asarray(b, float), rtol=0, atol=tol)


SCALES = [1e-8, 1e-3, 0.3, 1.0, 2.0]
tangent_cases = pytest.mark.parametrize(
    "G,scale,seed",
    [(G, s, k) for G in GROUPS for s in SCALES for k in range(3)],
    ids=[f"{n}-{s:g}-{k}" for n in IDS for s in SCALES for k in range(3)],
)


@tangent_cases
def test_log_inverts_exp(G, scale, seed):
    xi = tangent(G, scale, seed)
    close(G.log(G.exp(xi)), xi, 1e-12 * max(1.0, scale))


@tangent_cases
def test_vee_inverts_hat_and_exp_is_matrix_exponential(G, scale, seed):
    from scipy.linalg import expm

    xi = tangent(G, scale, seed)
    close(G.vee(G.hat(xi)), xi, 0.0)
    close(G.exp(xi), expm(G.hat(xi)), 1e-12 * max(1.0, scale**2))


@tangent_cases
def test_inverse_compose_and_associativity(G, scale, seed):
    X = G.exp(tangent(G, scale, seed))
    Y = G.exp(tangent(G, 1.0, seed + 100))
    Z = G.exp(tangent(G, 1.0, seed + 200))
    close(G.compose(X, G.inverse(X)), G.identity(), 1e-14)
    close(G.compose(G.inverse(X), X), G.identity(), 1e-14)
    close(G.compose(G.compose(X, Y), Z), G.compose(X, G.compose(Y, Z)), 1e-13)
    close(G.compose(X, G.identity()), X, 0.0)


@tangent_cases
def test_adjoint_and_bracket(G, scale, seed):
    xi = tangent(G, scale, seed)
    X = G.exp(xi)
    a = tangent(G, 0.5, seed + 7)
    close(G.exp(G.adjoint(X) @ a), G.compose(G.compose(X, G.exp(a)), G.inverse(X)), 1e-13)
    bracket = G.hat(xi) @ G.hat(a) - G.hat(a) @ G.hat(xi)
    close(G.hat(G.ad(xi) @ a), bracket, 1e-15)
    close(G.adjoint(G.inverse(X)) @ G.adjoint(X), np.eye(G.DIM), 1e-13)


@tangent_cases
def test_jacobian_identities(G, scale, seed):
    xi = tangent(G, scale, seed)
    X = G.exp(xi)
    I = np.eye(G.DIM)
    Jl, Jr = G.left_jacobian(xi), G.right_jacobian(xi)
    close(Jl @ G.left_jacobian_inverse(xi), I, 1e-12)
    close(Jr @ G.right_jacobian_inverse(xi), I, 1e-12)
    close(Jl, G.adjoint(X) @ Jr, 1e-13)
    close(G.right_jacobian_inverse(xi), G.adjoint(X) @ G.left_jacobian_inverse(xi) @ G.adjoint(X) @ G.adjoint(G.inverse(X)), 1e-12)
    close(Jr, G.left_jacobian(-xi), 0.0)


@tangent_cases
def test_jacobians_against_central_differences(G, scale, seed):
    xi = tangent(G, scale, seed, max_angle=2.8)
    X = G.exp(xi)
    Xi = G.inverse(X)
    Jr = central_difference(lambda x: G.log(G.compose(Xi, G.exp(x))), xi)
    Jl = central_difference(lambda x: G.log(G.compose(G.exp(x), Xi)), xi)
    close(G.right_jacobian(xi), Jr, 1e-8)
    close(G.left_jacobian(xi), Jl, 1e-8)
    # the inverse Jacobians are the derivatives of log
    Jr_inv = central_difference(lambda d: G.log(G.compose(X, G.exp(d))), np.zeros(G.DIM))
    close(G.right_jacobian_inverse(xi), Jr_inv, 1e-8)


@pytest.mark.parametrize("G", GROUPS, ids=IDS)
def test_identity_tangent(G):
    z = np.zeros(G.DIM)
    close(G.exp(z), G.identity(), 0.0)
    close(G.log(G.identity()), z, 0.0)
    for J in (G.left_jacobian, G.right_jacobian, G.left_jacobian_inverse, G.right_jacobian_inverse):
        close(J(z), np.eye(G.DIM), 1e-12)
    assert isinstance(G, lie.LieGroup)


@pytest.mark.parametrize("G", GROUPS, ids=IDS)
def test_near_pi(G):
    """log recovers angles just below pi; exp and log stay finite at pi."""
    for angle in (np.pi - 1e-6, np.pi - 1e-9):
        for seed in range(3):
            xi = tangent(G, 1.0, seed)
            w = rotation_part(G, xi)
            xi[-ROTATION_DIM[G] :] = w / np.linalg.norm(w) * angle
            close(G.log(G.exp(xi)), xi, 1e-8)
    xi = np.zeros(G.DIM)
    xi[-1] = np.pi
    assert np.all(np.isfinite(G.exp(xi)))
    back = G.log(G.exp(xi))
    assert np.all(np.isfinite(back)) and abs(abs(back[-1]) - np.pi) < 1e-12
    for J in (G.left_jacobian, G.right_jacobian, G.left_jacobian_inverse, G.right_jacobian_inverse):
        assert np.all(np.isfinite(J(xi)))


@pytest.mark.parametrize("G", [se2, se3, se23], ids=["SE2", "SE3", "SE23"])
def test_action_is_homogeneous_matrix_product(G):
    X = G.exp(tangent(G, 1.0, 3))
    n = 2 if G is se2 else 3
    p = np.arange(1.0, n + 1)
    h = np.zeros(G.MATRIX_SIZE)
    h[:n] = p
    h[-1] = 1.0
    close(G.act(X, p), (X @ h)[:n], 1e-14)


def test_so3_action_and_hat_cross_product():
    R = so3.exp([0.3, -0.2, 0.9])
    a, b = np.array([1.0, -2.0, 0.5]), np.array([0.3, 0.4, -1.1])
    close(so3.act(R, a), R @ a, 0.0)
    close(so3.hat(a) @ b, np.cross(a, b), 1e-15)


def test_invariant_errors():
    ref, act = se3.exp(tangent(se3, 1.0, 1)), se3.exp(tangent(se3, 1.0, 2))
    e_left = lie.left_invariant_error(se3, ref, act)
    e_right = lie.right_invariant_error(se3, ref, act)
    close(lie.plus(se3, ref, e_left), act, 1e-13)
    close(se3.compose(se3.exp(e_right), ref), act, 1e-13)
    close(e_right, se3.adjoint(ref) @ e_left, 1e-12)


# ---- hypothesis property sweeps ----------------------------------------------------------

finite = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(G=st.sampled_from(GROUPS), raw=arrays(float, 9, elements=finite), exponent=st.integers(-8, 0))
def test_property_round_trip_and_jacobian_inverse(G, raw, exponent):
    xi = raw[: G.DIM] * 10.0**exponent
    w = rotation_part(G, xi)
    n = np.linalg.norm(w)
    if n > 3.0:
        xi[-ROTATION_DIM[G] :] = w * (3.0 / n)
    X = G.exp(xi)
    close(G.log(X), xi, 1e-11)
    close(G.left_jacobian(xi) @ G.left_jacobian_inverse(xi), np.eye(G.DIM), 1e-11)
    close(G.left_jacobian(xi), G.adjoint(X) @ G.right_jacobian(xi), 1e-12)


# ---- the reference's cases (foundations.md §6) ----------------------------------------------


def test_reference_so2():
    close(so2.vee(so2.hat([1.0])), [1.0], 1e-10)
    R1 = so2.exp([1.0])
    close(so2.log(so2.compose(R1, so2.identity())), [1.0], 1e-10)
    close(so2.log(so2.compose(R1, so2.inverse(R1))), [0.0], 1e-10)
    close(R1.T @ R1, np.eye(2), 1e-10)
    close(so2.adjoint(R1), [[1.0]], 0.0)
    close(so2.ad([1.0]), [[0.0]], 0.0)
    close(so2.act(so2.from_angle(np.pi / 2), [1.0, 0.0]), [0.0, 1.0], 1e-15)
    assert so2.angle(so2.from_angle(0.7)) == pytest.approx(0.7, abs=1e-15)


def test_reference_se2():
    xi = np.array([1.0, 2.0, 0.3])
    X = se2.exp(xi)
    close(se2.log(X), xi, 1e-9)
    close(se2.compose(X, se2.inverse(X)), np.eye(3), 1e-9)
    xi = np.array([0.4, -0.2, 0.3])
    close(se2.log(se2.exp(xi)), xi, 5e-8)


def test_reference_so3():
    t = np.array([0.1, 0.2, 0.3])
    close(so3.ad(t), so3.hat(t), 0.0)
    R = so3.exp(t)
    close(so3.log(R), t, 2e-8)
    close(R @ R.T, np.eye(3), 2e-8)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=2e-8)
    close(so3.left_jacobian(t), so3.adjoint(R) @ so3.right_jacobian(t), 2e-8)
    close(so3.right_jacobian_inverse(t), so3.adjoint(R) @ so3.left_jacobian_inverse(t), 2e-8)


def test_reference_se3_and_se23_cases():
    xi6 = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    X = se3.exp(xi6)
    close(se3.log(X), xi6, 5e-8)
    close(se3.compose(X, se3.inverse(X)), np.eye(4), 5e-8)
    close(se3.adjoint(X) @ se3.adjoint(se3.inverse(X)), np.eye(6), 5e-8)
    xi9 = np.arange(1, 10) / 10.0
    X = se23.exp(xi9)
    close(se23.log(X), xi9, 8e-8)
    close(se23.compose(X, se23.inverse(X)), np.eye(5), 8e-8)
    close(se23.left_jacobian(xi9), se23.adjoint(X) @ se23.right_jacobian(xi9), 8e-8)


def test_reference_numerical_edge_cases():
    for v in ([1e-10, 0, 0], [0, 1e-10, 0], [0, 0, 1e-10], [1e-8, 1e-8, 1e-8]):
        assert np.all(np.isfinite(so3.left_jacobian(v)))
        assert np.all(np.isfinite(so3.right_jacobian(v)))
    for rho, omega in (([0, 0, 0], [0, 0, 0]), ([1, 0, 0], [0, 0, 0]), ([0, 0, 0], [1e-10, 0, 0]), ([1, 2, 3], [0, 0, np.pi])):
        assert np.all(np.isfinite(se3.left_q(rho, omega)))
        assert np.all(np.isfinite(se3.left_q(np.negative(rho), np.negative(omega))))
    for omega in ([1e-10, 0, 0], [0, 0, np.pi], [1, 2, 3]):
        assert np.all(np.isfinite(se23.left_jacobian(np.concatenate([np.zeros(6), omega]))))
    hover = np.array([1e-8] * 6 + [1e-10] * 3)
    assert np.all(np.isfinite(se23.left_jacobian(hover))) and np.all(np.isfinite(se23.right_jacobian(hover)))
    for t in (1e-6, np.sqrt(1e-7), np.sqrt(1e-5), np.sqrt(1e-9), np.sqrt(1e-6)):
        J = so3.left_jacobian([t, 0, 0])
        close(J, so3.left_jacobian([t, 0, 0]), 0.0)
        assert np.all(np.isfinite(J))


def test_q_matrix_is_the_se3_jacobian_coupling_block():
    rho, omega = np.array([1.0, 2.0, 3.0]), np.array([0.3, -0.4, 0.5])
    xi = np.concatenate([rho, omega])
    J = central_difference(lambda x: se3.log(se3.compose(se3.exp(x), se3.inverse(se3.exp(xi)))), xi)
    close(se3.left_q(rho, omega), J[:3, 3:], 1e-8)


# ---- derivative rules (foundations.md §6.10) ---------------------------------------------------


@pytest.mark.parametrize("magnitude", [1e-6, 1e-3, 0.05, 0.3, 2.0])
def test_so3_derivative_rules(magnitude):
    rng = np.random.default_rng(int(magnitude * 1e6))
    for _ in range(6):
        v = rng.normal(size=3)
        v *= magnitude / np.linalg.norm(v)
        R = so3.exp(v)
        R2 = so3.exp(rng.normal(size=3))
        p = rng.normal(size=3)
        right = lambda f: central_difference(f, np.zeros(3))  # noqa: E731
        # exp: d Log(Exp(v)^-1 Exp(v + d)) = J_r(v)
        close(central_difference(lambda x: so3.log(R.T @ so3.exp(x)), v), so3.right_jacobian(v), 1e-8)
        # log: d Log(R Exp(d)) = J_r^-1(Log R)
        close(right(lambda d: so3.log(R @ so3.exp(d))), so3.right_jacobian_inverse(so3.log(R)), 1e-8)
        # product left factor: (R Exp(d)) R2 = (R R2) Exp(Ad(R2^-1) d)
        close(right(lambda d: so3.log((R @ R2).T @ (R @ so3.exp(d) @ R2))), R2.T, 1e-8)
        # product right factor: R (R2 Exp(d)) = (R R2) Exp(d)
        close(right(lambda d: so3.log((R @ R2).T @ (R @ R2 @ so3.exp(d)))), np.eye(3), 1e-8)
        # inverse: (R Exp(d))^-1 = R^-1 Exp(-R d)
        close(right(lambda d: so3.log(R @ (R @ so3.exp(d)).T)), -R, 1e-8)
        # action, rotation slot and vector slot
        close(right(lambda d: R @ so3.exp(d) @ p), -R @ so3.hat(p), 1e-8)
        close(central_difference(lambda x: so3.act(R, x), p), R, 1e-8)


def test_se23_derivative_rules_with_50m_lever_arm():
    rng = np.random.default_rng(5)
    for _ in range(6):
        xi1 = np.concatenate([rng.normal(size=3) * 50.0, rng.normal(size=3), rng.normal(size=3)])
        X1, X2 = se23.exp(xi1), se23.exp(rng.normal(size=9))
        X12 = se23.compose(X1, X2)
        d_left = central_difference(lambda d: se23.log(se23.inverse(X12) @ X1 @ se23.exp(d) @ X2), np.zeros(9))
        d_right = central_difference(lambda d: se23.log(se23.inverse(X12) @ X1 @ X2 @ se23.exp(d)), np.zeros(9))
        d_inv = central_difference(lambda d: se23.log(X1 @ se23.inverse(X1 @ se23.exp(d))), np.zeros(9))
        close(d_left, se23.adjoint(se23.inverse(X2)), 1e-6)
        close(d_right, np.eye(9), 1e-6)
        close(d_inv, -se23.adjoint(X1), 1e-6)


# ---- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize("G", GROUPS, ids=IDS)
def test_wrong_shapes_name_the_argument(G):
    with pytest.raises(ValueError, match=r"(xi|omega) must have shape"):
        G.exp(np.zeros(G.DIM + 1))
    with pytest.raises(ValueError, match=r"must have shape \(\d, \d\)"):
        G.log(np.eye(G.MATRIX_SIZE + 1))
    with pytest.raises(ValueError, match="real numbers"):
        G.exp(["a"] * G.DIM)
