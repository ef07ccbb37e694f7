"""Write the stored mission references: every shipped mission flown at integrator accuracy 1e-10.

Run by hand from the project root: ``python tests/references/generate.py [OUT_DIR]`` (default:
this folder), on the commit before a change to the simulation's speed or integration, and again
after a deliberate change of behaviour. The stored files were first made on the commit before the
speed work (the slow generic Python plant and controller, RK5 at 1e-10), then remade after the
estimators changed their behaviour (issue 14: landed mode, recovery; the aided missions fly on
the estimate, so their paths moved by up to 7 cm) from the compiled code at the same accuracy:
each compiled kernel equals its generic function to 1e-12 (its own test), so both are the
converged solution of the same model. The CUBS2 references came out identical, digit for digit.
Each ``<vehicle>_<mission>.csv`` holds every 20th output row (0.1 s for RDD2, 0.4 s for CUBS2)
of the plant position (m, ENU) and attitude (w, x, y, z) and, for RDD2, the estimator's
position (m); ``touchdowns.json`` the touchdown count of every gear point at the end.
``tests/diagrams/test_references.py`` compares the shipped missions against them.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from diagrams import flight  # noqa: E402
from diagrams.recording import output_times, record  # noqa: E402
from systems.simulation import make_simulator  # noqa: E402
from vehicles import missions, registry  # noqa: E402

ACCURACY = 1e-10
INTEGRATOR = "runge_kutta5"
EVERY = 20
COLUMNS = ("time_s",) + tuple(f"plant.state.position_world.{a}" for a in "xyz") + tuple(
    f"plant.state.attitude.{a}" for a in "wxyz")
ESTIMATE = tuple(f"estimator.position_world.{a}" for a in "xyz")


def reference(mission):
    """``(columns, rows, touchdowns)`` of ``mission`` flown at :data:`ACCURACY`."""
    built = flight.build(mission)
    simulator = make_simulator(built.diagram, accuracy=ACCURACY, integrator=INTEGRATOR)
    columns, data = record(simulator, built.probes, output_times(mission.duration_s, mission.output_step_s))
    wanted = COLUMNS + (ESTIMATE if ESTIMATE[0] in columns else ())
    rows = data[::EVERY][:, [columns.index(c) for c in wanted]]
    return wanted, rows, touchdown_counts(built, simulator)


def touchdown_counts(built, simulator) -> list[int]:
    """Touchdowns of every gear point of the mission's plant so far."""
    plant = built["plant"]
    context = plant.GetMyContextFromRoot(simulator.get_context())
    counts = plant.contact_counts if hasattr(plant, "contact_counts") else plant.contact_events.counts
    touchdowns, _ = counts(context)
    return [int(n) for n in touchdowns]


def main(out=Path(__file__).resolve().parent):
    out = Path(out)
    counts = {}
    for vehicle in registry.vehicles():
        for name, mission in missions.missions(vehicle).items():
            if (mission.faults if hasattr(mission, "faults") else False) or getattr(mission, "wind", None) is not None:
                continue  # fault and wind missions are judged by their own criteria
            columns, rows, touchdowns = reference(mission)
            np.savetxt(out / f"{vehicle}_{name}.csv", rows, delimiter=",", header=",".join(columns), comments="",
                       fmt="%.12g")
            counts[f"{vehicle}/{name}"] = touchdowns
            print(f"{vehicle}/{name}: {len(rows)} rows, touchdowns {touchdowns}", flush=True)
    (out / "touchdowns.json").write_text(json.dumps(counts, indent=1) + "\n")


if __name__ == "__main__":
    main(*sys.argv[1:])
