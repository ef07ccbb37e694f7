"""``flight-diagrams qualify cubs2``: the CUBS2 open-model scenario verification (cubs2.md §9-§11, tooling.md §7).

For each selected scenario, in the reference's order (takeoff, altitude, heading, pattern,
mission; any other mission after them), :func:`qualify`

1. flies the scenario diagram (:func:`diagrams.cubs2.fly`: the outer loop with its takeoff
   phase, closed through the onboard-stabilizer surrogate) on the mission's 0.02 s output grid;
2. normalises the trace into the 32-column stage table (:func:`stage_table`, tooling.md §7.2),
   written as ``<mode>.csv`` beside ``trace.csv``;
3. evaluates the trace-integrity checks and the stage's criteria (:data:`STAGE_CRITERIA`,
   tooling.md §7.4 and cubs2.md §10, the takeoff clauses as written: the project lead kept
   them and gave the outer loop its takeoff phase), every check on its own
   (:func:`qualification.checks.guarded`): a failing or broken stage is reported and the
   others still run; a scenario that cannot be simulated is one failing ``simulation`` check; a
   mission with a ``[wind]`` table named ``<stage>_wind`` is judged by its stage's criteria plus the
   wind bounds of :func:`qualification.wind.fixed_wing_checks` (ground speed, downwind turn radius),
   and gets a ``<mission>-wind.png`` plot of the wind and the turbulence;
4. writes the mission's artifacts (architecture.md §4) into ``<out>/<mission>/`` through
   :func:`qualification.reports.write_mission`: trace.csv, trajectory.csv, plots/*.png,
   report.json, report.html and provenance.json, whose SHA-256 list also covers the stage CSV.

Plots (:func:`summary_figure` and the ``pattern-*`` figures, tooling.md §7.5, dpi 170) come from
the pattern stage; every other mission gets its own ``<mode>-summary.png`` in the same 3 x 2
layout. The mission stage also writes the canonical 7-column log ``<out>/mission-trajectory.csv``
(cubs2.md §11: the gold standard for SIL/BIL comparisons). Last, the vehicle summary
(:func:`qualification.reports.write_summary`: summary.json, summary.html, summary.md and
``cubs2-qualification-summary.png``) with the title :data:`TITLE` and the disclaimer that these runs
do not qualify the proprietary stabilizer. When a check fails, ``open-model scenario assertion
failed: <details joined by '; '>`` goes to stderr (tooling.md §7.6); the exit code is the caller's.

Stale artifacts: nothing is deleted here. ``qualify`` (:mod:`qualification.qualify`) hands
this harness a fresh staging folder and then replaces each mission folder whole and each
summary file (:func:`qualification.artifacts.commit`), and marks in the summary what it
did not rewrite (the other missions of a ``--mission`` run, an earlier ``mission-trajectory.csv``).

Options: :class:`qualification.qualify.Options` ``noise`` and ``seed`` are RDD2 sensor-noise
settings. The CUBS2 scenarios feed the plant truth to the outer loop, as the reference's
scenarios do (no sensor, no noise), so both are accepted and ignored: ``qualify`` says so on
stderr and the summary says so, naming the options given.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from diagrams import flight
from vehicles.cubs2 import outer_loop as ol

from . import artifacts, playback, reports, wind
from .checks import Check, compare, condition, guarded, within
from .traces import Trace, trajectory

TITLE = "CUBS2 open-model scenario verification"
DISCLAIMER = ("These runs verify the open CUBS2 outer loop (cubs2.md §4, with the takeoff phase) closed through "
              "the OnboardStabilizerSurrogate, an approximate proportional-only simulation fixture. They do not "
              "qualify the proprietary onboard stabilizer of the real aircraft.")
STAGE_ORDER = ("takeoff", "altitude", "heading", "pattern", "mission")
DPI = 170
MAX_THRUST_N = 0.30
"""The stick-throttle normalisation of the takeoff check (tooling.md §7.4: thrust / 0.30)."""

STAGE_COLUMNS = (
    "time", "mode", "x", "y", "z", "roll", "pitch", "yaw", "airspeed",
    "stick_roll", "stick_pitch", "stick_yaw", "stick_throttle",
    "surface_ail", "surface_elev", "surface_rud", "surface_thr",
    "airborne", "current_waypoint", "laps",
    "desired_heading", "desired_altitude", "desired_flight_path_angle", "desired_acceleration", "heading",
    "course_error", "roll_command", "inner_roll_command", "pitch_command", "tecs_pitch_command",
    "tecs_thrust_command", "mission_phase",
)
"""The normalised stage CSV, in this order (tooling.md §7.2)."""
NUMERIC_COLUMNS = tuple(c for c in STAGE_COLUMNS if c != "mode")

_NAV = "navigation.navigation_estimate"
SIGNALS = {
    # stage column: (trace column, default when the trace lacks it; None = required)
    "time": ("time_s", None),
    "x": ("plant.state.position_world.x", None),
    "y": ("plant.state.position_world.y", None),
    "z": ("plant.state.position_world.z", None),
    "roll": (f"{_NAV}.euler_rpy.roll", None),
    "pitch": (f"{_NAV}.euler_rpy.pitch", None),
    "yaw": (f"{_NAV}.euler_rpy.yaw", None),
    "airspeed": ("plant.air_data.airspeed", None),
    "stick_roll": ("surrogate.pilot_command.roll", None),
    "stick_pitch": ("surrogate.pilot_command.pitch", None),
    "stick_yaw": ("surrogate.pilot_command.yaw", None),
    "stick_throttle": ("surrogate.pilot_command.throttle", None),
    "surface_ail": ("surrogate.controls.aileron", None),
    "surface_elev": ("surrogate.controls.elevator", None),
    "surface_rud": ("surrogate.controls.rudder", None),
    "surface_thr": ("surrogate.controls.throttle", None),
    "current_waypoint": ("outer_loop.status.current_waypoint", 1.0),
    "laps": ("mission_logic.mission_status.lap_count", 0.0),
    "desired_heading": ("outer_loop.setpoints.heading", 0.0),
    "desired_flight_path_angle": ("outer_loop.setpoints.flight_path_angle", 0.0),
    "desired_acceleration": ("outer_loop.setpoints.acceleration", 0.0),
    "course_error": ("outer_loop.status.course_error", 0.0),
    "roll_command": ("outer_loop.status.roll_command", 0.0),
    "inner_roll_command": ("surrogate.attitude_command.roll", 0.0),
    "pitch_command": ("surrogate.attitude_command.pitch", 0.0),
    "tecs_pitch_command": ("outer_loop.tecs_commands.pitch", 0.0),
    "tecs_thrust_command": ("outer_loop.tecs_commands.thrust", 0.0),
    "mission_phase": ("mission_logic.mission_status.mission_phase", 1.0),
}
"""Where each stage column comes from in a :func:`diagrams.cubs2.fly` trace (the reference's
signal names and defaults of tooling.md §7.2, mapped onto this project's port layouts). Derived
columns: ``airborne = (z > 0.25) and (airspeed > 3.0)`` (cubs2.md §7), ``heading = atan2(vy, vx)``
of the world velocity (0 when ``|vx| + |vy| <= 1e-12``), ``desired_altitude`` = the mission's
target altitude (3 m for altitude, heading, pattern) or else the actual z."""
VELOCITY = (f"{_NAV}.velocity_world.x", f"{_NAV}.velocity_world.y")
AIRBORNE_HEIGHT_M, AIRBORNE_SPEED_M_S = 0.25, 3.0


# --- the stage table ---------------------------------------------------------------------------


@dataclass(frozen=True)
class StageTable:
    """One stage's normalised rows: ``data[:, i]`` is :data:`NUMERIC_COLUMNS` ``[i]``; ``mode`` the stage name."""

    mode: str
    data: np.ndarray = field(repr=False)

    def __post_init__(self):
        if self.data.ndim != 2 or self.data.shape[1] != len(NUMERIC_COLUMNS):
            raise ValueError(f"stage {self.mode}: {len(NUMERIC_COLUMNS)} numeric columns expected, "
                             f"got shape {self.data.shape}")
        self.data.setflags(write=False)

    def __len__(self) -> int:
        return int(self.data.shape[0])

    def column(self, name: str) -> np.ndarray:
        try:
            return self.data[:, NUMERIC_COLUMNS.index(name)]
        except ValueError:
            raise KeyError(f"stage table has no column {name!r}") from None

    def final(self, name: str) -> float:
        if not len(self):
            raise ValueError(f"stage {self.mode} has no rows")
        return float(self.column(name)[-1])

    def tail(self, name: str) -> np.ndarray:
        """``rows[N // 2:]`` of the column (tooling.md §7.4's "second half of samples")."""
        c = self.column(name)
        return c[len(c) // 2:]

    def write_csv(self, path) -> Path:
        """The 32-column ``<mode>.csv`` (header :data:`STAGE_COLUMNS`; numbers to 17 significant digits)."""
        k = STAGE_COLUMNS.index("mode")
        lines = [",".join(STAGE_COLUMNS)]
        for row in self.data.tolist():
            cells = [f"{v:.17g}" for v in row]
            cells.insert(k, self.mode)
            lines.append(",".join(cells))
        return artifacts.write_text(path, "\n".join(lines) + "\n")


def _signal(trace: Trace, name: str, default, rows: int) -> np.ndarray:
    """The trace column ``name`` (exact, else the unique column ending in ``.name``), else ``default``."""
    if name in trace.columns:
        return trace.column(name)
    matches = [c for c in trace.columns if c.endswith("." + name)]
    if len(matches) == 1:
        return trace.column(matches[0])
    if default is None:
        found = f"; {len(matches)} columns end in .{name}" if matches else ""
        raise KeyError(f"trace has no signal {name!r}{found}")
    return np.full(rows, float(default))


def stage_table(trace: Trace, mission) -> StageTable:
    """The normalised stage table of ``trace`` for ``mission`` (tooling.md §7.2, :data:`SIGNALS`)."""
    n = trace.data.shape[0]
    cols = {name: _signal(trace, source, default, n) for name, (source, default) in SIGNALS.items()}
    vx, vy = (_signal(trace, c, None, n) for c in VELOCITY)
    moving = (np.abs(vx) + np.abs(vy)) > 1e-12
    cols["heading"] = np.where(moving, np.arctan2(vy, vx), 0.0)
    cols["airborne"] = ((cols["z"] > AIRBORNE_HEIGHT_M) & (cols["airspeed"] > AIRBORNE_SPEED_M_S)).astype(float)
    target = getattr(mission, "target_altitude_m", None)
    cols["desired_altitude"] = cols["z"].copy() if target is None else np.full(n, float(target))
    data = np.column_stack([cols[c] for c in NUMERIC_COLUMNS]) if n else np.empty((0, len(NUMERIC_COLUMNS)))
    return StageTable(mission.name, np.asarray(data, dtype=float))


# --- checks ------------------------------------------------------------------------------------


def integrity_checks(t: StageTable) -> list[Check]:
    """Trace integrity (every stage, before its own criteria; tooling.md §7.4)."""
    s = t.mode

    def finite():
        bad = ~np.isfinite(t.data)
        cols = [NUMERIC_COLUMNS[i] for i in np.flatnonzero(bad.any(axis=0))]
        return compare(s, "trace finite", int(bad.sum()), "==", 0, "values",
                       f"non-finite in {', '.join(cols)}" if cols else "every numeric column finite")

    def surfaces():
        m = max(float(np.max(np.abs(t.column(c)))) for c in ("surface_ail", "surface_elev", "surface_rud"))
        return compare(s, "surfaces within [-1, 1]", m, "<=", 1.0 + 1e-9, "", "max |aileron|, |elevator|, |rudder|")

    return [
        guarded(s, "trace non-empty", lambda: compare(s, "trace non-empty", len(t), ">", 0, "rows")),
        guarded(s, "trace finite", finite),
        guarded(s, "surfaces within [-1, 1]", surfaces),
        guarded(s, "throttle surface min", lambda: compare(s, "throttle surface min", np.min(t.column("surface_thr")),
                                                           ">=", -1e-9)),
        guarded(s, "throttle surface max", lambda: compare(s, "throttle surface max", np.max(t.column("surface_thr")),
                                                           "<=", 1.0 + 1e-9)),
    ]


def _rows(t: StageTable, airborne: bool) -> np.ndarray:
    a = t.column("airborne")
    return a > 0.5 if airborne else a < 0.5


def _over(s: str, name: str, t: StageTable, airborne: bool, column: str, reduce, relation: str, limit, unit=""):
    mask = _rows(t, airborne)
    if not mask.any():
        return condition(s, name, False, f"no {'airborne' if airborne else 'grounded'} rows")
    return compare(s, name, reduce(t.column(column)[mask]), relation, limit, unit,
                   f"over {int(mask.sum())} {'airborne' if airborne else 'grounded'} rows")


def takeoff_criteria(t: StageTable):
    s = t.mode

    def tecs_pass_through():
        mask = _rows(t, True)
        if not mask.any():
            return condition(s, "airborne throttle = TECS thrust / 0.30", False, "no airborne rows")
        err = np.abs(t.column("stick_throttle")[mask] - t.column("tecs_thrust_command")[mask] / MAX_THRUST_N)
        return compare(s, "airborne throttle = TECS thrust / 0.30", np.max(err), "<", 1e-6, "",
                       f"max over {int(mask.sum())} airborne rows")

    return [
        ("final z", lambda: compare(s, "final z", t.final("z"), ">", 2.0, "m")),
        ("final x", lambda: compare(s, "final x", t.final("x"), ">", 8.0, "m")),
        ("final airspeed", lambda: compare(s, "final airspeed", t.final("airspeed"), ">", 3.0, "m/s")),
        ("max |roll|", lambda: compare(s, "max |roll|", np.max(np.abs(t.column("roll"))), "<", 0.45, "rad")),
        ("grounded rows exist", lambda: compare(s, "grounded rows exist", int(np.sum(_rows(t, False))), ">", 0,
                                                "rows", "airborne < 0.5")),
        ("grounded min throttle", lambda: _over(s, "grounded min throttle", t, False, "stick_throttle", np.min,
                                                ">", 0.99)),
        ("airborne rows exist", lambda: compare(s, "airborne rows exist", int(np.sum(_rows(t, True))), ">", 0,
                                                "rows", "airborne > 0.5")),
        ("airborne throttle = TECS thrust / 0.30", tecs_pass_through),
        ("airborne min throttle", lambda: _over(s, "airborne min throttle", t, True, "stick_throttle", np.min,
                                                "<", 0.9)),
    ]


def altitude_criteria(t: StageTable):
    s = t.mode

    def mean_error():
        mean = float(np.mean(t.tail("z")))
        return compare(s, "tail |mean z - 3|", abs(mean - 3.0), "<", 1.5, "m", f"tail mean z {mean:.4f} m")

    return [
        ("tail |mean z - 3|", mean_error),
        ("tail min airspeed", lambda: compare(s, "tail min airspeed", np.min(t.tail("airspeed")), ">", 2.0, "m/s")),
    ]


def heading_criteria(t: StageTable):
    s = t.mode
    return [
        ("final |yaw|", lambda: compare(s, "final |yaw|", abs(t.final("yaw")), "<", 0.7, "rad")),
        ("final x", lambda: compare(s, "final x", t.final("x"), ">", 10.0, "m")),
    ]


def pattern_criteria(t: StageTable):
    s = t.mode
    return [
        ("max laps", lambda: compare(s, "max laps", np.max(t.column("laps")), "==", 2.0)),
        ("max z", lambda: compare(s, "max z", np.max(t.column("z")), ">", 2.0, "m")),
        ("max x", lambda: compare(s, "max x", np.max(t.column("x")), ">", 25.0, "m")),
        ("max y", lambda: compare(s, "max y", np.max(t.column("y")), ">", 15.0, "m")),
        ("min x", lambda: compare(s, "min x", np.min(t.column("x")), "<", 5.0, "m")),
        ("final mission phase", lambda: compare(s, "final mission phase", t.final("mission_phase"), "==", 3.0, "",
                                                "3 = landing started")),
        ("final z", lambda: compare(s, "final z", t.final("z"), "<", 1.5, "m")),
    ]


def mission_criteria(t: StageTable):
    s = t.mode

    def pose_finite():
        cols = ("x", "y", "z", "roll", "pitch", "yaw")
        bad = [c for c in cols if not np.all(np.isfinite(t.column(c)))]
        if not len(t):
            return condition(s, "pose finite", False, "no rows")
        return condition(s, "pose finite", not bad, f"non-finite: {', '.join(bad)}" if bad else
                         "x, y, z, roll, pitch, yaw all finite")

    return [
        ("final time", lambda: compare(s, "final time", t.final("time"), ">=", 39.9, "s")),
        ("max laps", lambda: within(s, "max laps", np.max(t.column("laps")), 1.0, 4.0)),
        ("max z", lambda: compare(s, "max z", np.max(t.column("z")), ">", 1.5, "m")),
        ("min x", lambda: compare(s, "min x", np.min(t.column("x")), "<", -5.0, "m")),
        ("max x", lambda: compare(s, "max x", np.max(t.column("x")), ">", 10.0, "m")),
        ("min y", lambda: compare(s, "min y", np.min(t.column("y")), "<", -5.0, "m")),
        ("max y", lambda: compare(s, "max y", np.max(t.column("y")), ">", 0.0, "m")),
        ("pose finite", pose_finite),
    ]


PATH_BOUNDS = {"cross-track RMS": 1.0, "cross-track max": 2.5, "altitude error RMS": 0.2, "altitude error |mean|": 0.1}
"""Path-tracking bounds over the laps (m, issue 18), for the stages in :data:`PATH_STAGES`."""
PATH_STAGES = ("pattern", "mission")


@dataclass(frozen=True)
class PathTracking:
    """The flown track against the planned path, row by row (:func:`path_tracking`)."""

    cross_track_m: np.ndarray
    """Signed distance of the plant position from the planned path (m, positive left)."""
    altitude_error_m: np.ndarray
    """Plant z minus the path's altitude at the reference point (m)."""
    laps: np.ndarray
    """Rows of the laps: after the first turn of the cycle (the reference point past the cycle's first
    leg) and before the landing (mission phase 3)."""


def planned_route(mission):
    """The planned path the outer loop flies for ``mission`` (:attr:`vehicles.cubs2.outer_loop.OuterLoopParameters.planned_route`)."""
    from diagrams.cubs2 import route

    return ol.OuterLoopParameters(route=route(mission)).planned_route


def _planned_or_none(mission):
    try:
        return planned_route(mission)
    except ValueError:  # refused: the build refused it already, the simulation check says so
        return None


def path_tracking(t: StageTable, path) -> PathTracking:
    """Project every row's plant position on ``path`` (a :class:`planning.route_plan.PlannedRoute`)."""
    x, y, z = t.column("x"), t.column("y"), t.column("z")
    n = len(t)
    cross, zref, index = np.zeros(n), np.zeros(n), np.zeros(n, dtype=int)
    hint = -1
    for k in range(n):
        r = path.project(float(x[k]), float(y[k]), hint)
        hint = r.index
        cross[k], zref[k], index[k] = r.cross_track_m, r.altitude_m, r.index
    first_leg = path.legs[len(path.legs) - len(path.cycle_segments)]
    after = np.cumsum(index >= path.cycle_start + int(first_leg.length / path.spacing_m)) > 0
    before_landing = np.cumsum(t.column("mission_phase") == 3.0) == 0
    return PathTracking(cross, z - zref, after & before_landing)


def path_criteria(t: StageTable, path):
    """Cross-track and altitude error against the planned path over the laps (:data:`PATH_BOUNDS`)."""
    s = t.mode
    track = path_tracking(t, path)
    laps = track.laps
    if not laps.any():
        return [("path laps", lambda: condition(s, "path laps", False, "no row after the first turn of the cycle"))]
    e, ez = track.cross_track_m[laps], track.altitude_error_m[laps]
    where = f"over {int(laps.sum())} lap rows"
    b = PATH_BOUNDS
    return [
        ("cross-track RMS", lambda: compare(s, "cross-track RMS", float(np.sqrt(np.mean(e * e))), "<=",
                                            b["cross-track RMS"], "m", where)),
        ("cross-track max", lambda: compare(s, "cross-track max", float(np.max(np.abs(e))), "<=",
                                            b["cross-track max"], "m", where)),
        ("altitude error RMS", lambda: compare(s, "altitude error RMS", float(np.sqrt(np.mean(ez * ez))), "<=",
                                               b["altitude error RMS"], "m", where)),
        ("altitude error |mean|", lambda: compare(s, "altitude error |mean|", abs(float(np.mean(ez))), "<=",
                                                  b["altitude error |mean|"], "m",
                                                  f"mean {float(np.mean(ez)):+.4f} m {where}")),
    ]


STAGE_CRITERIA = {"takeoff": takeoff_criteria, "altitude": altitude_criteria, "heading": heading_criteria,
                  "pattern": pattern_criteria, "mission": mission_criteria}
"""The per-stage criteria of tooling.md §7.4 / cubs2.md §10, by stage (mission) name."""


def stage_checks(t: StageTable, path=None) -> list[Check]:
    """Integrity, then the stage's criteria; each check on its own (a broken one fails with its reason).

    With ``path`` (the planned path flown), the stages of :data:`PATH_STAGES` also get
    :func:`path_criteria`."""
    out = integrity_checks(t)
    # a windy variant "<stage>_wind" is judged by its stage's criteria (plus the wind's, run_stage)
    criteria = STAGE_CRITERIA.get(t.mode) or STAGE_CRITERIA.get(t.mode.removesuffix("_wind"))
    if criteria is None:
        out.append(condition(t.mode, "stage criteria", False,
                             f"no criteria for stage {t.mode!r}; known: {', '.join(STAGE_CRITERIA)}"))
        return out
    out += [guarded(t.mode, name, evaluate) for name, evaluate in criteria(t)]
    if path is not None and t.mode in PATH_STAGES and len(t):
        try:
            path_checks = path_criteria(t, path)
        except Exception as err:
            out.append(Check(t.mode, "path tracking", False, None, None, "", "",
                             f"could not compare with the planned path: {type(err).__name__}: {err}"))
        else:
            out += [guarded(t.mode, name, evaluate) for name, evaluate in path_checks]
    return out


# --- metrics -------------------------------------------------------------------------------------


def _first_time(time_s, mask):
    idx = np.flatnonzero(mask)
    return float(time_s[idx[0]]) if idx.size else None


def stage_metrics(t: StageTable, trace: Trace) -> dict:
    """Measured values of a stage for the reports (rounded to 6 significant digits by the HTML)."""
    if not len(t):
        return {"rows": 0}
    c = t.column
    time_s = c("time")
    m = {
        "rows": len(t), "duration_s": float(time_s[-1]),
        "final_x_m": t.final("x"), "final_y_m": t.final("y"), "final_z_m": t.final("z"),
        "min_x_m": float(np.min(c("x"))), "max_x_m": float(np.max(c("x"))),
        "min_y_m": float(np.min(c("y"))), "max_y_m": float(np.max(c("y"))),
        "max_z_m": float(np.max(c("z"))), "tail_mean_z_m": float(np.mean(t.tail("z"))),
        "final_airspeed_m_s": t.final("airspeed"), "tail_min_airspeed_m_s": float(np.min(t.tail("airspeed"))),
        "max_abs_roll_rad": float(np.max(np.abs(c("roll")))),
        "final_yaw_rad": t.final("yaw"), "final_heading_deg": math.degrees(t.final("heading")),
        "laps": float(np.max(c("laps"))), "final_waypoint": t.final("current_waypoint"),
        "final_mission_phase": t.final("mission_phase"),
    }
    airborne = c("airborne") > 0.5
    m["first_airborne_s"] = _first_time(time_s, airborne)
    if (~airborne).any():
        m["grounded_min_throttle"] = float(np.min(c("stick_throttle")[~airborne]))
    if airborne.any():
        m["airborne_min_throttle"] = float(np.min(c("stick_throttle")[airborne]))
    # The takeoff phase (outer loop status.phase: 1 ground roll .. 5 cruise) and its transitions.
    if "outer_loop.status.phase" in trace.columns:
        phase = trace.column("outer_loop.status.phase")
        for p in (ol.Phase.ROTATION, ol.Phase.CLIMB_OUT, ol.Phase.HANDOVER, ol.Phase.CRUISE):
            m[f"phase_{p.name.lower()}_from_s"] = _first_time(time_s, phase == int(p))
    if "mission_logic.mission_status.landing" in trace.columns:
        m["landing_latched_s"] = _first_time(time_s, trace.column("mission_logic.mission_status.landing") > 0.5)
    return m


def pattern_summary_metrics(t: StageTable) -> dict:
    """The summary's pattern metrics (cubs2.md §10), to 3 decimals."""
    return {"pattern_duration_s": round(t.final("time"), 3), "pattern_laps": round(float(np.max(t.column("laps"))), 3),
            "pattern_max_altitude_m": round(float(np.max(t.column("z"))), 3),
            "pattern_final_altitude_m": round(t.final("z"), 3),
            "pattern_final_heading_deg": round(math.degrees(t.final("heading")), 3),
            "pattern_final_waypoint": round(t.final("current_waypoint"), 3)}


# --- plots ---------------------------------------------------------------------------------------


def unwrap(angle_rad) -> np.ndarray:
    """Unwrapped angles: add -2 pi after a step above +pi, +2 pi after one below -pi (tooling.md §7.5)."""
    a = np.asarray(angle_rad, dtype=float)
    if a.size == 0:
        return a.copy()
    steps = np.diff(a)
    correction = np.concatenate([[0.0], np.cumsum(np.where(steps > math.pi, -2 * math.pi,
                                                           np.where(steps < -math.pi, 2 * math.pi, 0.0)))])
    return a + correction


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _route_axes(ax, t: StageTable, waypoints, numbered: bool, path=None):
    wp = np.asarray(waypoints, dtype=float)
    ax.plot(wp[:, 0], wp[:, 1], "--", color="0.45", marker="o", ms=4, lw=1.2, label="waypoint route")
    if path is not None:
        xy = path.closed_path_xy()
        ax.plot(xy[:, 0], xy[:, 1], color="C1", lw=1.2, label="planned path")
    if numbered:
        for i, (x, y, _) in enumerate(wp):
            ax.annotate(str(i), (x, y), textcoords="offset points", xytext=(6, 6), fontsize=10, color="0.25")
    ax.plot(t.column("x"), t.column("y"), color="C0", lw=1.6, label="flown track")
    ax.plot(t.column("x")[:1], t.column("y")[:1], "o", color="C2", label="start")
    ax.plot(t.column("x")[-1:], t.column("y")[-1:], "s", color="C3", label="end")
    ax.set_xlabel("east x [m]")
    ax.set_ylabel("north y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def _pair(ax, time_s, command, actual, command_label, actual_label, ylabel, extra=()):
    ax.plot(time_s, command, "--", color="C1", lw=1.3, label=command_label)
    for values, label, colour in extra:
        ax.plot(time_s, values, ":", color=colour, lw=1.3, label=label)
    ax.plot(time_s, actual, color="C0", lw=1.2, label=actual_label)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def _altitude(ax, t):
    command, z = t.column("desired_altitude"), t.column("z")
    label = "altitude command" if not np.array_equal(command, z) else "altitude command (none: the actual z)"
    _pair(ax, t.column("time"), command, z, label, "altitude z", "altitude z [m]")


def _heading(ax, t):
    command, course = (np.degrees(unwrap(t.column(c))) for c in ("desired_heading", "heading"))
    _pair(ax, t.column("time"), command, course, "heading command", "course atan2(vy, vx)", "heading, unwrapped [deg]")


def _bank(ax, t, inner: bool = False):
    extra = (((np.degrees(t.column("inner_roll_command")), "inner bank setpoint (surrogate)", "C2"),) if inner else ())
    _pair(ax, t.column("time"), np.degrees(t.column("roll_command")), np.degrees(t.column("roll")),
          "bank command (outer loop)", "bank (roll)", "bank [deg]", extra)


def _pitch(ax, t, tecs: bool = False):
    extra = (((np.degrees(t.column("tecs_pitch_command")), "TECS pitch command", "C2"),) if tecs else ())
    _pair(ax, t.column("time"), np.degrees(t.column("pitch_command")), np.degrees(t.column("pitch")),
          "pitch command (surrogate setpoint)", "pitch", "B321 pitch, + nose-down [deg]", extra)


def _throttle_elevator(ax, t):
    time_s = t.column("time")
    ax.plot(time_s, t.column("stick_throttle"), "--", color="C1", lw=1.3, label="throttle stick")
    ax.plot(time_s, t.column("surface_thr"), color="C0", lw=1.0, label="throttle surface")
    ax.plot(time_s, t.column("stick_pitch"), "--", color="C3", lw=1.3, label="pitch stick (+ nose-down)")
    ax.plot(time_s, t.column("surface_elev"), color="C2", lw=1.0, label="elevator surface (+ nose-up)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("normalised command [1]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def summary_figure(t: StageTable, waypoints, title: str | None = None, path=None):
    """The 3 x 2 summary (14 x 12 in): track, route and planned path, altitude, heading, bank, pitch,
    throttle/elevator."""
    plt = _pyplot()
    fig, axes = plt.subplots(3, 2, figsize=(14, 12), dpi=DPI)
    _route_axes(axes[0, 0], t, waypoints, numbered=False, path=path)
    axes[0, 0].set_title("top-down track")
    _altitude(axes[0, 1], t)
    axes[0, 1].set_title("altitude")
    _heading(axes[1, 0], t)
    axes[1, 0].set_title("heading")
    _bank(axes[1, 1], t)
    axes[1, 1].set_title("bank")
    _pitch(axes[2, 0], t)
    axes[2, 0].set_title("pitch")
    _throttle_elevator(axes[2, 1], t)
    axes[2, 1].set_title("throttle and elevator: command vs response")
    fig.suptitle(title or f"CUBS2 {t.mode} stage (outer loop through the stabilizer surrogate)")
    fig.tight_layout()
    return fig


def topdown_figure(t: StageTable, waypoints, path=None):
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 7), dpi=DPI)
    _route_axes(ax, t, waypoints, numbered=True, path=path)
    ax.set_title(f"CUBS2 {t.mode}: top-down track (numbered route points)")
    fig.tight_layout()
    return fig


def _single(t: StageTable, draw, title: str):
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 4), dpi=DPI)
    draw(ax, t)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def actuators_figure(t: StageTable):
    plt = _pyplot()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 7), dpi=DPI, sharex=True)
    time_s = t.column("time")
    a1.plot(time_s, t.column("stick_throttle"), "--", color="C1", lw=1.3, label="throttle stick")
    a1.plot(time_s, t.column("surface_thr"), color="C0", lw=1.0, label="throttle surface (200 Hz hold)")
    a1.set_ylabel("throttle [1]")
    a1.set_title(f"CUBS2 {t.mode}: throttle")
    a2.plot(time_s, t.column("stick_pitch"), "--", color="C1", lw=1.3, label="pitch stick (+ nose-down)")
    a2.plot(time_s, t.column("surface_elev"), color="C0", lw=1.0, label="elevator surface (+ nose-up)")
    a2.set_ylabel("elevator [1]")
    a2.set_title("elevator")
    a2.set_xlabel("time [s]")
    for ax in (a1, a2):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig


