"""FMU export: every target validates and loads in fmpy, reproduces the flown system, and closes the loop.

The FMUs are built once per session (about a second each). Truths: the mission diagrams
flown in-process (the systems the FMUs wrap, inside the missions that connect them), a plant
simulated in-process at the same accuracy, and the altitude of the in-process hover-and-land.
"""

from __future__ import annotations

import dataclasses
import io
import math
from contextlib import redirect_stderr

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from diagrams import flight
from qualification import cli, provenance
from qualification.export import builder, targets
from qualification.export import variables as fv
from systems.simulation import make_simulator
from systems.truth_navigation import truth_navigation
from vehicles import missions

from export_io import input_signal, output_matrix, record_io

ACCURACY = 1e-10


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmus")
    prov = builder.build_provenance()
    return {name: builder.build_fmu(t, out, prov) for name, t in targets.TARGETS.items()}


@pytest.fixture(scope="session")
def recipes():
    return {name: t.build() for name, t in targets.TARGETS.items()}


def test_every_fmu_validates_loads_and_names_its_variables_after_the_layouts(fmus, recipes):
    git = provenance.git_state()
    for name, path in fmus.items():
        assert validate_fmu(str(path)) == [], name
        md = fmpy.read_model_description(str(path), validate=True)
        assert md.fmiVersion == "3.0" and md.coSimulation is not None
        assert md.coSimulation.canHandleVariableCommunicationStepSize
        system = recipes[name].system
        by_name = {v.name: v for v in md.modelVariables}
        for i in range(system.num_output_ports()):
            port = system.get_output_port(i)
            layout = fv.port_layout(port)
            assert layout is not None, (name, port.get_name())
            expected = sum(f.size for f in layout.fields)
            got = [v for v in md.modelVariables if v.causality == "output" and v.name.startswith(port.get_name() + ".")]
            assert len(got) == expected == port.size(), (name, port.get_name())
        inputs = [v for v in md.modelVariables if v.causality == "input"]
        assert len(inputs) == sum(system.get_input_port(i).size() for i in range(system.num_input_ports()))
        assert git["revision"] in md.description and md.version
        assert by_name["provenance.git_revision"].start == git["revision"]
        assert by_name["provenance.git_dirty"].start == str(git["dirty"]).lower()
        assert any(v.causality == "parameter" for v in md.modelVariables)
    md = fmpy.read_model_description(str(fmus["rdd2-plant"]))
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["state.position_world.z"].unit == "m" and by_name["state.position_world.z"].causality == "output"
    assert by_name["rotor_command.rotor_command[4]"].causality == "input"
    assert by_name["plant.mass_kg"].start == "2.0" or float(by_name["plant.mass_kg"].start) == 2.0
    assert by_name["touchdown_count"].type == "Int32"
    units = {u.name: u for u in md.unitDefinitions}
    assert units["N"].baseUnit.kg == 1 and units["N"].baseUnit.m == 1 and units["N"].baseUnit.s == -2


def test_unknown_target_lists_the_valid_ones_and_exits_2():
    err = io.StringIO()
    with redirect_stderr(err):
        assert cli.main(["export", "rdd2-autopilot"]) == 2
    assert "rdd2-autopilot" in err.getvalue() and all(n in err.getvalue() for n in targets.TARGETS)


def _mission(vehicle, name, duration_s, **changes):
    return dataclasses.replace(missions.mission(vehicle, name), duration_s=duration_s, **changes)


def _simulate(path, times, signal, start_values=None, step=None):
    return fmpy.simulate_fmu(str(path), start_time=0.0, stop_time=float(times[-1]), output_interval=step or
                             float(times[1] - times[0]), input=signal, start_values=start_values or {})


@pytest.mark.parametrize("name, vehicle, mission, duration, step", [
    ("rdd2-controller", "rdd2", "truth", 1.6, 0.001),
    ("rdd2-estimator", "rdd2", "eskf_gps", 1.0, 0.001),
    ("cubs2-controller", "cubs2", "mission", 2.0, 0.02),
])
def test_sampled_fmu_reproduces_the_flown_system_to_1e_9(fmus, recipes, name, vehicle, mission, duration, step):
    target = targets.target(name)
    built = flight.build(_mission(vehicle, mission, duration))
    times = np.arange(int(round(duration / step)) + 1) * step
    rec = record_io(built, target.subsystem, times, flight.MISSION_ACCURACY)
    system = recipes[name].system
    result = _simulate(fmus[name], times, input_signal(rec["inputs_pre"], times, system))
    assert np.allclose(result["time"], times, rtol=0, atol=1e-12)
    # An input that an upstream update switches at a tick instant is read before the switch by the
    # tick (pre) but held after it (post); an FMU input has one value per point. Only a feedthrough
    # output (the rotor command's armed gate) shows it, at the point after such a switch.
    switched = np.zeros(len(times), dtype=bool)
    for port in rec["inputs_pre"]:
        switched[1:] |= np.any(rec["inputs_pre"][port][:-1] != rec["inputs_post"][port][:-1], axis=1)
    changed = False
    for port, expected in rec["outputs"].items():
        got = output_matrix(result, port, system)
        rows = ~switched if port == "rotor_command" else slice(None)
        assert np.max(np.abs(got - expected)[rows]) <= 1e-9, (name, port, np.max(np.abs(got - expected)[rows]))
        changed |= np.ptp(expected, axis=0).max() > 1e-3
    assert changed  # the outputs move: the comparison is not of constants


