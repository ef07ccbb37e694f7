"""One campaign run in a worker process: load its mission file, fly it, evaluate its criteria, return a row.

:func:`run` takes a plain task (below) and returns a plain row (numbers,
strings, booleans, None): nothing Drake-typed crosses a process boundary, so the local pool and Ray carry
the same values. The criteria are the vehicle's registered ones (:mod:`vehicles.registry`): its criteria
module's per-mission evaluation ``mission_checks(name, built, trace) -> (checks, metrics)``
(:func:`qualification.rdd2.mission_checks` for multirotors), the very function ``flight-diagrams qualify``
applies, so replaying a run's mission file with ``qualify`` gives the row's values again.

A task is ``{"run", "mission_file", "mission_label", "mission_text", "parameters"}``: the run index, the
mission file's path and its name in the campaign folder, its text (:func:`load_mission`), and the drawn
parameter columns. Row columns: ``run``, ``mission_file``, ``status`` (``passed``, ``failed``: a criterion failed, ``error``:
the run raised), ``error`` (its message), ``failed_criteria`` (comma-separated), ``wall_time_s``,
``param.<name>`` (the drawn values), ``criterion.<name>.value`` / ``criterion.<name>.passed``, and
``metric.<name>`` (the criteria's numeric metrics, nested names joined by dots).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from vehicles import missions as mission_files
from vehicles import registry

PER_MISSION_CRITERIA = "mission_checks"
"""The function of a vehicle's criteria module that judges one flown mission."""


def mission_criteria(vehicle):
    """``mission_checks`` of the module that ``vehicle.criteria`` names."""
    module = vehicle.criteria.partition(":")[0]
    try:
        return registry.resolve(f"{module}:{PER_MISSION_CRITERIA}")
    except AttributeError:
        raise ValueError(f"vehicle {vehicle.name}: its criteria module {module} has no {PER_MISSION_CRITERIA}"
                         f"(name, built, trace) to judge one run") from None


def _number(value):
    if isinstance(value, bool):
        return value
    if isinstance(value, (int, float)):
        return float(value)
    return None


def flatten(metrics: dict, prefix: str = "metric.") -> dict:
    """The numeric leaves of ``metrics`` as ``{prefix + dotted name: value}`` (lists indexed ``[i]``, a list of
    tables with a ``name`` keyed by it)."""
    out = {}
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, f"{name}."))
        elif isinstance(value, (list, tuple)):
            for i, item in enumerate(value):
                if isinstance(item, dict):
                    out.update(flatten(item, f"{name}.{item.get('name', i)}."))
                elif _number(item) is not None and not isinstance(item, bool):
                    out[f"{name}[{i}]"] = float(item)
        elif _number(value) is not None and not isinstance(value, bool):
            out[name] = float(value)
    return out


def check_columns(checks) -> dict:
    """``criterion.<name>.value`` and ``.passed`` of every check (a check without a value: None)."""
    out = {}
    for c in checks:
        out[f"criterion.{c.name}.value"] = None if c.value is None else float(c.value)
        out[f"criterion.{c.name}.passed"] = bool(c.passed)
    return out


def evaluate(mission) -> tuple[list, dict]:
    """Fly ``mission`` (as ``qualify`` does: its own noise and seed) and judge it: ``(checks, metrics)``."""
    from diagrams import flight
    from qualification.traces import Trace

    vehicle = registry.vehicle(mission.vehicle)
    judge = mission_criteria(vehicle)
    flown = flight.fly(mission)
    return judge(mission.name, flown.built, Trace(flown.columns, flown.data))


def load_mission(task: dict):
    """The run's mission: its file where this worker sees the same text there (the local pool, a shared folder),
    else the task's text through a temporary copy (a cluster node); errors name the run's file either way
    (in the row: by its name in the campaign folder, ``missions/run_<k>.toml``)."""
    path = Path(task["mission_file"])
    text = task["mission_text"]
    try:
        if path.is_file() and path.read_text(encoding="utf-8") == text:
            return mission_files.load(path)
    except OSError:
        pass
    with tempfile.TemporaryDirectory(prefix="campaign-run-") as folder:
        copy = Path(folder) / path.name
        copy.write_text(text, encoding="utf-8")
        try:
            return mission_files.load(copy)
        except ValueError as err:
            raise ValueError(str(err).replace(str(copy), str(path))) from None


def run(task: dict) -> dict:
    """The row of one task (module docstring); a run that raises is an ``error`` row with its message."""
    start = time.perf_counter()
    row = {"run": int(task["run"]), "mission_file": task["mission_label"], "status": "error", "error": "",
           "failed_criteria": ""}
    row.update({f"param.{k}": v for k, v in task["parameters"].items()})
    try:
        mission = load_mission(task)
        checks, metrics = evaluate(mission)
        row.update(check_columns(checks))
        row.update(flatten(metrics))
        failed = [c.name for c in checks if not c.passed]
        row["failed_criteria"] = ",".join(failed)
        row["status"] = "failed" if failed else "passed"
    except Exception as err:  # a run that raises is a row, never lost
        message = " ".join(f"{type(err).__name__}: {err}".split())
        row["error"] = message.replace(task["mission_file"], task["mission_label"])  # the same in any folder
    row["wall_time_s"] = time.perf_counter() - start
    return row

