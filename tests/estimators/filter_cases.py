"""Random filter states and covariances, and the 1e-12 comparisons, shared by the kernel-against-generic tests."""

from __future__ import annotations

import math

import numpy as np


def random_state(rng):
    """A 16-entry nominal state: metres, m/s, a random unit quaternion, small biases."""
    x = np.zeros(16)
    x[0:3], x[3:6] = rng.normal(0, 5, 3), rng.normal(0, 2, 3)
    q = rng.normal(size=4)
    x[6:10] = q / np.linalg.norm(q)
    x[10:13], x[13:16] = rng.normal(0, 0.02, 3), rng.normal(0, 0.2, 3)
    return x


def random_covariance(rng, scale=0.1, floor=1e-3):
    """A random 15x15 positive-definite covariance."""
    A = rng.normal(size=(15, 15)) * scale
    return A @ A.T + floor * np.eye(15)


def relative(a, b):
    """``max |a - b| / max |b|``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def assert_same_correction(got, want) -> None:
    """A compiled correction ``(outcome, nis, worst, row, x, P)`` equals the generic ``LinearCorrection`` to 1e-12."""
    outcome, nis, worst, row, x, P = got
    assert outcome == want.outcome
    assert math.isclose(nis, want.nis, rel_tol=1e-12, abs_tol=1e-300)
    assert math.isclose(worst, want.largest_residual, rel_tol=1e-12, abs_tol=1e-300)
    assert row == want.largest_residual_row
    assert relative(x, want.nominal) < 1e-12
    assert relative(P, want.covariance) < 1e-12
