"""The compiled UKF (sigma points, prediction, correction) against the generic functions (one behaviour).

Random states and covariances (sigma spreads on both series branches of the batch maps), IMU
samples from slow to fast rotation, GPS, mocap and optical-flow sigma measurements, every outcome:
the kernel must reproduce :func:`estimators.ukf.sigma_points`, :func:`estimators.ukf.predict` and
:func:`estimators.ukf.correct_unscented` to 1e-12 relative.
"""

from __future__ import annotations

import numpy as np
import pytest

from estimators import eskf_kernel, ukf
from estimators import ukf_kernel as kernel
from estimators.status import Outcome

SERIES = eskf_kernel.pack()
WEIGHTS = np.array([ukf.SIGMA_SCALE, ukf.SIGMA_WEIGHT, ukf.CENTRAL_COVARIANCE_WEIGHT, ukf.MEAN_ITERATIONS])
GQG = np.diag(np.linspace(1e-6, 1e-3, 15))
GRAVITY = np.array([0.0, 0.0, -9.80665])


def random_state(rng):
    x = np.zeros(16)
    x[0:3], x[3:6] = rng.normal(0, 5, 3), rng.normal(0, 2, 3)
    q = rng.normal(size=4)
    x[6:10] = q / np.linalg.norm(q)
    x[10:13], x[13:16] = rng.normal(0, 0.02, 3), rng.normal(0, 0.2, 3)
    return x


def random_covariance(rng, scale):
    A = rng.normal(size=(15, 15)) * scale
    return A @ A.T + 1e-4 * np.eye(15)


def relative(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(np.max(np.abs(b)), 1e-300))


def test_sigma_points_and_prediction_reproduce_the_generic_ones():
    rng = np.random.default_rng(21)
    for k in range(120):
        x, P = random_state(rng), random_covariance(rng, (0.005, 0.05, 0.1)[k % 3])  # spreads around t^2 = 1e-2
        chi, _, ok = ukf.sigma_points(x, P)
        got = np.empty((ukf.SIGMA_COUNT, 16))
        assert kernel.sigma_points(x, P, 1e30, WEIGHTS, got) == ok is True
        assert relative(got, chi) < 1e-12
        w, f = rng.normal(0, (0.1, 3.0, 30.0)[k % 3], 3), rng.normal(0, 10, 3)
        dt = (0.01, 0.02)[k % 2]
        want_x, want_P, want_ok = ukf.predict(x, P, w, f, GRAVITY, dt, GQG)
        got_x, got_P = np.empty(16), np.empty((15, 15))
        assert kernel.predict(x, P, w, f, GRAVITY, dt, GQG, WEIGHTS, *SERIES, got_x, got_P) == want_ok is True
        assert relative(got_x, want_x) < 1e-12
        assert relative(got_P, want_P) < 1e-12


def test_a_covariance_that_is_not_positive_definite_is_refused_alike():
    x = random_state(np.random.default_rng(1))
    P = np.eye(15)
    P[4, 4] = -1e-3
    chi, _, ok = ukf.sigma_points(x, P)
    got = np.empty((ukf.SIGMA_COUNT, 16))
    assert kernel.sigma_points(x, P, 1e30, WEIGHTS, got) is ok is False
    np.testing.assert_array_equal(got, chi)
    got_x, got_P = np.empty(16), np.empty((15, 15))
    assert not kernel.predict(x, P, np.zeros(3), np.zeros(3), GRAVITY, 0.01, GQG, WEIGHTS, *SERIES, got_x, got_P)
    np.testing.assert_array_equal(got_P, P)


def _measurements(kind, chi, rng, k):
    if kind == "gps":
        Z = ukf.gps_sigma_measurements(chi)
        return Z, Z[0] + rng.normal(0, (0.05, 0.5, 5.0)[k % 3], 6), 0.05 * np.eye(6)
    if kind == "mocap":
        Z = ukf.mocap_sigma_measurements(chi, chi[0, 6:10])
        return Z, Z[0] + rng.normal(0, (0.01, 0.1, 1.0)[k % 3], 6), 0.01 * np.eye(6)
    Z, _ = ukf.optical_flow_sigma_measurements(chi)
    return Z, Z[0] + rng.normal(0, (0.02, 0.2, 2.0)[k % 3], 3), 0.01 * np.eye(3)


@pytest.mark.parametrize("kind", ["gps", "mocap", "flow"])
def test_the_correction_reproduces_the_generic_one(kind):
    rng = np.random.default_rng(33)
    seen = set()
    for k in range(90):
        x, P = random_state(rng), random_covariance(rng, (0.01, 0.05)[k % 2])
        x[2] = abs(x[2]) + 1.0  # above the terrain plane (flow range)
        chi, _, _ = ukf.sigma_points(x, P)
        Z, z, R = _measurements(kind, chi, rng, k)
        gate = (0.0, 6.0)[k % 2]
        want = ukf.correct_unscented(x, P, Z, z, R, gate, chi)
        got_x, got_P = np.empty(16), np.empty((15, 15))
        outcome, nis, worst, row = kernel.correct(x, P, Z, z, R, gate, chi, WEIGHTS, *SERIES, got_x, got_P)
        assert outcome == int(want.outcome)
        assert row == want.largest_residual_row
        assert nis == pytest.approx(want.nis, rel=1e-12, abs=1e-300)
        assert worst == pytest.approx(want.largest_residual, rel=1e-12, abs=1e-300)
        assert relative(got_x, want.nominal) < 1e-12
        assert relative(got_P, want.covariance) < 1e-12
        seen.add(Outcome(outcome))
    assert seen == {Outcome.ACCEPTED, Outcome.REJECTED_GATE}


def test_unusable_measurements_are_refused_alike():
    rng = np.random.default_rng(5)
    x, P = random_state(rng), random_covariance(rng, 0.05)
    chi, _, _ = ukf.sigma_points(x, P)
    Z = ukf.gps_sigma_measurements(chi)
    for z, R in ((np.full(6, np.nan), np.eye(6)), (Z[0], np.diag([1.0, 1, 1, 1, 1, 0])),
                 (Z[0], np.full((6, 6), 1e31))):
        want = ukf.correct_unscented(x, P, Z, z, R, 0.0, chi)
        got_x, got_P = np.empty(16), np.empty((15, 15))
        outcome, *_ = kernel.correct(x, P, Z, z, R, 0.0, chi, WEIGHTS, *SERIES, got_x, got_P)
        assert outcome == int(want.outcome) == Outcome.REJECTED_COVARIANCE
        np.testing.assert_array_equal(got_P, P)
