"""Read a flight log in the replay's CSV schema (for autopilots other than PX4) into a FlightLog.

The log is a folder holding ``imu.csv`` and ``gps.csv`` and, optionally, ``estimate.csv`` (the
autopilot's own estimate) and ``truth.csv``. Every file has a header row naming its columns (any
order, extra columns ignored); times are seconds on one clock for all files; frames are the
project's: ENU world, FLU body, Hamilton quaternions ``[w, x, y, z]`` body to world.

``imu.csv`` (required): ``time_s``; ``gyro_x_rad_s, gyro_y_rad_s, gyro_z_rad_s`` (body rate, FLU);
``accel_x_m_s2, accel_y_m_s2, accel_z_m_s2`` (specific force, FLU: +9.8 on z when level at rest).
Each row is the mean over the interval since the previous row; intervals may be irregular.

``gps.csv`` (required): ``time_s`` (when the fix arrived); ``latitude_deg, longitude_deg`` (WGS-84);
``altitude_m`` (above the WGS-84 ellipsoid); ``velocity_east_m_s, velocity_north_m_s,
velocity_up_m_s``; ``horizontal_accuracy_m, vertical_accuracy_m`` (1-sigma per axis, m);
``speed_accuracy_m_s`` (1-sigma per axis). Optional: ``fix_type`` (3 = 3-D fix, the default; below 3
is not used), ``capture_time_s`` (when the receiver sampled it, exactly: no delay is subtracted from it;
default: unknown, the arrival time minus ``--gps-delay``), ``velocity_valid`` (1/0, default 1).

``estimate.csv`` and ``truth.csv`` (optional): ``time_s, x_m, y_m, z_m`` (ENU about the producer's own
origin: the replay aligns it), ``qw, qx, qy, qz`` (body FLU to ENU); optional ``vx_m_s, vy_m_s,
vz_m_s`` (ENU) and ``reset`` (an integer that changes where the producer reset its state).

Bad input is one ValueError naming the file, the column or the line.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from . import frames
from .flight_log import FIX_3D, FlightLog, GpsSeries, ImuSeries, ReferenceTrack

IMU_COLUMNS = ("time_s", "gyro_x_rad_s", "gyro_y_rad_s", "gyro_z_rad_s", "accel_x_m_s2", "accel_y_m_s2",
               "accel_z_m_s2")
GPS_COLUMNS = ("time_s", "latitude_deg", "longitude_deg", "altitude_m", "velocity_east_m_s", "velocity_north_m_s",
               "velocity_up_m_s", "horizontal_accuracy_m", "vertical_accuracy_m", "speed_accuracy_m_s")
GPS_OPTIONAL = {"fix_type": float(FIX_3D), "capture_time_s": np.nan, "velocity_valid": 1.0}
TRACK_COLUMNS = ("time_s", "x_m", "y_m", "z_m", "qw", "qx", "qy", "qz")
TRACK_OPTIONAL = {"vx_m_s": np.nan, "vy_m_s": np.nan, "vz_m_s": np.nan, "reset": 0.0}
FILES = ("imu.csv", "gps.csv", "estimate.csv", "truth.csv")


def _table(path: Path, required, optional=None) -> dict:
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as err:
        raise OSError(f"{path}: cannot read: {err.strerror or err}") from None
    if not rows:
        raise ValueError(f"{path}: empty file (a header row is required)")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in required if c not in header]
    if missing:
        raise ValueError(f"{path}: missing columns {', '.join(missing)} (header: {','.join(header)})")
    body = [r for r in rows[1:] if any(x.strip() for x in r)]
    for line, r in enumerate(body, start=2):
        if len(r) != len(header):
            raise ValueError(f"{path}: line {line} has {len(r)} fields, the header {len(header)}")
    out = {}
    for c in [*required, *(optional or {})]:
        if c not in header:
            out[c] = np.full(len(body), (optional or {})[c])
            continue
        j = header.index(c)
        values = np.empty(len(body))
        for line, r in enumerate(body, start=2):
            try:
                values[line - 2] = float(r[j])
            except ValueError:
                raise ValueError(f"{path}: line {line}, column {c}: not a number: {r[j]!r}") from None
        if c in required and not np.all(np.isfinite(values)):
            bad = int(np.flatnonzero(~np.isfinite(values))[0]) + 2
            raise ValueError(f"{path}: line {bad}, column {c}: not a finite number")
        out[c] = values
    t = out["time_s"]
    if t.size < 2 or not np.all(np.diff(t) > 0):
        k = int(np.flatnonzero(~(np.diff(t) > 0))[0]) + 3 if t.size >= 2 else 2
        raise ValueError(f"{path}: time_s must increase strictly over at least 2 rows (line {k})")
    return out


def _track(name: str, path: Path) -> ReferenceTrack:
    c = _table(path, TRACK_COLUMNS, TRACK_OPTIONAL)
    n = c["time_s"].size
    p = np.column_stack([c["x_m"], c["y_m"], c["z_m"]])
    v = np.column_stack([c["vx_m_s"], c["vy_m_s"], c["vz_m_s"]])
    q = frames.normalized(np.column_stack([c["qw"], c["qx"], c["qy"], c["qz"]]))
    segment = np.cumsum(np.concatenate([[0], np.diff(c["reset"]) != 0])).astype(int)
    return ReferenceTrack(name, c["time_s"], p, v, np.ones(n, bool), np.all(np.isfinite(v), axis=1), segment,
                          np.zeros(n, int), c["time_s"], q)


def read(folder) -> FlightLog:
    """The FlightLog of a CSV folder (module docstring)."""
    folder = Path(folder)
    missing = [f for f in FILES[:2] if not (folder / f).is_file()]
    if missing:
        raise ValueError(f"{folder}: a CSV flight log needs {' and '.join(missing)} (schema: imu.csv, gps.csv, "
                         "optional estimate.csv, truth.csv)")
    m = _table(folder / "imu.csv", IMU_COLUMNS)
    imu = ImuSeries(m["time_s"], np.column_stack([m[c] for c in IMU_COLUMNS[1:4]]),
                    np.column_stack([m[c] for c in IMU_COLUMNS[4:7]]))
    g = _table(folder / "gps.csv", GPS_COLUMNS, GPS_OPTIONAL)
    gps = GpsSeries(g["time_s"], g["capture_time_s"], g["fix_type"].astype(int), g["latitude_deg"],
                    g["longitude_deg"], g["altitude_m"],
                    np.column_stack([g["velocity_east_m_s"], g["velocity_north_m_s"], g["velocity_up_m_s"]]),
                    g["velocity_valid"] > 0.5, g["horizontal_accuracy_m"], g["vertical_accuracy_m"],
                    g["speed_accuracy_m_s"])
    estimate = _track("estimate", folder / "estimate.csv") if (folder / "estimate.csv").is_file() else None
    truth = _track("truth", folder / "truth.csv") if (folder / "truth.csv").is_file() else None
    duration = float(max(imu.time_s[-1], gps.time_s[-1]))
    survey = {"format": "replay CSV folder", "imu": {"samples": len(imu), "period_s": imu.period_s},
              "gps": {"fixes": len(gps), "fixes_3d": int(gps.usable.sum())},
              "files": [f for f in FILES if (folder / f).is_file()]}
    start = float(min(imu.time_s[0], gps.time_s[0]))
    return FlightLog(str(folder), duration, imu, gps, "estimate", estimate, truth, None, {}, (), survey, start)
