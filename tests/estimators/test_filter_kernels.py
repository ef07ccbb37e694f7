"""The compiled filters against the generic pure functions (one behaviour), to 1e-12 relative.

ESKF (:mod:`estimators.eskf_kernel`): random states, covariances, IMU samples and measurements
(rotations on both series branches of every trigonometric coefficient, corrections big enough for
the attitude trust region), every correction outcome (accepted, gate, non-finite residual, unusable
covariance, failed factorisation) against :func:`estimators.eskf.predict` and
:func:`estimators.eskf.correct_linear`, and the estimator that calls them against a tick of the
generic functions. UKF (:mod:`estimators.ukf_kernel`): sigma spreads on both series branches of the
batch maps, slow to fast rotation, GPS, mocap and optical-flow sigma measurements, every outcome,
against :func:`estimators.ukf.sigma_points`, :func:`estimators.ukf.predict` and
:func:`estimators.ukf.correct_unscented`.
"""

from __future__ import annotations

import numpy as np
import pytest

from estimators import eskf, ukf
from estimators import eskf_kernel as kernel
from estimators import ukf_kernel
from estimators.config import EstimatorConfig
from estimators.records import GpsRecord, ImuRecord
from estimators.status import Outcome

from filter_cases import random_covariance, random_state, relative

TABLE, SCALARS = kernel.pack()
SERIES = (TABLE, SCALARS)
WEIGHTS = np.array([ukf.SIGMA_SCALE, ukf.SIGMA_WEIGHT, ukf.CENTRAL_COVARIANCE_WEIGHT, ukf.MEAN_ITERATIONS])
GQG = np.diag(np.linspace(1e-6, 1e-3, 15))
GRAVITY = np.array([0.0, 0.0, -9.80665])


def test_eskf_kernel_prediction_reproduces_the_generic_one():
    rng = np.random.default_rng(5)
    gqg = np.diag(rng.uniform(1e-6, 1e-2, 15))
    g = np.array([0.0, 0.0, -9.80665])
    angles = set()
    for k in range(400):
        x, P = random_state(rng), random_covariance(rng)
        rate = (0.01, 1.0, 20.0, 60.0)[k % 4]  # rotation per step 1e-4 .. 6 rad: series and closed forms
        w, f = rng.normal(0, rate, 3), rng.normal(0, 10, 3)
        dt = (0.005, 0.01, 0.02, 0.1)[k % 4]
        want_x, want_P = eskf.predict(x, P, w, f, g, dt, gqg)
        got_x, got_P = np.empty(16), np.empty((15, 15))
        kernel.predict(x, P, w, f, g, dt, gqg, TABLE, SCALARS, got_x, got_P)
        assert relative(got_x, want_x) < 1e-12
        assert relative(got_P, want_P) < 1e-12
        angles.add(float(np.linalg.norm((w - x[10:13]) * dt)) ** 2 < 0.25)
    assert angles == {True, False}


def _case(rng, k):
    x, P = random_state(rng), random_covariance(rng)
    m = (3, 6)[k % 2]
    H = rng.normal(size=(m, 15))
    B = rng.normal(size=(m, m))
    Rm = 0.01 * B @ B.T + 0.01 * np.eye(m)
    r = rng.normal(0, (0.05, 1.0, 30.0)[k % 3], m)
    gate = (0.0, 6.0, 1.0, 6.0)[k % 4]
    return x, P, r, H, Rm, gate


def same_correction(got, got_x, got_P, want):
    """The kernel's ``(outcome, NIS, largest residual, row)`` and state equal the generic LinearCorrection."""
    outcome, nis, worst, row = got
    assert outcome == int(want.outcome)
    assert row == want.largest_residual_row
    assert nis == pytest.approx(want.nis, rel=1e-12, abs=1e-300)
    assert worst == pytest.approx(want.largest_residual, rel=1e-12, abs=1e-300)
    assert relative(got_x, want.nominal) < 1e-12
    assert relative(got_P, want.covariance) < 1e-12
    return Outcome(outcome)


