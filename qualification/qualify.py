"""``flight-diagrams qualify rdd2|cubs2|all``: fly the missions, evaluate every criterion, write the evidence.

Each registered vehicle (:mod:`vehicles.registry`) names its criteria, a function
``qualify(vehicle, missions, out_dir, options, progress) -> list[Check]``
(:mod:`qualification.rdd2`, :mod:`qualification.cubs2`): it
flies the selected missions, checks every stage even when one fails, writes the
per-mission artifacts under ``out_dir/<mission>/`` and its summary report in
``out_dir``. This module selects the missions, prints progress and the summary
table, and turns the verdict into the exit code: 0 everything passed, 1 a
criterion failed (2, usage and input errors, is the CLI's).

Everything is checked before anything flies: the vehicle, the mission selection (every
file loaded and validated), ``--seed`` (an integer in [0, 2^64)) and the destination
folders (:func:`qualification.artifacts.check_replaceable`: a mission folder is replaced
only when every file in it was written by a run).

Artifacts: ``<out>/vehicles/<vehicle>/`` (built with :func:`qualification.artifacts.under`,
so it stays inside ``--out``). The criteria write into a staging folder; when they
return, each mission folder and summary file is renamed over its old version
(:func:`qualification.artifacts.commit`): a mission's folder is replaced whole, never
merged with the files of an earlier run. Entries of the vehicle folder that the run did
not rewrite (the other missions of a ``--mission`` run) are listed in the summary as
not rewritten (:func:`qualification.reports.note_not_rewritten`) and on the console. An
error or Ctrl-C (``KeyboardInterrupt``) removes the staging folder: nothing is half
written and the earlier evidence stays as it was.

A vehicle flown on truth only (no avionics: CUBS2) has no sensor noise; ``--seed`` and
``--no-noise`` are accepted for it and ignored, and stderr says so.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

from vehicles import missions as mission_files
from vehicles import registry

from . import artifacts, parallel_flights, reports
from .campaign.executors import available_cpus
from .reports import console_table


@dataclass(frozen=True)
class Options:
    """Command-line options shared by the vehicles."""

    noise: bool = True
    """False: every mission flies noiseless (``--no-noise``), a diagnostic run."""
    seed: int | None = None
    """Overrides every mission's noise seed (``--seed``): an integer in [0, 2^64)."""

    def __post_init__(self):
        if not isinstance(self.noise, bool):
            raise ValueError(f"Options.noise must be true or false, got {self.noise!r}")
        if self.seed is not None:
            mission_files.check_seed("--seed", self.seed)


def select(vehicle: str, mission: str | None):
    """The missions of ``vehicle`` to fly: all of them, the one named ``mission``, or a mission file path."""
    if mission is not None and mission.endswith(".toml"):
        loaded = mission_files.load(mission)
        if loaded.vehicle != vehicle:
            raise ValueError(f"{loaded.source}: a {loaded.vehicle} mission, not {vehicle}'s")
        return {loaded.name: loaded}
    available = mission_files.missions(vehicle)
    if mission is None:
        return available
    if mission not in available:
        raise ValueError(f"{vehicle} has no mission {mission!r}; available: {', '.join(available)}")
    return {mission: available[mission]}


class Progress:
    """Prints ``vehicle/mission  NN%`` lines to stderr while a mission simulates."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stderr
        self.last = {}

    def __call__(self, label: str, fraction: float) -> None:
        step = int(fraction * 10)
        if self.last.get(label) != step:
            self.last[label] = step
            self.stream.write(f"  {label:<32} {fraction * 100:5.1f}%\n")
            self.stream.flush()


def _ignored_options(v: str, options: Options) -> str | None:
    """The note printed when noise options are given for a vehicle that has no sensor noise."""
    given = ([f"--seed {options.seed}"] if options.seed is not None else []) + ([] if options.noise else ["--no-noise"])
    if not given:
        return None
    return (f"{v}: {' and '.join(given)} ignored: {v} has no sensor noise (its missions fly on truth feedback, "
            f"no sensors)")


def _flight_options(vehicle, options: Options) -> tuple:
    """The ``(noise, seed)`` the criteria fly ``vehicle``'s missions with: the options, or the missions' own for a
    vehicle without sensor noise (the options are ignored for it)."""
    return (options.noise, options.seed) if vehicle.avionics is not None else (True, None)


def run(vehicle: str, mission: str | None, out, options: Options, stream=None, workers: int | None = None) -> int:
    """Qualify ``vehicle`` (or all); the missions fly in ``workers`` processes (default: the CPUs available,
    :mod:`qualification.parallel_flights`; 1: in this process, one after the other)."""
    known = registry.vehicles()
    if vehicle != "all" and vehicle not in known:
        raise ValueError(f"vehicle must be one of {', '.join(known)} or all, got {vehicle!r}")
    if vehicle == "all" and mission is not None:
        raise ValueError(f"--mission needs a single vehicle ({', '.join(known)}), not all")
    if not isinstance(options, Options):
        raise ValueError(f"options must be qualify.Options, got {type(options).__name__}")
    out = Path(out)
    stream = stream or sys.stdout
    vehicles = tuple(known) if vehicle == "all" else (vehicle,)
    selections = {v: select(v, mission) for v in vehicles}  # validate every file before flying anything
    targets = {v: artifacts.under(out, "vehicles", v) for v in vehicles}
    for v in vehicles:
        artifacts.check_replaceable(targets[v], selections[v])
    workers = available_cpus() if workers is None else workers
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"--workers must be an integer >= 1, got {workers!r}")
    progress = Progress()
    all_checks = []
    jobs = [(m, *_flight_options(known[v], options)) for v in vehicles for m in selections[v].values()]
    with parallel_flights.flying(jobs, workers):
        for v in vehicles:
            all_checks += _qualify_vehicle(v, known[v], selections[v], targets[v], options, progress, stream)
    return 0 if all(c.passed for c in all_checks) else 1


def _qualify_vehicle(v: str, vehicle, selection: dict, target, options: Options, progress, stream) -> list:
    """Run ``vehicle``'s criteria on ``selection`` into a staging folder, commit it over ``target`` and print the
    table; returns the checks."""
    start = time.perf_counter()
    print(f"qualifying {v}: {', '.join(selection)}", file=stream, flush=True)
    note = _ignored_options(v, options) if vehicle.avionics is None else None
    if note:
        print(note, file=sys.stderr, flush=True)
    criteria = registry.resolve(vehicle.criteria)
    with artifacts.staged(target) as stage:
        checks = criteria(vehicle, selection, stage, options, progress)
        written = set(artifacts.entries(stage))
        kept = {name: reports.earlier_entry(target / name) for name in artifacts.entries(target)
                if name not in written}
        reports.note_not_rewritten(stage, kept)
        artifacts.commit(stage, target)
    print(console_table(checks), file=stream)
    if kept:
        print(f"{v}: not rewritten by this run (from earlier runs, not covered by this summary): "
              f"{', '.join(kept)}", file=stream)
    print(f"{v}: {'PASS' if all(c.passed for c in checks) else 'FAIL'} in {time.perf_counter() - start:.1f} s, "
          f"reports in {target}", file=stream, flush=True)
    return checks