def _plant_run(path, recipe, times, commands, x0=None, step=None):
    layout = recipe.state_layout
    start = {"accuracy": ACCURACY}
    if x0 is not None:
        start.update({v.name: float(x0[v.index]) for v in fv.layout_variables("initial_state", layout)})
    return _simulate(path, times, input_signal(commands, times, recipe.system), start, step)


@pytest.mark.parametrize("name, vehicle, mission, duration, step, scales", [
    ("rdd2-plant", "rdd2", "truth", 2.5, 0.001, {"rotor_speed": 1100.0}),
    ("cubs2-plant", "cubs2", "takeoff", 3.0, 0.005, {}),
])
def test_plant_fmu_reproduces_the_flown_plant_to_1e_6(fmus, recipes, name, vehicle, mission, duration, step, scales):
    """Commands recorded after each instant's updates (what the plant integrates over the next step)."""
    built = flight.build(_mission(vehicle, mission, duration))
    times = np.arange(int(round(duration / step)) + 1) * step
    rec = record_io(built, "plant", times, ACCURACY)
    system = recipes[name].system
    result = _plant_run(fmus[name], recipes[name], times, rec["inputs_post"], x0=built.initial_state)
    for port, expected in rec["outputs"].items():
        got = output_matrix(result, port, system)
        # a feedthrough output (CUBS2 air data shows the controls) at t = 0 reads the input the importer
        # set for the first step; the flown diagram's row 0 precedes the surrogate's first update
        rows = slice(1, None) if system.HasDirectFeedthrough(system.GetOutputPort(port).get_index()) else slice(None)
        assert np.max(np.abs(got - expected)[rows]) / scales.get(port, 1.0) <= 1e-6, (name, port)
    position = output_matrix(result, "state", system)[:, :3]
    assert np.linalg.norm(position[-1] - position[0]) > 0.05  # it moved: took off, or rolled


def _drop(recipe, height_m):
    x0 = np.array(recipe.initial_state, dtype=float)
    x0[2] += height_m
    return x0


def test_plant_fmu_locates_a_touchdown_inside_a_communication_step(fmus, recipes):
    recipe = recipes["rdd2-plant"]
    x0 = _drop(recipe, 0.3)
    step, duration = 0.05, 0.6
    times = np.arange(int(round(duration / step)) + 1) * step
    commands = {"rotor_command": np.zeros((len(times), 4))}
    coarse = _plant_run(fmus["rdd2-plant"], recipe, times, commands, x0)
    fine_times = np.arange(int(round(duration / 0.001)) + 1) * 0.001
    fine = _plant_run(fmus["rdd2-plant"], recipe, fine_times, {"rotor_command": np.zeros((len(fine_times), 4))}, x0)

    plant = recipe.make(recipe.records, x0)
    simulator = make_simulator(plant, accuracy=ACCURACY)
    simulator.get_mutable_context()
    plant.rotor_command_port.FixValue(simulator.get_mutable_context(), np.zeros(4))
    expected, counts = [], []
    for t in times:
        simulator.AdvanceTo(t) if t > 0 else simulator.Initialize()
        context = simulator.get_context()
        expected.append(plant.state_port.Eval(context).copy())
        counts.append(int(plant.contact_counts(context)[0].sum()))
    expected = np.array(expected)
    got = output_matrix(coarse, "state", plant)
    assert np.max(np.abs(got - expected)) <= 1e-6
    assert coarse["touchdown_count"].tolist() == counts and counts[-1] >= 1
    # free fall from rest: the gear (0.02 m clearance + 0.3 m) meets the ground at sqrt(2 h / g)
    t_touch = math.sqrt(2 * 0.32 / 9.80665)
    k = int(np.argmax(coarse["touchdown_count"] > 0))
    assert times[k - 1] < t_touch < times[k] and not math.isclose(t_touch, times[k], abs_tol=1e-3)
    # the step size does not move the touchdown: 50 ms steps agree with 1 ms steps at the common points
    same = np.isin(np.round(fine_times, 9), np.round(times, 9))
    assert np.max(np.abs(output_matrix(fine, "state", plant)[same] - got)) <= 1e-6
    assert fine["touchdown_count"][same].tolist() == counts


