"""The compiled ESKF prediction and correction against the generic pure functions (one behaviour).

Random states, covariances, IMU samples and measurements (rotations on both series branches of
every trigonometric coefficient, corrections big enough for the attitude trust region), every
correction outcome (accepted, gate, non-finite residual, unusable covariance, failed factorisation):
the kernel must reproduce :func:`estimators.eskf.predict` and :func:`estimators.eskf.correct_linear`
to 1e-12 relative, and the estimator that calls it must match a tick of the generic functions.
"""

from __future__ import annotations

import numpy as np
import pytest

from estimators import eskf
from estimators import eskf_kernel as kernel
from estimators.config import EstimatorConfig
from estimators.records import GpsRecord, ImuRecord
from estimators.status import Outcome

TABLE, SCALARS = kernel.pack()


def random_state(rng):
    x = np.zeros(16)
    x[0:3], x[3:6] = rng.normal(0, 5, 3), rng.normal(0, 2, 3)
    q = rng.normal(size=4)
    x[6:10] = q / np.linalg.norm(q)
    x[10:13], x[13:16] = rng.normal(0, 0.02, 3), rng.normal(0, 0.2, 3)
    return x


def random_covariance(rng, n=15, scale=0.1):
    A = rng.normal(size=(n, n)) * scale
    return A @ A.T + 1e-3 * np.eye(n)


def relative(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(np.max(np.abs(b)), 1e-300))


def test_the_kernel_prediction_reproduces_the_generic_one():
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


def _compare(x, P, r, H, Rm, gate):
    want = eskf.correct_linear(x, P, r, H, Rm, gate)
    got_x, got_P = np.empty(16), np.empty((15, 15))
    outcome, nis, worst, row = kernel.correct(x, P, r, H, Rm, gate, TABLE, SCALARS, got_x, got_P)
    assert outcome == int(want.outcome)
    assert row == want.largest_residual_row
    assert nis == pytest.approx(want.nis, rel=1e-12, abs=1e-300)
    assert worst == pytest.approx(want.largest_residual, rel=1e-12, abs=1e-300)
    assert relative(got_x, want.nominal) < 1e-12
    assert relative(got_P, want.covariance) < 1e-12
    return Outcome(outcome), want


def test_the_kernel_correction_reproduces_the_generic_one():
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
def test_the_kernel_refuses_what_the_generic_correction_refuses(change, outcome):
    rng = np.random.default_rng(3)
    x, P = random_state(rng), random_covariance(rng)
    r, H, Rm = change(rng.normal(size=3), rng.normal(size=(3, 15)), np.eye(3))
    got, want = _compare(x, P, r, H, Rm, 0.0)
    assert got == outcome


def test_the_estimator_tick_is_the_generic_prediction_and_correction():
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