def attitude_figure(t: StageTable):
    plt = _pyplot()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 7), dpi=DPI, sharex=True)
    _bank(a1, t, inner=True)
    a1.set_title(f"CUBS2 {t.mode}: bank")
    a1.set_xlabel("")
    _pitch(a2, t, tecs=True)
    a2.set_title("pitch")
    fig.tight_layout()
    return fig


def pattern_figures(t: StageTable, waypoints, path=None) -> dict:
    """The pattern stage's plots (tooling.md §7.5), by file stem; ``path`` the planned path, drawn when given."""
    return {
        "cubs2-qualification-summary": summary_figure(t, waypoints, "CUBS2 pattern stage: open-model scenario summary",
                                                      path),
        "pattern-topdown": topdown_figure(t, waypoints, path),
        "pattern-altitude": _single(t, _altitude, "CUBS2 pattern: altitude command vs actual"),
        "pattern-heading": _single(t, _heading, "CUBS2 pattern: heading command vs actual"),
        "pattern-actuators": actuators_figure(t),
        "pattern-attitude": attitude_figure(t),
    }


def mission_figures(t: StageTable, waypoints, path=None) -> dict:
    """A mission's plots: the pattern's full set, else ``<mode>-summary``."""
    if t.mode.removesuffix("_wind") == "pattern":
        return pattern_figures(t, waypoints, path)
    return {f"{t.mode}-summary": summary_figure(t, waypoints, path=path)}


