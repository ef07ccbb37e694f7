"""The RDD2 mission trace report (tooling.md §9 mapped onto Drake): ``flight-diagrams mission-report optical|gps|FILE.toml``.

A trace report, not flight acceptance or mission qualification: it flies (or
replays) one explicit mission, validates the trace, and writes into the output
folder (default ``artifacts/vehicles/rdd2/mission-report/<mode>/``)::

    drake-selected.csv      time_s + the TRACE_COLUMNS signals, one row per output instant
    drake-receipt.json      the receipt of that CSV (schema below)
    rdd2-<mode>-mission.png ground track, altitude, navigation error, estimator health, aiding, motors
    rdd2-<mode>-mission.html self-contained: the PNG inlined, the JSON report in a <pre>
    report.json             the observation report (schema ``rdd2-mission-trace-report-v1``)

Modes: ``optical`` flies ``eskf_optical_flow`` (velocity-only aiding: absolute
position drift is reported with no threshold), ``gps`` flies ``eskf_gps`` (the
0.5 m navigation-error criterion is shown as a model diagnostic). No pass/fail
verdict is issued in either mode.

A user's own mission: in place of the mode, the path of a mission file (``*.toml``) of a
multirotor vehicle, loaded and validated exactly as the shipped ones
(:func:`vehicles.missions.load`); its ``navigation.source`` picks the mode (``optical_flow``
-> optical, ``gps`` -> gps; a truth mission has no aiding to report and is refused). Its
report goes to ``artifacts/vehicles/<vehicle>/mission-report/<mission name>/`` by default,
its files are named ``<vehicle>-<mission name>-mission.*``, and its receipt names the file
(relative to the project, else absolute; a file outside the package sources makes the
tree dirty, as below).

Live run (the default): the mission's own duration and output step (45 s at a 5 ms step
for the shipped ones); ``--stop-time`` and ``--step`` override (the step must be a multiple
of 5 ms, the stop time a multiple of the step and at most 3600 s, the longest mission
duration: at most 720,001 samples, checked before anything flies). The source tree is
checked before and after the run with
:func:`qualification.provenance.git_state` (package sources, ``pyproject.toml``)
extended to the mission file (it must be tracked and lie among the package
sources). A dirty tree is labelled ``<revision>-dirty``, never as the clean
revision; a tree that changed during the run is labelled as such.

Replay (``--drake-csv TRACE.csv --drake-receipt RECEIPT.json``, aliases
``--replay``/``--receipt``) re-renders the report from a receipted trace without
simulating. The receipt (JSON object, exactly these keys) must match:

==================  =============================================================
``schema``          ``rdd2-mission-trace-receipt-v1``
``engine``          ``drake``
``mode``            the requested mode
``model``           the mode's mission name (``eskf_optical_flow`` / ``eskf_gps``)
``mission_file``    the mission file, relative to the project (``vehicles/rdd2/missions/<name>.toml``)
``mission_sha256``  the SHA-256 of that file now (64 lowercase hex digits)
``compiler``        exactly ``{"name": "Drake", "identity": "drake==<v>", "revision": "<v>"}`` (installed drake)
``model_revision``  the checkout's git revision (null only outside a git checkout)
``model_dirty``     true/false: the tree was dirty when the trace was produced (null with a null revision)
``stop_time_s``     JSON number (not a boolean), finite, = the requested stop time within 1e-12
``step_s``          JSON number, finite, = the requested step within 1e-12
``csv_sha256``      64 lowercase hex digits, the SHA-256 of the trace CSV
``columns``         the CSV header, which must be exactly TRACE_COLUMNS
==================  =============================================================

Trace validation (live and replay, before anything is written): a header row,
every row as wide as the header and every value a finite number, time starting
at 0, strictly increasing, every step equal to the step within 1e-9 s, the last
sample at the stop time and round(stop / step) + 1 samples (9001 by default).

Fail-closed: every refusal is one ``ValueError`` line (exit 2 from the CLI) and
nothing is written; the outputs are committed together at the end through
:mod:`qualification.artifacts` temporary files, so an error while rendering
leaves no partial artifact.
"""

from __future__ import annotations

import base64
import contextlib
import csv
import hashlib
import html
import importlib.metadata
import io
import json
import math
import re
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from . import artifacts, provenance, reports