@pytest.mark.slow
def test_exported_controller_and_plant_hover_and_land_like_the_diagram(fmus, recipes):
    """Controller and plant FMUs stepped together (controller first, its new command to the plant for
    the same step): 10 s of take-off to 1 m, hover and landing against the in-process diagram."""
    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Slave

    mission = _mission("rdd2", "truth", 10.0, waypoints_enu_m=np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0],
                                                                      [0.0, 0.0, 1.0], [0.0, 0.0, 0.1]]))
    built = flight.build(mission)
    step = 0.001
    times = np.arange(10001) * step
    rec = record_io(built, "controller", times, flight.MISSION_ACCURACY)
    truth_z = record_io(built, "plant", times, flight.MISSION_ACCURACY)["outputs"]["state"][:, 2]

    def open_fmu(name, start):
        md = read_model_description(str(fmus[name]))
        fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmus[name])),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        fmu.instantiate()
        fmu.enterInitializationMode(startTime=0.0)
        refs = {v.name: v.valueReference for v in md.modelVariables}
        for key, value in start.items():
            fmu.setFloat64([refs[key]], [value])
        fmu.exitInitializationMode()
        return fmu, refs

    controller, c_refs = open_fmu("rdd2-controller", {})
    plant, p_refs = open_fmu("rdd2-plant", {"accuracy": flight.MISSION_ACCURACY})
    c_sys, p_sys = recipes["rdd2-controller"].system, recipes["rdd2-plant"].system
    vr = lambda refs, system, port, out: [refs[v.name] for v in fv.port_variables(
        (system.GetOutputPort if out else system.GetInputPort)(port))]
    state_vr, force_vr = vr(p_refs, p_sys, "state", True), vr(p_refs, p_sys, "specific_force_body", True)
    nav_vr, ref_vr = vr(c_refs, c_sys, "navigation_estimate", False), vr(c_refs, c_sys, "flat_reference", False)
    armed_vr, command_vr = vr(c_refs, c_sys, "armed", False), vr(c_refs, c_sys, "rotor_command", True)
    plant_command_vr = vr(p_refs, p_sys, "rotor_command", False)
    g = recipes["rdd2-plant"].records["plant"].gravity_m_s2
    z = np.empty(len(times))
    for k, t in enumerate(times):
        state = plant.getFloat64(state_vr)
        z[k] = state[2]
        if k == len(times) - 1:
            break
        nav = truth_navigation(t, state, plant.getFloat64(force_vr), g)
        controller.setFloat64(nav_vr, list(nav))
        controller.setFloat64(ref_vr, list(rec["inputs_pre"]["flat_reference"][k]))
        controller.setFloat64(armed_vr, list(rec["inputs_pre"]["armed"][k]))
        controller.doStep(t, step)
        plant.setFloat64(plant_command_vr, controller.getFloat64(command_vr))
        plant.doStep(t, step)
    for fmu in (controller, plant):
        fmu.terminate()
        fmu.freeInstance()
    assert truth_z.max() > 0.9 and truth_z[-1] < 0.11  # the diagram took off, hovered at 1 m and landed
    assert np.max(np.abs(z - truth_z)) <= 0.01


def test_plant_parameters_reach_the_wrapped_plant(fmus, recipes):
    """A changed gravity parameter and initial height: a 0.3 s drop with the rotors off follows z0 - g t^2 / 2."""
    recipe = recipes["rdd2-plant"]
    x0 = _drop(recipe, 1.0)
    times = np.arange(31) * 0.01
    commands = {"rotor_command": np.zeros((len(times), 4))}
    start = {"plant.gravity_m_s2": 3.0}
    result = _simulate(fmus["rdd2-plant"], times, input_signal(commands, times, recipe.system),
                       {**start, "accuracy": ACCURACY,
                        **{v.name: float(x0[v.index]) for v in fv.layout_variables("initial_state", recipe.state_layout)}})
    z = output_matrix(result, "state", recipe.system)[:, 2]
    assert np.max(np.abs(z - (x0[2] - 0.5 * 3.0 * times**2))) <= 2e-3  # drag at under 1 m/s: about 1 mm
    assert abs(z[-1] - (x0[2] - 0.5 * 9.80665 * 0.09)) > 0.2  # not the default gravity


def test_export_writes_the_table_folders_and_refuses_c_for_other_targets(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["export", "cubs2-plant"]) == 0
    assert (tmp_path / "artifacts/vehicles/cubs2/plant/Cubs2Plant.fmu").is_file()
    err = io.StringIO()
    with redirect_stderr(err):
        assert cli.main(["export", "cubs2-plant", "--c"]) == 2
    assert "rdd2-controller" in err.getvalue()


@pytest.mark.slow
def test_export_rdd2_controller_with_c_writes_the_fmu_header_and_source(tmp_path):
    assert cli.main(["export", "rdd2-controller", "--c", "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["Rdd2Controller.fmu", "rdd2_controller.c",
                                                          "rdd2_controller.h"]
    assert provenance.git_state()["revision"] in (tmp_path / "rdd2_controller.c").read_text()
