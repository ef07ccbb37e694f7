"""CUBS2 scenario diagrams: the closed loop of cubs2.md §7/§9 through the stabilizer surrogate.

:func:`build` turns a :class:`vehicles.missions.FixedWingMission` (CUBS2's: one of the five scenarios of
cubs2.md §9, shipped in ``vehicles/cubs2/missions/``) into a Drake Diagram with named subsystems::

    plant.state ──────────────────▶ surrogate.vehicle_state, mission_logic.vehicle_state
    plant.navigation_truth ───────▶ outer_loop.navigation_estimate
    outer_loop.command ───────────▶ mission_logic.command       (no pattern logic: ▶ surrogate.pilot_command)
    outer_loop.status ────────────▶ mission_logic.outer_loop_status
    mission_logic.pilot_command ──▶ surrogate.pilot_command      (pattern only)
    mission_logic.armed ──────────▶ surrogate.armed              (pattern only; otherwise unconnected = armed)
    surrogate.controls ───────────▶ plant.controls

* ``plant``: :class:`vehicles.templates.fixed_wing.FixedWingPlant` with
  :data:`vehicles.cubs2.params.CUBS2` (gear on), started at the mission's initial position, body
  velocity and attitude (body rates zero).
* the navigation input: the plant's ``navigation_truth`` port, the plant truth as a
  :data:`~systems.avionics.NAVIGATION_ESTIMATE` computed at the instant it is read (the reference's outer
  loop samples the continuous plant outputs at its tick), with the plant's gravity 9.81 m/s^2: the record of
  :class:`systems.truth_navigation.TruthNavigation` with ``period_s=None`` on the plant's ``state`` and
  ``specific_force_body``, in one evaluation.
* ``outer_loop``: :class:`vehicles.cubs2.outer_loop.OuterLoop` (50 Hz, first tick at t = 0,
  with the takeoff phase) on a :class:`~controllers.fixed_wing.guidance.RouteParameters` made of the
  mission's waypoints, cruise speed and switching distance (the other gains at their defaults);
  it flies the path planned from that route (:attr:`~vehicles.cubs2.outer_loop.OuterLoopParameters.planned_route`),
  and :func:`build` raises ``ValueError`` naming the leg when the aircraft cannot fly it.
* ``mission_logic`` (pattern and laps missions only):
  :class:`vehicles.cubs2.mission_logic.MissionLogic` on the outer loop's clock: the lap counter,
  the pattern's landing latch and its stick/arming overrides. Its deferred commit makes a row at
  ``t_k`` show tick ``k``'s laps and landing, computed from tick ``k``'s waypoint, with no
  one-tick skew (see that module).
* ``wind`` (missions with a ``[wind]`` table only): :class:`systems.wind.WindSystem` between
  ``plant.state`` and ``plant.wind_world`` (:func:`diagrams.wind.add_wind`); recorded as
  ``wind.wind_world``, ``wind.wind_body`` and ``wind.turbulence``.
* ``surrogate``: :class:`vehicles.cubs2.surrogate.OnboardStabilizerSurrogate`, the 200 Hz
  held stand-in for the proprietary stabilizer, driving the plant's ``controls``. Its hold
  sample at a 50 Hz tick reads the pre-tick sticks: the sticks reach the surfaces 5 ms later
  than in the reference's single avionics fixture (cubs2.md §6; documented in the surrogate).

The stick the surrogate receives (the reference's ``stickCommand``) is the pattern logic's
``pilot_command`` (its landing override), else the outer loop's ``command``; the ``armed`` input is the
pattern logic's (unconnected, i.e. armed, otherwise). The lap counter (``laps``) overrides nothing: its
``pilot_command`` is the outer loop's ``command`` and its ``armed`` is always 1, so the surrogate reads
the outer loop and the unconnected ``armed`` directly (the same values, without two Python calculations per
stabilizer sample).

Exported diagram outputs: ``state`` (plant), ``controls`` (surrogate), ``stick_command`` and
``outer_loop_status``. :func:`build` returns a :class:`~diagrams.mission_diagram.MissionDiagram`
(the outer loop's parameters in ``settings["outer_loop"]``); :func:`diagrams.flight.fly`
simulates it on the mission's output grid and records every probe, named
``<system>.<port>.<field>.<label>``. Lean logging: the ``navigation.navigation_estimate`` columns (the
truth record the outer loop reads) and ``plant.air_data`` are derived after the run from the logged plant
state, the surrogate's controls and (with wind) ``wind.wind_world``, by the plant's compiled row helpers
(:class:`diagrams.recording.Derived`: the same arithmetic as the ports, so the same table).

Cost (this machine, one core, recording included; ``bench/missions.py --worker . cubs2 NAME``): in flight a
simulated second costs about 20 ms on an idle core: the 200 Hz stabilizer hold bounds the steps (about 200-250
per second, 3 derivatives each, about 6.5 us of Python and pybind per derivative), the 50 Hz outer loop (about
60 us per tick, compiled: :meth:`~vehicles.cubs2.outer_loop.OuterLoop.tick`), the compiled stabilizer sample
(about 13 us) and the mission logic (about 2-3 ms per second in the pattern). On the gear the
explicit RK3 is held at about 0.65 ms steps by the stiff pitch mode about the main wheels that the tail-wheel
damper sets (eigenvalue about -3.9e3 1/s at rest; RK3's real-axis limit 2.51/3.9e3 s): about 1500 steps, 5600
derivatives (a fifth of them in the 360 steps per second that error control rejects) and 3000 lift-off witness
calls per second, about 85 ms per simulated second, so the pattern's 20 s of landing roll and rest are about
half its cost. An exact reformulation keeps that eigenvalue; only a model change (a rest state) or another
integrator would lift the bound (measured: Radau1 at the same accuracy while parked, RK3 elsewhere, flies the
pattern in about 1 s less, within 0.05 mm of the reference). The mission's build plans its route
(:attr:`~vehicles.cubs2.outer_loop.OuterLoopParameters.planned_route`, about 0.27 s CPU, counted by the
benchmark). `qualify cubs2` (six scenarios, all reports) takes about 65 s.

These closed loops verify the open outer loop through an approximate surrogate; they do not
qualify the real stabilizer.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from controllers.fixed_wing import guidance as gd
from systems import rigid_body as rb
from systems.contact import REACH_HORIZON_S
from systems.avionics import NAVIGATION_ESTIMATE
from systems.truth_navigation import truth_navigation_rows
from systems.wind import WIND_WORLD
from vehicles.cubs2 import gains
from vehicles.cubs2 import outer_loop as ol
from vehicles.cubs2.mission_logic import LAP_MISSION_STATUS, MissionLogic, MissionLogicParameters
from vehicles.cubs2.surrogate import ATTITUDE_COMMAND, OnboardStabilizerSurrogate
from vehicles.missions import FixedWingMission
from vehicles.templates.fixed_wing import AIR_DATA, CONTROLS, FixedWingPlant

from .mission_diagram import MissionDiagram
from .recording import Derived, Probe, event_grid
from .wind import add_wind, wind_probes


def route(mission: FixedWingMission) -> gd.RouteParameters:
    """The outer loop's route: the mission's waypoints, cruise speed and switching distance."""
    return gains.mission_route(mission)


def initial_state(mission: FixedWingMission) -> np.ndarray:
    """The plant's initial state: the mission's position, body velocity and attitude, body rates zero."""
    return rb.initial_state(position_world=mission.initial_position_m, velocity_body=mission.initial_velocity_body_m_s,
                            attitude=mission.initial_attitude_wxyz)


def mission_logic_parameters(mission: FixedWingMission, period_s: float) -> MissionLogicParameters | None:
    """The scenario logic of ``mission.logic`` (None for ``"none"``), on the outer loop's period."""
    n = len(mission.waypoints_enu_m) - 1
    if mission.logic == "pattern":
        return MissionLogicParameters.pattern(n, sample_period_s=period_s)
    if mission.logic == "laps":
        return MissionLogicParameters.laps(n, sample_period_s=period_s)
    return None


