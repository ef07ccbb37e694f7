"""Quadratic Lyapunov tools (controllers.lyapunov): candidate, levels, the SOS programme, samples.

Independent truths: the Lyapunov equation A' P + P A = -I solved by hand for a companion
matrix; the extent of an axis-aligned ellipse along an axis; the SOS programme against
Drake's own RegionOfAttraction on the time-reversed Van der Pol oscillator, whose certified
level is then checked by simulation (scipy, written here); the sampled states' V computed
here from P.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controllers import lyapunov


def test_lyapunov_candidate_solves_the_lyapunov_equation():
    # A = [[0, 1], [-2, -3]]: A' P + P A = -I gives p12 = 1/4, p22 = 1/4, p11 = 3 p12 + 2 p22 = 5/4 (by hand)
    P = lyapunov.lyapunov_candidate(np.array([[0.0, 1.0], [-2.0, -3.0]]))
    np.testing.assert_allclose(P, [[1.25, 0.25], [0.25, 0.25]], rtol=1e-12)
    A = -np.eye(6) + 0.3 * np.random.default_rng(2).standard_normal((6, 6))
    assert np.all(np.linalg.eigvals(A).real < 0)
    P = lyapunov.lyapunov_candidate(A)
    np.testing.assert_allclose(A.T @ P + P @ A, -np.eye(6), atol=1e-10)
    assert np.all(np.linalg.eigvalsh(P) > 0) and np.array_equal(P, P.T)
    with pytest.raises(ValueError, match="Hurwitz"):
        lyapunov.lyapunov_candidate(np.array([[0.1, 0.0], [0.0, -1.0]]))


def test_linear_bound_level_is_the_ellipse_extent():
    P = np.diag([1.0, 4.0])  # x^2 + 4 y^2 <= rho: |x| <= sqrt(rho), |y| <= sqrt(rho) / 2
    assert lyapunov.linear_bound_level(P, [1.0, 0.0], 2.0) == pytest.approx(4.0)
    assert lyapunov.linear_bound_level(P, [0.0, 1.0], 2.0) == pytest.approx(16.0)
    assert lyapunov.linear_bound_level(P, [0.0, 0.0], 1.0) == math.inf


def test_samples_lie_where_they_say():
    P = np.array([[2.0, 0.5], [0.5, 1.0]])
    x, levels = lyapunov.sample_initial_states(P, 50, 3.0, seed=5)
    np.testing.assert_allclose(np.einsum("ij,jk,ik->i", x, P, x), levels, rtol=1e-12)
    assert np.all((levels > 0.0) & (levels <= 3.0))
    again, _ = lyapunov.sample_initial_states(P, 50, 3.0, seed=5)
    np.testing.assert_array_equal(again, x)  # reproducible
    edge = lyapunov.boundary_states(P, 20, 0.7)
    np.testing.assert_allclose(np.einsum("ij,jk,ik->i", edge, P, edge), 0.7, rtol=1e-12)
    with pytest.raises(ValueError, match="count"):
        lyapunov.sample_initial_states(np.eye(6), 0, 1.0)


def test_sos_programme_reproduces_drakes_region_of_attraction_on_van_der_pol():
    from pydrake.symbolic import MakeVectorContinuousVariable
    from pydrake.systems.primitives import SymbolicVectorSystem

    x = MakeVectorContinuousVariable(2, "x")
    f = np.array([-x[1], x[0] + (x[0] ** 2 - 1.0) * x[1]])  # time-reversed Van der Pol
    P = lyapunov.lyapunov_candidate(np.array([[0.0, -1.0], [1.0, -1.0]]))
    drake = lyapunov.drake_region_of_attraction(SymbolicVectorSystem(state=x, dynamics=f), P)
    same = lyapunov.sos_level(x, f, P, multiplier_degree=4)  # Drake's choice: deg lambda = deg V' = 4
    assert drake.status == same.status == "solved"
    assert same.rho == pytest.approx(drake.rho, rel=1e-5)
    assert 2.0 < drake.rho < 2.6  # measured 2.3045
    # the certified set is attracting: boundary points of V <= 0.99 rho converge (simulated here)
    L = np.linalg.cholesky(P)
    for a in np.linspace(0, 2 * math.pi, 12, endpoint=False):
        z0 = math.sqrt(0.99 * drake.rho) * np.array([math.cos(a), math.sin(a)])
        x0 = np.linalg.solve(L.T, z0)
        sol = solve_ivp(lambda _t, s: [-s[1], s[0] + (s[0] ** 2 - 1) * s[1]], (0, 30), x0, rtol=1e-9, atol=1e-12)
        assert np.linalg.norm(sol.y[:, -1]) < 1e-4