RECEIPT_SCHEMA = "rdd2-mission-trace-receipt-v1"
REPORT_SCHEMA = "rdd2-mission-trace-report-v1"
ENGINE = "drake"
DEFAULT_STOP_TIME_S = 45.0
DEFAULT_STEP_S = 0.005
MAX_STOP_TIME_S = 3600.0
"""The longest stop time: the longest mission duration (:data:`vehicles.missions.DURATION_S`)."""
MAX_SAMPLES = 1_000_000
"""The most output samples of a report (:data:`vehicles.missions.MAX_OUTPUT_SAMPLES`)."""
BASE_STEP_S = 0.005
"""Every output step is a multiple of the 5 ms guidance tick (the missions' output step)."""
GPS_DIAGNOSTIC_CRITERION_M = 0.5
CADENCE_TOLERANCE_S = 1e-9
RECEIPT_TOLERANCE = 1e-12
PURPOSE = "trace report, not flight acceptance or mission qualification"
SCOPE_SENTENCE = "Trace report only: this is not flight acceptance or mission qualification."
DEFAULT_OUT = Path("artifacts") / "vehicles" / "rdd2" / "mission-report"
CSV_NAME = f"{ENGINE}-selected.csv"
RECEIPT_NAME = f"{ENGINE}-receipt.json"
REPORT_NAME = "report.json"
DPI = 160


@dataclass(frozen=True)
class Mode:
    """One report mode: the mission it flies, the aiding it names and the aiding flags it counts."""

    name: str
    mission: str
    aiding: str
    aiding_signals: tuple[str, ...]
    vehicle: str = "rdd2"
    """The vehicle that flies ``mission``."""
    stem: str = ""
    """The output files' stem (default ``rdd2-<name>``, a user's mission ``<vehicle>-<mission>``)."""

    @property
    def file_stem(self) -> str:
        return self.stem or f"{self.vehicle}-{self.name}"


MODES = {
    "optical": Mode("optical", "eskf_optical_flow", "optical flow",
                    ("estimator_status.optical_flow_correction_accepted",)),
    "gps": Mode("gps", "eskf_gps", "GPS position and velocity",
                ("estimator_status.gps_position_correction_accepted",
                 "estimator_status.gps_velocity_correction_accepted")),
}

_XYZ = ("x", "y", "z")
POSITION = tuple(f"plant.state.position_world.{a}" for a in _XYZ)
REFERENCE = tuple(f"reference.position_world.{a}" for a in _XYZ)
ESTIMATE = tuple(f"estimator.position_world.{a}" for a in _XYZ)
STATUS = tuple(f"estimator_status.{n}" for n in (
    "initialized", "prediction_accepted", "mocap_correction_accepted", "optical_flow_correction_accepted",
    "gps_position_correction_accepted", "gps_velocity_correction_accepted", "consecutive_rejected_corrections",
    "correction_outcome", "recovery_stage"))
MOTORS = tuple(f"controller.rotor_command.{i}" for i in range(1, 5))
TRACE_COLUMNS = ("time_s", *POSITION, *REFERENCE, *ESTIMATE, "mission.mission_phase", "estimator.valid",
                 *STATUS, *MOTORS)
"""The selected CSV's header: the signals the report is computed from (navigation error = |estimate - position|)."""

GATE_REJECTED = 3
"""``estimator_status.correction_outcome`` of a correction refused by the innovation gate."""
_HEX64 = re.compile(r"[0-9a-f]{64}")
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
RECEIPT_KEYS = ("schema", "engine", "mode", "model", "mission_file", "mission_sha256", "compiler",
                "model_revision", "model_dirty", "stop_time_s", "step_s", "csv_sha256", "columns")


# --- arguments ---------------------------------------------------------------------------------


def _finite(value) -> bool:
    """A real number (not a bool) that is finite as a float (a JSON integer may be too large for one)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def output_grid(stop_time_s=None, step_s=None, default_stop_s: float = DEFAULT_STOP_TIME_S,
                default_step_s: float = DEFAULT_STEP_S) -> tuple[float, float, int]:
    """``(stop, step, samples)``; refuses a step that is not a multiple of 5 ms, a stop time off the step grid
    or beyond :data:`MAX_STOP_TIME_S`, and more than :data:`MAX_SAMPLES` samples (before anything is allocated)."""
    stop = default_stop_s if stop_time_s is None else stop_time_s
    step = default_step_s if step_s is None else step_s
    for flag, value in (("--stop-time", stop), ("--step", step)):
        if not _finite(value) or value <= 0:
            raise ValueError(f"{flag} must be a finite number > 0 s, got {value!r}")
    stop, step = float(stop), float(step)
    if stop > MAX_STOP_TIME_S:
        raise ValueError(f"--stop-time must be at most {MAX_STOP_TIME_S:g} s (the longest mission), got {stop!r}")
    ticks = step / BASE_STEP_S
    if abs(ticks - round(ticks)) > 1e-9:
        raise ValueError(f"--step must be a multiple of {BASE_STEP_S} s, got {step!r}")
    if step > stop:
        raise ValueError(f"--step {step!r} s must not exceed --stop-time {stop!r} s")
    intervals = stop / step
    if abs(intervals - round(intervals)) > 1e-9:
        raise ValueError(f"--stop-time must be a multiple of --step {step!r} s, got {stop!r}")
    if intervals + 1 > MAX_SAMPLES:
        raise ValueError(f"--stop-time {stop!r} s at --step {step!r} s gives {int(round(intervals)) + 1} samples, "
                         f"at most {MAX_SAMPLES}")
    return stop, step, int(round(intervals)) + 1


# --- identity and provenance -------------------------------------------------------------------


def compiler_identity() -> dict:
    """The engine identity a receipt must name: the installed drake distribution."""
    try:
        version = importlib.metadata.version("drake")
    except importlib.metadata.PackageNotFoundError:
        version = None
    return {"name": "Drake", "identity": f"drake=={version}", "revision": version}


def python_identity() -> dict:
    """The interpreter that runs the reporter: its path, resolved file and SHA-256."""
    resolved = Path(sys.executable).resolve()
    return {"path": sys.executable, "resolved_path": str(resolved), "sha256": provenance.sha256(resolved)}


def mission_file(mode: Mode):
    """``(mission, path, path relative to the project)`` for ``mode``'s shipped mission."""
    from vehicles import missions

    m = missions.mission(mode.vehicle, mode.mission)
    return (m, *_project_path((missions.PACKAGE_ROOT / m.source).resolve()))


