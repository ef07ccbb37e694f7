"""Align the reference tracks with the replay's frame and measure the differences between tracks.

Alignment
---------
The replay's frame is ENU about the first 3-D fix. A reference (EKF2, simulator truth) lives in its
own local frame: its origin is where *it* started. For each of its frames (a new origin starts
one) the offset is measured where both are first valid: the mean of ``reference - fix`` over the
GPS fixes of the first :data:`ALIGN_SPAN_S` after the later of the reference's first valid sample
and the first fix, the reference interpolated at the fixes' capture times. The offset is
subtracted and reported, beside the offset the reference's published geodetic origin implies (when it
publishes one: a cross-check, not used, since a barometric height reference or a simulator's zero
altitude need not match the GPS). A reference that never flags its position valid (EKF2 before its GPS checks
pass) is aligned on its unflagged output, and the report says so.

Differences
-----------
A candidate track is interpolated (linearly; attitudes by normalised interpolation) at the gold
track's sample times inside the window where the gold is valid; never across a segment boundary of
either (a reset), never outside the candidate's samples. Position and velocity differences are 3-D
distances (per axis too), attitude differences the rotation angle of ``q_gold^-1 q_candidate`` (and the
roll, pitch, yaw differences); each as RMS and maximum over the samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import frames
from .flight_log import FlightLog, ReferenceTrack

ALIGN_SPAN_S = 1.0
"""GPS fixes over this span after the first common valid time average the alignment offset."""


@dataclass(frozen=True)
class Track:
    """A track in the replay's frame: positions/velocities at ``time_s`` (NaN where invalid), a ``segment`` per
    sample, attitudes at ``attitude_time_s``."""

    name: str
    time_s: np.ndarray
    position_world: np.ndarray
    velocity_world: np.ndarray
    segment: np.ndarray
    attitude_time_s: np.ndarray
    attitude: np.ndarray
    alignment: list = field(default_factory=list)


def run_track(run) -> Track:
    n = run.time_s.size
    return Track(run.name, run.time_s, run.position_world, run.velocity_world, np.zeros(n, int), run.time_s,
                 run.attitude)


def sample(t, values, segment, at) -> np.ndarray:
    """``values`` (n, d) at increasing ``t`` interpolated at ``at``: NaN outside, across a segment change, or
    next to a NaN sample."""
    t, values, at = np.asarray(t, float), np.asarray(values, float), np.asarray(at, float)
    out = np.full((at.size, values.shape[1]), np.nan)
    if t.size < 2:
        return out
    inside = (at >= t[0]) & (at <= t[-1])
    k = np.clip(np.searchsorted(t, at[inside], side="right") - 1, 0, t.size - 2)
    h = ((at[inside] - t[k]) / (t[k + 1] - t[k]))[:, None]
    v = values[k] * (1.0 - h) + values[k + 1] * h
    v[segment[k] != segment[k + 1]] = np.nan
    out[inside] = v
    return out


def gps_in_frame(log: FlightLog, origin, gps_delay_s: float):
    """``(capture_s, position)`` of the usable fixes in the replay frame."""
    g = log.gps
    use = g.usable
    capture = g.capture_times(gps_delay_s)[use]
    e, n, u = origin.to_enu(g.latitude_deg[use], g.longitude_deg[use], g.altitude_m[use])
    return capture, np.column_stack([e, n, u])


def align(ref: ReferenceTrack, log: FlightLog, origin, gps_delay_s: float) -> Track:
    """The reference in the replay's frame (module docstring)."""
    fix_t, fix_p = gps_in_frame(log, origin, gps_delay_s)
    flagged = bool(ref.position_valid.any())
    valid = ref.position_valid if flagged else np.all(np.isfinite(ref.position_world), axis=1)
    p = np.where(valid[:, None], ref.position_world, np.nan)
    v = np.where(ref.velocity_valid[:, None] if ref.velocity_valid.any() else valid[:, None], ref.velocity_world,
                 np.nan)
    alignment = []
    for frame in np.unique(ref.frame):
        rows = ref.frame == frame
        sel = rows & valid
        if not sel.any():
            p[rows] = np.nan
            continue
        begin = max(float(ref.time_s[sel][0]), float(fix_t[0]) if fix_t.size else math.inf)
        end = min(begin + ALIGN_SPAN_S, float(ref.time_s[sel][-1]))
        pick = (fix_t >= begin) & (fix_t <= end)
        if not pick.any():
            p[rows] = np.nan
            alignment.append({"frame": int(frame), "time_s": begin, "offset_m": None,
                              "note": "no GPS fix while this reference frame was valid: not compared"})
            continue
        at = sample(ref.time_s[sel], p[sel], ref.segment[sel], fix_t[pick])
        ok = np.all(np.isfinite(at), axis=1)
        offset = np.mean(at[ok] - fix_p[pick][ok], axis=0) if ok.any() else np.full(3, np.nan)
        p[rows] -= offset
        entry = {"frame": int(frame), "time_s": begin, "offset_m": offset.tolist(), "fixes": int(ok.sum()),
                 "note": "" if flagged else f"{ref.name} never flagged its position valid: aligned and compared on "
                                            "its unflagged output"}
        published = ref.origins.get(int(frame))
        if published is not None:  # the offset its published origin implies: minus that origin in the replay frame
            entry["published_origin"] = list(published)
            entry["published_origin_offset_m"] = [-float(x) for x in origin.to_enu(*published)]
        alignment.append(entry)
    return Track(ref.name, ref.time_s, p, v, ref.segment, ref.attitude_time_s, ref.attitude, alignment)


