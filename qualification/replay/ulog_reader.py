"""Read a PX4 ULog into a :class:`~qualification.replay.flight_log.FlightLog` (pyulog; NED/FRD -> ENU/FLU here).

Topics (instance 0 of each):

==========================================  ===================================================================
``sensor_combined``                         IMU (required): ``gyro_rad``, ``accelerometer_m_s2`` (FRD), each the
                                            mean over ``gyro_integral_dt``; rows whose accelerometer is flagged
                                            invalid (relative timestamp 0x7fffffff) or whose time does not advance
                                            are dropped and counted
``vehicle_gps_position`` (or ``sensor_gps``) GPS (required): ``latitude_deg``/``longitude_deg``/``altitude_ellipsoid_m``
                                            (older logs: ``lat``/``lon`` 1e-7 deg, ``alt_ellipsoid`` mm), ``vel_[ned]_m_s``,
                                            ``vel_ned_valid``, ``fix_type``, ``eph``/``epv`` (m) and ``s_variance_m_s``
                                            (m/s; PX4's speed accuracy, a standard deviation despite its name)
``vehicle_local_position``                  EKF2 position and velocity (NED about EKF2's origin), validity flags, reset
                                            counters (each change starts a segment), ``ref_timestamp`` (a new origin)
``vehicle_attitude``                        EKF2 attitude (``q``, FRD to NED)
``vehicle_local_position_groundtruth``,     simulator truth when logged (the global one is projected through the
``vehicle_attitude_groundtruth``,           first truth sample when the local one is missing)
``vehicle_global_position_groundtruth``
``vehicle_land_detected``                   ``landed``: the airborne intervals
==========================================  ===================================================================

Times are seconds since the log's start, computed in signed 64-bit integers (a message stamped before
the start is negative, never a wrapped unsigned number); a ``timestamp_sample`` of 0 (not filled in)
falls back to ``timestamp``. ``EKF2_GPS_DELAY`` (ms) gives the assumed GPS delay.

Bad input is one ``ValueError`` naming the file: not a ULog, a corrupt or truncated file (the message
stream is walked to its end; a message running past the end of the file is a truncation), or missing
IMU/GPS topics (named).
"""

from __future__ import annotations

import contextlib
import io
import mmap
import os
import struct
from pathlib import Path

import numpy as np

from geometry.geodesy import GeodeticOrigin

from . import frames
from .flight_log import FlightLog, GpsSeries, ImuSeries, ReferenceTrack

IMU_TOPIC = "sensor_combined"
GPS_TOPICS = ("vehicle_gps_position", "sensor_gps")
ESTIMATE_TOPICS = ("vehicle_local_position", "vehicle_attitude")
TRUTH_TOPICS = ("vehicle_local_position_groundtruth", "vehicle_attitude_groundtruth",
                "vehicle_global_position_groundtruth")
LAND_TOPIC = "vehicle_land_detected"
RAW_IMU_TOPICS = ("sensor_accel", "sensor_gyro", "vehicle_imu")
"""Surveyed only: PX4 logs the raw and integrated IMU topics at a low rate by default (1-2 Hz), too slow to replay."""
TOPICS = (IMU_TOPIC, *GPS_TOPICS, *ESTIMATE_TOPICS, *TRUTH_TOPICS, LAND_TOPIC, *RAW_IMU_TOPICS)
RELATIVE_TIMESTAMP_INVALID = 0x7FFFFFFF
PARAMETER_PREFIXES = ("EKF2_", "IMU_", "SENS_")
_MAGIC = b"ULog\x01\x12\x35"
_HEADER_BYTES = 16


