"""The estimator configuration a replay derives from the log: noise, prior, initial attitude.

* **IMU period**: the median sample interval (the estimators integrate the actual intervals;
  the period only splits long ones and seeds the first step).
* **Process noise** mirrors the autopilot's own tuning when the log carries it. EKF2 applies
  its noise parameters per prediction step of ``EKF2_PREDICT_US``: a rate-gyro noise ``sigma``
  (rad/s) gives a delta-angle variance ``(sigma dt)^2`` per step of ``dt``, the spectral density
  ``sigma^2 dt`` (rad^2/s); the same for the accelerometer (``EKF2_ACC_NOISE``, m^2/s^3). The bias
  random walks ``EKF2_GYR_B_NOISE`` (rad/s^2) and ``EKF2_ACC_B_NOISE`` (m/s^3) are densities once
  squared. Without those parameters the project's defaults apply.
* **Prior**: the filter starts at the first 3-D fix (``initialize_on_first_fix``) with that fix's
  position and velocity variances (its reported accuracies squared).
* **Initial attitude**: the GPS and the IMU do not observe the heading of a vehicle that does not
  accelerate horizontally, and the project's estimators have no magnetometer. The heading (and,
  to start consistent, roll and pitch) are therefore seeded from the log's reference attitude
  (EKF2) at the start when there is one; otherwise roll and pitch are levelled from the mean
  specific force of the IMU samples of the half second before the start and the heading is
  ``initial_yaw_rad`` (ENU: from East towards North). The seed is reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from estimators.config import EstimatorConfig, InitialVariances, ProcessNoise

from . import frames
from .flight_log import FlightLog

LEVELLING_WINDOW_S = 0.5
"""IMU time before the start whose mean specific force levels the initial attitude (no reference attitude)."""
ATTITUDE_PRIOR_RAD = 0.05
"""1-sigma of the initial attitude per axis (rad) when seeded from the reference."""
LEVELLED_YAW_PRIOR_RAD = 1.0
"""1-sigma of the initial heading (rad) when it is not seeded from a reference."""


@dataclass(frozen=True)
class Seed:
    """The initial attitude and where it came from."""

    attitude: np.ndarray
    source: str
    time_s: float

    def as_dict(self) -> dict:
        roll, pitch, yaw = frames.euler_b321(self.attitude)
        return {"source": self.source, "time_s": self.time_s,
                "roll_deg": math.degrees(roll), "pitch_deg": math.degrees(pitch), "yaw_deg": math.degrees(yaw)}


def process_noise(log: FlightLog) -> tuple[ProcessNoise, str]:
    """The process noise (module docstring) and a note saying where it came from."""
    p = log.parameters
    names = ("EKF2_GYR_NOISE", "EKF2_ACC_NOISE", "EKF2_GYR_B_NOISE", "EKF2_ACC_B_NOISE")
    if not all(n in p and p[n] > 0 for n in names):
        return ProcessNoise(), "project defaults (the log has no EKF2 noise parameters)"
    dt = p.get("EKF2_PREDICT_US", 10000.0) * 1e-6
    noise = ProcessNoise(gyroscope_rad2_s=p["EKF2_GYR_NOISE"] ** 2 * dt,
                         accelerometer_m2_s3=p["EKF2_ACC_NOISE"] ** 2 * dt,
                         gyroscope_bias_rad2_s3=p["EKF2_GYR_B_NOISE"] ** 2,
                         accelerometer_bias_m2_s5=p["EKF2_ACC_B_NOISE"] ** 2)
    return noise, f"EKF2 noise parameters over its {dt * 1e3:g} ms prediction step"


def levelled(log: FlightLog, start_s: float, yaw_rad: float) -> np.ndarray:
    """Roll and pitch from the mean specific force before ``start_s``, heading ``yaw_rad``."""
    t = log.imu.time_s
    pick = (t > start_s - LEVELLING_WINDOW_S) & (t <= start_s)
    if not pick.any():
        pick = np.arange(t.size) == int(np.clip(np.searchsorted(t, start_s), 0, t.size - 1))
    f = log.imu.specific_force_body[pick].mean(axis=0)
    roll = math.atan2(f[1], f[2])
    pitch = math.atan2(-f[0], math.hypot(f[1], f[2]))
    cr, sr, cp, sp = math.cos(roll / 2), math.sin(roll / 2), math.cos(pitch / 2), math.sin(pitch / 2)
    q_roll_pitch = np.array([cp * cr, cp * sr, sp * cr, -sp * sr])  # Ry(pitch) Rx(roll)
    return frames.normalized(frames.product(frames.yaw_quaternion(yaw_rad), q_roll_pitch))


def seed(log: FlightLog, start_s: float, initial_yaw_rad: float | None) -> Seed:
    """The initial attitude at ``start_s`` (module docstring); ``initial_yaw_rad`` forces levelling with that heading."""
    ref = log.estimate
    if initial_yaw_rad is None and ref is not None and ref.attitude_time_s.size:
        q = frames.interpolate_attitude(ref.attitude_time_s, ref.attitude, [start_s])[0]
        if not np.all(np.isfinite(q)):  # the start lies outside the reference's attitude: its nearest sample
            k = int(np.argmin(np.abs(ref.attitude_time_s - start_s)))
            q = ref.attitude[k]
        return Seed(q, f"{log.autopilot} attitude", start_s)
    yaw = 0.0 if initial_yaw_rad is None else initial_yaw_rad
    return Seed(levelled(log, start_s, yaw), f"levelled from the IMU, heading {math.degrees(yaw):g} deg", start_s)


def configuration(log: FlightLog, first_fix: int, attitude: Seed) -> tuple[EstimatorConfig, dict]:
    """The configuration of both estimators for a replay starting at GPS fix ``first_fix``, and its notes."""
    g = log.gps
    noise, noise_note = process_noise(log)
    eph, epv = float(g.horizontal_accuracy_m[first_fix]), float(g.vertical_accuracy_m[first_fix])
    sacc = float(g.speed_accuracy_m_s[first_fix]) if g.velocity_valid[first_fix] else 1.0
    seeded = not attitude.source.startswith("levelled")
    yaw_sigma = ATTITUDE_PRIOR_RAD if seeded else LEVELLED_YAW_PRIOR_RAD
    variances = InitialVariances(position_m2=(eph ** 2, eph ** 2, epv ** 2), velocity_m2_s2=sacc ** 2,
                                 attitude_rad2=(ATTITUDE_PRIOR_RAD ** 2, ATTITUDE_PRIOR_RAD ** 2, yaw_sigma ** 2))
    config = EstimatorConfig(sample_period_s=log.imu.period_s, initial_attitude=attitude.attitude,
                             initial_variances=variances, process_noise=noise, initialize_on_first_fix=True)
    notes = {"imu_period_s": config.sample_period_s, "process_noise": noise_note,
             "process_noise_values": {"gyroscope_rad2_s": float(noise.gyroscope_rad2_s[0, 0]),
                                      "accelerometer_m2_s3": float(noise.accelerometer_m2_s3[0, 0]),
                                      "gyroscope_bias_rad2_s3": float(noise.gyroscope_bias_rad2_s3[0, 0]),
                                      "accelerometer_bias_m2_s5": float(noise.accelerometer_bias_m2_s5[0, 0])},
             "initial_attitude": attitude.as_dict(), "innovation_gate_per_dof": config.innovation_gate,
             "gps_covariance": "diag(eph^2, eph^2, epv^2) and s_variance_m_s^2 I of each fix"}
    return config, notes