# --- the harness ---------------------------------------------------------------------------------


SUMMARY_FILES = ("summary.json", "summary.html", "summary.md", "cubs2-qualification-summary.png")
"""The vehicle-level files of the summary (beside the mission folders)."""
MISSION_TRAJECTORY = "mission-trajectory.csv"


def ordered(missions: dict) -> list:
    """The missions in the reference's stage order, any other after them (in the given order)."""
    known = [missions[n] for n in STAGE_ORDER if n in missions]
    return known + [m for n, m in missions.items() if n not in STAGE_ORDER]


@dataclass
class StageResult:
    """What one stage produced (in memory; the files are in its folder)."""

    name: str
    checks: list
    metrics: dict
    table: StageTable | None = None
    wall_time_s: float = 0.0
    files: list = field(default_factory=list)
    trajectory: object = None
    """The canonical 7-column log (:class:`qualification.trajectory_log.TrajectoryLog`), when it could be formed."""


def _simulate(mission, label: str, progress):
    report = None if progress is None else (lambda fraction: progress(label, fraction))
    flown = flight.fly(mission, progress=report)
    return Trace(flown.columns, flown.data)


def run_stage(mission, out_dir: Path, progress=None) -> StageResult:
    """Fly, check and write one stage; never raises (a failure is a failing check)."""
    name = mission.name
    folder = artifacts.under(out_dir, name)
    checks: list[Check] = []
    start = time.perf_counter()
    try:
        trace = _simulate(mission, f"{mission.vehicle}/{name}", progress)
    except Exception as err:  # a stage that cannot fly is reported, the others still run
        trace = None
        checks.append(Check(name, "simulation", False, None, None, "", "",
                            f"could not simulate: {type(err).__name__}: {err}"))
    wall = time.perf_counter() - start
    result = StageResult(name, checks, {"wall_time_s": wall}, wall_time_s=wall)
    if trace is None:
        _write(result, folder, mission, None, None)
        return result
    checks.append(Check(name, "simulation", True, float(trace.time_s[-1]) if len(trace.time_s) else 0.0, None, "",
                        "s", f"simulated {mission.duration_s:g} s in {wall:.1f} s wall"))
    try:
        table = stage_table(trace, mission)
    except Exception as err:
        checks.append(Check(name, "stage table", False, None, None, "", "",
                            f"could not normalise the trace: {type(err).__name__}: {err}"))
        _write(result, folder, mission, trace, None)
        return result
    result.table = table
    checks += stage_checks(table, _planned_or_none(mission))
    if getattr(mission, "wind", None) is not None:
        try:
            from vehicles import registry
            from vehicles.cubs2 import gains as cubs2_gains

            gravity = registry.vehicle(mission.vehicle).parameters.mass.gravity_m_s2
            found, result.metrics["wind"] = wind.fixed_wing_checks(
                name, mission, trace, cubs2_gains.ATTITUDE.roll_limit_rad, gravity)
            checks += found
        except Exception as err:
            checks.append(Check(name, "wind bounds", False, None, None, "", "",
                                f"could not evaluate: {type(err).__name__}: {err}"))
    try:
        result.metrics.update(stage_metrics(table, trace))
    except Exception as err:
        result.metrics["metrics_error"] = f"{type(err).__name__}: {err}"
    if mission.duration_s > 0 and wall > 0:
        result.metrics["real_time_factor"] = mission.duration_s / wall
    _write(result, folder, mission, trace, table)
    return result