def check_stream(path: Path) -> None:
    """ValueError unless ``path`` starts with the ULog header and its message stream ends exactly at the end
    of the file (each message: uint16 size, uint8 type, then size bytes)."""
    with open(path, "rb") as fh:
        if fh.read(7) != _MAGIC:
            raise ValueError(f"{path}: not a ULog file (it must start with the ULog header 'ULog' 0x01 0x12 0x35)")
        end = os.fstat(fh.fileno()).st_size
        if end < _HEADER_BYTES:
            raise ValueError(f"{path}: truncated: {end} bytes, shorter than the {_HEADER_BYTES}-byte ULog header")
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as data:
            pos = _HEADER_BYTES
            unpack = struct.Struct("<HB").unpack_from
            while pos + 3 <= end:
                size, kind = unpack(data, pos)
                if pos + 3 + size > end:
                    raise ValueError(f"{path}: truncated or corrupt: the message of type {chr(kind)!r} at byte {pos} "
                                     f"declares {size} bytes, the file ends {end - pos - 3} bytes later")
                pos += 3 + size
    if pos != end:
        raise ValueError(f"{path}: truncated: {end - pos} stray bytes at the end of the file (byte {pos})")


def _load(path: Path):
    from pyulog import ULog
    from pyulog.core import ULogException

    check_stream(path)
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # pyulog prints its own corruption notice
            ulog = ULog(str(path), list(TOPICS))
    except (ULogException, struct.error, UnicodeDecodeError, IndexError, KeyError) as err:
        raise ValueError(f"{path}: not a readable ULog file ({err})") from None
    if getattr(ulog, "file_corruption", False):
        raise ValueError(f"{path}: corrupt: pyulog found damaged messages in the data section")
    return ulog


def _seconds(values, start_us: int) -> np.ndarray:
    """Microsecond stamps as seconds since the log start, in signed integers first."""
    return (np.asarray(values).astype(np.int64) - np.int64(start_us)) / 1e6


def _sample_time(data: dict, start_us: int) -> np.ndarray:
    """``timestamp_sample`` where filled in, else ``timestamp`` (s since the start)."""
    stamp = np.asarray(data["timestamp"]).astype(np.int64)
    if "timestamp_sample" in data:
        sample = np.asarray(data["timestamp_sample"]).astype(np.int64)
        stamp = np.where(sample != 0, sample, stamp)
    return _seconds(stamp, start_us)


def _vector(data: dict, names) -> np.ndarray:
    return np.column_stack([np.asarray(data[n], dtype=float) for n in names])


def _topics(ulog) -> dict:
    out = {}
    for d in ulog.data_list:
        if d.multi_id == 0 and len(d.data["timestamp"]) > 0:
            out[d.name] = d.data
    return out


def _rate(t: np.ndarray) -> float:
    return float((t.size - 1) / (t[-1] - t[0])) if t.size > 1 and t[-1] > t[0] else 0.0


def _imu(path, data, start_us, survey) -> ImuSeries:
    t = _seconds(data["timestamp"], start_us)
    keep = np.ones(t.size, bool)
    if "accelerometer_timestamp_relative" in data:
        rel = np.asarray(data["accelerometer_timestamp_relative"]).astype(np.int64)
        keep &= rel != RELATIVE_TIMESTAMP_INVALID
        survey["imu_accelerometer_offset_max_s"] = float(np.max(np.abs(rel[keep]), initial=0) / 1e6)
    w = frames.frd_to_flu(_vector(data, [f"gyro_rad[{i}]" for i in range(3)]))
    f = frames.frd_to_flu(_vector(data, [f"accelerometer_m_s2[{i}]" for i in range(3)]))
    keep &= np.all(np.isfinite(w), axis=1) & np.all(np.isfinite(f), axis=1)
    t, w, f = t[keep], w[keep], f[keep]
    advancing = np.concatenate([[True], np.diff(t) > 0])
    while not advancing.all():  # drop every sample not later than the last kept one
        t, w, f = t[advancing], w[advancing], f[advancing]
        advancing = np.concatenate([[True], np.diff(t) > 0])
    survey["imu_samples_dropped"] = int(keep.size - t.size)
    if t.size < 2:
        raise ValueError(f"{path}: {IMU_TOPIC} has {t.size} usable samples; the replay needs at least 2")
    dt = np.diff(t)
    survey["imu"] = {"topic": IMU_TOPIC, "samples": int(t.size), "rate_hz": round(_rate(t), 2),
                     "interval_s": {"min": round(float(dt.min()), 6), "median": round(float(np.median(dt)), 6),
                                   "max": round(float(dt.max()), 6)}}
    return ImuSeries(t, w, f)


