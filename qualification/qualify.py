"""``flight-diagrams qualify rdd2|cubs2|all``: fly the missions, evaluate every criterion, write the evidence.

Each registered vehicle (:mod:`vehicles.registry`) names its criteria, a function
``qualify(vehicle, missions, out_dir, options, progress) -> list[Check]``
(:mod:`qualification.rdd2`, :mod:`qualification.cubs2`): it
flies the selected missions, checks every stage even when one fails, writes the
per-mission artifacts under ``out_dir/<mission>/`` and its summary report in
``out_dir``. This module selects the missions, prints progress and the summary
table, and turns the verdict into the exit code: 0 everything passed, 1 a
criterion failed (2, usage and input errors, is the CLI's).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

from vehicles import missions as mission_files
from vehicles import registry

from .reports import console_table


@dataclass(frozen=True)
class Options:
    """Command-line options shared by the vehicles."""

    noise: bool = True
    """False: every mission flies noiseless (``--no-noise``), a diagnostic run."""
    seed: int | None = None
    """Overrides every mission's noise seed (``--seed``)."""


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


def run(vehicle: str, mission: str | None, out, options: Options, stream=None) -> int:
    known = registry.vehicles()
    if vehicle != "all" and vehicle not in known:
        raise ValueError(f"vehicle must be one of {', '.join(known)} or all, got {vehicle!r}")
    if vehicle == "all" and mission is not None:
        raise ValueError(f"--mission needs a single vehicle ({', '.join(known)}), not all")
    out = Path(out)
    stream = stream or sys.stdout
    vehicles = tuple(known) if vehicle == "all" else (vehicle,)
    selections = {v: select(v, mission) for v in vehicles}  # validate every file before flying anything
    progress = Progress()
    all_checks = []
    for v in vehicles:
        start = time.perf_counter()
        print(f"qualifying {v}: {', '.join(selections[v])}", file=stream, flush=True)
        criteria = registry.resolve(known[v].criteria)
        checks = criteria(known[v], selections[v], out / "vehicles" / v, options, progress)
        print(console_table(checks), file=stream)
        print(f"{v}: {'PASS' if all(c.passed for c in checks) else 'FAIL'} in {time.perf_counter() - start:.1f} s, "
              f"reports in {out / 'vehicles' / v}", file=stream, flush=True)
        all_checks += checks
    return 0 if all(c.passed for c in all_checks) else 1
