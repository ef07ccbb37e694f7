"""A synthetic flight log with exact IMU samples and noiseless, delayed GPS fixes (the replay's independent truth)."""

from __future__ import annotations

import math

import numpy as np

from geometry.geodesy import GeodeticOrigin
from qualification.replay import frames
from qualification.replay.flight_log import FlightLog, GpsSeries, ImuSeries, ReferenceTrack

G = 9.80665
ORIGIN = GeodeticOrigin(lat_deg=40.4237, lon_deg=-86.9212, alt_m=180.0)
YAW = 0.6
"""The constant heading (rad, ENU)."""
OMEGA = 1.0
AMPLITUDE = np.array([3.0, 1.5, 1.0])


def motion(t):
    """True position, velocity (ENU) at ``t``: at rest for 2 s, then a smooth sinusoidal excursion."""
    t = np.asarray(t, float)
    s = np.clip(t - 2.0, 0.0, None)
    p = AMPLITUDE * (1.0 - np.cos(OMEGA * s))[:, None]
    v = AMPLITUDE * (OMEGA * np.sin(OMEGA * s))[:, None]
    return p + np.array([5.0, -2.0, 0.0]), v


def flight(duration_s=7.0, delay_s=0.1, gps_period_s=0.1, outlier=None) -> FlightLog:
    """IMU at irregular 4/6 ms intervals (each sample the exact mean acceleration over its interval), GPS fixes
    captured every ``gps_period_s`` and arriving ``delay_s`` later (``outlier``: index of a fix moved up 30 m)."""
    dt = np.resize([0.004, 0.006], int(duration_s / 0.005))
    t = np.concatenate([[0.0], np.cumsum(dt)])
    _, v = motion(t)
    a_mean = np.diff(v, axis=0) / dt[:, None]
    q = frames.yaw_quaternion(YAW)
    c, s = math.cos(YAW), math.sin(YAW)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    f_body = (a_mean + [0.0, 0.0, G]) @ R  # R^T (a - g_world) row by row
    imu = ImuSeries(t[1:], np.zeros_like(f_body), f_body)
    capture = np.arange(0.5, duration_s - delay_s, gps_period_s)
    p, v = motion(capture)
    if outlier is not None:
        p[outlier, 2] += 30.0
    lat, lon, alt = ORIGIN.to_geodetic(p[:, 0], p[:, 1], p[:, 2])
    n = capture.size
    gps = GpsSeries(capture + delay_s, np.full(n, np.nan), np.full(n, 3), lat, lon, alt, v, np.ones(n, bool),
                    np.full(n, 0.05), np.full(n, 0.08), np.full(n, 0.03))
    tt = np.arange(0.0, duration_s, 0.02)
    pt, vt = motion(tt)
    truth = ReferenceTrack("truth", tt, pt, vt, np.ones(tt.size, bool), np.ones(tt.size, bool), np.zeros(tt.size, int),
                           np.zeros(tt.size, int), tt, np.tile(q, (tt.size, 1)))
    return FlightLog("synthetic", float(t[-1]), imu, gps, "none", None, truth, delay_s)
