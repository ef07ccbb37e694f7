"""Statistical criteria of a navigation filter that a consistent filter passes: bands from independent samples.

A criterion such as "the mean NEES of one run lies in [lo, hi]" is a statistical
test: even a perfectly consistent filter fails it with some probability. This
module sets every band so that a consistent filter fails a criterion with a
stated probability ``alpha`` (two-sided), from the number of *effectively
independent* samples the statistic averages:

* **innovations** (NIS) of a consistent filter are white, so ``N_eff`` is the
  number of corrections and the mean NIS per dof of ``N`` corrections of ``m``
  rows is ``chi2(m N) / (m N)`` (:func:`chi_square_mean_band`);
* **estimation errors** (NEES) are strongly correlated from tick to tick (the
  filter's closed loop forgets an error over seconds), so the mean of ``N``
  NEES values of ``n`` dof has the variance ``2 n / N_eff`` with
  ``N_eff = 2 n N^2 / sum_k sum_l cov(NEES_k, NEES_l)``. For Gaussian errors
  ``cov(NEES_k, NEES_l) = 2 tr(A_k C_kl A_l C_kl^T)`` (``A_k = P_k^-1`` of the
  ``n`` compared components, ``C_kl = E[e_k e_l^T]``) and in a linear filter
  ``E[e_l e_k^T] = F_l ... F_(k+1) P_k`` with the closed-loop error transition
  ``F = (I - K H) Phi``. :func:`nees_effective_samples` evaluates the double sum
  exactly in linear time (the recursion ``Z_l = F_l (Z_(l-1) + B_(l-1)) F_l^T``,
  ``B_k = P_k E^T A_k E P_k``) on the filter's own linear model along the flown
  trajectory (:func:`kalman_sequence`: the mission's prior, tick, process noise,
  aiding rows and measurement noise, linearised at the published estimate of each
  tick). The mean is then taken as ``chi2(n N_eff) / N_eff`` (matched mean and
  variance). A Monte Carlo of the linear error process reproduces ``N_eff``
  (``tests/qualification/test_rdd2_faults.py``);
* a **coverage** (the fraction of samples inside their 95 % chi-square interval)
  is a mean of indicators with ``p = 0.95``: normal approximation with
  ``p (1 - p) / N_eff`` (:func:`proportion_band`); the indicator of a NEES is less
  correlated than the NEES itself, so the NEES ``N_eff`` makes that band conservative;
* a **sample variance ratio** of ``N`` independent noise samples is
  ``chi2(N - 1) / (N - 1)`` and a **lag or cross correlation** of white samples is
  ``N(0, 1 / N)`` (:func:`correlation_bound`).

Family-wise: a mission evaluates ``k`` statistical criteria; each gets
``alpha = FAMILY_ALPHA / k`` (Bonferroni), so a consistent filter passes all of
them in at least ``1 - FAMILY_ALPHA`` = 99 % of seeds.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import chi2, norm

FAMILY_ALPHA = 0.01
"""Probability that a consistent filter fails at least one statistical criterion of one mission run."""
COVERAGE_PROBABILITY = 0.95
"""The chi-square interval a coverage counts samples in (two-sided 95 %)."""


def chi_square_mean_band(dof: int, samples: float, alpha: float) -> tuple[float, float]:
    """``(lo, hi)`` of the mean of ``samples`` independent ``chi2(dof)`` values: ``chi2(dof N) / N`` at ``alpha/2``, ``1 - alpha/2``."""
    nu = dof * float(samples)
    lo, hi = chi2.ppf([alpha / 2.0, 1.0 - alpha / 2.0], nu)
    return float(lo / samples), float(hi / samples)


def proportion_band(p: float, samples: float, alpha: float) -> tuple[float, float]:
    """``(lo, hi)`` of a fraction with success probability ``p`` over ``samples`` independent trials (normal approximation, clipped to [0, 1])."""
    z = float(norm.ppf(1.0 - alpha / 2.0))
    half = z * math.sqrt(p * (1.0 - p) / float(samples))
    return max(0.0, p - half), min(1.0, p + half)


def correlation_bound(samples: int, alpha: float) -> float:
    """``|r| <= z / sqrt(N)``: the bound of one sample correlation of ``N`` white samples at two-sided ``alpha``."""
    return float(norm.ppf(1.0 - alpha / 2.0)) / math.sqrt(samples)


def variance_ratio_band(samples: int, alpha: float) -> tuple[float, float]:
    """``(lo, hi)`` of ``s^2 / sigma^2`` of ``N`` independent Gaussian samples: ``chi2(N - 1) / (N - 1)``."""
    return chi_square_mean_band(1, samples - 1, alpha)


def nees_effective_samples(transitions, covariances, selected=slice(0, 6), counted=None) -> float:
    """``N_eff`` of the mean NEES over the counted ticks of ``0 .. N-1`` (module docstring).

    ``covariances[k]`` is the posterior error covariance ``P_k`` (full state) at
    tick ``k``, ``transitions[k]`` the closed-loop error transition from tick
    ``k - 1`` to tick ``k`` (``transitions[0]`` is not used); ``selected`` the
    compared components (position and velocity: ``0:6``); ``counted`` (default all)
    the ticks whose NEES the mean takes (the others only carry the correlation on).
    """
    P = np.asarray(covariances, dtype=float)
    F = np.asarray(transitions, dtype=float)
    N, n_state = P.shape[0], P.shape[1]
    use = np.ones(N, dtype=bool) if counted is None else np.asarray(counted, dtype=bool)
    idx = np.arange(n_state)[selected]
    n = len(idx)
    Z = np.zeros((n_state, n_state))
    B_prev = np.zeros((n_state, n_state))
    total = 0.0
    for k in range(N):
        if k:
            Z = F[k] @ (Z + B_prev) @ F[k].T
        if not use[k]:
            B_prev = np.zeros((n_state, n_state))
            continue
        Pk = P[k]
        Ak = np.linalg.inv(Pk[np.ix_(idx, idx)])
        total += 2.0 * n + 4.0 * float(np.sum(Ak * Z[np.ix_(idx, idx)]))  # var, and 2 cov with every earlier
        Pe = Pk[:, idx]
        B_prev = Pe @ Ak @ Pe.T
    count = int(use.sum())
    variance_of_mean = total / (count * count)
    return 2.0 * n / variance_of_mean


def kalman_sequence(models, P0):
    """``(transitions, posteriors)`` of a linear Kalman filter from the prior ``P0`` over ``models``.

    ``models`` yields one ``(Phi, Qd, H, R)`` per tick (``H`` None: no correction on that tick); each tick
    predicts (``P <- Phi P Phi^T + Qd``) and corrects (Joseph form); the closed-loop error transition is
    ``(I - K H) Phi`` (``Phi`` on a tick without a correction).
    """
    n = P0.shape[0]
    I = np.eye(n)
    P = np.array(P0, dtype=float)
    transitions, posteriors = [], []
    for Phi, Qd, H, R in models:
        P = Phi @ P @ Phi.T + Qd
        F = Phi
        if H is not None:
            S = H @ P @ H.T + R
            K = np.linalg.solve(S, H @ P).T
            G = I - K @ H
            P = G @ P @ G.T + K @ R @ K.T
            F = G @ Phi
        P = 0.5 * (P + P.T)
        transitions.append(F)
        posteriors.append(P)
    return np.array(transitions), np.array(posteriors)


def truth_at(time_s, values, times) -> np.ndarray:
    """``values`` (rows on ``time_s``) linearly interpolated at ``times``, column by column (exact on a row)."""
    v = np.asarray(values, dtype=float)
    if v.ndim == 1:
        return np.interp(times, time_s, v)
    return np.column_stack([np.interp(times, time_s, v[:, i]) for i in range(v.shape[1])])