def _project_path(path: Path) -> tuple[Path, str]:
    """``(path, its name in a receipt)``: relative to the project when inside it, else absolute."""
    try:
        return path, path.relative_to(provenance.PROJECT_ROOT).as_posix()
    except ValueError:
        return path, str(path)


def resolve(spec: str):
    """``(mode, mission, path, receipt name)`` of ``optical``, ``gps`` or a multirotor mission file ``*.toml``."""
    from vehicles import missions, registry

    if spec in MODES:
        return (MODES[spec], *mission_file(MODES[spec]))
    if not spec.endswith(".toml"):
        raise ValueError(f"mode must be one of {', '.join(MODES)} or a mission file (*.toml), got {spec!r}")
    path = Path(spec).expanduser().resolve()
    m = missions.load(path)
    kind = registry.vehicle(m.vehicle).mission_kind
    if kind != "multirotor":
        raise ValueError(f"{m.source}: a {kind} mission ({m.vehicle}); the mission report is of multirotor missions")
    sources = {"optical_flow": "optical", "gps": "gps"}
    if m.navigation_source not in sources:
        raise ValueError(f"{m.source}: navigation.source must be optical_flow or gps for a mission report (it reports "
                         f"the aided estimator), got {m.navigation_source!r}")
    base = MODES[sources[m.navigation_source]]
    mode = replace(base, mission=m.name, vehicle=m.vehicle, stem=f"{m.vehicle}-{m.name}")
    return (mode, m, *_project_path(path))


def source_tree(mission_path: Path) -> dict:
    """:func:`provenance.git_state` extended to the scenario file: untracked, or outside the sources, is dirty."""
    state = provenance.git_state()
    if state["revision"] is None:
        return {**state, "mission_sha256": provenance.sha256(mission_path)}
    dirty = list(state["dirty_files"])
    try:
        rel = mission_path.resolve().relative_to(provenance.PROJECT_ROOT)
    except ValueError:
        dirty.append(f"{mission_path} (outside the project)")
    else:
        if rel.parts[0] not in provenance.SOURCE_FOLDERS:
            dirty.append(f"{rel.as_posix()} (outside the package sources)")
        elif provenance._git("ls-files", "--error-unmatch", "--", rel.as_posix()) is None:
            dirty.append(f"{rel.as_posix()} (not tracked)")
    return {"revision": state["revision"], "dirty": bool(dirty), "dirty_files": dirty,
            "mission_sha256": provenance.sha256(mission_path)}


def revision_label(revision, dirty, changed: bool = False) -> str:
    """The revision as the report shows it: never the bare revision unless the tree was clean."""
    if revision is None:
        return "unknown revision (not a git checkout)"
    if changed:
        return f"{revision}-dirty (source tree changed during the run)"
    return revision if dirty is False else f"{revision}-dirty"


# --- trace reading and validation --------------------------------------------------------------


