"""``flight-diagrams qualify rdd2|cubs2|all``: fly the missions, evaluate every criterion, write the evidence.

Each vehicle module (:mod:`qualification.rdd2`, :mod:`qualification.cubs2`)
provides ``qualify(missions, out_dir, options, progress) -> list[Check]``: it
flies the selected missions, checks every stage even when one fails, writes the
per-mission artifacts under ``out_dir/<mission>/`` and its summary report in
``out_dir``. This module selects the missions, prints progress and the summary
table, and turns the verdict into the exit code: 0 everything passed, 1 a
criterion failed (2, usage and input errors, is the CLI's).
"""

from __future__ import annotations

import importlib
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from vehicles import missions as mission_files

from .reports import console_table

VEHICLES = ("rdd2", "cubs2")


@dataclass(frozen=True)
class Options:
    """Command-line options shared by the vehicles."""

    noise: bool = True
    """False: every mission flies noiseless (``--no-noise``), a diagnostic run."""
    seed: int | None = None
    """Overrides every mission's noise seed (``--seed``)."""


def select(vehicle: str, mission: str | None):
    """The missions of ``vehicle`` to fly: all of them, or the one named ``mission``."""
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
    if vehicle != "all" and vehicle not in VEHICLES:
        raise ValueError(f"vehicle must be one of {', '.join(VEHICLES)} or all, got {vehicle!r}")
    if vehicle == "all" and mission is not None:
        raise ValueError("--mission needs a single vehicle (rdd2 or cubs2), not all")
    out = Path(out)
    stream = stream or sys.stdout
    vehicles = VEHICLES if vehicle == "all" else (vehicle,)
    selections = {v: select(v, mission) for v in vehicles}  # validate every file before flying anything
    progress = Progress()
    all_checks = []
    for v in vehicles:
        start = time.perf_counter()
        print(f"qualifying {v}: {', '.join(selections[v])}", file=stream, flush=True)
        module = importlib.import_module(f"qualification.{v}")
        checks = module.qualify(selections[v], out / "vehicles" / v, options, progress)
        print(console_table(checks), file=stream)
        print(f"{v}: {'PASS' if all(c.passed for c in checks) else 'FAIL'} in {time.perf_counter() - start:.1f} s, "
              f"reports in {out / 'vehicles' / v}", file=stream, flush=True)
        all_checks += checks
    return 0 if all(c.passed for c in all_checks) else 1
