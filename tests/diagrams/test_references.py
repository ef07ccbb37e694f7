"""The shipped missions against their stored references, flown at integrator accuracy 1e-10.

``tests/references/*.csv`` (made by ``tests/references/generate.py`` on the commit before the
mission speed-up, with Drake's RK5 at accuracy 1e-10) hold every 20th output row of the plant
position and attitude (and the RDD2 estimate); ``touchdowns.json`` each gear point's touchdowns.
The missions as shipped (error-controlled RK3 at :data:`diagrams.flight.MISSION_ACCURACY`, compiled
kernels) must agree: in flight
(plant above 0.5 m) within 1 mm and 0.05 deg, near and on the ground within 5 mm, the estimate
within 1 mm in flight and 5 cm on the ground, and the touchdown count of every gear point within
one. (After touchdown the optical-flow estimate is ill-conditioned, range 0.1 m: a 0.1 mm
difference in how the gear settles moves it by 1-4 cm; the criteria of the issue bound the
vehicle, not the estimate at rest.)
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from diagrams import flight
from systems.simulation import make_simulator
from vehicles import missions, registry

REFERENCES = Path(__file__).resolve().parents[1] / "references"
CASES = [(v, n) for v in ("rdd2", "cubs2") for n, m in missions.missions(v).items()
         if not getattr(m, "faults", None) and getattr(m, "wind", None) is None]
"""Every shipped still-air mission without faults (the fault and wind missions are judged by their own criteria)."""


def read(path):
    with open(path) as fh:
        header = fh.readline().strip().split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def angle_deg(qa, qb):
    """The rotation angle between unit quaternions (rows), in degrees."""
    dot = np.clip(np.abs(np.sum(qa * qb, axis=1)) / (np.linalg.norm(qa, axis=1) * np.linalg.norm(qb, axis=1)), 0, 1)
    return np.degrees(2.0 * np.arccos(dot))


def fly(mission):
    from diagrams.recording import output_times, record

    built = flight.build(mission)
    simulator = make_simulator(built.diagram, accuracy=flight.MISSION_ACCURACY)
    columns, data = record(simulator, built.probes, output_times(mission.duration_s, mission.output_step_s))
    plant = built["plant"]
    counts = plant.contact_counts if hasattr(plant, "contact_counts") else plant.contact_events.counts
    touchdowns, _ = counts(plant.GetMyContextFromRoot(simulator.get_context()))
    return columns, data, [int(n) for n in touchdowns]


@pytest.mark.slow
@pytest.mark.parametrize("vehicle, name", CASES, ids=[f"{v}/{n}" for v, n in CASES])
def test_mission_agrees_with_its_accuracy_1e_10_reference(vehicle, name):
    header, ref = read(REFERENCES / f"{vehicle}_{name}.csv")
    columns, data, touchdowns = fly(missions.mission(vehicle, name))
    rows = data[::20][:, [columns.index(c) for c in header]]
    assert rows.shape == ref.shape
    np.testing.assert_allclose(rows[:, 0], ref[:, 0], rtol=0, atol=1e-9)
    position, attitude = slice(1, 4), slice(4, 8)
    flying = ref[:, 3] > 0.5
    error = np.linalg.norm(rows[:, position] - ref[:, position], axis=1)
    turn = angle_deg(rows[:, attitude], ref[:, attitude])
    assert np.max(error[flying], initial=0.0) <= 1e-3, f"flight position error {np.max(error[flying]):.3g} m"
    assert np.max(turn[flying], initial=0.0) <= 0.05, f"flight attitude error {np.max(turn[flying]):.3g} deg"
    assert np.max(error[~flying], initial=0.0) <= 5e-3, f"ground position error {np.max(error[~flying]):.3g} m"
    if len(header) > 8:
        estimate = slice(8, 11)
        gap = np.linalg.norm(rows[:, estimate] - ref[:, estimate], axis=1)
        assert np.max(gap[flying], initial=0.0) <= 1e-3, f"estimate in flight differs by {np.max(gap[flying]):.3g} m"
        assert np.max(gap, initial=0.0) <= 5e-2, f"estimate differs by {np.max(gap):.3g} m"
    want = json.loads((REFERENCES / "touchdowns.json").read_text())[f"{vehicle}/{name}"]
    assert all(abs(a - b) <= 1 for a, b in zip(touchdowns, want)), (touchdowns, want)
    assert math.isfinite(float(np.sum(rows)))


def test_every_shipped_mission_has_a_reference():
    stored = {p.stem for p in REFERENCES.glob("*.csv")}
    assert stored == {f"{v}_{n}" for v, n in CASES}
    assert set(json.loads((REFERENCES / "touchdowns.json").read_text())) == {f"{v}/{n}" for v, n in CASES}
    assert set(registry.vehicles()) >= {"rdd2", "cubs2"}
