"""Feed a flight log through one of the project's estimators: the records, the clock, the per-fix outcomes.

The IMU samples are presented one per estimator tick, in log time, with their irregular
intervals as they are (the estimators integrate ``t_k - t_{k-1}``). A GPS fix is handed over on
the first IMU tick at or after its *arrival* (the estimator cannot know it earlier) with its
capture time (:meth:`~qualification.replay.flight_log.GpsSeries.capture_times`: the exact one when the
log has it, else ``stamp - gps_delay`` with PX4's ``timestamp_sample`` or the arrival time as the stamp). Its position is the fix projected through the
:class:`~geometry.geodesy.GeodeticOrigin` at the first 3-D fix, its covariances the receiver's
accuracies squared (``diag(eph^2, eph^2, epv^2)``, ``s^2 I``). Fixes that are not 3-D are never
given to the filter (they are counted).

With a GPS delay the backend runs inside :class:`~estimators.fixed_lag.FixedLagEstimator`: a fix is
fused at its capture tick and the prediction replayed to the present. Without one (``gps_delay_s``
0) the bare backend fuses each fix on its arrival tick: the uncompensated baseline.

Each fix ends with one outcome (:class:`FixOutcome`): fused (wholly or one part), used to
initialise the filter, rejected (the correction code, its NIS against the gate and the row of the
largest normalised residual say why), refused by the fixed-lag window, or never presented (not
3-D, before the start, superseded by a later fix within one IMU interval).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from estimators.backends import BACKENDS
from estimators.fixed_lag import FixedLagEstimator
from estimators.records import GpsRecord, ImuRecord, Source
from estimators.status import Outcome
from geometry.geodesy import GeodeticOrigin
from systems import avionics

from . import tuning
from .flight_log import FlightLog
from .progress import Progress

HORIZON_JITTER_MARGIN_S = 0.05
"""The fixed-lag window covers the GPS delay plus this margin plus one IMU period (at least 0.2 s)."""
MINIMUM_HORIZON_S = 0.2
_GPS = int(Source.GPS) - 1
_RESIDUAL_ROWS = ("east position", "north position", "up position", "east velocity", "north velocity", "up velocity")
_SLICES = {name: avionics.NAVIGATION_ESTIMATE.slice(name)
           for name in ("timestamp_s", "valid", "position_world", "velocity_world", "attitude")}


@dataclass(frozen=True)
class FixOutcome:
    """What became of one GPS fix: ``status`` is ``accepted``, ``partial``, ``initialised``, ``rejected``,
    ``refused`` or ``not presented``; ``reason`` explains anything but a plain acceptance."""

    index: int
    arrival_s: float
    capture_s: float
    status: str
    reason: str = ""
    nis: float = math.nan
    rows: int = 0
    gate: float = math.nan
    largest_sigma: float = math.nan

    def as_dict(self) -> dict:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class Run:
    """One estimator's replay: the track (IMU ticks once initialised) and the fix outcomes (:meth:`counts`: a
    fix is *used* when it was fused whole or started the filter; a partial one is not)."""

    name: str
    backend: str
    gps_delay_s: float
    fusion_horizon_s: float | None
    time_s: np.ndarray
    position_world: np.ndarray
    velocity_world: np.ndarray
    attitude: np.ndarray
    fixes: tuple
    origin: GeodeticOrigin
    start_s: float
    config_notes: dict
    wall_s: float

    def counts(self) -> dict:
        out = {}
        for f in self.fixes:
            out[f.status] = out.get(f.status, 0) + 1
        presented = sum(v for k, v in out.items() if k != "not presented")
        used = sum(out.get(k, 0) for k in ("accepted", "initialised"))  # a partial fix lost its position: not used
        return {"by_status": out, "presented": presented, "used": used,
                "used_fraction": used / presented if presented else math.nan}


def first_fix(log: FlightLog) -> int:
    """Index of the first usable 3-D fix; ValueError when the log has none."""
    usable = np.flatnonzero(log.gps.usable)
    if usable.size == 0:
        raise ValueError(f"{log.source}: no 3-D GPS fix with finite position and accuracies (fix_type >= 3); "
                         "nothing to replay")
    return int(usable[0])


def origin_of(log: FlightLog) -> GeodeticOrigin:
    """The local ENU origin of a replay: the first 3-D fix."""
    k = first_fix(log)
    g = log.gps
    return GeodeticOrigin(lat_deg=float(g.latitude_deg[k]), lon_deg=float(g.longitude_deg[k]),
                          alt_m=float(g.altitude_m[k]))


def fusion_horizon(gps_delay_s: float, period_s: float, fixed_lag_s: float | None) -> float:
    """The fixed-lag window: ``fixed_lag_s``, or the smallest that covers the delay (at least 0.2 s)."""
    if fixed_lag_s is not None:
        return fixed_lag_s
    return max(MINIMUM_HORIZON_S, gps_delay_s + HORIZON_JITTER_MARGIN_S + 2.0 * period_s)


def make_estimator(backend: str, config, gps_delay_s: float, horizon_s: float | None, on_final=None):
    """The backend (``eskf``/``ukf``), wrapped in the fixed-lag window when ``gps_delay_s > 0``."""
    if backend not in BACKENDS:
        raise ValueError(f"estimator must be one of {sorted(BACKENDS)}, got {backend!r}")
    est = BACKENDS[backend](config)
    if gps_delay_s <= 0.0:
        return est
    return FixedLagEstimator(est, fusion_horizon_s=horizon_s, maximum_source_delay_s=gps_delay_s,
                             horizon_jitter_margin_s=HORIZON_JITTER_MARGIN_S, on_final=on_final)


def _explain(status) -> tuple[str, str]:
    """``(status, reason)`` of the tick that attempted a GPS correction."""
    outcome = Outcome(status.correction_outcome)
    pos, vel = status.gps_position_correction_accepted, status.gps_velocity_correction_accepted
    nis, rows = status.normalized_innovation_squared, status.correction_dimension
    gate = status.last_gate_limits[_GPS]
    sigma = status.largest_normalized_residuals[_GPS]
    row = status.largest_residual_rows[_GPS]
    where = _RESIDUAL_ROWS[row] if rows == 6 and 0 <= row < 6 else f"row {row}"
    if outcome == Outcome.ACCEPTED:
        return "accepted", ""
    why = {Outcome.REJECTED_GATE: f"innovation gate: NIS {nis:.3g} > {gate:.3g} ({rows} rows), largest residual "
                                  f"{sigma:.2f} sigma in the {where}",
           Outcome.REJECTED_NON_FINITE: "non-finite residual",
           Outcome.REJECTED_FACTORIZATION: "innovation covariance not positive definite",
           Outcome.REJECTED_COVARIANCE: "measurement covariance unusable"}.get(outcome, outcome.name)
    if pos or vel:
        return "partial", f"joint correction refused ({why}); the {'position' if pos else 'velocity'} alone was fused"
    return "rejected", why


def replay(log: FlightLog, backend: str, gps_delay_s: float, fixed_lag_s: float | None = None,
           initial_yaw_rad: float | None = None, name: str | None = None, progress: bool = True) -> Run:
    """Replay ``log`` through ``backend`` (module docstring) and return the :class:`Run`."""
    g = log.gps
    k0 = first_fix(log)
    origin = origin_of(log)
    delay = float(gps_delay_s)
    capture = g.capture_times(delay)
    start = float(capture[k0])
    attitude = tuning.seed(log, start, initial_yaw_rad)
    config, notes = tuning.configuration(log, k0, attitude)
    T = config.sample_period_s
    horizon = fusion_horizon(delay, T, fixed_lag_s) if delay > 0 else None
    finals = {}
    est = make_estimator(backend, config, delay, horizon, on_final=lambda k, e, s: finals.__setitem__(k, s))
    e, n, u = origin.to_enu(g.latitude_deg, g.longitude_deg, g.altitude_m)
    position = np.column_stack([e, n, u])
    usable = g.usable

    imu = log.imu
    first = int(np.searchsorted(imu.time_s, start - (horizon or 0.0) - T, side="left"))
    first = max(0, first - 1)
    times = imu.time_s[first:]
    # the tick each fix is handed over on: the first IMU sample at or after its arrival
    hand_tick = np.searchsorted(times, g.time_s - 1e-9, side="left")
    outcomes = {}
    by_tick = {}
    for i in range(len(g)):
        if not usable[i]:
            outcomes[i] = FixOutcome(i, float(g.time_s[i]), float(capture[i]), "not presented",
                                     f"fix type {int(g.fix_type[i])}, not a usable 3-D fix")
        elif i < k0 or hand_tick[i] >= times.size:
            outcomes[i] = FixOutcome(i, float(g.time_s[i]), float(capture[i]), "not presented",
                                     "outside the IMU samples of the replay")
        else:
            if hand_tick[i] in by_tick:
                j = by_tick[hand_tick[i]]
                outcomes[j] = FixOutcome(j, float(g.time_s[j]), float(capture[j]), "not presented",
                                         "superseded by a later fix within one IMU interval")
            by_tick[int(hand_tick[i])] = i
    # the tick each fix is fused on (its capture tick; the hand-over tick without a delay)
    fuse_tick = {}
    for tick, i in sorted(by_tick.items()):
        k = int(np.searchsorted(times, capture[i] - 1e-9, side="left")) if delay > 0 else tick
        fuse_tick.setdefault(k, []).append(i)

    w, f = imu.angular_velocity_body[first:], imu.specific_force_body[first:]
    cov_p = np.zeros((len(g), 3, 3))
    cov_p[:, 0, 0] = cov_p[:, 1, 1] = g.horizontal_accuracy_m ** 2
    cov_p[:, 2, 2] = g.vertical_accuracy_m ** 2
    sacc = np.where(np.isfinite(g.speed_accuracy_m_s), g.speed_accuracy_m_s, 1.0)
    no_gps = GpsRecord()
    held = no_gps
    n_ticks = times.size
    track = np.full((n_ticks, 14), np.nan)
    label = name or backend
    bar = Progress(label, n_ticks, enabled=progress)
    wall = time.perf_counter()
    for k in range(n_ticks):
        i = by_tick.get(k)
        if i is not None:  # a new fix: fresh on this tick, then held (not fresh) until the next one
            gps = GpsRecord(float(capture[i]), True, True, True, bool(g.velocity_valid[i]),
                            position_world=position[i], velocity_world=g.velocity_world[i],
                            position_covariance_world=cov_p[i], velocity_covariance_world=np.eye(3) * sacc[i] ** 2)
            held = dataclasses.replace(gps, fresh=False)
        else:
            gps = held
        imu_record = ImuRecord(float(times[k]), True, True, angular_velocity_body=w[k], specific_force_body=f[k])
        late = est.fixed_lag_status.aiding_refused_late_count if delay > 0 else 0
        status = est.step(False, imu_record, gps=gps)
        if i is not None and delay > 0 and est.fixed_lag_status.aiding_refused_late_count > late:
            outcomes[i] = FixOutcome(i, float(g.time_s[i]), float(capture[i]), "refused",
                                     f"capture time {capture[i]:.3f} s is older than the fixed-lag window "
                                     f"({horizon:g} s)")
        if delay <= 0 and k in fuse_tick:
            finals[k] = status
        if status.initialized:
            x = est.estimate()
            track[k, 0] = x[_SLICES["timestamp_s"]][0]
            track[k, 1:4] = x[_SLICES["position_world"]]
            track[k, 4:7] = x[_SLICES["velocity_world"]]
            track[k, 7:11] = x[_SLICES["attitude"]]
            track[k, 11] = x[_SLICES["valid"]][0]
        bar.update(k + 1, float(times[k]))
    if delay > 0:  # a reset tick emits every entry still in the window as final
        est.step(True, ImuRecord(float(times[-1]) + T, True, True, angular_velocity_body=w[-1],
                                 specific_force_body=f[-1]), gps=no_gps)
    bar.close()
    wall = time.perf_counter() - wall
    for tick, candidates in fuse_tick.items():
        attached = [i for i in candidates if i not in outcomes]  # not refused as late
        if not attached:
            continue
        i = max(attached, key=lambda j: capture[j])  # of two captures in one IMU interval the later is kept
        for j in attached:
            if j != i:
                outcomes[j] = FixOutcome(j, float(g.time_s[j]), float(capture[j]), "refused",
                                         "superseded by a later fix captured within the same IMU interval")
        status = finals.get(tick)
        fix = (i, float(g.time_s[i]), float(capture[i]))
        if status is None:
            outcomes[i] = FixOutcome(*fix, "rejected", "no final estimator status for its tick")
        elif status.correction_source == int(Source.GPS):
            kind, reason = _explain(status)
            outcomes[i] = FixOutcome(*fix, kind, reason, status.normalized_innovation_squared,
                                     status.correction_dimension, status.last_gate_limits[_GPS],
                                     status.largest_normalized_residuals[_GPS])
        elif status.initialized and status.accepted_counts[0] <= 1:
            outcomes[i] = FixOutcome(*fix, "initialised", "started the filter (position and velocity)")
        else:
            outcomes[i] = FixOutcome(*fix, "rejected", "no correction attempted on its tick (estimator not "
                                     f"initialised: {not status.initialized})")
    good = np.isfinite(track[:, 0]) & (track[:, 11] > 0.5)
    rows = track[good]
    keep = np.concatenate([[True], np.diff(rows[:, 0]) > 0]) if rows.size else np.zeros(0, bool)
    rows = rows[keep]
    notes["fixed_lag"] = ({"fusion_horizon_s": horizon, "maximum_source_delay_s": delay,
                           "horizon_jitter_margin_s": HORIZON_JITTER_MARGIN_S} if delay > 0 else None)
    return Run(label, backend, delay, horizon, rows[:, 0], rows[:, 1:4], rows[:, 4:7], rows[:, 7:11],
               tuple(outcomes[i] for i in sorted(outcomes)), origin, start, notes, wall)
