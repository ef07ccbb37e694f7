"""The statistical criteria of ``qualify rdd2`` pass a consistent filter on (at least) 99 % of seeds.

Each band is set for a family-wise false alarm of at most 1 % per mission run (:mod:`qualification.consistency`).
Twenty seeds therefore show it as a binomial test: at most one of the 20 runs may fail a criterion (if runs
failed with 1 %, two or more failures would have a probability of 1.7 %). In the study behind this test
(24 seeds, the shipped filters) no run failed a NEES or NIS criterion and one ESKF run (seed 13) failed one
GPS noise-variance ratio by 3.6 sigma of its 1251 samples (the 144 ratios of the study have the predicted
spread, 0.039 against 0.040). The aggregate over the seeds is an independent check of the bands' premise:
the mean of the 20 mean NEES lies within 4 of its standard errors of 6 (and the mean NIS per dof within 4
of its standard errors of 1), with the standard errors from the effective sample counts.

Before the NEES was taken at the estimate's own timestamp, the same flights gave a mean NEES of 7.96 (24
seeds, sd 1.08) and failed the old band [3.9, 8.1] on 10 of 24 seeds.

The flights are cut at 25 s: every statistical criterion of the estimate reads only the rows of the active
mission (arm at 1 s to disarm at 24.7 s), which a 25 s flight holds exactly as the 45 s one does (the same
seed gives the same samples; the simulation is causal); the GPS noise criteria read every row, with bands
from however many samples there are.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from diagrams import flight
from qualification import consistency as stats
from qualification import rdd2
from qualification.traces import Trace
from vehicles import missions

SEEDS = range(1, 21)
STATISTICAL = ("nees_mean", "nees_coverage", "nis_mean_dof6", "nis_coverage_dof6")


@pytest.mark.slow
@pytest.mark.parametrize("estimator", ["eskf", "ukf"])
def test_every_seed_passes_every_statistical_criterion(estimator):
    mission = flight.shortened(missions.mission("rdd2", f"{estimator}_gps"), 25.0)
    nees, nees_var, nis, nis_var, failing = [], [], [], [], {}
    for seed in SEEDS:
        f = flight.fly(mission, seed=seed)
        built, trace = f.built, Trace(f.columns, f.data)
        active = (trace.column("mission.mission_phase") > 0.5) & rdd2.airborne(built, trace)
        alpha = stats.FAMILY_ALPHA / rdd2.statistical_criteria_count(built, trace, active)
        checks = rdd2.consistency_checks(estimator, built, trace, active, alpha) \
            + rdd2.noise_checks(estimator, built, trace, alpha)
        failed = [(c.name, c.describe()) for c in checks if not c.passed]
        if failed:
            failing[seed] = failed
        by_name = {c.name: c for c in checks}
        assert set(STATISTICAL) <= set(by_name)
        rows = rdd2._estimator_rows(built, trace, active)
        n_eff, = rdd2.nees_effective_ticks(built, trace, rows)
        nees.append(by_name["nees_mean"].value)
        nees_var.append(2 * 6 / n_eff)
        corrections = int(by_name["nis_mean_dof6"].detail.split()[0])
        nis.append(by_name["nis_mean_dof6"].value)
        nis_var.append(2.0 / (6 * corrections))
    assert len(failing) <= 1, failing
    k = len(SEEDS)
    assert abs(np.mean(nees) - 6.0) <= 4.0 * math.sqrt(np.sum(nees_var)) / k, (np.mean(nees), nees)
    assert abs(np.mean(nis) - 1.0) <= 4.0 * math.sqrt(np.sum(nis_var)) / k, (np.mean(nis), nis)