def _gps(path, name, data, start_us, survey) -> GpsSeries:
    t = _seconds(data["timestamp"], start_us)
    stamp = _sample_time(data, start_us)  # EKF2 counts EKF2_GPS_DELAY back from this stamp
    if "latitude_deg" in data:
        lat, lon = np.asarray(data["latitude_deg"], float), np.asarray(data["longitude_deg"], float)
        alt = np.asarray(data.get("altitude_ellipsoid_m", data.get("altitude_msl_m")), float)
        position_fields = "latitude_deg, longitude_deg, altitude_ellipsoid_m"
    elif "lat" in data:
        lat, lon = np.asarray(data["lat"], float) * 1e-7, np.asarray(data["lon"], float) * 1e-7
        alt = np.asarray(data.get("alt_ellipsoid", data.get("alt")), float) * 1e-3
        position_fields = "lat, lon (1e-7 deg), alt_ellipsoid (mm)"
    else:
        raise ValueError(f"{path}: {name} has no position fields (latitude_deg/longitude_deg or lat/lon)")
    missing = [f for f in ("fix_type", "eph", "epv", "vel_n_m_s", "vel_e_m_s", "vel_d_m_s") if f not in data]
    if missing:
        raise ValueError(f"{path}: {name} lacks the fields {', '.join(missing)}")
    v = frames.ned_to_enu(_vector(data, ["vel_n_m_s", "vel_e_m_s", "vel_d_m_s"]))
    vvalid = np.asarray(data["vel_ned_valid"], bool) if "vel_ned_valid" in data else np.ones(t.size, bool)
    sacc = np.asarray(data["s_variance_m_s"], float) if "s_variance_m_s" in data else np.full(t.size, np.nan)
    vvalid = vvalid & np.isfinite(sacc) & (sacc > 0)
    fix = np.asarray(data["fix_type"]).astype(int)
    gps = GpsSeries(t, np.full(t.size, np.nan), fix, lat, lon, alt, v, vvalid, np.asarray(data["eph"], float),
                    np.asarray(data["epv"], float), sacc, stamp)
    usable = gps.usable
    survey["gps"] = {
        "topic": name, "fixes": int(t.size), "rate_hz": round(_rate(t), 2), "position_fields": position_fields,
        "timestamp_sample": ("absent" if "timestamp_sample" not in data else
                             f"{int(np.sum(stamp == t))} of {t.size} are 0 or equal to timestamp"),
        "fixes_3d": int(usable.sum()),
        "first_3d_fix_s": float(t[usable][0]) if usable.any() else None,
        "eph_m": [float(np.min(gps.horizontal_accuracy_m)), float(np.max(gps.horizontal_accuracy_m))],
        "epv_m": [float(np.min(gps.vertical_accuracy_m)), float(np.max(gps.vertical_accuracy_m))],
        "s_variance_m_s": [float(np.nanmin(sacc)), float(np.nanmax(sacc))] if np.isfinite(sacc).any() else None,
    }
    return gps


def _counter_segments(data: dict, names) -> np.ndarray:
    present = [np.asarray(data[n]).astype(np.int64) for n in names if n in data]
    if not present:
        return np.zeros(len(data["timestamp"]), int)
    stacked = np.column_stack(present)
    change = np.concatenate([[False], np.any(np.diff(stacked, axis=0) != 0, axis=1)])
    return np.cumsum(change)


def _resets(t, data, counters) -> list:
    out = []
    for name, what, deltas, vector in counters:
        if name not in data:
            continue
        c = np.asarray(data[name]).astype(np.int64)
        for k in np.flatnonzero(np.diff(c) != 0) + 1:
            delta = None
            if all(d in data for d in deltas):
                raw = [float(data[d][k]) for d in deltas]
                delta = ([raw[1], raw[0]] if vector == "xy" else [-raw[0]]) if raw else None
            out.append({"time_s": float(t[k]), "what": what, "delta": delta})
    return out


