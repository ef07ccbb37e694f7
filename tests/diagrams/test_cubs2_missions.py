"""CUBS2 scenario diagrams, the scenario logic and the ``qualify cubs2`` harness.

Independent truths: the scenario table of cubs2.md §9 (routes, initial states, which scenario
has which logic), the lap/landing rules of §9 written out as a plain loop over a scripted
waypoint sequence (``reference_laps`` below, not the module's function), the stage CSV columns of
tooling.md §7.2, the §7.4 clauses, and physical expectations (an aircraft started level at 3 m
and 4 m/s stays near 3 m and near cruise speed for a few seconds; one started on the runway
shows full throttle in the t = 0 row and rolls along its runway heading).

Tiers: the default tier builds every scenario and flies shortened versions (a few simulated
seconds each, about 0.1-0.3 s of wall time per simulated 4 s on this machine); the ``slow`` tier
runs the full five-stage qualification into a temporary folder (about 20 s wall for 159
simulated seconds) and checks every verdict and artifact.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import struct
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem

from diagrams import cubs2 as dc
from diagrams import flight
from qualification import cubs2 as qc
from qualification.checks import Check
from qualification.qualify import Options
from qualification.trajectory_log import COLUMNS, read_log
from qualification.traces import Trace
from systems.simulation import make_simulator
from vehicles import missions as mf
from vehicles import registry
from vehicles.cubs2 import mission_logic as ml
from vehicles.cubs2 import outer_loop as ol

MISSIONS = {n: m for n, m in mf.missions("cubs2").items() if m.wind is None}  # the five still-air scenarios
NAMES = ("takeoff", "altitude", "heading", "pattern", "mission")
DT = 0.02


def z_of(trace):
    return trace.column("plant.state.position_world.z")


# --- the diagrams ------------------------------------------------------------------------------


def test_the_five_scenarios_are_shipped():
    assert set(MISSIONS) == set(NAMES)
    assert {n: MISSIONS[n].logic for n in NAMES} == {
        "takeoff": "none", "altitude": "none", "heading": "none", "pattern": "pattern", "mission": "laps"}


@pytest.mark.parametrize("name", NAMES)
def test_every_scenario_diagram_builds_with_named_subsystems(name):
    m = MISSIONS[name]
    built = flight.build(m)
    names = {s.get_name() for s in built.diagram.GetSystems()}
    expected = {"plant", "outer_loop", "surrogate"}
    if m.logic != "none":
        expected.add("mission_logic")
        assert built["mission_logic"].params.kind == m.logic
        assert built["mission_logic"].params.sample_period_s == built["outer_loop"].params.sample_period_s
    else:
        assert "mission_logic" not in built.systems
    assert names == expected == set(built.systems)
    for name in expected:
        assert built[name].get_name() == name
    # The route and initial state are the mission's (cubs2.md §9 table).
    route = built.settings["outer_loop"].route
    np.testing.assert_array_equal(route.waypoints_m, m.waypoints_enu_m)
    assert route.cruise_speed_m_s == m.cruise_speed_m_s and route.switching_distance_m == m.switching_distance_m
    x0 = built.initial_state
    np.testing.assert_array_equal(x0[0:3], m.initial_position_m)
    np.testing.assert_array_equal(x0[3:6], m.initial_velocity_body_m_s)
    np.testing.assert_array_equal(x0[6:10], m.initial_attitude_wxyz)
    np.testing.assert_array_equal(x0[10:13], 0.0)
    # Probes: unique names, the plant truth and the stick the surrogate receives among them.
    columns = [c for p in built.probes for c in p.columns]
    assert len(columns) == len(set(columns))
    for c in ("plant.state.position_world.z", "surrogate.pilot_command.throttle", "outer_loop.status.current_waypoint",
              "navigation.navigation_estimate.euler_rpy.yaw"):
        assert c in columns
    assert ("mission_logic.mission_status.lap_count" in columns) == (m.logic != "none")
    for port in ("state", "controls", "stick_command", "outer_loop_status"):
        assert built.diagram.HasOutputPort(port)


@pytest.mark.parametrize("name", ["mission", "pattern_wind"])
def test_derived_air_data_and_navigation_columns_are_the_ports_values(name):
    """Lean logging: the columns derived after the run equal the plant's ``air_data`` and ``navigation_truth``
    ports read at each row (the mission's takeoff roll on the gear and climb in still air; the pattern in wind)."""
    from diagrams.recording import Derived, Probe, output_times, record
    from systems.avionics import NAVIGATION_ESTIMATE
    from vehicles.templates.fixed_wing import AIR_DATA

    mission = flight.shortened(mf.mission("cubs2", name), 3.0)
    built = flight.build(mission)
    plant = built["plant"]
    ports = {"plant.air_data": Probe.of("port.air_data", plant.air_data_port, AIR_DATA),
             "navigation.navigation_estimate": Probe.of("port.navigation", plant.navigation_truth_port,
                                                        NAVIGATION_ESTIMATE)}
    assert sum(isinstance(p, Derived) for p in built.probes) == 2
    simulator = make_simulator(built.diagram, accuracy=flight.MISSION_ACCURACY)
    columns, data = record(simulator, tuple(built.probes) + tuple(ports.values()),
                           output_times(mission.duration_s, mission.output_step_s), None, built.event_grid_s)
    for prefix, probe in ports.items():
        mine = [columns.index(c) for c in columns if c.startswith(prefix + ".")]
        theirs = [columns.index(c) for c in probe.columns]
        assert len(mine) == len(theirs) > 0
        np.testing.assert_array_equal(data[:, mine], data[:, theirs])
    assert np.ptp(data[:, columns.index("plant.air_data.airspeed")]) > 1.0  # rows that differ


def test_the_lap_counter_overrides_nothing_so_the_surrogate_reads_the_outer_loop():
    """The laps mission wires the surrogate to the outer loop's sticks and leaves ``armed`` unconnected: the lap
    counter's own ``pilot_command`` and ``armed`` outputs are those values along a flight (takeoff and laps)."""
    mission = flight.shortened(MISSIONS["mission"], 12.0)
    built = flight.build(mission)
    logic, loop, surrogate = built["mission_logic"], built["outer_loop"], built["surrogate"]
    simulator = make_simulator(built.diagram, accuracy=flight.MISSION_ACCURACY)
    root = simulator.get_context()
    lc, sc = logic.GetMyContextFromRoot(root), surrogate.GetMyContextFromRoot(root)
    assert not surrogate.armed_port.HasValue(sc)
    sticks = []
    for t in np.arange(0.5, 12.0, 0.5):
        simulator.AdvanceTo(t)
        np.testing.assert_array_equal(logic.pilot_command_port.Eval(lc), surrogate.pilot_command_port.Eval(sc))
        np.testing.assert_array_equal(surrogate.pilot_command_port.Eval(sc), loop.command_port.Eval(
            loop.GetMyContextFromRoot(root)))
        assert logic.armed_port.Eval(lc)[0] == 1.0
        sticks.append(surrogate.pilot_command_port.Eval(sc).copy())
    assert np.ptp(np.array(sticks), axis=0).min() > 0.05  # the sticks moved


def test_build_rejects_a_non_mission():
    with pytest.raises(ValueError, match="FixedWingMission"):
        dc.build("altitude", registry.vehicle("cubs2"))


@pytest.fixture(scope="module")
def short():
    """Every scenario flown for 4 simulated seconds (the fast tier)."""
    return {name: Trace(*flight.fly(MISSIONS[name], duration_s=4.0)[1:3]) for name in NAMES}


@pytest.mark.parametrize("name", NAMES)
def test_short_flights_are_on_the_exact_output_grid_and_finite(short, name):
    tr = short[name]
    assert isinstance(tr, Trace)
    np.testing.assert_array_equal(tr.time_s, np.arange(201) * DT)
    assert np.all(np.isfinite(tr.data))
    # The t = 0 row is post-tick: the outer loop has left its INIT phase (status.phase 0).
    assert tr.column("outer_loop.status.phase")[0] != int(ol.Phase.INIT)


@pytest.mark.parametrize("name", ("altitude", "heading", "pattern"))
def test_airborne_starts_stay_near_3_m_and_near_cruise(short, name):
    tr = short[name]
    z = z_of(tr)
    v = tr.column("plant.air_data.airspeed")
    assert np.all(np.abs(z - 3.0) < 0.6)  # started level at 3 m; the closed loop trims a little low (2.6 m)
    # Cruise 4 m/s is below what the plant flies level with this TECS (cubs2.md §2.6, the review sim's
    # 5.22 m/s tail minimum): the speed rises from 4 m/s toward 5.2-5.7 m/s, never far from cruise.
    cruise = MISSIONS[name].cruise_speed_m_s
    assert np.all((v > cruise - 0.5) & (v < cruise + 2.0))  # measured 4.0 .. 5.37 (heading 5.68) m/s
    assert np.all(tr.column("outer_loop.status.phase") == int(ol.Phase.CRUISE))  # no takeoff phase in the air


def test_heading_scenario_turns_toward_the_east_track(short):
    yaw = short["heading"].column("navigation.navigation_estimate.euler_rpy.yaw")
    assert yaw[0] == pytest.approx(-0.5, abs=1e-9)  # q = (0.96891, 0, 0, -0.24740): yaw -0.5 rad
    assert abs(yaw[-1]) < 0.25  # most of the 0.5 rad offset is gone after 4 s


@pytest.mark.parametrize("name, runway_yaw", [("takeoff", 0.0), ("mission", -0.75 * math.pi)])
def test_runway_starts_show_full_throttle_at_t0_and_roll_along_the_runway(short, name, runway_yaw):
    tr = short[name]
    throttle = tr.column("surrogate.pilot_command.throttle")
    assert throttle[0] == 1.0  # the t = 0 row shows the t = 0 tick (a pre-tick log would show 0)
    assert z_of(tr)[0] == pytest.approx(0.1)
    yaw = tr.column("navigation.navigation_estimate.euler_rpy.yaw")
    speed = tr.column("plant.air_data.airspeed")
    rolling = (tr.time_s < 1.5)
    assert speed[rolling][-1] > 1.0  # accelerating on the runway
    assert np.all(np.abs(np.angle(np.exp(1j * (yaw[rolling] - runway_yaw)))) < 0.1)
    assert np.all(throttle[rolling] == 1.0)  # the takeoff phase: full throttle on the wheels


def test_pattern_start_is_armed_airborne_and_counts_no_lap(short):
    tr = short["pattern"]
    assert np.all(tr.column("mission_logic.mission_status.lap_count") == 0)
    assert np.all(tr.column("mission_logic.mission_status.armed") == 1)
    assert np.all(tr.column("mission_logic.mission_status.mission_phase") == 2)  # z > 0.4 and not landing
    # The stick passes through unchanged while not landing.
    for axis in ("roll", "pitch", "yaw", "throttle"):
        np.testing.assert_array_equal(tr.column(f"surrogate.pilot_command.{axis}"),
                                      tr.column(f"outer_loop.command.{axis}"))


def test_stage_table_has_the_32_columns_and_the_reference_defaults(short, tmp_path):
    table = qc.stage_table(short["altitude"], MISSIONS["altitude"])
    assert len(qc.STAGE_COLUMNS) == 32 and qc.STAGE_COLUMNS[:3] == ("time", "mode", "x")
    assert qc.STAGE_COLUMNS[-1] == "mission_phase"
    assert np.all(table.column("laps") == 0) and np.all(table.column("mission_phase") == 1)  # no logic: defaults
    assert np.all(table.column("desired_altitude") == 3.0)  # altitude mode: 3.0
    mission_table = qc.stage_table(short["mission"], MISSIONS["mission"])
    np.testing.assert_array_equal(mission_table.column("desired_altitude"), mission_table.column("z"))
    # Heading = course of the world velocity; airborne = z > 0.25 and airspeed > 3.
    vx, vy = (short["altitude"].column(f"navigation.navigation_estimate.velocity_world.{a}") for a in "xy")
    np.testing.assert_allclose(table.column("heading"), np.arctan2(vy, vx))
    assert np.all(table.column("airborne") == 1.0)
    assert mission_table.column("airborne")[0] == 0.0 and mission_table.column("heading")[0] == 0.0  # at rest
    path = table.write_csv(tmp_path / "altitude.csv")
    with open(path) as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == qc.STAGE_COLUMNS
    assert len(rows) == 202 and all(r[1] == "altitude" for r in rows[1:])
    assert float(rows[-1][0]) == pytest.approx(4.0)


def test_a_missing_required_signal_is_a_key_error():
    with pytest.raises(KeyError, match="plant.state.position_world.x"):
        qc.stage_table(Trace(("time_s",), np.zeros((3, 1))), MISSIONS["altitude"])


# --- the scenario logic on synthetic input -------------------------------------------------------


def reference_laps(kind, waypoints, z, n=6):
    """cubs2.md §9 as a plain loop: (lap_count, landing) after each tick."""
    laps, prev, landing, out = 0, 1, False, []
    for wp, h in zip(waypoints, z):
        if prev == n and wp == 1 and (kind == "laps" or (not landing and h > 2.0)):
            laps += 1
        prev = wp
        if kind == "pattern":
            landing = landing or laps >= 2
        out.append((laps, landing))
    return out


LAP_SCRIPT = [1, 1, 2, 3, 4, 5, 6, 6, 1, 2, 3, 4, 5, 6, 1, 2, 2, 3, 4, 5, 6, 1, 2, 3]


@pytest.mark.parametrize("kind", ml.KINDS)
def test_lap_step_follows_the_rules(kind):
    params = ml.MissionLogicParameters(kind=kind)
    z = [3.0] * len(LAP_SCRIPT)
    z[14] = 1.5  # the second wrap happens below the pattern's 2 m gate
    memory, got = ml.INITIAL_MEMORY, []
    for wp, h in zip(LAP_SCRIPT, z):
        memory = ml.lap_step(params, memory, wp, h)
        got.append((memory.lap_count, memory.landing))
    assert got == reference_laps(kind, LAP_SCRIPT, z)
    if kind == "pattern":
        assert got[-1] == (2, True) and got[20] == (1, False)  # gated wrap not counted; latched on the third
    else:
        assert got[-1] == (3, False)  # no gate, no landing


def test_landing_latches_and_stops_counting():
    params = ml.MissionLogicParameters.pattern()
    memory = ml.LapMemory(2, 6, True)
    memory = ml.lap_step(params, memory, 1, 3.0)
    assert memory == ml.LapMemory(2, 1, True)


def test_overrides():
    p = ml.MissionLogicParameters.pattern()
    cmd = (0.1, 0.2, 0.3, 0.4)
    assert ml.overrides(p, False, cmd, 3.0) == ml.Overrides(cmd, 1.0, 2)
    assert ml.overrides(p, False, cmd, 0.3) == ml.Overrides(cmd, 1.0, 1)
    assert ml.overrides(p, True, cmd, 1.0) == ml.Overrides((0.0, -0.25, 0.0, 0.12), 1.0, 3)
    assert ml.overrides(p, True, cmd, 0.39) == ml.Overrides((0.0, -0.25, 0.0, 0.12), 0.0, 3)  # disarmed near ground
    laps = ml.MissionLogicParameters.laps()
    assert ml.overrides(laps, True, cmd, 0.1) == ml.Overrides(cmd, 1.0, 1)


def test_parameters_are_validated():
    with pytest.raises(ValueError, match="kind"):
        ml.MissionLogicParameters(kind="loops")
    with pytest.raises(ValueError, match="n_segments"):
        ml.MissionLogicParameters.pattern(0)
    with pytest.raises(ValueError, match="landing_stick"):
        ml.MissionLogicParameters.pattern(landing_stick=(0.0, 1.0))


class ScriptedOuterLoop(LeafSystem):
    """Stands in for the outer loop: its status.current_waypoint steps through ``script`` at each 0.02 s tick."""

    def __init__(self, script):
        super().__init__()
        self.script = list(script)
        self._x = self.DeclareDiscreteState(BasicVector([-1.0, 1.0]))  # (tick index, waypoint)
        self.DeclarePeriodicDiscreteUpdateEvent(DT, 0.0, self._update)
        self.status_port = ol.OUTER_LOOP_STATUS.declare_output(self, self._status, "status", {self.xd_ticket()})
        self.command_port = ol.PILOT_COMMAND.declare_output(
            self, lambda c, o: o.SetFromVector([0.1, 0.2, 0.3, 0.4]), "command", {self.nothing_ticket()})

    def _update(self, context, state):
        k = int(context.get_discrete_state(self._x).get_value()[0]) + 1
        state.get_mutable_vector(self._x).SetFromVector([k, self.script[min(k, len(self.script) - 1)]])

    def _status(self, context, output):
        v = np.zeros(ol.OUTER_LOOP_STATUS.size)
        v[0] = context.get_discrete_state(self._x).get_value()[1]
        output.SetFromVector(v)


class HeightProfile(LeafSystem):
    """A 13-entry 'vehicle state' whose z is ``z_of_t(t)`` (feedthrough of time only)."""

    def __init__(self, z_of_t):
        super().__init__()
        self.z_of_t = z_of_t
        self.DeclareVectorOutputPort("state", 13, self._calc, prerequisites_of_calc={self.time_ticket()})

    def _calc(self, context, output):
        x = np.zeros(13)
        x[6] = 1.0
        x[2] = self.z_of_t(context.get_time())
        output.SetFromVector(x)


def logic_rows(kind, script, z_of_t):
    builder = DiagramBuilder()
    src = builder.AddSystem(ScriptedOuterLoop(script))
    height = builder.AddSystem(HeightProfile(z_of_t))
    logic = builder.AddNamedSystem("mission_logic", ml.MissionLogic(ml.MissionLogicParameters(kind=kind)))
    builder.Connect(src.status_port, logic.outer_loop_status_port)
    builder.Connect(src.command_port, logic.command_port)
    builder.Connect(height.get_output_port(0), logic.vehicle_state_port)
    diagram = builder.Build()
    sim = make_simulator(diagram)
    sim.Initialize()
    ctx = logic.GetMyContextFromRoot(sim.get_mutable_context())
    rows = []
    for k in range(len(script)):
        sim.AdvanceTo(k * DT)
        sim.AdvancePendingEvents()
        rows.append(logic.mission_status_port.Eval(ctx).copy())
    return np.array(rows)


@pytest.mark.parametrize("kind", ml.KINDS)
def test_mission_logic_system_counts_in_the_same_row_as_the_wrap(kind):
    """The deferred commit: each post-event row shows tick k's laps from tick k's waypoint (no one-tick skew)."""
    rows = logic_rows(kind, LAP_SCRIPT, lambda t: 3.0)
    expected = reference_laps(kind, LAP_SCRIPT, [3.0] * len(LAP_SCRIPT))
    np.testing.assert_array_equal(rows[:, 0], [e[0] for e in expected])
    np.testing.assert_array_equal(rows[:, 1], [float(e[1]) for e in expected])
    np.testing.assert_array_equal(rows[:, 4], LAP_SCRIPT)  # previous_waypoint := this tick's waypoint
    first_wrap = LAP_SCRIPT.index(1, 2)
    assert rows[first_wrap, 0] == 1 and rows[first_wrap - 1, 0] == 0


def test_mission_logic_gate_uses_z_at_the_tick_instant():
    """z is 1.9 m at the wrap tick and 2.5 m 1 ms later: the reference does not count that wrap."""
    wrap = LAP_SCRIPT.index(1, 2)
    t_wrap = wrap * DT
    rows = logic_rows("pattern", LAP_SCRIPT, lambda t: 1.9 if t <= t_wrap + 1e-9 else 2.5)
    z = [1.9 if k <= wrap else 2.5 for k in range(len(LAP_SCRIPT))]
    np.testing.assert_array_equal(rows[:, 0], [e[0] for e in reference_laps("pattern", LAP_SCRIPT, z)])
    assert rows[wrap:wrap + 6, 0].max() == 0


@pytest.mark.parametrize("kind", ml.KINDS)
def test_mission_logic_outputs_feed_through_only_from_what_they_read(kind):
    """Drake derives feedthrough from the declared prerequisites: the sticks do not depend on the plant
    state (so they are not recomputed as it moves), the armed level and the status not on the sticks,
    and every output on the outer loop's status (the current tick's waypoint); the lap counter's armed level
    and status not on the plant state either (only the pattern's overrides read z)."""
    logic = ml.MissionLogic(ml.MissionLogicParameters(kind=kind))
    inputs = {p: p.get_index() for p in (logic.command_port, logic.outer_loop_status_port, logic.vehicle_state_port)}
    z = {logic.vehicle_state_port} if kind == "pattern" else set()
    expected = {
        logic.pilot_command_port: {logic.command_port, logic.outer_loop_status_port},
        logic.armed_port: {logic.outer_loop_status_port} | z,
        logic.mission_status_port: {logic.outer_loop_status_port} | z,
    }
    for output, reads in expected.items():
        for port, index in inputs.items():
            assert logic.HasDirectFeedthrough(index, output.get_index()) == (port in reads), \
                (output.get_name(), port.get_name())


def test_lap_mission_status_layout_keeps_the_mission_status_port_name():
    logic = ml.MissionLogic(ml.MissionLogicParameters.laps())
    assert ml.LAP_MISSION_STATUS.name == "lap_mission_status"
    assert logic.mission_status_port.get_name() == "mission_status"


# --- the harness ---------------------------------------------------------------------------------


def table_from(columns: dict, mode="takeoff", n=5) -> qc.StageTable:
    data = np.zeros((n, len(qc.NUMERIC_COLUMNS)))
    data[:, 0] = np.arange(n) * DT
    for name, values in columns.items():
        data[:, qc.NUMERIC_COLUMNS.index(name)] = values
    return qc.StageTable(mode, data)


def by_name(checks):
    return {c.name: c for c in checks}


def test_path_criteria_measure_the_offset_from_the_planned_path():
    """A track 0.5 m right of the planned path, then 3 m right on one row: RMS and max against the bounds."""
    path = qc.planned_route(MISSIONS["pattern"])
    idx = np.arange(0, path.size, 5)
    right = np.column_stack([np.sin(path.course[idx]), -np.cos(path.course[idx])])
    offset = np.full(idx.size, 0.5)
    xy = np.column_stack([path.x[idx], path.y[idx]]) + offset[:, None] * right
    t = table_from({"x": xy[:, 0], "y": xy[:, 1], "z": path.altitude[idx] - 0.05, "mission_phase": 2.0},
                   mode="pattern", n=idx.size)
    track = qc.path_tracking(t, path)
    np.testing.assert_allclose(track.cross_track_m, -0.5, atol=2e-3)
    np.testing.assert_allclose(track.altitude_error_m, -0.05, atol=1e-9)
    first_leg = path.legs[len(path.legs) - len(path.cycle_segments)]
    assert not track.laps[idx < path.cycle_start + first_leg.length / path.spacing_m].any()  # the entry, first leg
    assert track.laps[-1]
    checks = by_name(qc.stage_checks(t, path))
    assert all(checks[name].passed for name in qc.PATH_BOUNDS)
    assert checks["cross-track RMS"].value == pytest.approx(0.5, abs=2e-3)
    far = 3.0 * right[-20] + xy[-20]
    t2 = table_from({"x": np.r_[xy[:-20, 0], far[0], xy[-19:, 0]], "y": np.r_[xy[:-20, 1], far[1], xy[-19:, 1]],
                     "z": path.altitude[idx] - 0.05, "mission_phase": 2.0}, mode="pattern", n=idx.size)
    checks = by_name(qc.stage_checks(t2, path))
    assert not checks["cross-track max"].passed and checks["cross-track max"].value == pytest.approx(3.5, abs=0.01)
    assert "path laps" not in checks and "cross-track RMS" not in by_name(qc.stage_checks(t2))  # no path: no check


def test_checks_evaluate_every_clause_and_never_raise():
    # A NaN, an out-of-range surface, no airborne rows: each clause fails on its own with a reason.
    t = table_from({"z": [0.1, 0.1, np.nan, 0.1, 0.1], "surface_ail": [0, 0, 1.5, 0, 0], "stick_throttle": 1.0})
    checks = by_name(qc.stage_checks(t))
    assert not checks["trace finite"].passed and "z" in checks["trace finite"].detail
    assert not checks["surfaces within [-1, 1]"].passed
    assert checks["grounded min throttle"].passed  # throttle 1 on every (grounded) row
    assert not checks["airborne rows exist"].passed
    assert not checks["airborne min throttle"].passed and "no airborne rows" in checks["airborne min throttle"].detail
    assert len(checks) == 5 + 9
    empty = qc.stage_checks(qc.StageTable("pattern", np.empty((0, len(qc.NUMERIC_COLUMNS)))))
    assert len(empty) == 5 + 7 and not any(c.passed for c in empty if c.name != "trace finite")
    unknown = qc.stage_checks(table_from({}, mode="loiter"))
    assert not unknown[-1].passed and "no criteria" in unknown[-1].detail


def test_takeoff_clauses_as_written():
    n = 6
    t = table_from({"z": [0.1, 0.1, 0.5, 1.5, 2.2, 2.5], "x": np.linspace(0, 20, n), "airspeed": [0, 2, 3.5, 4, 4.5, 5],
                    "airborne": [0, 0, 1, 1, 1, 1], "stick_throttle": [1, 1, 1, 0.8, 0.7, 0.6],
                    "tecs_thrust_command": [0.3, 0.3, 0.3, 0.24, 0.21, 0.18]}, n=n)
    checks = by_name(qc.stage_checks(t))
    assert all(c.passed for c in checks.values()), [c for c in checks.values() if not c.passed]
    bypass = table_from({"airborne": [0, 0, 1, 1, 1, 1], "stick_throttle": [1, 1, 1, 0.8, 0.7, 0.6],
                         "tecs_thrust_command": 0.3}, n=n)
    assert not by_name(qc.stage_checks(bypass))["airborne throttle = TECS thrust / 0.30"].passed


def test_unwrap_follows_the_reference_rule():
    a = np.array([3.0, -3.0, 3.1, -3.1, 0.0])
    np.testing.assert_allclose(qc.unwrap(a), np.unwrap(a))
    assert qc.unwrap(np.array([])).size == 0


def shortened(names, duration_s=2.0):
    return {n: replace(MISSIONS[n], duration_s=duration_s) for n in names}


def test_qualify_reports_a_broken_stage_and_still_runs_the_others(tmp_path, monkeypatch, capsys):
    real = qc._simulate

    def simulate(mission, label, progress):
        if mission.name == "heading":
            raise RuntimeError("integrator gave up")
        return real(mission, label, progress)

    monkeypatch.setattr(qc, "_simulate", simulate)
    seen = []
    checks = qc.qualify(registry.vehicle("cubs2"), shortened(["heading", "altitude"]), tmp_path, Options(noise=False, seed=7),
                        lambda label, f: seen.append(label))
    stages = [c.stage for c in checks]
    assert stages.index("altitude") < stages.index("heading")  # the reference's order
    broken = [c for c in checks if c.stage == "heading"]
    assert len(broken) == 1 and not broken[0].passed and "integrator gave up" in broken[0].detail
    assert all(c.passed for c in checks if c.stage == "altitude")
    assert set(seen) == {"cubs2/altitude"}
    for f in ("trace.csv", "trajectory.csv", "altitude.csv", "report.json", "report.html", "provenance.json"):
        assert (tmp_path / "altitude" / f).is_file()
    assert (tmp_path / "heading" / "report.json").is_file() and not (tmp_path / "heading" / "trace.csv").exists()
    assert json.loads((tmp_path / "heading" / "report.json").read_text())["passed"] is False
    assert json.loads((tmp_path / "summary.json").read_text())["missions"]["heading"]["failed"] == ["simulation"]
    assert "open-model scenario assertion failed: heading: simulation" in capsys.readouterr().err


def test_cli_qualifies_one_scenario_end_to_end(tmp_path):
    """``flight-diagrams qualify cubs2 --mission altitude`` (the full 16 s altitude hold: about 1 s of flight)."""
    out = subprocess.run([sys.executable, "-m", "qualification.cli", "qualify", "cubs2", "--mission", "altitude",
                          "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "altitude  tail |mean z - 3|" in out.stdout and "0 failed" in out.stdout
    folder = tmp_path / "vehicles" / "cubs2"
    assert (folder / "altitude" / "plots" / "altitude-summary.png").is_file()
    assert (folder / "summary.md").read_text().startswith(f"# {qc.TITLE}")


# --- slow: the full qualification ----------------------------------------------------------------


def png_size(path) -> tuple[int, int]:
    head = Path(path).read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


@pytest.mark.slow
def test_full_qualification_passes_and_writes_every_artifact(tmp_path):
    """All five scenarios at their full durations through ``qualify`` (about 20 s wall on this machine)."""
    checks = qc.qualify(registry.vehicle("cubs2"), MISSIONS, tmp_path, Options(), None)
    failed = [c for c in checks if not c.passed]
    assert not failed, failed
    assert [s for s in dict.fromkeys(c.stage for c in checks)] == list(NAMES)
    got = {(c.stage, c.name): c for c in checks}
    # Rough expectations: this outer loop (takeoff phase, planned path, TECS holding 4.5 m/s, issue 18)
    # no longer matches the review sim's 2.62 m tail altitude, 5.2 m/s and 125 m (cubs2.md §10).
    assert got[("pattern", "max laps")].value == 2.0
    assert got[("pattern", "final z")].value == pytest.approx(0.078, abs=0.03)  # at rest on the gear
    assert got[("altitude", "tail |mean z - 3|")].value < 0.1  # measured 0.035 m
    assert got[("heading", "final x")].value == pytest.approx(4.5 * 24.0, abs=5.0)  # measured 106 m
    assert got[("mission", "max laps")].value == 2.0
    for stage in qc.PATH_STAGES:  # the path-tracking criteria ran, on lap rows
        for name in qc.PATH_BOUNDS:
            assert got[(stage, name)].passed and "lap rows" in got[(stage, name)].detail
    for name in NAMES:
        folder = tmp_path / name
        for f in ("trace.csv", "trajectory.csv", f"{name}.csv", "report.json", "report.html", "provenance.json"):
            assert (folder / f).is_file(), f"{name}/{f}"
        pngs = sorted((folder / "plots").glob("*.png"))
        assert pngs
        prov = json.loads((folder / "provenance.json").read_text())
        files = ("trace.csv", "trajectory.csv", f"{name}.csv", "report.json", "report.html")
        for path in [folder / f for f in files] + pngs:
            assert prov["artifacts"][path.name] == hashlib.sha256(path.read_bytes()).hexdigest()
        report = json.loads((folder / "report.json").read_text())
        assert report["passed"] is True and report["mission"] == name
        assert "data:image/png;base64," in (folder / "report.html").read_text()
        with open(folder / f"{name}.csv") as fh:
            header = next(csv.reader(fh))
        assert tuple(header) == qc.STAGE_COLUMNS
        log = read_log(folder / "trajectory.csv", exact=True)
        assert log.rows == round(MISSIONS[name].duration_s / DT) + 1
    plots = {p.name for p in (tmp_path / "pattern" / "plots").glob("*.png")}
    assert plots == {"cubs2-qualification-summary.png", "pattern-topdown.png", "pattern-altitude.png",
                     "pattern-heading.png", "pattern-actuators.png", "pattern-attitude.png"}
    assert png_size(tmp_path / "cubs2-qualification-summary.png") == (14 * 170, 12 * 170)
    assert png_size(tmp_path / "pattern" / "plots" / "pattern-topdown.png") == (8 * 170, 7 * 170)
    gold = read_log(tmp_path / "mission-trajectory.csv", exact=True)
    assert gold.duration_s == pytest.approx(40.0)
    assert (tmp_path / "mission-trajectory.csv").read_text().splitlines()[0] == ",".join(COLUMNS)
    summary = (tmp_path / "summary.md").read_text()
    assert summary.startswith(f"# {qc.TITLE}") and "do not qualify the proprietary onboard stabilizer" in summary
    payload = json.loads((tmp_path / "summary.json").read_text())
    assert payload["passed"] is True and set(payload["missions"]) == set(NAMES)
    assert payload["metrics"]["pattern_laps"] == 2.0
    assert "data:image/png;base64," in (tmp_path / "summary.html").read_text()
    assert all(isinstance(c, Check) for c in checks)
