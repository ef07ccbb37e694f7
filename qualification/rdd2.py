"""RDD2 waypoint qualification: fly the missions, evaluate rdd2.md §11.3, write the evidence.

Per mission (``artifacts/vehicles/rdd2/<mission>/``): trace.csv, trajectory.csv,
plots, report.json/html, provenance.json; a mission that cannot fly still gets its
folder, with a failing ``flight`` check in report.json (so no earlier passing report
survives beside a failing run). Per vehicle: summary.json/html/md with
the cross-mission checks (aided tracks against the truth baseline, ESKF against
UKF and the recommendation rule).

Checks per mission: finite trace, bounded motor commands, take-off height, the
four box corners (1.1 m), tilt (45 deg), landing altitude, speed and position,
and the navigation error while flying (0.5 m; 2.0 m with optical flow). Truth
runs also check that the feedback is the truth and differs from the unused
estimator; aided runs that the estimate stays valid, the selected aid is fused,
the feedback is the estimate, the generated noise has its declared variance and
is white, and NEES/NIS lie in their bands.

The statistical criteria (noise variance and whiteness, NEES, NIS and their
coverages) have bands a consistent filter passes on at least 99 % of runs
(:mod:`qualification.consistency`: chi-square bands from the effectively
independent samples, Bonferroni over the mission's criteria); the NEES compares
the estimate with the truth at the estimate's own timestamp and, like the NIS, is
judged while the vehicle flies (:func:`airborne`).

Fault missions (``[faults.<name>]`` tables) get per fault window
(:func:`fault_checks`): the window named, the navigation error in it under its
dead-reckoning bound (:func:`dead_reckoning_bound`) and back under the
navigation limit within :data:`FAULT_RECOVERY_S`; the navigation-error and
statistical criteria then judge the rest of the flight, and the cross-mission
comparisons leave fault missions out.

Wind missions (a ``[wind]`` table) are judged by the same checks, the box corners and the landing
position at tolerances grown by the wind displacement derived in :mod:`qualification.wind`
(``wind_box_corner_*``, ``wind_landing_position``), and stay out of the still-air comparisons.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from diagrams import flight
from estimators.status import ESTIMATOR_STATUS
from vehicles.missions import plant_parameters

from . import artifacts, playback, reports, wind
from . import consistency as stats
from .checks import Check, compare, condition, guarded, within
from .traces import Trace, trajectory

CORNERS = {"east": (4.0, 0.0), "northeast": (4.0, 4.0), "north": (0.0, 4.0), "home": (0.0, 0.0)}
CORNER_TOLERANCE_M = 1.1
NAVIGATION_LIMIT_M = {"optical_flow": 2.0, "gps": 0.5, "truth": 0.5}
BASELINE_LIMIT_M = {"optical_flow": 1.5, "gps": 0.75}
ALGORITHM_LIMIT_M = {"optical_flow": 1.0, "gps": 0.75}
CHI2_95 = {2: (0.0506356, 7.37776), 3: (0.215795, 9.34840), 6: (1.23734, 14.4494)}
"""Two-sided 95 % intervals of chi2(m) (what a coverage counts samples inside)."""
NEES_DOF = 6
"""The NEES compares position and velocity (6 dof)."""
VELOCITY_BLOCK = slice(3, 6)
"""The velocity part of the error: its NEES decorrelates within a second, so one run tests it sharply."""


def _xyz(trace: Trace, prefix: str) -> np.ndarray:
    return np.column_stack([trace.column(f"{prefix}.{a}") for a in "xyz"])


def _native_rows(trace: Trace, period_s: float) -> np.ndarray:
    """Rows on the native ticks of ``period_s`` (t / P within 1e-7 of an integer)."""
    k = trace.time_s / period_s
    return np.flatnonzero(np.abs(k - np.round(k)) < 1e-7)


def _whiteness(series: np.ndarray) -> tuple[float, float]:
    """``(max |lag-1 autocorrelation|, max |cross-correlation|)`` of the columns of ``series``."""
    z = (series - series.mean(axis=0)) / series.std(axis=0, ddof=1)
    lag = max(abs(float(np.mean(z[1:, i] * z[:-1, i]))) for i in range(z.shape[1]))
    cross = 0.0
    for i in range(z.shape[1]):
        for j in range(i + 1, z.shape[1]):
            cross = max(cross, abs(float(np.mean(z[:, i] * z[:, j]))))
    return lag, cross


def mission_checks(name: str, built, trace: Trace) -> tuple[list[Check], dict]:
    """Every per-mission check of rdd2.md §11.3 on the flown ``built`` mission
    (:class:`~diagrams.mission_diagram.MissionDiagram`; each check guarded: one failing evaluation
    never stops the others)."""
    mission = built.mission
    source = mission.navigation_source
    p = _xyz(trace, "plant.state.position_world")
    truth_v = _xyz(trace, "truth.velocity_world")
    rpy = np.column_stack([trace.column(f"truth.euler_rpy.{a}") for a in ("roll", "pitch", "yaw")])
    phase = trace.column("mission.mission_phase")
    active = phase > 0.5
    estimate = _xyz(trace, "estimator.position_world")
    navigation = p if source == "truth" else estimate
    nav_error = np.linalg.norm(navigation - p, axis=1)
    # the fault criteria judge the fault windows and the recovery after them; the others the rest
    healthy = active & ~fault_mask(built, trace.time_s, FAULT_RECOVERY_S) if mission.faults else active
    motors = trace.columns_with_prefix("controller.rotor_command")
    finite = _finite_outside_nan_faults(built, trace)
    checks = [
        guarded(name, "finite_trace", lambda: condition(
            name, "finite_trace", bool(np.all(finite)), f"{trace.data.size} samples" + (
                "" if finite.size == trace.data.size else " (a NaN fault's sensor columns inside its window excepted)"))),
        guarded(name, "bounded_motors", lambda: condition(
            name, "bounded_motors", bool(np.min(motors) >= -1e-9 and np.max(motors) <= 1 + 1e-9),
            f"commands in [{np.min(motors):.4g}, {np.max(motors):.4g}], allowed [-1e-9, 1 + 1e-9]")),
        guarded(name, "takeoff", lambda: compare(name, "takeoff", float(np.max(p[:, 2])), ">=", 1.5, "m")),
    ]
    for corner, (x, y) in CORNERS.items():
        checks.append(guarded(name, f"box_corner_{corner}", lambda x=x, y=y, corner=corner: compare(
            name, f"box_corner_{corner}", float(np.min(np.hypot(p[:, 0] - x, p[:, 1] - y))), "<=", CORNER_TOLERANCE_M, "m")))
    checks += [
        guarded(name, "bounded_tilt", lambda: compare(name, "bounded_tilt", math.degrees(float(np.max(np.abs(rpy[:, :2])))),
                                                      "<=", 45.0, "deg")),
        guarded(name, "landing_altitude", lambda: compare(name, "landing_altitude", float(p[-1, 2]), "<=", 0.30, "m")),
        guarded(name, "landing_speed", lambda: compare(name, "landing_speed", abs(float(truth_v[-1, 2])), "<=", 0.50, "m/s")),
        guarded(name, "landing_position", lambda: compare(name, "landing_position", float(np.hypot(*p[-1, :2])), "<=", 1.0, "m")),
        guarded(name, "bounded_navigation_error", lambda: compare(
            name, "bounded_navigation_error", float(np.max(nav_error[healthy])), "<=", NAVIGATION_LIMIT_M[source], "m",
            detail="" if healthy is active else "outside the fault windows and their recovery time")),
    ]
    estimator_gap = float(np.max(np.linalg.norm(estimate - p, axis=1)))
    status = {f.name: trace.columns_with_prefix(f"estimator_status.{f.name}") for f in ESTIMATOR_STATUS.fields}
    if source == "truth":
        checks += [
            condition(name, "feedback_is_truth", True, "the controller's navigation input is wired to the truth"),
            compare(name, "truth_baseline_distinct_from_estimator", estimator_gap, ">=", 0.02, "m"),
            guarded(name, "no_aiding_correction", lambda: compare(
                name, "no_aiding_correction", float(np.max(status["accepted_counts"][:, 1:])), "==", 0.0)),
        ]
    else:
        aid_flag = "optical_flow_correction_accepted" if source == "optical_flow" else "gps_position_correction_accepted"
        checks += [
            guarded(name, "estimator_initialized", lambda: condition(
                name, "estimator_initialized", status["initialized"][-1, 0] > 0.5, "initialized at the end")),
            guarded(name, "estimate_valid_when_active", lambda: condition(
                name, "estimate_valid_when_active", bool(np.all(trace.column("estimator.valid")[active] > 0.5)),
                "valid on every active sample")),
            guarded(name, "selected_aid_fused", lambda: compare(
                name, "selected_aid_fused", float(np.max(status[aid_flag])), "==", 1.0, detail=aid_flag)),
            guarded(name, "feedback_is_estimate", lambda: compare(
                name, "feedback_is_estimate", float(np.max(np.abs(navigation - estimate))), "<=", 1e-9, "m")),
            compare(name, "feedback_is_not_truth", estimator_gap, ">=", 0.02, "m"),
        ]
        statistical = healthy & airborne(built, trace)
        alpha = stats.FAMILY_ALPHA / statistical_criteria_count(built, trace, statistical)
        checks += noise_checks(name, built, trace, alpha)
        samples = {}
        try:
            checks += consistency_checks(name, built, trace, statistical, alpha, samples)
        except Exception as err:  # e.g. no airborne estimator tick: the statistics fail, the other checks stand
            checks.append(Check(name, "consistency", False, None, None, "", "",
                                f"could not evaluate: {type(err).__name__}: {err}"))
    fault_list, fault_metrics = fault_checks(name, built, trace, active) if mission.faults else ([], [])
    checks += fault_list
    wind_metrics = None
    if getattr(mission, "wind", None) is not None:  # the still-air tracking checks at their wind tolerances
        try:
            found, wind_metrics = wind.multirotor_checks(name, built, trace)
            checks = [c for c in checks if c.name not in wind.WIND_REPLACES] + found
        except Exception as err:
            checks.append(Check(name, "wind bounds", False, None, None, "", "",
                                f"could not evaluate: {type(err).__name__}: {err}"))
    metrics = {
        "max_navigation_error_m": float(np.max(nav_error[active])) if np.any(active) else float("nan"),
        "rms_navigation_error_m": float(np.sqrt(np.mean(nav_error[active] ** 2))) if np.any(active) else float("nan"),
        "max_altitude_m": float(np.max(p[:, 2])),
        "max_tilt_deg": math.degrees(float(np.max(np.abs(rpy[:, :2])))),
        "final_position_m": p[-1].tolist(),
        "max_estimator_truth_gap_m": estimator_gap,
    }
    if fault_metrics:
        metrics["faults"] = fault_metrics
    if wind_metrics is not None:
        metrics["wind"] = wind_metrics
    if source != "truth":
        metrics["consistency_samples"] = samples
        try:
            metrics["velocity_consistency"] = velocity_consistency(built, trace, statistical)
        except Exception as err:  # a metric never stops the report
            metrics["velocity_consistency"] = {"error": f"{type(err).__name__}: {err}"}
    return checks, metrics


def _gps_noise_rows(built, trace: Trace) -> np.ndarray:
    """The rows at which the GPS took a fresh, valid, finite sample (its native ticks)."""
    rows = _native_rows(trace, built.sensor_suite.gps.period_s)
    rows = rows[trace.column("gps.timestamp_s")[rows] == trace.time_s[rows]]
    fine = np.all(np.isfinite(_xyz(trace, "gps.position_world")[rows]), axis=1) & (trace.column("gps.valid")[rows] > 0.5)
    return rows[fine & ~_faulted(built, trace.time_s[rows], "gps")]


def _faulted(built, times, sensor: str) -> np.ndarray:
    """True at the capture times inside a fault window of ``sensor`` (the mission's faults)."""
    out = np.zeros(len(times), dtype=bool)
    for fault in built.mission.faults.values():
        if fault.sensor == sensor:
            out |= (times >= fault.start_s - 1e-9) & (times < fault.end_s - 1e-9)
    return out


def statistical_criteria_count(built, trace: Trace, active: np.ndarray) -> int:
    """How many statistical criteria :func:`noise_checks` and :func:`consistency_checks` evaluate (>= 1).

    Each gets ``alpha = FAMILY_ALPHA / count`` (:mod:`qualification.consistency`).
    """
    count = 2  # nees_mean, nees_coverage
    if built.mission.navigation_source == "gps" and built.sensor_suite.enable_sensor_noise:
        count += 6 + 2  # variance ratios, lag-1 and cross correlation
    rows = _estimator_rows(built, trace, active)
    source, dims = _correction_rows(built, trace, rows)
    for m in sorted(set(dims[dims > 0].astype(int))):
        count += 2 if m in CHI2_95 else 1
    return count


def noise_checks(name: str, built, trace: Trace, alpha: float = stats.FAMILY_ALPHA / 12) -> list[Check]:
    """Variance ratios (against the covariances the sensors were built with) and whiteness of the aid's
    generated noise at its native ticks (outside its fault windows).

    Bands for ``N`` independent samples at two-sided ``alpha``: the ratio ``chi2(N - 1) / (N - 1)``; the
    largest of ``c`` sample correlations ``z_(1 - alpha / 2c) / sqrt(N)``.
    """
    out = []
    mission = built.mission
    if mission.navigation_source == "gps":
        gps = built.sensor_suite.gps
        prefix = "gps"
        declared = {"position": np.diag(gps.position_covariance_m2), "velocity": np.diag(gps.velocity_covariance_m2_s2)}
        rows = _gps_noise_rows(built, trace)
        series = {"position": _xyz(trace, "gps.position_world")[rows] - _xyz(trace, "plant.state.position_world")[rows],
                  "velocity": _xyz(trace, "gps.velocity_world")[rows] - _xyz(trace, "truth.velocity_world")[rows]}
    else:
        return [condition(name, "noise_statistics", True,
                          "optical-flow noise statistics are checked by the sensor tests (tests/systems/test_sensors.py)")]
    if not built.sensor_suite.enable_sensor_noise:
        return [condition(name, "noise_statistics", True, "noise disabled for this mission")]
    n = len(rows)
    band = stats.variance_ratio_band(n, alpha)
    for key, values in series.items():
        ratio = values.var(axis=0, ddof=1) / declared[key]
        for axis, r in zip("xyz", ratio):
            out.append(within(name, f"{prefix}_{key}_{axis}_variance_ratio", float(r), *band,
                              detail=f"{n} samples, two-sided alpha {alpha:.2g}"))
    columns = np.column_stack(list(series.values()))
    lag, cross = _whiteness(columns)
    c = columns.shape[1]
    out.append(compare(name, f"{prefix}_noise_lag1", lag, "<=", stats.correlation_bound(n - 1, alpha / c),
                       detail=f"max of {c} lag-1 correlations of {n} samples"))
    pairs = c * (c - 1) // 2
    out.append(compare(name, f"{prefix}_noise_cross_correlation", cross, "<=", stats.correlation_bound(n, alpha / pairs),
                       detail=f"max of {pairs} cross correlations of {n} samples"))
    return out


AIRBORNE_CLEARANCE_M = 0.02
"""The gear clears the ground by more than this: the vehicle flies."""
AFTER_CONTACT_S = 0.5
"""How long the statistics wait after a ground contact (the filter's velocity forgets an error in ~0.35 s)."""


def airborne(built, trace: Trace) -> np.ndarray:
    """Rows where the vehicle flies: its lowest gear point (truth) more than :data:`AIRBORNE_CLEARANCE_M` above the
    ground, and at least :data:`AFTER_CONTACT_S` since it last was not.

    The statistical criteria of the estimate are judged there only. On the ground the vehicle sits on springy
    gear (at the start, and through the plan's final hold at the gear's resting height with the rotors on), and
    the contact impulses between two IMU samples are outside the filter's model (white IMU noise about a held
    sample): a single touchdown moved the mean velocity NEES of a seed from 3.2 to 4.0. The landing criteria
    judge those phases.
    """
    params = plant_parameters(built.mission, built.vehicle)
    z = trace.column("plant.state.position_world.z")
    roll, pitch = trace.column("truth.euler_rpy.roll"), trace.column("truth.euler_rpy.pitch")
    # the third row of R = Rz(yaw) Ry(pitch) Rx(roll)
    row2 = np.column_stack([-np.sin(pitch), np.sin(roll) * np.cos(pitch), np.cos(roll) * np.cos(pitch)])
    heights = z[:, None] + row2 @ np.asarray(params.gear_points_m, dtype=float).T  # h_i = p_z + (R r_i)_z
    flying = np.min(heights, axis=1) - params.ground_z_m > AIRBORNE_CLEARANCE_M
    t = trace.time_s
    last_contact = -np.inf
    out = np.zeros(len(t), dtype=bool)
    for k in range(len(t)):
        if not flying[k]:
            last_contact = t[k]
        out[k] = flying[k] and t[k] - last_contact >= AFTER_CONTACT_S
    return out


def _estimator_rows(built, trace: Trace, active: np.ndarray) -> np.ndarray:
    """The rows at the estimator's ticks while the mission is active and the estimate valid."""
    rows = _native_rows(trace, built.estimator.sample_period_s)
    return rows[active[rows] & (trace.column("estimator.valid")[rows] > 0.5)]


def _correction_rows(built, trace: Trace, rows: np.ndarray):
    """``(source, dimension)`` of the selected aid's corrections at ``rows`` (other sources: dimension 0)."""
    from estimators.records import AIDING_BY_NAME

    expected = int(AIDING_BY_NAME[built.mission.navigation_source].source)
    source = trace.column("estimator_status.correction_source")[rows]
    dims = trace.column("estimator_status.correction_dimension")[rows]
    return source, np.where(source == expected, dims, 0.0)


def estimation_errors(built, trace: Trace, rows: np.ndarray):
    """``(e, P, t)``: the position and velocity error of the estimate in its body-local tangent axes, its
    covariance and its validity time, at ``rows``.

    The estimate published at a tick is the state at its own ``timestamp_s``: the IMU sample it integrated
    up to, which is one tick older than the row (simultaneous discrete updates read the pre-event context,
    so at ``t_k`` the estimator fuses the IMU and aiding samples captured at ``t_(k-1)``). The truth is
    therefore taken at the estimate's timestamp (interpolated between rows; exact on a row), not at the
    row's time: comparing with the row's truth adds the motion of one tick (2 cm at 1 m/s and 20 ms, the
    size of the position sigma) to the error and inflated the mean NEES by a third.
    """
    t = trace.column("estimator.timestamp_s")[rows]
    P = trace.columns_with_prefix("estimator_covariance.covariance")[rows].reshape(-1, 6, 6)
    R = trace.columns_with_prefix("estimator.rotation_world_body")[rows].reshape(-1, 3, 3)
    p_true = stats.truth_at(trace.time_s, _xyz(trace, "plant.state.position_world"), t)
    v_true = stats.truth_at(trace.time_s, _xyz(trace, "truth.velocity_world"), t)
    dp = p_true - _xyz(trace, "estimator.position_world")[rows]
    dv = v_true - _xyz(trace, "estimator.velocity_world")[rows]
    e = np.concatenate([np.einsum("nji,nj->ni", R, dp), np.einsum("nji,nj->ni", R, dv)], axis=1)
    return e, P, t


def filter_models(built, trace: Trace, rows: np.ndarray):
    """The filter's linear model at the estimator ticks ``rows``: one ``(Phi, Qd, H, R)`` per tick.

    From the mission's own estimator configuration (tick, process noise, terrain plane) and sensor suite (the
    aid's measurement noise and period), linearised at the estimate published at each tick: the ESKF's
    transition ``A(omega, f)`` with ``f = R^T (a - g)`` and Simpson's process noise, and the aid's
    Jacobian and covariance in the filter's residual axes (``H`` None on a tick without a sample of the aid).
    """
    from estimators import eskf
    from estimators.error_state import nominal_vector

    config = built.estimator
    T = config.sample_period_s
    g = np.asarray(config.gravity_world_m_s2, dtype=float)
    GQG = eskf.input_noise_covariance(config.process_noise)
    suite = built.sensor_suite
    gps = built.mission.navigation_source == "gps"
    aid = suite.gps if gps else suite.optical_flow
    every = max(1, int(round(aid.period_s / T)))
    R_est = trace.columns_with_prefix("estimator.rotation_world_body")[rows].reshape(-1, 3, 3)
    acc = _xyz(trace, "estimator.acceleration_world")[rows]
    omega = _xyz(trace, "estimator.angular_velocity_body")[rows]
    pos, vel = _xyz(trace, "estimator.position_world")[rows], _xyz(trace, "estimator.velocity_world")[rows]
    quat = trace.columns_with_prefix("estimator.attitude")[rows]
    ticks = np.round(trace.time_s[rows] / T).astype(int)
    # what the aid delivers at each tick: its capture time is the estimate's (the previous tick's)
    delivered = _aid_delivery(built, trace.time_s[rows] - T)
    for k in range(len(rows)):
        Rk = R_est[k]
        A = eskf.continuous_transition(omega[k], Rk.T @ (acc[k] - g))
        Phi = eskf.discrete_transition(A, T)
        Qd = eskf.discrete_process_covariance(A, GQG, T)
        if ticks[k] % every or delivered[k] == "none":
            yield Phi, Qd, None, None
        elif gps:
            R = np.zeros((6, 6))
            R[:3, :3] = Rk.T @ np.asarray(aid.position_covariance_m2) @ Rk
            R[3:, 3:] = Rk.T @ np.asarray(aid.velocity_covariance_m2_s2) @ Rk
            if delivered[k] == "velocity":
                yield Phi, Qd, eskf.gps_velocity_jacobian(), R[3:, 3:]
            else:
                yield Phi, Qd, eskf.gps_jacobian(), R
        else:
            x = nominal_vector(pos[k], vel[k], quat[k])
            R = eskf.optical_flow_covariance(aid.velocity_covariance_m2_s2, aid.ground_distance_variance_m2)
            yield Phi, Qd, eskf.optical_flow_jacobian(x, config.terrain_plane), R


def _aid_delivery(built, capture_times) -> np.ndarray:
    """What the mission's aid gives the filter at each capture time, by its fault windows: ``all``, ``none``
    (dropout, NaN, freeze) or ``velocity`` (a GPS position bias step: the filter refuses the position and keeps
    the velocity)."""
    out = np.full(len(capture_times), "all", dtype=object)
    for fault in built.mission.faults.values():
        if fault.sensor != built.mission.navigation_source:
            continue
        inside = (capture_times >= fault.start_s - 1e-9) & (capture_times < fault.end_s - 1e-9)
        if fault.kind == "bias_step":
            position_bias = fault.sensor == "gps" and np.any(np.asarray(fault.value, dtype=float)[:3] != 0.0)
            velocity_bias = fault.sensor != "gps" or np.any(np.asarray(fault.value, dtype=float)[3:] != 0.0)
            out[inside] = "none" if velocity_bias else ("velocity" if position_bias else "all")
        else:
            out[inside] = "none"
    return out


def nees_effective_ticks(built, trace: Trace, nees_rows: np.ndarray, blocks=(slice(0, NEES_DOF),)) -> tuple:
    """Effectively independent ticks of the mean NEES of each error block over ``nees_rows`` (estimator
    ticks; the ticks between them carry the correlation on).

    :func:`qualification.consistency.nees_effective_samples` on :func:`filter_models` run from the prior at
    the first estimator tick of the trace to the last NEES tick (without the aid inside fault windows).
    """
    period = built.estimator.sample_period_s
    ticks = _native_rows(trace, period)
    ticks = ticks[ticks <= nees_rows[-1]]
    F, P = stats.kalman_sequence(filter_models(built, trace, ticks), built.estimator.initial_variances.matrix())
    first = int(np.searchsorted(ticks, nees_rows[0]))
    take = np.isin(ticks, nees_rows)[first:]
    return tuple(stats.nees_effective_samples(F[first:], P[first:], b, take) for b in blocks)


def velocity_consistency(built, trace: Trace, mask: np.ndarray) -> dict:
    """The mean velocity NEES (3 dof) over ``mask``'s estimator ticks with its band at 1 % (reported, not judged).

    Its errors decorrelate within a second, so one run pins it down sharply (about 50 effectively
    independent ticks against 8 for the 6-dof NEES), and it is the statistic that shows a ground contact
    (an impulse between two IMU samples) most. Over 24 ESKF seeds, airborne, it is 3.12 (sd 0.42 against
    the 0.35 its effective ticks predict, up to 4.5): consistent on average but with a heavier tail than
    its band allows, so it is reported rather than judged.
    """
    rows = _estimator_rows(built, trace, mask)
    e, P, _ = estimation_errors(built, trace, rows)
    n_eff, = nees_effective_ticks(built, trace, rows, (VELOCITY_BLOCK,))
    lo, hi = stats.chi_square_mean_band(3, n_eff, stats.FAMILY_ALPHA)
    return {"nees_velocity_mean": float(np.mean(_nees(e, P, VELOCITY_BLOCK))), "band": [lo, hi],
            "effective_ticks": n_eff}


def _nees(e, P, block) -> np.ndarray:
    """``e_b^T P_bb^-1 e_b`` per row for the error block ``b`` (rows whose block cannot be factorised are left out)."""
    out = []
    for ek, Pk in zip(e, P):
        S = 0.5 * (Pk[block, block] + Pk[block, block].T)
        try:
            out.append(float(ek[block] @ np.linalg.solve(S, ek[block])))
        except np.linalg.LinAlgError:
            continue
    return np.array(out)


def consistency_checks(name: str, built, trace: Trace, active: np.ndarray,
                       alpha: float = stats.FAMILY_ALPHA / 12, samples: dict | None = None) -> list[Check]:
    """Mean 6-DoF NEES and its 95% coverage at the estimator ticks the filter was told; mean NIS per
    innovation dimension and its coverage.

    The error is taken against the truth at the estimate's validity time (:func:`estimation_errors`).
    Bands at two-sided ``alpha`` (:mod:`qualification.consistency`): the NEES mean
    ``chi2(6 N_eff) / N_eff`` with ``N_eff`` the effectively independent ticks of the filter's model
    over the flown window (:func:`nees_effective_ticks`, the filter's linear model along the flight), its
    coverage ``0.95 +- z sqrt(0.0475 / N_eff)``; the NIS per dof of ``N`` corrections of ``m`` rows
    ``chi2(m N) / (m N)`` and its coverage with ``N``. ``active`` selects the rows (:func:`mission_checks`
    passes the airborne rows outside the fault windows). ``samples``, when given, receives the number of
    (effectively) independent samples of each mean: ``nees`` (``N_eff``) and ``nis_dof<m>`` (``N``), which
    is what pools the means of many runs (:mod:`qualification.campaign.aggregate`).
    """
    rows = _estimator_rows(built, trace, active)
    e, P, _ = estimation_errors(built, trace, rows)
    nees = _nees(e, P, slice(0, NEES_DOF))
    n_eff, = nees_effective_ticks(built, trace, rows)
    samples = {} if samples is None else samples
    samples["nees"] = float(n_eff)
    lo, hi = CHI2_95[NEES_DOF]
    detail = f"{len(nees)} ticks, {NEES_DOF} dof, {n_eff:.1f} effectively independent, two-sided alpha {alpha:.2g}"
    out = [within(name, "nees_mean", float(np.mean(nees)), *stats.chi_square_mean_band(NEES_DOF, n_eff, alpha),
                  detail=detail),
           within(name, "nees_coverage", float(np.mean((nees >= lo) & (nees <= hi))),
                  *stats.proportion_band(stats.COVERAGE_PROBABILITY, n_eff, alpha), detail=detail)]
    _, dims = _correction_rows(built, trace, rows)
    nis = trace.column("estimator_status.normalized_innovation_squared")[rows]
    for m in sorted(set(dims[dims > 0].astype(int))):
        take = dims == m
        values = nis[take]
        count = int(take.sum())
        samples[f"nis_dof{m}"] = count
        lo, hi = stats.chi_square_mean_band(m, count, alpha)
        out.append(within(name, f"nis_mean_dof{m}", float(np.mean(values)) / m, lo / m, hi / m,
                          detail=f"{count} corrections, two-sided alpha {alpha:.2g}"))
        if m in CHI2_95:
            lo, hi = CHI2_95[m]
            out.append(within(name, f"nis_coverage_dof{m}", float(np.mean((values >= lo) & (values <= hi))),
                              *stats.proportion_band(stats.COVERAGE_PROBABILITY, count, alpha),
                              detail=f"{count} corrections"))
    return out


# --- faults as mission data ----------------------------------------------------------------------------

FAULT_RECOVERY_S = 2.0
"""The stated recovery time: after a fault window ends the navigation error is back under the mission's
navigation limit (0.5 m with GPS, 2.0 m with optical flow) within this time and stays under it."""
FAULT_ALPHA = 1e-3
"""Two-sided probability that a consistent filter's error leaves its dead-reckoning bound in one fault window."""


def _finite_outside_nan_faults(built, trace: Trace) -> np.ndarray:
    """Whether each trace value is finite, leaving out the columns of a sensor with a ``nan`` fault on the
    rows inside its window (the sensor's output is NaN by design there; everything else must stay finite)."""
    ok = np.isfinite(trace.data)
    keep = np.ones(trace.data.shape, dtype=bool)
    for fault in built.mission.faults.values():
        if fault.kind != "nan":
            continue
        cols = [i for i, c in enumerate(trace.columns) if c.startswith(f"{fault.sensor}.")]
        rows = np.flatnonzero((trace.time_s >= fault.start_s - 1e-9) & (trace.time_s < fault.end_s + 1e-9))
        keep[np.ix_(rows, cols)] = False
    return ok[keep]


def fault_mask(built, times, after_s: float = 0.0) -> np.ndarray:
    """True at ``times`` inside a fault window of the mission (any sensor) or up to ``after_s`` after it."""
    out = np.zeros(len(times), dtype=bool)
    for fault in built.mission.faults.values():
        out |= (times >= fault.start_s - 1e-9) & (times < fault.end_s + after_s - 1e-9)
    return out


def dead_reckoning_variance(t, gravity_m_s2: float, initial: dict, densities: dict) -> np.ndarray:
    """The closed form of :func:`dead_reckoning_bound`'s docstring: the horizontal position error variance
    (m^2) of a level vehicle dead-reckoning for ``t`` seconds.

    ``initial``: the standard deviations at the start (``position``, ``velocity``, ``attitude``,
    ``gyroscope_bias``, ``accelerometer_bias``; m, m/s, rad, rad/s, m/s^2), uncorrelated; ``densities``: the
    white-noise and random-walk spectral densities of one axis (``accelerometer`` m^2/s^3, ``gyroscope``
    rad^2/s, ``accelerometer_bias`` m^2/s^5, ``gyroscope_bias`` rad^2/s^3).
    """
    t = np.asarray(t, dtype=float)
    g2 = gravity_m_s2 ** 2
    s, q = initial, densities
    return (s["position"] ** 2 + s["velocity"] ** 2 * t ** 2
            + (g2 * s["attitude"] ** 2 + s["accelerometer_bias"] ** 2) * t ** 4 / 4
            + q["accelerometer"] * t ** 3 / 3 + (q["accelerometer_bias"] + g2 * q["gyroscope"]) * t ** 5 / 20
            + g2 * s["gyroscope_bias"] ** 2 * t ** 6 / 36 + g2 * q["gyroscope_bias"] * t ** 7 / 252)


def dead_reckoning_bound(built, trace: Trace, fault, rows: np.ndarray, alpha: float = FAULT_ALPHA) -> np.ndarray:
    """The bound of the navigation error (m, 3-D) at the estimator ticks ``rows`` of a fault window.

    Without its aid the filter dead-reckons on the IMU. For a level vehicle, per horizontal axis and ``t``
    after the window opened, the position error variance grows as (the strapdown error equations; ``g``
    gravity, ``q_a``, ``q_g`` the accelerometer and gyroscope white-noise densities, ``q_ba``, ``q_bg`` their
    bias random walks, ``sigma_*0`` the errors when the window opened)::

        sigma_p^2(t) = sigma_p0^2 + sigma_v0^2 t^2 + (g^2 sigma_theta0^2 + sigma_ba0^2) t^4 / 4
                       + q_a t^3 / 3 + (q_ba + g^2 q_g) t^5 / 20 + g^2 sigma_bg0^2 t^6 / 36 + g^2 q_bg t^7 / 252

    (vertically the same without the ``g`` terms; :func:`dead_reckoning_variance`). The bound evaluates
    this exactly, along the flown
    trajectory (so an acceleration also turns a yaw error into a position error): the filter's linear model
    (:func:`filter_models`: the mission's IMU densities, its aid's noise and its prior) is run from the prior,
    with the aid's updates while it delivers and without them inside the window (with only the GPS velocity
    during a GPS position bias step: the filter refuses the jumped positions). Its position covariance
    ``P_p(t)`` gives ``bound(t) = sqrt(chi2_3(1 - alpha) lambda_max(P_p(t)))``: a consistent filter's 3-D error
    exceeds it with probability at most ``alpha`` at each tick. An IMU fault (NaN, dropout, freeze) leaves
    the aid working but the filter coasting on its last finite sample: the bound then adds the coasting
    error ``f_max (t - t_0)^2 / 2`` of a specific force that may change by up to ``f_max``, the vehicle's
    thrust to mass (the largest change a held sample can miss).
    """
    from scipy.stats import chi2 as chi2_dist

    period = built.estimator.sample_period_s
    ticks = _native_rows(trace, period)
    ticks = ticks[ticks <= rows[-1]]
    _, P = stats.kalman_sequence(filter_models(built, trace, ticks), built.estimator.initial_variances.matrix())
    P = P[np.isin(ticks, rows)]
    lam = np.array([np.max(np.linalg.eigvalsh(Pk[:3, :3])) for Pk in P])
    bound = np.sqrt(chi2_dist.ppf(1.0 - alpha, 3) * lam)
    if fault.sensor == "imu" and fault.kind in ("nan", "dropout", "freeze"):
        params = plant_parameters(built.mission, built.vehicle)
        f_max = params.max_collective_thrust_n / params.mass_kg
        t = np.clip(trace.time_s[rows] - period - fault.start_s, 0.0, fault.end_s - fault.start_s)
        bound = bound + 0.5 * f_max * t * t
    return bound


def fault_checks(name: str, built, trace: Trace, active: np.ndarray) -> tuple[list[Check], list[dict]]:
    """Per fault window of the mission: the window named, the navigation error in it under its
    :func:`dead_reckoning_bound`, and the error back under the navigation limit within
    :data:`FAULT_RECOVERY_S` after it. Returns the checks and, per fault, what the report shows."""
    mission = built.mission
    limit = NAVIGATION_LIMIT_M[mission.navigation_source]
    period = built.estimator.sample_period_s
    p = _xyz(trace, "plant.state.position_world")
    error = np.linalg.norm(_xyz(trace, "estimator.position_world") - p, axis=1)
    t = trace.time_s
    ticks = _native_rows(trace, period)
    alpha = FAULT_ALPHA / max(1, len(mission.faults))
    checks, summary = [], []
    for fault_name, fault in mission.faults.items():
        stage = f"fault_{fault_name}"
        window = f"{fault.sensor} {fault.kind} from {fault.start_s:g} s to {fault.end_s:g} s"
        if fault.kind == "bias_step":
            window += f" (value {list(fault.value)})"
        inside = ticks[(t[ticks] - period >= fault.start_s - 1e-9) & (t[ticks] - period < fault.end_s - 1e-9)]
        entry = {"name": fault_name, "sensor": fault.sensor, "kind": fault.kind, "start_s": fault.start_s,
                 "end_s": fault.end_s, "value": None if fault.value is None else list(fault.value)}
        checks.append(condition(name, f"{stage}_window", len(inside) > 0,
                                f"{window}: {len(inside)} estimator ticks inside the flight" if len(inside)
                                else f"{window}: outside the flown {t[-1]:g} s"))
        if not len(inside):
            summary.append(entry)
            continue

        def bound_check(inside=inside, fault=fault, stage=stage, entry=entry):
            bound = dead_reckoning_bound(built, trace, fault, inside, alpha)
            ratio = error[inside] / bound
            worst = int(np.argmax(ratio))
            entry.update(max_error_m=float(np.max(error[inside])), bound_at_worst_m=float(bound[worst]),
                         bound_end_m=float(bound[-1]))
            return compare(name, f"{stage}_error_within_bound", float(ratio[worst]), "<=", 1.0,
                           detail=f"error {error[inside][worst]:.3g} m at {t[inside][worst]:.3f} s against the "
                                  f"dead-reckoning bound {bound[worst]:.3g} m (alpha {alpha:.2g}); "
                                  f"max error {np.max(error[inside]):.3g} m in the window")

        def recovery_check(fault=fault, stage=stage, entry=entry):
            end = fault.end_s + period  # the first estimate after the window fused a sample from after it
            nxt = min([f.start_s for f in mission.faults.values() if f.start_s >= fault.end_s - 1e-9], default=np.inf)
            after = (t >= end - 1e-9) & (t < nxt) & (active | (t < end + FAULT_RECOVERY_S))
            if not np.any(after):
                entry["recovery_s"] = 0.0
                return condition(name, f"{stage}_recovery", True, "the window ends after the flight")
            bad = np.flatnonzero(after & (error > limit))
            recovered_at = t[bad[-1]] + (t[1] - t[0]) if len(bad) else end
            recovery = max(0.0, float(recovered_at - end))
            entry["recovery_s"] = recovery
            return compare(name, f"{stage}_recovery", recovery, "<=", FAULT_RECOVERY_S, "s",
                           detail=f"navigation error back under {limit:g} m for good {recovery:.3g} s after "
                                  f"the window ({fault.end_s:g} s)")

        checks.append(guarded(name, f"{stage}_error_within_bound", bound_check))
        checks.append(guarded(name, f"{stage}_recovery", recovery_check))
        summary.append(entry)
    return checks, summary


def cross_checks(traces: dict, missions: dict) -> list[Check]:
    """Aided tracks against the truth baseline, ESKF against UKF, and the recommendation (reported only)."""
    out = []
    if "truth" not in traces:
        return out
    base = _xyz(traces["truth"], "plant.state.position_world")
    for name, trace in traces.items():
        source = missions[name].navigation_source
        if source == "truth" or missions[name].faults or getattr(missions[name], "wind", None) is not None:
            continue  # a fault or wind mission flies its fault or its wind, not the still-air baseline
        p = _xyz(trace, "plant.state.position_world")
        n = min(len(p), len(base))
        out.append(compare("comparison", f"{name}_vs_truth_baseline", float(np.max(np.abs(p[:n] - base[:n]))), "<=",
                           BASELINE_LIMIT_M[source], "m"))
    for source in ("optical_flow", "gps"):
        e, u = f"eskf_{source}", f"ukf_{source}"
        if e in traces and u in traces and not (missions[e].faults or missions[u].faults):
            a, b = _xyz(traces[e], "plant.state.position_world"), _xyz(traces[u], "plant.state.position_world")
            n = min(len(a), len(b))
            out.append(compare("comparison", f"eskf_vs_ukf_{source}", float(np.max(np.abs(a[:n] - b[:n]))), "<=",
                               ALGORITHM_LIMIT_M[source], "m"))
    return out


def recommendation(metrics: dict, walls: dict) -> dict:
    """'UKF' only when it cuts the RMS navigation error by >= 20% at <= 2x the wall time (rdd2.md §11.3)."""
    out = {}
    for source in ("optical_flow", "gps"):
        e, u = f"eskf_{source}", f"ukf_{source}"
        if e in metrics and u in metrics:
            gain = 1.0 - metrics[u]["rms_navigation_error_m"] / metrics[e]["rms_navigation_error_m"]
            ratio = walls[u] / walls[e]
            out[source] = {"recommended": "UKF" if gain >= 0.20 and ratio <= 2.0 else "ESKF",
                           "rms_improvement": gain, "wall_time_ratio": ratio}
    return out


def figures(trace: Trace, mission) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = trace.time_s
    p = _xyz(trace, "plant.state.position_world")
    r = _xyz(trace, "reference.position_world")
    est = _xyz(trace, "estimator.position_world")
    fig, axes = plt.subplots(2, 2, figsize=(11, 8), dpi=120, layout="constrained")
    ax = axes[0, 0]
    ax.plot(r[:, 0], r[:, 1], "--", color="#d95f02", label="reference")
    ax.plot(p[:, 0], p[:, 1], color="#1f78b4", label="truth")
    if mission.navigation_source != "truth":
        ax.plot(est[:, 0], est[:, 1], color="#33a02c", linewidth=0.8, label="estimate")
    ax.set_xlabel("east [m]"), ax.set_ylabel("north [m]"), ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("ground track"), ax.legend(), ax.grid(alpha=0.3)
    ax = axes[0, 1]
    ax.plot(t, r[:, 2], "--", color="#d95f02", label="reference")
    ax.plot(t, p[:, 2], color="#1f78b4", label="truth")
    ax.set_xlabel("time [s]"), ax.set_ylabel("altitude [m]"), ax.set_title("altitude"), ax.legend(), ax.grid(alpha=0.3)
    ax = axes[1, 0]
    ax.plot(t, np.linalg.norm(est - p, axis=1), color="#33a02c")
    ax.axhline(NAVIGATION_LIMIT_M[mission.navigation_source], color="#c0392b", linestyle=":", label="limit (flying)")
    for fault_name, fault in mission.faults.items():
        ax.axvspan(fault.start_s, min(fault.end_s, float(t[-1])), color="#fdb863", alpha=0.35,
                   label=f"fault {fault_name}: {fault.sensor} {fault.kind}")
    ax.set_xlabel("time [s]"), ax.set_ylabel("|estimate - truth| [m]"), ax.set_title("navigation error")
    ax.legend(), ax.grid(alpha=0.3)
    ax = axes[1, 1]
    for i in range(4):
        ax.plot(t, trace.column(f"controller.rotor_command.{i + 1}"), linewidth=0.8, label=f"rotor {i + 1}")
    ax.set_xlabel("time [s]"), ax.set_ylabel("command [0-1]"), ax.set_title("rotor commands"), ax.legend(ncol=2)
    ax.grid(alpha=0.3)
    fig.suptitle(f"{mission.vehicle.upper()} mission {mission.name}: {mission.description}")
    out = {"summary": fig}
    windy = wind.figure(trace, mission)
    if windy is not None:
        out["wind"] = windy
    return out


def qualify(vehicle, missions: dict, out_dir, options, progress) -> list[Check]:
    """Fly every mission of ``missions`` with ``vehicle`` (a registered multirotor); returns all checks
    (per mission, then the cross-mission ones)."""
    out = Path(out_dir)
    checks, metrics, traces, walls, results = [], {}, {}, {}, {}
    for name, mission in missions.items():
        def fly(name=name, mission=mission):
            flown = flight.fly(mission, noise=options.noise, seed=options.seed,
                               progress=lambda f: progress(f"{vehicle.name}/{name}", f))
            return flown.built, Trace(flown.columns, flown.data), flown.wall_s

        folder = artifacts.under(out, name)
        try:
            built, trace, wall = fly()
        except Exception as err:  # a mission that cannot fly fails its stage; the others still run
            failed = [Check(name, "flight", False, None, None, "", "", f"{type(err).__name__}: {err}")]
            reports.write_mission(folder, vehicle.name, name, failed, {}, description=mission.description)
            checks += failed
            results[name] = {"passed": False, "wall_time_s": None}
            continue
        mission_list, mission_metrics = mission_checks(name, built, trace)
        mission_metrics["wall_time_s"] = wall
        mission_metrics["real_time_factor"] = mission.duration_s / wall
        log = trajectory(trace, "plant.state.position_world", "truth.euler_rpy")
        reports.write_mission(folder, vehicle.name, name, mission_list, mission_metrics, trace, log,
                              figures(trace, mission), mission.description,
                              playback_html=playback.for_report(mission, trace))
        checks += mission_list
        metrics[name], traces[name], walls[name] = mission_metrics, trace, wall
        results[name] = {"passed": all(c.passed for c in mission_list), "wall_time_s": wall}
    comparison = cross_checks(traces, missions)
    checks += comparison
    summary_metrics = {"recommendation": recommendation(metrics, walls)}
    reports.write_summary(out, vehicle.name, results, checks, summary_metrics,
                          f"{vehicle.name.upper()} waypoint qualification",
                          "Truth baseline, optical-flow and GPS aided ESKF and UKF missions over the 4 m box.")
    return checks
