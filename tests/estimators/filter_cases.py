"""Random filter states and covariances and the relative error, shared by the kernel-against-generic tests."""

from __future__ import annotations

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