_POSITION_COUNTERS = (
    ("xy_reset_counter", "horizontal position", ("delta_xy[0]", "delta_xy[1]"), "xy"),
    ("z_reset_counter", "vertical position", ("delta_z",), "z"),
    ("vxy_reset_counter", "horizontal velocity", ("delta_vxy[0]", "delta_vxy[1]"), "xy"),
    ("vz_reset_counter", "vertical velocity", ("delta_vz",), "z"),
)


def _local_track(name, position, attitude, start_us) -> ReferenceTrack:
    """A track from a ``vehicle_local_position``-like topic and a ``vehicle_attitude``-like topic (either may be None)."""
    resets = []
    if position is not None:
        t = _sample_time(position, start_us)
        p = frames.ned_to_enu(_vector(position, ["x", "y", "z"]))
        v = frames.ned_to_enu(_vector(position, ["vx", "vy", "vz"]))
        flag = lambda n: np.asarray(position[n], bool) if n in position else np.ones(t.size, bool)  # noqa: E731
        pvalid = flag("xy_valid") & flag("z_valid") & np.all(np.isfinite(p), axis=1)
        vvalid = flag("v_xy_valid") & flag("v_z_valid") & np.all(np.isfinite(v), axis=1)
        frame = _counter_segments(position, ["ref_timestamp"])
        origins = _origins(position, frame)
        segment = _counter_segments(position, [c[0] for c in _POSITION_COUNTERS] + ["ref_timestamp"])
        resets = _resets(t, position, _POSITION_COUNTERS)
        resets += [{"time_s": float(t[k]), "what": "origin", "delta": None} for k in np.flatnonzero(np.diff(frame)) + 1]
    else:
        t, p, v = np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
        pvalid = vvalid = np.zeros(0, bool)
        frame = segment = np.zeros(0, int)
        origins = {}
    if attitude is not None:
        ta = _sample_time(attitude, start_us)
        q = frames.ned_frd_to_enu_flu(_vector(attitude, [f"q[{i}]" for i in range(4)]))
        good = np.all(np.isfinite(q), axis=1)
        ta, q = ta[good], q[good]
        resets += _resets(ta, attitude, (("quat_reset_counter", "attitude", (), None),))
    else:
        ta, q = np.zeros(0), np.zeros((0, 4))
    order = np.argsort(t, kind="stable")
    aorder = np.argsort(ta, kind="stable")
    return ReferenceTrack(name, t[order], p[order], v[order], pvalid[order], vvalid[order], segment[order],
                          frame[order], ta[aorder], q[aorder], tuple(sorted(resets, key=lambda r: r["time_s"])),
                          origins)


def _origins(position: dict, frame: np.ndarray) -> dict:
    """``{frame: (ref_lat, ref_lon, ref_alt)}`` for the frames whose published origin is finite."""
    if not all(k in position for k in ("ref_lat", "ref_lon", "ref_alt")):
        return {}
    ref = np.column_stack([np.asarray(position[k], float) for k in ("ref_lat", "ref_lon", "ref_alt")])
    out = {}
    for f in np.unique(frame):
        rows = ref[frame == f]
        good = rows[np.all(np.isfinite(rows), axis=1)]
        if good.size:
            out[int(f)] = tuple(float(x) for x in good[0])
    return out


def _global_truth(data, start_us) -> dict:
    """``vehicle_global_position_groundtruth`` as a local-position-like table about its first sample."""
    lat = np.asarray(data["lat"], float)
    lon = np.asarray(data["lon"], float)
    alt = np.asarray(data.get("alt_ellipsoid", data.get("alt")), float)
    e, n, u = GeodeticOrigin(lat_deg=float(lat[0]), lon_deg=float(lon[0]), alt_m=float(alt[0])).to_enu(lat, lon, alt)
    nan = np.full(lat.size, np.nan)
    return {"timestamp": data["timestamp"], "x": n, "y": e, "z": -np.asarray(u), "vx": nan, "vy": nan, "vz": nan,
            "v_xy_valid": np.zeros(lat.size, bool), "v_z_valid": np.zeros(lat.size, bool)}


