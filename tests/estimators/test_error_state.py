"""The right-local error maps against a direct SE_2(3) construction: ``inject`` is ``X Exp(xi)`` and
``local_error`` is ``Log(X_ref^-1 X)`` on the 5x5 matrices of :mod:`geometry.se23`, biases additive."""

from __future__ import annotations

import numpy as np
from estimators.error_state import ATTITUDE, POSITION, VELOCITY, inject, local_error, nominal_vector
from geometry import quaternion, se23


def random_states(n: int, seed: int = 7):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = rng.standard_normal(4)
        x = nominal_vector(100.0 * rng.standard_normal(3), 10.0 * rng.standard_normal(3), q,
                           0.01 * rng.standard_normal(3), 0.1 * rng.standard_normal(3))
        scale = 10.0 ** rng.uniform(-6.0, 0.0)
        delta = scale * rng.standard_normal(15)
        delta[6:9] *= min(1.0, 2.5 / max(np.linalg.norm(delta[6:9]), 1e-300))  # inside |phi| < pi
        yield x, delta


def matrix(x) -> np.ndarray:
    return se23.from_parts(quaternion.to_matrix(x[ATTITUDE]), x[POSITION], x[VELOCITY])


def test_inject_is_the_se23_right_perturbation():
    for x, delta in random_states(300):
        X1 = se23.compose(matrix(x), se23.exp(delta[:9]))
        y = inject(x, delta)
        assert np.max(np.abs(y[POSITION] - X1[:3, 4])) <= 1e-13 * (1.0 + np.max(np.abs(x[POSITION])))
        assert np.max(np.abs(y[VELOCITY] - X1[:3, 3])) <= 1e-13 * (1.0 + np.max(np.abs(x[VELOCITY])))
        assert np.max(np.abs(quaternion.to_matrix(y[ATTITUDE]) - X1[:3, :3])) <= 1e-14
        np.testing.assert_array_equal(y[10:], x[10:] + delta[9:])
        # the attitude is q ⊗ Exp(phi) to the last bit, with the canonical sign
        q = quaternion.normalize(quaternion.product(x[ATTITUDE], quaternion.exp(delta[6:9])))
        assert y[ATTITUDE][0] >= 0.0
        np.testing.assert_array_equal(y[ATTITUDE], q if q[0] >= 0.0 else -q)


def test_local_error_is_the_se23_log_of_the_relative_pose():
    for x, delta in random_states(300, seed=11):
        y = inject(x, delta)
        xi = se23.log(se23.compose(se23.inverse(matrix(x)), matrix(y)))
        e = local_error(x, y)
        assert np.max(np.abs(e[:9] - xi)) <= 1e-11
        assert np.max(np.abs(e - delta)) <= 1e-11  # the round trip
        np.testing.assert_array_equal(e[9:], y[10:] - x[10:])
