"""The vehicle registry: the shipped vehicles, a third one defined under tests/, and bad registrations.

Independent truths: the shipped mission files on disk; the static gear deflection m g / (4 k)
of the heavier airframe (its mass reaches the plant); the hover command sqrt(m g / (n Ct)) /
omega_max (its mass reaches the gains); the qualification verdict of the same criteria.
"""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from diagrams import flight
from qualification.playback import read_trace
from qualification.traces import Trace
from vehicles import missions, registry
from vehicles.rdd2.params import RDD2

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent


@pytest.fixture
def heavy():
    """The test vehicle ``rdd2_heavy`` registered for one test, then removed."""
    module = importlib.import_module("heavy_rdd2")
    registry.register(module.VEHICLE)
    yield module.VEHICLE
    registry.unregister("rdd2_heavy")


def test_the_shipped_vehicles_register_themselves():
    known = registry.vehicles()
    assert {"rdd2", "cubs2"} <= set(known)
    for name, kind in (("rdd2", "multirotor"), ("cubs2", "fixed_wing")):
        v = known[name]
        assert v.name == name and v.mission_kind == kind
        on_disk = sorted((ROOT / "vehicles" / name / "missions").glob("*.toml"))
        assert v.mission_paths() == on_disk and len(on_disk) == {"rdd2": 10, "cubs2": 6}[name]  # 4 RDD2 fault, 1 wind each
        assert set(missions.missions(name)) == {p.stem for p in on_disk}
        parts, size = v.playback_geometry()
        assert parts and size > 0
    assert known["rdd2"].parameters is RDD2 and known["rdd2"].avionics is not None


def test_the_registry_finds_a_third_vehicle_and_flies_it_through_the_same_path(heavy):
    assert registry.vehicle("rdd2_heavy") is heavy
    mission = missions.mission("rdd2_heavy", "truth")
    assert mission.vehicle == "rdd2_heavy"
    assert mission.seed == heavy.avionics.seed and mission.origin == heavy.avionics.mission_origin  # defaults
    built = flight.build(mission)
    assert built.vehicle is heavy and built.diagram.get_name() == "rdd2_heavy_truth"
    assert built["controller"].log_linear.trim_n == pytest.approx(2.6 * 9.8, rel=1e-15)
    flown = flight.fly(mission, duration_s=0.9)  # at rest on the gear before arming (1 s)
    z = Trace(flown.columns, flown.data).column("plant.state.position_world.z")
    stiffness = RDD2.gear_stiffness_n_m
    rest = 0.1 - 2.6 * RDD2.gravity_m_s2 / (4 * stiffness)
    assert z[-1] == pytest.approx(rest, abs=2e-5)
    assert abs(z[-1] - (0.1 - RDD2.weight_n / (4 * stiffness))) > 4e-4  # not RDD2's 2.0 kg


def test_registration_errors_name_the_problem(heavy):
    import dataclasses

    with pytest.raises(ValueError, match="already registered"):
        registry.register(dataclasses.replace(heavy))
    with pytest.raises(ValueError, match="builder must be a 'module:function' entry point"):
        dataclasses.replace(heavy, builder="diagrams.rdd2.build")
    with pytest.raises(ValueError, match=r"name must match"):
        dataclasses.replace(heavy, name="Heavy RDD2")
    with pytest.raises(ValueError, match="mission_kind must be one of"):
        dataclasses.replace(heavy, mission_kind="rotorcraft")
    with pytest.raises(ValueError, match="unknown vehicle 'blimp'; vehicles: cubs2, rdd2, rdd2_heavy"):
        registry.vehicle("blimp")


@pytest.mark.slow
def test_the_cli_qualifies_the_third_vehicle_found_through_the_environment(tmp_path):
    env = dict(os.environ, FLIGHT_DIAGRAMS_VEHICLES="heavy_rdd2",
               PYTHONPATH=os.pathsep.join([str(HERE), str(ROOT), os.environ.get("PYTHONPATH", "")]))
    run = subprocess.run([sys.executable, "-m", "qualification.cli", "qualify", "rdd2_heavy", "--out", str(tmp_path)],
                         capture_output=True, text=True, env=env, cwd=ROOT, timeout=600)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    folder = tmp_path / "vehicles" / "rdd2_heavy"
    report = json.loads((folder / "truth" / "report.json").read_text())
    assert report["passed"] is True
    trace = read_trace(folder / "truth" / "trace.csv")
    # hovering at rest over the first box corner: the command holds the 2.6 kg airframe
    ref_v = np.column_stack([trace.column(f"reference.velocity_world.{a}") for a in "xyz"])
    z = trace.column("plant.state.position_world.z")
    still = (np.linalg.norm(ref_v, axis=1) < 1e-9) & (z > 1.8) & (trace.time_s > 5.0)
    u = np.mean([trace.column(f"controller.rotor_command.{i}")[still] for i in range(1, 5)])
    hover = np.sqrt(2.6 * RDD2.gravity_m_s2 / (4 * RDD2.thrust_coefficient_n_s2_rad2)) / RDD2.max_rotor_speed_rad_s
    assert u == pytest.approx(hover, rel=0.02)
    assert u > RDD2.hover_command * 1.1  # not RDD2's 0.6885