def read_trace(label: str, raw: bytes) -> tuple[tuple[str, ...], np.ndarray]:
    """``(header, data)`` of a trace CSV; every value must be a number (finiteness is checked later)."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{label}: not UTF-8 text") from None
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as err:
        raise ValueError(f"{label}: not a valid CSV ({err})") from None
    if not rows:
        raise ValueError(f"{label}: empty file (no header row)")
    header = tuple(rows[0])
    if not header or all(not c.strip() for c in header):
        raise ValueError(f"{label}: row 1 (the header) is blank")
    if len(set(header)) != len(header):
        raise ValueError(f"{label}: the header repeats a column")
    if len(rows) < 2:
        raise ValueError(f"{label}: no data rows")
    data = np.empty((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise ValueError(f"{label}: row {i + 2} has {len(row)} fields, the header has {len(header)}")
        for j, cell in enumerate(row):
            if not _NUMBER.fullmatch(cell):
                raise ValueError(f"{label}: row {i + 2}, column {header[j]!r}: {cell!r} is not a number")
            data[i, j] = float(cell)
    return header, data


def validate_trace(label: str, columns, data: np.ndarray, stop_time_s: float, step_s: float) -> dict:
    """tooling.md §9.5: finite, starts at 0, strictly increasing, exact cadence, complete coverage."""
    columns = tuple(columns)
    if columns[:1] != ("time_s",):
        raise ValueError(f"{label}: the first column must be time_s, got {columns[:1]}")
    if data.ndim != 2 or data.shape[1] != len(columns) or data.shape[0] == 0:
        raise ValueError(f"{label}: expected (samples, {len(columns)}) values, got shape {data.shape}")
    bad = np.argwhere(~np.isfinite(data))
    if bad.size:
        i, j = (int(v) for v in bad[0])
        raise ValueError(f"{label}: row {i + 2}, column {columns[j]!r}: value {float(data[i, j])!r} is not finite")
    t = data[:, 0]
    if abs(t[0]) > CADENCE_TOLERANCE_S:
        raise ValueError(f"{label}: time must start at 0 s, first sample at {float(t[0])!r} s")
    dt = np.diff(t)
    order = np.flatnonzero(~(dt > 0))
    if order.size:
        k = int(order[0]) + 1
        raise ValueError(f"{label}: time must increase strictly; row {k + 2} has time_s {float(t[k])!r} "
                         f"after {float(t[k - 1])!r}")
    off = np.flatnonzero(np.abs(dt - step_s) > CADENCE_TOLERANCE_S)
    if off.size:
        k = int(off[0]) + 1
        raise ValueError(f"{label}: cadence must be exactly {step_s!r} s; row {k + 2} is {float(dt[k - 1]):.9g} s "
                         f"after the previous sample")
    expected = int(round(stop_time_s / step_s)) + 1
    if len(t) != expected or abs(t[-1] - stop_time_s) > CADENCE_TOLERANCE_S:
        raise ValueError(f"{label}: incomplete coverage: {len(t)} samples ending at {float(t[-1])!r} s, "
                         f"expected {expected} samples from 0 to {stop_time_s!r} s")
    return {"start_time_s": float(t[0]), "end_time_s": float(t[-1]), "samples": int(len(t)),
            "strictly_increasing_time": True, "cadence_s": step_s, "finite": True, "complete_coverage": True}


def select(columns, data: np.ndarray, label: str = "trace") -> np.ndarray:
    """The TRACE_COLUMNS of a full mission trace, in order."""
    columns = list(columns)
    missing = [c for c in TRACE_COLUMNS if c not in columns]
    if missing:
        raise ValueError(f"{label}: missing the column(s) {', '.join(missing)}")
    return np.column_stack([data[:, columns.index(c)] for c in TRACE_COLUMNS])


# --- receipts ----------------------------------------------------------------------------------


def make_receipt(mode: Mode, mission_rel: str, mission_sha256: str, revision, dirty, stop_time_s: float,
                 step_s: float, csv_sha256: str, columns=TRACE_COLUMNS) -> dict:
    """The receipt of a trace CSV (keys in RECEIPT_KEYS order)."""
    return {"schema": RECEIPT_SCHEMA, "engine": ENGINE, "mode": mode.name, "model": mode.mission,
            "mission_file": mission_rel, "mission_sha256": mission_sha256, "compiler": compiler_identity(),
            "model_revision": revision, "model_dirty": None if revision is None else bool(dirty),
            "stop_time_s": stop_time_s, "step_s": step_s, "csv_sha256": csv_sha256, "columns": list(columns)}


def _hex64(value) -> bool:
    return isinstance(value, str) and _HEX64.fullmatch(value) is not None


def check_receipt(label: str, raw: bytes, *, mode: Mode, mission_rel: str, mission_sha256: str, revision,
                  stop_time_s: float, step_s: float, csv_sha256: str) -> dict:
    """The parsed receipt if it matches exactly (tooling.md §9.4 with engine ``drake``), else one ValueError line."""
    try:
        receipt = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{label}: not a JSON document ({' '.join(str(err).split())})") from None
    if not isinstance(receipt, dict):
        raise ValueError(f"{label}: must be a JSON object, got {type(receipt).__name__}")
    missing = [k for k in RECEIPT_KEYS if k not in receipt]
    if missing:
        raise ValueError(f"{label}: missing field(s) {', '.join(missing)}")
    extra = sorted(set(receipt) - set(RECEIPT_KEYS))
    if extra:
        raise ValueError(f"{label}: unknown field(s) {', '.join(extra)}")

    def exact(key, expected):
        if type(receipt[key]) is not type(expected) or receipt[key] != expected:
            raise ValueError(f"{label}: {key} must be {expected!r}, got {receipt[key]!r}")

    exact("schema", RECEIPT_SCHEMA)
    exact("engine", ENGINE)
    exact("mode", mode.name)
    exact("model", mode.mission)
    exact("mission_file", mission_rel)
    if not _hex64(receipt["mission_sha256"]):
        raise ValueError(f"{label}: mission_sha256 must be 64 lowercase hexadecimal digits")
    if receipt["mission_sha256"] != mission_sha256:
        raise ValueError(f"{label}: mission_sha256 does not match {mission_rel} (the mission file changed since "
                         f"the trace was produced)")
    compiler = compiler_identity()
    if not isinstance(receipt["compiler"], dict) or receipt["compiler"] != compiler:
        raise ValueError(f"{label}: compiler must be exactly {compiler}, got {receipt['compiler']!r}")
    if receipt["model_revision"] != revision or not (revision is None or isinstance(receipt["model_revision"], str)):
        raise ValueError(f"{label}: model_revision {receipt['model_revision']!r} is not the checkout revision "
                         f"{revision!r}")
    dirty = receipt["model_dirty"]
    if not (isinstance(dirty, bool) or (dirty is None and revision is None)):
        raise ValueError(f"{label}: model_dirty must be true or false, got {dirty!r}")
    for key, requested, flag in (("stop_time_s", stop_time_s, "--stop-time"), ("step_s", step_s, "--step")):
        value = receipt[key]
        if not _finite(value):
            raise ValueError(f"{label}: {key} must be a finite number, got {value!r}")
        if abs(value - requested) > RECEIPT_TOLERANCE:
            raise ValueError(f"{label}: {key} is {value!r} but {requested!r} was requested "
                             f"(pass {flag} {value!r} to replay this trace)")
    if not _hex64(receipt["csv_sha256"]):
        raise ValueError(f"{label}: csv_sha256 must be 64 lowercase hexadecimal digits")
    if receipt["csv_sha256"] != csv_sha256:
        raise ValueError(f"{label}: csv_sha256 does not match the trace CSV (the trace is not the receipted one)")
    columns = receipt["columns"]
    if not isinstance(columns, list) or not all(isinstance(c, str) for c in columns):
        raise ValueError(f"{label}: columns must be a list of column names")
    if tuple(columns) != TRACE_COLUMNS:
        raise ValueError(f"{label}: columns are not this reporter's selected columns ({len(columns)} given, "
                         f"{len(TRACE_COLUMNS)} expected)")
    return receipt


# --- observations ------------------------------------------------------------------------------


def _cols(data: np.ndarray, names) -> np.ndarray:
    return data[:, [TRACE_COLUMNS.index(n) for n in names]]


def _col(data: np.ndarray, name: str) -> np.ndarray:
    return data[:, TRACE_COLUMNS.index(name)]


def navigation_error(data: np.ndarray) -> np.ndarray:
    """|estimated - true position| (m) per sample."""
    return np.linalg.norm(_cols(data, ESTIMATE) - _cols(data, POSITION), axis=1)


def _enu(v) -> dict:
    return {"east": float(v[0]), "north": float(v[1]), "up": float(v[2])}


def _short(name: str) -> str:
    return name.rsplit(".", 1)[-1]


def observe(mode: Mode, data: np.ndarray) -> dict:
    """``{"observations", "metrics", "diagnostics"}`` of a validated selected trace (no verdict)."""
    err = navigation_error(data)
    active = _col(data, "mission.mission_phase") > 0.5
    p, ref = _cols(data, POSITION), _cols(data, REFERENCE)
    flags = lambda name: int(np.count_nonzero(_col(data, name) > 0.5))  # noqa: E731
    observations = {
        "estimate_initialized_at_end": bool(_col(data, "estimator_status.initialized")[-1] > 0.5),
        "estimate_valid_at_end": bool(_col(data, "estimator.valid")[-1] > 0.5),
        "prediction_accepted_samples": flags("estimator_status.prediction_accepted"),
        "recovery_stage_active_samples": flags("estimator_status.recovery_stage"),
        "innovation_gate_rejected_samples": int(np.count_nonzero(
            _col(data, "estimator_status.correction_outcome") == GATE_REJECTED)),
        "maximum_consecutive_rejected_corrections": int(np.max(
            _col(data, "estimator_status.consecutive_rejected_corrections"))),
        "mocap_correction_accepted_samples": flags("estimator_status.mocap_correction_accepted"),
        **{f"{_short(s)}_samples": flags(s) for s in mode.aiding_signals},
    }
    metrics = {
        "samples": int(len(data)),
        "final_time_s": float(data[-1, 0]),
        "maximum_absolute_navigation_error_m": float(np.max(err)),
        "rms_navigation_error_m": float(np.sqrt(np.mean(err ** 2))),
        "terminal_absolute_navigation_error_m": float(err[-1]),
        "maximum_active_navigation_error_m": float(np.max(err[active])) if active.any() else None,
        "rms_active_navigation_error_m": float(np.sqrt(np.mean(err[active] ** 2))) if active.any() else None,
        "active_samples": int(np.count_nonzero(active)),
        "maximum_tracking_error_m": float(np.max(np.linalg.norm(p - ref, axis=1))),
        "final_position_m": _enu(p[-1]),
        "final_estimated_position_m": _enu(_cols(data, ESTIMATE)[-1]),
        "maximum_altitude_m": float(np.max(p[:, 2])),
    }
    if mode.name == "optical":
        metrics["terminal_absolute_position_drift_m"] = float(err[-1])
        metrics["maximum_absolute_position_drift_m"] = float(np.max(err))
        diagnostics = {"absolute_position_observability": {
            "statement": "velocity-only optical-flow aiding does not observe absolute horizontal position; the drift "
                         "is reported and no threshold is applied",
            "threshold_m": None, "scope": "model diagnostic; not flight acceptance"}}
    else:
        worst = float(np.max(err))
        diagnostics = {"established_model_navigation_error_metric": {
            "criterion_m": GPS_DIAGNOSTIC_CRITERION_M, "observed_maximum_m": worst,
            "within_criterion": bool(worst <= GPS_DIAGNOSTIC_CRITERION_M),
            "scope": "model diagnostic; not flight acceptance"}}
    return {"observations": observations, "metrics": metrics, "diagnostics": diagnostics}


# --- rendering ---------------------------------------------------------------------------------


def render_png(mode: Mode, data: np.ndarray, label: str) -> bytes:
    """The 2 x 3 figure (headless Figure, no pyplot state) as PNG bytes."""
    from matplotlib.figure import Figure

    t = data[:, 0]
    p, ref, est = _cols(data, POSITION), _cols(data, REFERENCE), _cols(data, ESTIMATE)
    err = navigation_error(data)
    fig = Figure(figsize=(16, 9), dpi=DPI, layout="constrained")
    axes = fig.subplots(2, 3)
    fig.suptitle(f"{mode.vehicle.upper()} {mode.mission} — {mode.aiding} mission\nTrace report — not flight acceptance "
                 f"(engine {ENGINE}, revision {label})")
    ax = axes[0, 0]
    ax.plot(ref[:, 0], ref[:, 1], "k--", linewidth=1.0, label="reference")
    ax.plot(p[:, 0], p[:, 1], color="#2563eb", linewidth=1.2, label="true position")
    ax.plot(est[:, 0], est[:, 1], color="#dc2626", linewidth=0.8, alpha=0.8, label="estimate")
    ax.set(xlabel="east (m)", ylabel="north (m)", title="ENU ground track")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    ax = axes[0, 1]
    ax.plot(t, ref[:, 2], "k--", linewidth=1.0, label="reference")
    ax.plot(t, p[:, 2], color="#2563eb", linewidth=1.2, label="true")
    ax.plot(t, est[:, 2], color="#dc2626", linewidth=0.8, alpha=0.8, label="estimate")
    ax.set(xlabel="time (s)", ylabel="up (m)", title="altitude")
    ax.legend(fontsize=8)
    ax = axes[0, 2]
    if mode.name == "gps":
        ax.plot(t, err, color="#2563eb", linewidth=1.0, label="|estimate - truth|")
        ax.axhline(GPS_DIAGNOSTIC_CRITERION_M, color="k", linestyle="--", linewidth=1.0,
                   label=f"{GPS_DIAGNOSTIC_CRITERION_M} m model diagnostic (not acceptance)")
        ax.set(title="navigation error")
    else:
        ax.plot(t, err, color="#2563eb", linewidth=1.0, label="|estimate - truth| (flow does not observe it)")
        ax.set(title="absolute position drift (no threshold)")
    ax.set(xlabel="time (s)", ylabel="error (m)")
    ax.legend(fontsize=8)
    ax = axes[1, 0]
    for name, style, text in (("estimator_status.initialized", "-", "initialized"),
                              ("estimator.valid", "--", "estimate valid"),
                              ("estimator_status.recovery_stage", ":", "recovery stage > 0"),
                              ("__gate__", "-.", "innovation gate rejection")):
        y = (_col(data, "estimator_status.correction_outcome") == GATE_REJECTED) if name == "__gate__" \
            else _col(data, name) > 0.5
        ax.step(t, y.astype(float), where="post", linestyle=style, linewidth=1.0, label=text)
    ax.set(xlabel="time (s)", ylim=(-0.05, 1.05), title="estimator health")
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    for name, style in zip(mode.aiding_signals, ("-", "--")):
        ax.step(t, (_col(data, name) > 0.5).astype(float), where="post", linestyle=style, linewidth=1.0,
                label=_short(name))
    ax.set(xlabel="time (s)", ylim=(-0.05, 1.05), title=f"{mode.aiding} aiding acceptance")
    ax.legend(fontsize=8)
    ax = axes[1, 2]
    for i, name in enumerate(MOTORS):
        ax.plot(t, _col(data, name), linewidth=0.8, label=f"rotor {i + 1}")
    ax.set(xlabel="time (s)", ylabel="command (0..1)", title="motor commands")
    ax.legend(fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def render_html(mode: Mode, png_name: str, png: bytes, report_json: str, label: str) -> str:
    """The self-contained page (tooling.md §9.6, §13): scope sentence, the PNG inlined, the JSON report."""
    title = f"{mode.vehicle.upper()} {mode.mission} mission report"
    heading = Path(png_name).stem.replace("-", " ").title()
    data = base64.b64encode(png).decode("ascii")
    return "\n".join([
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
        f"<style>{reports.STYLE}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f"<p><strong>{html.escape(SCOPE_SENTENCE)}</strong></p>",
        f"<p>Mode: {html.escape(mode.name)}; aiding: {html.escape(mode.aiding)}; engine: {ENGINE}; "
        f"revision: {html.escape(label)}</p>",
        f"<h2>{html.escape(heading)}</h2><img alt='{html.escape(heading)}' src='data:image/png;base64,{data}'>",
        "<h2>Machine-readable report</h2>",
        f"<pre class=meta>{html.escape(report_json)}</pre>",
        "</body></html>",
    ]) + "\n"


# --- the command -------------------------------------------------------------------------------


def _read(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ValueError(f"{path}: is a folder, not a file") from None


def _fly(m, stop: float, step: float):
    from diagrams import flight

    try:
        _, columns, data, wall = flight.fly(replace(m, output_step_s=step), duration_s=stop)
    except RuntimeError as err:
        raise ValueError(f"simulation of {m.name} failed: {' '.join(str(err).split())}") from None
    return columns, data, wall


def _commit(out: Path, files: dict) -> list[Path]:
    """Write every file (name -> bytes) into temporaries first, then rename them all (CSV first, receipt last)."""
    order = [n for n in (RECEIPT_NAME, REPORT_NAME) if n in files] + \
            [n for n in files if n not in (RECEIPT_NAME, REPORT_NAME, CSV_NAME)] + [CSV_NAME]
    with contextlib.ExitStack() as stack:
        for name in order:
            tmp = stack.enter_context(artifacts.atomic_path(out / name))
            tmp.write_bytes(files[name])
    return [out / name for name in files]


def _csv_bytes(data: np.ndarray) -> bytes:
    buf = io.StringIO(newline="")
    writer = csv.writer(buf, lineterminator="\r\n")
    writer.writerow(TRACE_COLUMNS)
    writer.writerows([f"{v:.17g}" for v in row] for row in data)
    return buf.getvalue().encode("utf-8")


def default_out(mode: Mode) -> Path:
    """``artifacts/vehicles/rdd2/mission-report/<mode>`` (a user's mission: ``.../<vehicle>/mission-report/<mission>``)."""
    if not mode.stem:
        return artifacts.under(DEFAULT_OUT, mode.name)
    return artifacts.under(Path("artifacts"), "vehicles", mode.vehicle, "mission-report", mode.mission)


def run(mode_name: str, stop_time_s=None, step_s=None, out=None, trace_csv=None, receipt=None) -> int:
    """Live (no ``trace_csv``) or replayed report of ``mode_name`` (a mode, or a mission file path); returns 0
    or raises one-line ValueError."""
    if (trace_csv is None) != (receipt is None):
        raise ValueError("--drake-csv needs --drake-receipt" if receipt is None else "--drake-receipt needs --drake-csv")
    mode, m, mission_path, mission_rel = resolve(mode_name)
    stop, step, _ = output_grid(stop_time_s, step_s, m.duration_s, m.output_step_s)
    out = Path(out) if out is not None else default_out(mode)
    python = python_identity()
    png_name, html_name = f"{mode.file_stem}-mission.png", f"{mode.file_stem}-mission.html"

    if trace_csv is not None:
        csv_path, receipt_path = Path(trace_csv), Path(receipt)
        raw_csv, raw_receipt = _read(csv_path), _read(receipt_path)
        checkout = source_tree(mission_path)
        csv_sha = hashlib.sha256(raw_csv).hexdigest()
        rec = check_receipt(str(receipt_path), raw_receipt, mode=mode, mission_rel=mission_rel,
                            mission_sha256=checkout["mission_sha256"], revision=checkout["revision"],
                            stop_time_s=stop, step_s=step, csv_sha256=csv_sha)
        header, data = read_trace(str(csv_path), raw_csv)
        if header != tuple(rec["columns"]):
            raise ValueError(f"{csv_path}: the header does not match the receipt's columns")
        validation = validate_trace(str(csv_path), header, data, stop, step)
        revision, dirty = rec["model_revision"], rec["model_dirty"]
        label = revision_label(revision, dirty)
        tree = {"revision": revision, "clean": dirty is False, "label": label, "from": "receipt",
                "checkout_at_replay": checkout}
        engine_provenance = {"source": "receipted_csv_replay", "csv_path": str(csv_path), "csv_sha256": csv_sha,
                             "receipt_path": str(receipt_path),
                             "receipt_sha256": hashlib.sha256(raw_receipt).hexdigest(),
                             "compiler": rec["compiler"], "model_revision": revision, "model_dirty": dirty}
        csv_out, receipt_out = raw_csv, raw_receipt
    else:
        before = source_tree(mission_path)
        print(f"flying rdd2 {m.name} ({mode.aiding}) for {stop:g} s at {step:g} s output steps with {ENGINE}",
              flush=True)
        columns, full, wall = _fly(m, stop, step)
        after = source_tree(mission_path)
        changed = any(before[k] != after[k] for k in ("revision", "dirty_files", "mission_sha256"))
        data = select(columns, full, f"{m.name} trace")
        validation = validate_trace(f"{m.name} trace", TRACE_COLUMNS, data, stop, step)
        revision = before["revision"]
        dirty = None if revision is None else bool(before["dirty"] or after["dirty"] or changed)
        label = revision_label(revision, dirty, changed)
        tree = {"revision": revision, "clean": dirty is False, "label": label, "changed_during_run": changed,
                "checked": "package sources, pyproject.toml and the mission file", "before": before, "after": after}
        csv_out = _csv_bytes(data)
        csv_sha = hashlib.sha256(csv_out).hexdigest()
        rec = make_receipt(mode, mission_rel, before["mission_sha256"], revision, dirty, stop, step, csv_sha)
        receipt_out = (json.dumps(rec, indent=2) + "\n").encode("utf-8")
        engine_provenance = {"source": "simulation", "compiler": rec["compiler"], "wall_time_s": wall,
                             "noise_enabled": m.noise_enabled, "seed": m.seed, "model_revision": revision,
                             "model_dirty": dirty}

    png = render_png(mode, data, label)
    report = {
        "schema": REPORT_SCHEMA, "purpose": PURPOSE, "mode": mode.name, "model": mode.mission,
        "mission_file": mission_rel, "mission_sha256": rec["mission_sha256"],
        "model_revision": revision, "revision_label": label, "source_tree": tree,
        "reporter_python": python, "aiding": mode.aiding,
        "requested_stop_time_s": stop, "requested_step_s": step,
        "engines": {ENGINE: {"trace_validation": validation, **observe(mode, data)}},
        "comparison": {"available": False, "metrics": {},
                       "scope": f"single engine ({ENGINE}); no cross-engine comparison"},
        "provenance": {ENGINE: engine_provenance, "versions": provenance.versions(),
                       "artifacts": {CSV_NAME: csv_sha, RECEIPT_NAME: hashlib.sha256(receipt_out).hexdigest(),
                                     png_name: hashlib.sha256(png).hexdigest()}},
    }
    report_json = json.dumps(report, indent=2, allow_nan=False, default=str) + "\n"
    page = render_html(mode, png_name, png, report_json, label)
    files = {CSV_NAME: csv_out, RECEIPT_NAME: receipt_out, png_name: png, html_name: page.encode("utf-8"),
             REPORT_NAME: report_json.encode("utf-8")}
    written = _commit(out, files)
    for path in written:
        print(f"wrote {path}")
    print(f"revision: {label}")
    print(f"scope: {PURPOSE}")
    return 0


__all__ = ["run", "output_grid", "read_trace", "validate_trace", "check_receipt", "make_receipt", "observe",
           "source_tree", "revision_label", "MODES", "TRACE_COLUMNS", "RECEIPT_SCHEMA", "REPORT_SCHEMA"]
