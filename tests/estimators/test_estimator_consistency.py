"""Monte Carlo consistency on a synthetic flight (30 runs, 4 s at 50 Hz, GPS-aided, mission prior and noise).

For a consistent filter the 15-dof NEES of the local error and the 6-dof NIS of the GPS updates are chi-square:
their averages over M runs at each tick lie inside the two-sided 95 % band of chi2(n M) / M on about 95 % of the
ticks, and their grand means inside that band. The ESKF and the UKF, fed the same streams, agree to millimetres.
"""

from __future__ import annotations

import numpy as np
import pytest
from estimator_flight import mission_config, run, synthetic_flight
from scipy.stats import chi2

from estimators import eskf, ukf
from estimators.error_state import local_error
from estimators.records import Source

RUNS = 30
TICKS = 200


@pytest.fixture(scope="module")
def flight():
    return synthetic_flight(np.random.default_rng(1), mission_config(0.02), RUNS, TICKS)


def monte_carlo(cls, flight):
    nees = np.zeros((RUNS, TICKS))
    nees6 = np.zeros((RUNS, TICKS))
    nis = np.zeros((RUNS, TICKS))
    nominal = np.zeros((RUNS, TICKS + 1, 16))
    for r in range(RUNS):
        x, P, status = run(cls(flight.config), flight, r)
        nominal[r] = x
        for k in range(1, TICKS + 1):
            e = local_error(x[k], flight.truth[r, k])
            nees[r, k - 1] = e @ np.linalg.solve(P[k], e)
            nees6[r, k - 1] = e[:6] @ np.linalg.solve(P[k][:6, :6], e[:6])
            s = status[k]
            assert s.correction_source == Source.GPS and s.correction_dimension == 6
            nis[r, k - 1] = s.normalized_innovation_squared
    return dict(nees=nees, nees6=nees6, nis=nis, nominal=nominal)


@pytest.fixture(scope="module")
def results(flight):
    return {"eskf": monte_carlo(eskf.EskfEstimator, flight), "ukf": monte_carlo(ukf.UkfEstimator, flight)}


def band(dof: int, runs: int = RUNS):
    lo, hi = chi2.ppf([0.025, 0.975], dof * runs)
    return lo / runs, hi / runs


@pytest.mark.parametrize("name", ["eskf", "ukf"])
def test_mean_nees_and_nis_inside_the_chi_square_bands(results, name):
    res = results[name]
    for key, dof in (("nees", 15), ("nees6", 6), ("nis", 6)):
        average = res[key].mean(axis=0)  # over runs, per tick
        lo, hi = band(dof)
        inside = np.mean((average > lo) & (average < hi))
        grand = res[key].mean()
        assert lo < grand < hi, f"{name} {key}: mean {grand:.3f} outside [{lo:.3f}, {hi:.3f}]"
        assert inside >= 0.85, f"{name} {key}: run-average inside the band on {inside:.2%} of ticks"
    # the qualification's per-sample form (estimation.md §9): fraction of NEES_6 inside the 95 % chi2(6) interval
    lo6, hi6 = chi2.ppf([0.025, 0.975], 6)
    frac = np.mean((res["nees6"] > lo6) & (res["nees6"] < hi6))
    assert 0.80 <= frac <= 0.995
    assert 0.65 * 6 <= res["nees6"].mean() <= 1.35 * 6


def test_eskf_and_ukf_agree_on_a_benign_trajectory(results, flight):
    a, b = results["eskf"]["nominal"], results["ukf"]["nominal"]
    assert np.max(np.abs(a[:, :, 0:3] - b[:, :, 0:3])) < 0.005  # m
    assert np.max(np.abs(a[:, :, 3:6] - b[:, :, 3:6])) < 0.01   # m/s
    rel = np.array([[local_error(a[r, k], b[r, k])[6:9] for k in range(0, TICKS + 1, 10)] for r in range(RUNS)])
    assert np.max(np.abs(rel)) < 1e-3  # rad
    err = {n: np.sqrt(np.mean(np.sum((results[n]["nominal"][:, 1:, 0:3] - flight.truth[:, 1:, 0:3]) ** 2, axis=2)))
           for n in results}
    assert abs(err["eskf"] - err["ukf"]) < 0.02 * err["eskf"]
