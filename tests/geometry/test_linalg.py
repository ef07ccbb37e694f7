"""Linear algebra helpers: the reference's LinearAlgebraTests (foundations.md §6.11) and more."""

import numpy as np
import pytest

from geometry import linalg

A1, B1 = np.array([[4.0]]), np.array([8.0, -4.0]).reshape(1, 2)
A3 = np.array([[4.0, 1.0, 1.0], [1.0, 3.0, 0.5], [1.0, 0.5, 2.0]])
B3 = np.array([[1.0, 2.0], [-1.0, 0.5], [3.0, -2.0]])
A5 = 5.0 * np.eye(5) + np.eye(5, k=1) + np.eye(5, k=-1)
B5 = np.array([[1, 0, -1], [2, 1, 0], [3, 0, 1], [4, -1, 0], [5, 2, 1]], dtype=float)


@pytest.mark.parametrize("A,B", [(A1, B1), (A3, B3), (A5, B5)], ids=["1x1", "3x3", "5x5"])
def test_solve_spd_residuals(A, B):
    X, ok = linalg.solve_spd(A, B)
    assert ok
    assert np.max(np.abs(A @ X - B)) < 1e-10


def test_indefinite_and_singular_matrices_are_rejected():
    X, ok = linalg.solve_spd([[1.0, 2.0], [2.0, 1.0]], np.ones(2))
    assert not ok and np.all(X == 0)
    X, ok = linalg.solve_spd([[1.0, 1.0], [1.0, 1.0]], np.ones(2))  # semidefinite: zero pivot
    assert not ok and np.all(X == 0)
    eps = np.finfo(float).eps
    X, ok = linalg.solve_spd([[1.0, 0.0], [0.0, 0.5 * eps]], np.ones(2))  # below 2 eps * max diag
    assert not ok
    _, ok = linalg.solve_spd([[1.0, 0.0], [0.0, 1e-3]], np.ones(2), relative_tolerance=1e-2)
    assert not ok


def test_symmetrize_and_joseph_update():
    S = linalg.symmetrize([[1, 2, 3], [4, 5, 6], [7, 8, 9]])
    np.testing.assert_array_equal(S, S.T)
    assert S[0, 1] == 3.0
    np.testing.assert_array_equal(linalg.joseph_update(np.eye(3), np.eye(3), np.zeros((3, 2)), np.eye(2)), np.eye(3))
    # the Joseph form equals (I - KH) P for the optimal gain
    P = np.diag([2.0, 1.0, 0.5])
    H = np.array([[1.0, 0.0, 1.0]])
    R = np.array([[0.3]])
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    F = np.eye(3) - K @ H
    np.testing.assert_allclose(linalg.joseph_update(F, P, K, R), F @ P, atol=1e-15)


def test_bad_shapes():
    with pytest.raises(ValueError, match="A must be a non-empty square matrix"):
        linalg.solve_spd(np.zeros((2, 3)), np.zeros(2))
    with pytest.raises(ValueError, match="B must have 2 rows"):
        linalg.solve_spd(np.eye(2), np.zeros(3))


def test_solve_spd_rejects_non_finite_input():
    for A, B in (([[np.nan, 0.0], [0.0, 1.0]], np.ones(2)), (np.eye(2), [1.0, np.inf])):
        X, ok = linalg.solve_spd(A, B)
        assert ok is False and np.all(X == 0.0)
