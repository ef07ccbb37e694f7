"""Synthetic flights for estimator tests: truth, IMU and GPS streams from numpy's Generator.

The truth is propagated with the exact held-input strapdown map (vectorised
over runs) from noise-free body rates and specific forces held over each tick,
so the only model mismatch a filter sees is the noise it is told about: white
IMU noise of standard deviation ``sqrt(Q_c,ii / T)`` held over a tick, bias
random-walk increments ``sqrt(Q_bias,ii T)`` per tick, and Gaussian GPS noise
drawn from the covariance each sample carries. The initial truth is the
estimator's prior mean perturbed by a draw from its prior covariance, so NEES
is chi-square from the first tick of a consistent filter.

Tick ``k`` presents the IMU sample held over ``((k-1) T, k T]`` and the GPS fix
captured at ``k T``; tick 0 is the initialisation tick (GPS invalid there, so
the ESKF does not seed its position from a fix its prior does not describe).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimators import _manifold
from estimators.config import EstimatorConfig, InitialVariances, TerrainPlane
from estimators.error_state import local_error, range_to_plane
from estimators.records import NO_FLOW, NO_GPS, NO_MOCAP, GpsRecord, ImuRecord, OpticalFlowRecord


def mission_config(sample_period_s: float = 0.02, **overrides) -> EstimatorConfig:
    """The RDD2 mission prior (estimation.md §8) with the generic process noise."""
    kw = dict(
        sample_period_s=sample_period_s,
        gravity_world_m_s2=(0.0, 0.0, -9.81),
        initial_velocity_world_m_s=(1.0, 0.0, 0.0),
        initial_variances=InitialVariances(0.04, 0.01, 0.007615435494667714, 1e-5, 1e-3),
    )
    kw.update(overrides)
    return EstimatorConfig(**kw)


@dataclass
class Flight:
    """``truth`` (runs, ticks + 1, 16), and per run the record lists (index = tick)."""

    config: EstimatorConfig
    truth: np.ndarray
    imu: list
    gps: list
    gps_clean: np.ndarray  # (runs, ticks + 1, 6) noise-free [p, v] at capture

    @property
    def runs(self) -> int:
        return self.truth.shape[0]

    @property
    def ticks(self) -> int:
        return self.truth.shape[1] - 1


def body_rate(t):
    return np.array([0.1 * np.sin(0.7 * t), 0.1 * np.cos(0.5 * t), 0.2 * np.sin(0.3 * t)])


def world_acceleration(t, scale=1.0):
    return scale * np.array([0.5 * np.sin(0.4 * t), 0.4 * np.cos(0.3 * t), 0.2 * np.sin(0.5 * t)])


def synthetic_flight(rng: np.random.Generator, config: EstimatorConfig, runs: int, ticks: int,
                     gps_every: int = 1, gps_position_m2: float = 0.25, gps_velocity_m2_s2: float = 0.01,
                     acceleration_scale: float = 1.0) -> Flight:
    T = config.sample_period_s
    g = config.gravity_world_m_s2
    pn = config.process_noise
    sq = lambda M: np.linalg.cholesky(M)  # noqa: E731
    Lg, La = sq(pn.gyroscope_rad2_s / T), sq(pn.accelerometer_m2_s3 / T)
    Lbg, Lba = sq(pn.gyroscope_bias_rad2_s3 * T), sq(pn.accelerometer_bias_m2_s5 * T)
    x0 = config.initial_nominal()
    L0 = np.linalg.cholesky(config.initial_variances.matrix())
    truth = np.empty((runs, ticks + 1, 16))
    truth[:, 0] = _manifold.inject(x0, rng.standard_normal((runs, 15)) @ L0.T)
    omega_m = np.zeros((runs, ticks + 1, 3))
    force_m = np.zeros((runs, ticks + 1, 3))
    force_m[:, 0] = -g
    for k in range(1, ticks + 1):
        t0 = (k - 1) * T
        x = truth[:, k - 1]
        R = _manifold.quat_to_matrix(x[:, 6:10])
        w_true = np.broadcast_to(body_rate(t0), (runs, 3))
        f_true = np.einsum("nji,j->ni", R, world_acceleration(t0, acceleration_scale) - g)
        bg, ba = x[:, 10:13], x[:, 13:16]
        # the truth moves under the noise-free inputs (the map subtracts the state's own, true, biases)
        xk = _manifold.predict_nominal(x, w_true + bg, f_true + ba, g, T)
        xk[:, 10:13] += rng.standard_normal((runs, 3)) @ Lbg.T
        xk[:, 13:16] += rng.standard_normal((runs, 3)) @ Lba.T
        truth[:, k] = xk
        omega_m[:, k] = w_true + bg + rng.standard_normal((runs, 3)) @ Lg.T
        force_m[:, k] = f_true + ba + rng.standard_normal((runs, 3)) @ La.T
    Sp, Sv = gps_position_m2 * np.eye(3), gps_velocity_m2_s2 * np.eye(3)
    clean = truth[:, :, 0:6].copy()
    noisy = clean + np.concatenate([rng.standard_normal((runs, ticks + 1, 3)) * np.sqrt(gps_position_m2),
                                    rng.standard_normal((runs, ticks + 1, 3)) * np.sqrt(gps_velocity_m2_s2)], axis=2)
    imu, gps = [], []
    for r in range(runs):
        imu.append([ImuRecord(k * T, True, True, angular_velocity_body=omega_m[r, k], specific_force_body=force_m[r, k]) for k in range(ticks + 1)])
        gps.append([
            GpsRecord(k * T, True, True, True, True, position_world=noisy[r, k, 0:3], velocity_world=noisy[r, k, 3:6], position_covariance_world=Sp, velocity_covariance_world=Sv)
            if (k > 0 and k % gps_every == 0) else NO_GPS
            for k in range(ticks + 1)
        ])
    return Flight(config, truth, imu, gps, clean)


def nees(estimate_nominal, covariance, truth_nominal) -> float:
    """``e^T P^-1 e`` with ``e = local_error(estimate, truth)`` (15 dof)."""
    e = local_error(estimate_nominal, truth_nominal)
    return float(e @ np.linalg.solve(covariance, e))


def run(estimator, flight: Flight, r: int, gps=None):
    """Feed run ``r`` through ``estimator.step``; returns per-tick arrays (nominal, covariance, status)."""
    gps = flight.gps[r] if gps is None else gps
    nominal, cov, status = [], [], []
    for k in range(flight.ticks + 1):
        status.append(estimator.step(False, flight.imu[r][k], gps=gps[k]))
        nominal.append(estimator.nominal_state)
        cov.append(estimator.covariance)
    return np.array(nominal), np.array(cov), status


def flow_records(rng: np.random.Generator, flight: Flight, r: int, every: int = 1, velocity_m2_s2: float = 0.01,
                 range_m2: float = 0.0025, plane: TerrainPlane = TerrainPlane()) -> list:
    """Seed-era optical-flow samples of run ``r``: compensated body velocity (forward, left) and nadir range."""
    T = flight.config.sample_period_s
    out = []
    for k in range(flight.ticks + 1):
        if k == 0 or k % every:
            out.append(NO_FLOW)
            continue
        x = flight.truth[r, k]
        R = _manifold.quat_to_matrix(x[None, 6:10])[0]
        v_b = R.T @ x[3:6]
        rho = range_to_plane(x[0:3], x[6:10], plane.normal_world, plane.offset_m)
        out.append(OpticalFlowRecord(
            k * T, True, True, velocity_body=v_b[0:2] + rng.standard_normal(2) * np.sqrt(velocity_m2_s2),
            velocity_covariance_body=velocity_m2_s2 * np.eye(2), ground_distance_m=rho + rng.standard_normal() * np.sqrt(range_m2), ground_distance_variance_m2=range_m2, integration_time_s=T, quality=1.0))
    return out


def held(records: list, invalid) -> list:
    """The stream a consumer sees: each new record fresh once, then held (fresh False) until the next one."""
    import dataclasses

    out, last = [], None
    for rec in records:
        if rec.valid and rec.fresh:
            last = rec
            out.append(rec)
        elif last is not None:
            out.append(dataclasses.replace(last, fresh=False))
        else:
            out.append(invalid)
    return out


def delayed(records: list, ticks: int, invalid) -> list:
    """Each valid record arriving ``ticks`` later (capture time unchanged), as a held stream."""
    out = [invalid] * len(records)
    for k, rec in enumerate(records):
        if rec.valid and k + ticks < len(records):
            out[k + ticks] = rec
    return held(out, invalid)