def _write(result: StageResult, folder: Path, mission, trace, table) -> None:
    """The stage's artifacts; a failure to write is a failing check, not an exception."""
    name = result.name
    extra = []
    try:
        if table is not None:
            extra.append(table.write_csv(folder / f"{name}.csv"))
        traj = None
        if trace is not None:
            try:
                traj = trajectory(trace, "plant.state.position_world", "navigation.navigation_estimate.euler_rpy")
            except Exception as err:
                result.checks.append(Check(name, "trajectory log", False, None, None, "", "",
                                           f"could not form the 7-column log: {type(err).__name__}: {err}"))
        figures = {}
        if table is not None and len(table):
            try:
                figures = mission_figures(table, mission.waypoints_enu_m, _planned_or_none(mission))
                windy = wind.figure(trace, mission) if trace is not None else None
                if windy is not None:
                    figures[f"{name}-wind"] = windy
            except Exception as err:
                result.checks.append(Check(name, "plots", False, None, None, "", "",
                                           f"could not draw the plots: {type(err).__name__}: {err}"))
        written = reports.write_mission(folder, mission.vehicle, name, result.checks, result.metrics, trace, traj, figures,
                                        mission.description, extra_files=extra,
                                        playback_html=playback.for_report(mission, trace))
        result.files = written + extra
        result.trajectory = traj
    except Exception as err:
        result.checks.append(Check(name, "artifacts", False, None, None, "", "",
                                   f"could not write the artifacts: {type(err).__name__}: {err}"))