def _stats(d: np.ndarray, scale: float = 1.0) -> dict:
    ok = np.all(np.isfinite(d), axis=1)
    if not ok.any():
        return {"samples": 0, "rms": None, "max": None, "rms_axes": None}
    d = d[ok] * scale
    norm = np.linalg.norm(d, axis=1)
    return {"samples": int(ok.sum()), "rms": float(np.sqrt(np.mean(norm ** 2))), "max": float(norm.max()),
            "rms_axes": np.sqrt(np.mean(d ** 2, axis=0)).tolist()}


def differences(candidate: Track, gold: Track, window) -> dict:
    """``{"position_m", "velocity_m_s", "attitude_deg"}`` statistics of ``candidate - gold`` over ``window``
    (module docstring); ``series`` holds the per-sample differences for the plots."""
    t0, t1 = window
    in_w = (gold.time_s >= t0) & (gold.time_s <= t1)
    t = gold.time_s[in_w]
    out, series = {}, {}
    for key, attr in (("position_m", "position_world"), ("velocity_m_s", "velocity_world")):
        g = getattr(gold, attr)[in_w]
        c = sample(candidate.time_s, getattr(candidate, attr), candidate.segment, t)
        d = c - g
        out[key] = _stats(d)
        series[key] = (t, d)
    ta_in = (gold.attitude_time_s >= t0) & (gold.attitude_time_s <= t1)
    ta = gold.attitude_time_s[ta_in]
    qc = frames.interpolate_attitude(candidate.attitude_time_s, candidate.attitude, ta)
    qg = gold.attitude[ta_in]
    angle = np.degrees(frames.angle_between(qg, qc))
    euler = frames.euler_b321(qc) - frames.euler_b321(qg)
    euler = np.degrees((euler + np.pi) % (2.0 * np.pi) - np.pi)
    ok = np.isfinite(angle)
    out["attitude_deg"] = ({"samples": int(ok.sum()), "rms": float(np.sqrt(np.mean(angle[ok] ** 2))),
                            "max": float(angle[ok].max()), "rms_axes": np.sqrt(np.mean(euler[ok] ** 2, axis=0)).tolist()}
                           if ok.any() else {"samples": 0, "rms": None, "max": None, "rms_axes": None})
    series["attitude_deg"] = (ta, euler)
    out["series"] = series
    return out


def gps_residuals(track: Track, capture_s, fix_position) -> tuple:
    """``(capture_s, fix - track)`` at the fixes' capture times (NaN outside the track)."""
    at = sample(track.time_s, track.position_world, track.segment, capture_s)
    return np.asarray(capture_s), np.asarray(fix_position) - at


def airborne_window(log: FlightLog, reference: Track | None) -> tuple[float, float]:
    """The first airborne interval of the land detector, cut to where ``reference`` has valid positions;
    ValueError when the log has none."""
    if not log.airborne_s:
        raise ValueError(f"{log.source}: the log has no airborne interval (land detector); give --window T0:T1")
    t0, t1 = log.airborne_s[0]
    if reference is not None:
        valid = np.all(np.isfinite(reference.position_world), axis=1)
        if valid.any():
            t0, t1 = max(t0, float(reference.time_s[valid][0])), min(t1, float(reference.time_s[valid][-1]))
    if not t0 < t1:
        raise ValueError(f"{log.source}: {reference.name} has no valid position while airborne "
                         f"({log.airborne_s[0][0]:g} to {log.airborne_s[0][1]:g} s); give --window T0:T1")
    return float(t0), float(t1)