def _compare(x, P, r, H, Rm, gate):
    want = eskf.correct_linear(x, P, r, H, Rm, gate)
    got_x, got_P = np.empty(16), np.empty((15, 15))
    got = kernel.correct(x, P, r, H, Rm, gate, TABLE, SCALARS, got_x, got_P)
    return same_correction(got, got_x, got_P, want), want


def test_eskf_kernel_correction_reproduces_the_generic_one():
    rng = np.random.default_rng(7)
    seen = set()
    for k in range(600):
        outcome, _ = _compare(*_case(rng, k))
        seen.add(outcome)
    assert seen == {Outcome.ACCEPTED, Outcome.REJECTED_GATE}
    # the attitude trust region: a large attitude innovation is clipped to 0.15 rad in both
    x, P = random_state(rng), random_covariance(rng, scale=0.5)
    H = np.zeros((3, 15))
    H[:, 6:9] = np.eye(3)
    outcome, want = _compare(x, P, np.array([2.0, -1.0, 1.5]), H, 1e-4 * np.eye(3), 0.0)
    assert outcome == Outcome.ACCEPTED
    assert np.linalg.norm(eskf.local_error(x, want.nominal)[6:9]) == pytest.approx(0.15, rel=1e-9)


@pytest.mark.parametrize("change, outcome", [
    (lambda r, H, Rm: (np.array([np.nan, 0.0, 0.0]), H, Rm), Outcome.REJECTED_NON_FINITE),
    (lambda r, H, Rm: (r, H, np.diag([1.0, 0.0, 1.0])), Outcome.REJECTED_COVARIANCE),
    (lambda r, H, Rm: (r, H, np.full((3, 3), 1e31)), Outcome.REJECTED_COVARIANCE),
    (lambda r, H, Rm: (r, np.full((3, 15), np.nan), Rm), Outcome.REJECTED_FACTORIZATION),
    (lambda r, H, Rm: (r, H, -np.eye(3)), Outcome.REJECTED_COVARIANCE),
    (lambda r, H, Rm: (r, np.zeros((3, 15)), np.diag([1.0, 1.0, 1e-300])), Outcome.REJECTED_FACTORIZATION),
])
def test_eskf_kernel_refuses_what_the_generic_correction_refuses(change, outcome):
    rng = np.random.default_rng(3)
    x, P = random_state(rng), random_covariance(rng)
    r, H, Rm = change(rng.normal(size=3), rng.normal(size=(3, 15)), np.eye(3))
    got, want = _compare(x, P, r, H, Rm, 0.0)
    assert got == outcome


def test_eskf_estimator_tick_is_the_generic_prediction_and_correction():
    config = EstimatorConfig(sample_period_s=0.02)
    f = eskf.EskfEstimator(config)
    f.initialize(position_world=[1.0, 2.0, 3.0])
    x0, P0 = f.nominal_state, f.covariance
    w, a = np.array([0.01, -0.02, 0.3]), np.array([0.1, 0.0, 9.7])
    assert f.predict(ImuRecord(0.02, True, True, angular_velocity_body=w, specific_force_body=a))
    x1, P1 = eskf.predict(x0, P0, w, a, config.gravity_world_m_s2, 0.02, eskf.input_noise_covariance(config.process_noise))
    assert relative(f.nominal_state, x1) < 1e-12 and relative(f.covariance, P1) < 1e-12
    gps = GpsRecord(0.02, True, True, True, True, position_world=[1.3, 1.9, 3.2], velocity_world=[0.1, 0.0, -0.1],
                    position_covariance_world=np.eye(3) * 0.25, velocity_covariance_world=np.eye(3) * 0.01)
    report = f.correct(gps)
    meas = eskf.gps_measurement(x1, gps.position_world, gps.velocity_world, np.eye(3) * 0.25, np.eye(3) * 0.01)
    want = eskf.correct_linear(x1, P1, *meas, config.innovation_gate)
    assert report.outcome == want.outcome == Outcome.ACCEPTED
    assert report.nis == pytest.approx(want.nis, rel=1e-12)
    assert relative(f.nominal_state, want.nominal) < 1e-12 and relative(f.covariance, want.covariance) < 1e-12