def qualify(vehicle, missions: dict, out_dir, options=None, progress=None) -> list[Check]:
    """Fly, check and report the ``missions`` (by name) of ``vehicle`` (CUBS2) into ``out_dir``; every check,
    never raising.

    ``options`` (:class:`qualification.qualify.Options`) is accepted and ignored: its noise and
    seed are RDD2 sensor settings and the CUBS2 scenarios are noiseless truth feedback (the
    summary names the options given). ``progress(label, fraction)`` reports the simulation of
    each mission. Files are written into ``out_dir`` as they are produced; ``qualify`` gives a
    fresh staging folder and replaces the old evidence when this returns.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stages = ordered(missions)
    results = []
    for mission in stages:
        result = run_stage(mission, out, progress)
        if mission.name == "mission" and result.trajectory is not None:
            from .trajectory_log import write_log

            try:
                write_log(out / MISSION_TRAJECTORY, result.trajectory)
            except Exception as err:
                result.checks.append(Check(mission.name, "mission trajectory", False, None, None, "", "",
                                           f"could not write {MISSION_TRAJECTORY}: {type(err).__name__}: {err}"))
        results.append(result)
    checks = [c for r in results for c in r.checks]
    try:
        _summary(vehicle.name, out, results, checks, {m.name: m for m in stages}, options)
    except Exception as err:
        failure = Check("summary", "summary report", False, None, None, "", "",
                        f"could not write the summary: {type(err).__name__}: {err}")
        checks.append(failure)
    failed = [c for c in checks if not c.passed]
    if failed:
        print("open-model scenario assertion failed: " + "; ".join(f"{c.stage}: {c.name}: {c.describe()}"
                                                                    for c in failed), file=sys.stderr)
    return checks


def _options_sentence(options) -> str:
    """What the summary says about the RDD2 noise options (named when they were given)."""
    given = []
    if options is not None and getattr(options, "seed", None) is not None:
        given.append(f"--seed {options.seed}")
    if options is not None and getattr(options, "noise", True) is False:
        given.append("--no-noise")
    if given:
        return (f"{' and '.join(given)} {'was' if len(given) == 1 else 'were'} given and ignored: CUBS2 has no "
                f"sensor noise (the scenarios feed the plant truth to the outer loop).")
    return "The --no-noise and --seed options do not apply: the scenarios feed the plant truth to the outer loop."


def _summary(vehicle: str, out: Path, results: list, checks: list, missions: dict, options=None) -> None:
    metrics, pattern_metrics = {}, {}
    figures = {}
    pattern = next((r for r in results if r.name == "pattern" and r.table is not None and len(r.table)), None)
    if pattern is not None:
        pattern_metrics = pattern_summary_metrics(pattern.table)
        metrics.update(pattern_metrics)
        figures["cubs2-qualification-summary"] = summary_figure(
            pattern.table, missions["pattern"].waypoints_enu_m, "CUBS2 pattern stage: open-model scenario summary",
            _planned_or_none(missions["pattern"]))
    for r in results:
        metrics[f"{r.name}_wall_time_s"] = round(r.wall_time_s, 3)
    summary = {r.name: {"passed": all(c.passed for c in r.checks), "checks": len(r.checks),
                        "failed": [c.name for c in r.checks if not c.passed],
                        "report": f"{r.name}/report.html", "stage_csv": f"{r.name}/{r.name}.csv",
                        "wall_time_s": round(r.wall_time_s, 3)} for r in results}
    plots = ", ".join(f"{r.name}/plots/{p.name}" for r in results for p in r.files if p.suffix == ".png")
    shown = ", ".join(f"{k} {v:g}" for k, v in pattern_metrics.items())
    intro = (f"{DISCLAIMER} Stages in order: {', '.join(r.name for r in results)}; each stage is checked (trace "
             f"integrity, then the criteria of tooling.md §7.4) even when another fails. {_options_sentence(options)}"
             + (f" Pattern metrics: {shown}." if shown else "") + (f" Plots: {plots}." if plots else ""))
    reports.write_summary(out, vehicle, summary, checks, metrics, TITLE, intro, figures)