def _airborne(data, start_us, duration_s) -> tuple:
    if data is None or "landed" not in data:
        return ()
    t = _seconds(data["timestamp"], start_us)
    flying = ~np.asarray(data["landed"], bool)
    out, begin = [], None
    for ti, f in zip(t, flying):
        if f and begin is None:
            begin = float(ti)
        elif not f and begin is not None:
            out.append((begin, float(ti)))
            begin = None
    if begin is not None:
        out.append((begin, float(duration_s)))
    return tuple(out)


def read(path) -> FlightLog:
    """The :class:`FlightLog` of the ULog at ``path`` (module docstring); ValueError/OSError on bad input."""
    path = Path(path)
    if not path.is_file():
        raise OSError(f"{path}: no such file")
    ulog = _load(path)
    start = int(ulog.start_timestamp)
    topics = _topics(ulog)
    gps_topic = next((g for g in GPS_TOPICS if g in topics), None)
    missing = ([IMU_TOPIC] if IMU_TOPIC not in topics else []) + ([" or ".join(GPS_TOPICS)] if gps_topic is None else [])
    if missing:
        raise ValueError(f"{path}: the log has no {' and no '.join(missing)} data (IMU: {IMU_TOPIC}; GPS: "
                         f"{' or '.join(GPS_TOPICS)}); it cannot be replayed")
    duration = float((int(ulog.last_timestamp) - start) / 1e6)
    survey = {"format": "PX4 ULog", "software": ulog.msg_info_dict.get("ver_sw"),
              "hardware": ulog.msg_info_dict.get("ver_hw"),
              "topics": {name: {"samples": len(d["timestamp"]), "rate_hz": round(_rate(_seconds(d["timestamp"], start)), 2)}
                         for name, d in sorted(topics.items())},
              "missing_topics": [t for t in TOPICS if t not in topics and t not in ("sensor_gps", *RAW_IMU_TOPICS)],
              "raw_imu_topics": {t: round(_rate(_seconds(topics[t]["timestamp"], start)), 2)
                                 for t in RAW_IMU_TOPICS if t in topics}}
    imu = _imu(path, topics[IMU_TOPIC], start, survey)
    gps = _gps(path, gps_topic, topics[gps_topic], start, survey)
    estimate = None
    if any(t in topics for t in ESTIMATE_TOPICS):
        estimate = _local_track("EKF2", topics.get("vehicle_local_position"), topics.get("vehicle_attitude"), start)
    truth = None
    local_truth = topics.get("vehicle_local_position_groundtruth")
    if local_truth is None and "vehicle_global_position_groundtruth" in topics:
        local_truth = _global_truth(topics["vehicle_global_position_groundtruth"], start)
    if local_truth is not None or "vehicle_attitude_groundtruth" in topics:
        truth = _local_track("truth", local_truth, topics.get("vehicle_attitude_groundtruth"), start)
    params = {k: float(v) for k, v in sorted(ulog.initial_parameters.items()) if k.startswith(PARAMETER_PREFIXES)}
    delay = params.get("EKF2_GPS_DELAY")
    survey["parameters"] = {k: params[k] for k in ("EKF2_GPS_DELAY", "EKF2_GYR_NOISE", "EKF2_ACC_NOISE",
                                                    "EKF2_GYR_B_NOISE", "EKF2_ACC_B_NOISE", "EKF2_PREDICT_US",
                                                    "EKF2_HGT_REF", "EKF2_HGT_MODE", "EKF2_GPS_P_NOISE",
                                                    "EKF2_GPS_V_NOISE", "EKF2_GPS_P_GATE", "EKF2_GPS_V_GATE",
                                                    "IMU_INTEG_RATE") if k in params}
    return FlightLog(str(path), duration, imu, gps, "EKF2", estimate, truth,
                     None if delay is None else delay / 1000.0, params,
                     _airborne(topics.get(LAND_TOPIC), start, duration), survey)