# --- the UKF ---------------------------------------------------------------------------------


def test_ukf_sigma_points_and_prediction_reproduce_the_generic_ones():
    rng = np.random.default_rng(21)
    for k in range(120):
        x, P = random_state(rng), random_covariance(rng, (0.005, 0.05, 0.1)[k % 3], 1e-4)  # spreads around t^2 = 1e-2
        chi, _, ok = ukf.sigma_points(x, P)
        got = np.empty((ukf.SIGMA_COUNT, 16))
        assert ukf_kernel.sigma_points(x, P, 1e30, WEIGHTS, got) == ok is True
        assert relative(got, chi) < 1e-12
        w, f = rng.normal(0, (0.1, 3.0, 30.0)[k % 3], 3), rng.normal(0, 10, 3)
        dt = (0.01, 0.02)[k % 2]
        want_x, want_P, want_ok = ukf.predict(x, P, w, f, GRAVITY, dt, GQG)
        got_x, got_P = np.empty(16), np.empty((15, 15))
        assert ukf_kernel.predict(x, P, w, f, GRAVITY, dt, GQG, WEIGHTS, *SERIES, got_x, got_P) == want_ok is True
        assert relative(got_x, want_x) < 1e-12
        assert relative(got_P, want_P) < 1e-12


def test_ukf_refuses_alike_a_covariance_that_is_not_positive_definite():
    x = random_state(np.random.default_rng(1))
    P = np.eye(15)
    P[4, 4] = -1e-3
    chi, _, ok = ukf.sigma_points(x, P)
    got = np.empty((ukf.SIGMA_COUNT, 16))
    assert ukf_kernel.sigma_points(x, P, 1e30, WEIGHTS, got) is ok is False
    np.testing.assert_array_equal(got, chi)
    got_x, got_P = np.empty(16), np.empty((15, 15))
    assert not ukf_kernel.predict(x, P, np.zeros(3), np.zeros(3), GRAVITY, 0.01, GQG, WEIGHTS, *SERIES, got_x, got_P)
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
def test_ukf_correction_reproduces_the_generic_one(kind):
    rng = np.random.default_rng(33)
    seen = set()
    for k in range(90):
        x, P = random_state(rng), random_covariance(rng, (0.01, 0.05)[k % 2], 1e-4)
        x[2] = abs(x[2]) + 1.0  # above the terrain plane (flow range)
        chi, _, _ = ukf.sigma_points(x, P)
        Z, z, R = _measurements(kind, chi, rng, k)
        gate = (0.0, 6.0)[k % 2]
        want = ukf.correct_unscented(x, P, Z, z, R, gate, chi)
        got_x, got_P = np.empty(16), np.empty((15, 15))
        got = ukf_kernel.correct(x, P, Z, z, R, gate, chi, WEIGHTS, *SERIES, got_x, got_P)
        seen.add(same_correction(got, got_x, got_P, want))
    assert seen == {Outcome.ACCEPTED, Outcome.REJECTED_GATE}


def test_ukf_refuses_alike_unusable_measurements():
    rng = np.random.default_rng(5)
    x, P = random_state(rng), random_covariance(rng, 0.05, 1e-4)
    chi, _, _ = ukf.sigma_points(x, P)
    Z = ukf.gps_sigma_measurements(chi)
    for z, R in ((np.full(6, np.nan), np.eye(6)), (Z[0], np.diag([1.0, 1, 1, 1, 1, 0])),
                 (Z[0], np.full((6, 6), 1e31))):
        want = ukf.correct_unscented(x, P, Z, z, R, 0.0, chi)
        got_x, got_P = np.empty(16), np.empty((15, 15))
        outcome, *_ = ukf_kernel.correct(x, P, Z, z, R, 0.0, chi, WEIGHTS, *SERIES, got_x, got_P)
        assert outcome == int(want.outcome) == Outcome.REJECTED_COVARIANCE
        np.testing.assert_array_equal(got_P, P)