def _derived(plant, windy: bool) -> tuple:
    """The ``plant.air_data`` and ``navigation.navigation_estimate`` columns derived after the run (lean logging):
    the plant's outputs of the logged state, controls and (``windy``) wind, with the ports' compiled arithmetic."""
    state = tuple(rb.STATE.columns("plant.state"))
    controls = tuple(CONTROLS.columns("surrogate.controls"))
    wind = tuple(WIND_WORLD.columns("wind.wind_world")) if windy else ()
    n, m = len(state), len(controls)

    def inputs(block):
        return block[:, :n], block[:, n:n + m], (block[:, n + m:] if windy else None)

    def air_data(block):
        return plant.air_data_rows(*inputs(block))

    def navigation(block):
        states, u, winds = inputs(block[:, 1:])
        forces = plant.specific_force_rows(states, u, winds)
        return truth_navigation_rows(block[:, 0], states, forces, plant.params.mass.gravity_m_s2)

    return (Derived.of("plant.air_data", AIR_DATA, state + controls + wind, air_data),
            Derived.of("navigation.navigation_estimate", NAVIGATION_ESTIMATE, ("time_s",) + state + controls + wind,
                       navigation))


def build(mission: FixedWingMission, vehicle, noise: bool = True, seed: int | None = None) -> MissionDiagram:
    """The closed-loop scenario diagram of ``mission`` flown by ``vehicle`` (module docstring).

    The loop flies on truth: there is no sensor noise, so ``noise`` changes nothing; ``seed`` is the
    turbulence seed when the ``[wind]`` table gives none (default 0).
    """
    if not isinstance(mission, FixedWingMission):
        raise ValueError(f"mission must be a FixedWingMission, got {type(mission).__name__}: {mission!r}")
    params = ol.OuterLoopParameters(route=route(mission))
    x0 = initial_state(mission)
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", FixedWingPlant(vehicle.parameters, x0))
    loop = builder.AddNamedSystem("outer_loop", ol.OuterLoop(params))
    surrogate = builder.AddNamedSystem("surrogate", OnboardStabilizerSurrogate())
    builder.Connect(plant.navigation_truth_port, loop.navigation_estimate_port)
    builder.Connect(plant.state_port, surrogate.vehicle_state_port)
    builder.Connect(surrogate.controls_port, plant.controls_port)

    logic_params = mission_logic_parameters(mission, params.sample_period_s)
    logic = None
    if logic_params is None:
        stick_port = loop.command_port
    else:
        logic = builder.AddNamedSystem("mission_logic", MissionLogic(logic_params))
        builder.Connect(loop.command_port, logic.command_port)
        builder.Connect(loop.status_port, logic.outer_loop_status_port)
        builder.Connect(plant.state_port, logic.vehicle_state_port)
        stick_port = loop.command_port
        if logic_params.kind == "pattern":  # the lap counter's sticks and armed level are the pass-through
            builder.Connect(logic.armed_port, surrogate.armed_port)
            stick_port = logic.pilot_command_port
    builder.Connect(stick_port, surrogate.pilot_command_port)
    wind = add_wind(builder, plant, mission, 0 if seed is None else seed)

    builder.ExportOutput(plant.state_port, "state")
    builder.ExportOutput(surrogate.controls_port, "controls")
    builder.ExportOutput(stick_port, "stick_command")
    builder.ExportOutput(loop.status_port, "outer_loop_status")
    diagram = builder.Build()
    diagram.set_name(f"{vehicle.name}_{mission.name}")

    air_data, navigation = _derived(plant, wind is not None)
    probes = [
        Probe.of("plant.state", plant.state_port, rb.STATE),
        air_data,
        navigation,
        Probe.of("outer_loop.command", loop.command_port, ol.PILOT_COMMAND),
        Probe.of("outer_loop.setpoints", loop.setpoints_port, ol.SETPOINTS),
        Probe.of("outer_loop.tecs_commands", loop.tecs_commands_port, ol.TECS_COMMANDS),
        Probe.of("outer_loop.estimate", loop.estimate_port, ol.FLIGHT_STATE),
        Probe.of("outer_loop.status", loop.status_port, ol.OUTER_LOOP_STATUS),
        Probe.of("surrogate.pilot_command", stick_port, ol.PILOT_COMMAND),
        Probe.of("surrogate.controls", surrogate.controls_port, CONTROLS),
        Probe.of("surrogate.attitude_command", surrogate.attitude_command_port, ATTITUDE_COMMAND),
    ]
    if logic is not None:
        probes.append(Probe.of("mission_logic.mission_status", logic.mission_status_port, LAP_MISSION_STATUS))
    systems = {"plant": plant, "outer_loop": loop, "surrogate": surrogate}
    if logic is not None:
        systems["mission_logic"] = logic
    if wind is not None:
        probes.extend(wind_probes(wind))
        systems["wind"] = wind
    exported = ("state", "controls", "stick_command", "outer_loop_status")
    periods = [params.sample_period_s, surrogate.params.sample_period_s, REACH_HORIZON_S]
    if logic is not None:
        periods.append(logic_params.sample_period_s)
    if wind is not None:
        periods.append(wind.config.sample_period_s)
    return MissionDiagram(mission, vehicle, diagram, systems, exported, tuple(probes), x0,
                          settings={"outer_loop": params}, event_grid_s=event_grid(min(periods), periods))
