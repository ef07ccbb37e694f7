"""Multirotor waypoint missions (RDD2 and its variants) as Drake diagrams: plant, sensors, estimator,
reference, controller.

::

    WaypointReferenceSource ──flat_reference, armed──▶ controller ──rotor_command──▶ plant
                                                          ▲                           │ state,
              navigation (plant truth or estimate) ───────┘                           │ specific force
    plant ──▶ imu, gps | optical_flow ──▶ estimator (ESKF or UKF) ◀────────────────────┘

One builder, :func:`build`, serves every ``multirotor`` mission of a registered vehicle
(RDD2's five in ``vehicles/rdd2/missions``), with that vehicle's parameters, controller and
avionics (:mod:`vehicles.rdd2.avionics` for RDD2):
the navigation source selects what the controller flies on (``truth``: the plant's
``navigation_truth`` record, the estimator runs unused; ``gps`` or ``optical_flow``: the estimate of the
estimator aided by that sensor). Subsystems are named (``plant``, ``reference``,
``controller``, ``imu``, ``gps``/``optical_flow``, ``estimator``, and ``wind`` for a mission
with a ``[wind]`` table: :func:`diagrams.wind.add_wind`, recorded as ``wind.*``). Every
mission takes off, flies the box, lands through the contact events and disarms.
The diagram names in the issue map onto missions: ``TruthWaypointMission`` =
``truth``, ``WaypointMission`` = ``eskf_optical_flow``, ``GlobalWaypointMission`` =
``eskf_gps``, ``UkfWaypointMission`` = ``ukf_optical_flow``, ``UkfGlobalWaypointMission``
= ``ukf_gps``.

Task periods (README era, rdd2.md §5.5 and §7.2): rate loop 1 ms, guidance 5 ms
(:mod:`vehicles.rdd2.gains`), planner 20 ms, truth navigation continuous (the plant's ``navigation_truth``
port; the ``truth.*`` columns are derived after the run); the sensor and
estimator periods are the vehicle's avionics data.
"""

from __future__ import annotations

import math

from pydrake.systems.framework import DiagramBuilder

from estimators.status import ESTIMATOR_STATUS, NAVIGATION_COVARIANCE_LOCAL
from estimators.backends import BACKENDS
from estimators.system import StrapdownEstimatorSystem
from planning.waypoints import WaypointTrajectory
from systems import avionics, rigid_body
from systems.contact import REACH_HORIZON_S
from systems.sensor_systems import add_sensors
from systems.truth_navigation import truth_navigation_rows
from systems.wind import WIND_WORLD
from vehicles.missions import MultirotorMission, plant_parameters
from vehicles.templates import quadrotor

from .mission_diagram import MissionDiagram
from .recording import Derived, Probe, StateProbe, event_grid
from .wind import add_wind, wind_probes
from .reference_source import WAYPOINT_MISSION_STATUS, WaypointReferenceSource


def _derived_truth(plant, windy: bool) -> Derived:
    """The ``truth`` columns derived after the run (lean logging): the plant's ``navigation_truth`` record, from
    the logged plant state, rotor speeds and (``windy``) wind, with the same compiled arithmetic."""
    state = tuple(rigid_body.STATE.columns("plant.state"))
    speeds = tuple(plant.rotor_speed_layout.columns("plant.rotor_speed"))
    wind = tuple(WIND_WORLD.columns("wind.wind_world")) if windy else ()
    n, m = len(state), len(speeds)

    def compute(block):
        forces = plant.specific_force_rows(block[:, 1:1 + n], block[:, 1 + n:1 + n + m],
                                           block[:, 1 + n + m:] if windy else None)
        return truth_navigation_rows(block[:, 0], block[:, 1:1 + n], forces, plant.params.gravity_m_s2)

    return Derived.of("truth", avionics.NAVIGATION_ESTIMATE, ("time_s",) + state + speeds + wind, compute)


def build(mission: MultirotorMission, vehicle, noise: bool = True, seed: int | None = None) -> MissionDiagram:
    """Assemble ``mission`` for ``vehicle`` (a registered multirotor) as one Drake Diagram (module docstring).

    The plant, the gains and the navigation settings all come from ``vehicle``: its
    parameters, its controller factory applied to them, and its avionics record with
    the mission's overrides (``noise=False`` or ``seed`` override the mission's). A mission's
    ``[vehicle]`` table changes the plant only (:func:`vehicles.missions.plant_parameters`): the
    controller's gains and the estimator's gravity stay those of the vehicle's own parameters, as on a
    vehicle built off its design; its ``[initial]`` table sets the plant's initial position and yaw.
    The estimator's prior position is the plant's initial position plus the mission's
    ``initial_position_error_m`` (a witness that feedback follows the estimate).
    """
    if not isinstance(mission, MultirotorMission):
        raise ValueError(f"mission must be a MultirotorMission, got {type(mission).__name__}")
    params = vehicle.parameters
    plant_params = plant_parameters(mission, vehicle)
    half_yaw = 0.5 * mission.initial_yaw_rad
    attitude = (math.cos(half_yaw), 0.0, 0.0, math.sin(half_yaw))
    x0 = quadrotor.initial_state(plant_params, mission.initial_position_m, attitude=attitude)
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", quadrotor.QuadrotorPlant(plant_params, x0))
    trajectory = WaypointTrajectory(mission.waypoints_enu_m, nominal_speed=mission.nominal_speed_m_s,
                                    minimum_duration=mission.minimum_segment_duration_s)
    reference = builder.AddNamedSystem(
        "reference", WaypointReferenceSource(trajectory, mission.arm_time_s, mission.disarm_delay_s))
    controller = builder.AddNamedSystem("controller", vehicle.controller(params))
    aid = "optical_flow" if mission.navigation_source == "truth" else mission.navigation_source
    suite = vehicle.avionics.sensor_suite(mission, noise, seed)
    # truth feedback: the estimator runs on the IMU alone, so no aiding sensor is built (nothing would read it)
    sensors = add_sensors(builder, plant, suite, ("imu",) if mission.navigation_source == "truth" else ("imu", aid))
    start = [float(a + b) for a, b in zip(x0[:3], mission.initial_position_error_m)]
    config = vehicle.avionics.estimator_config(mission, suite, params.gravity_m_s2, start, attitude)
    estimator = builder.AddNamedSystem("estimator", StrapdownEstimatorSystem(BACKENDS[mission.estimator](config)))

    builder.Connect(reference.flat_reference_port, controller.flat_reference_port)
    builder.Connect(reference.armed_port, controller.armed_port)
    builder.Connect(controller.rotor_command_port, plant.GetInputPort("rotor_command"))
    builder.Connect(sensors["imu"].GetOutputPort(avionics.IMU_SAMPLE.name), estimator.GetInputPort("imu_sample"))
    if mission.navigation_source != "truth":
        layout = avionics.GPS_SAMPLE if aid == "gps" else avionics.OPTICAL_FLOW_SAMPLE
        builder.Connect(sensors[aid].GetOutputPort(layout.name), estimator.GetInputPort(layout.name))
        navigation = estimator.GetOutputPort("navigation_estimate")
    else:
        navigation = plant.navigation_truth_port
    builder.Connect(navigation, controller.navigation_estimate_port)
    wind = add_wind(builder, plant, mission, mission.seed if seed is None else seed)
    diagram = builder.Build()
    diagram.set_name(f"{vehicle.name}_{mission.name}")

    estimate = avionics.NAVIGATION_ESTIMATE
    probes = [
        StateProbe.of("plant.state", plant, rigid_body.STATE),  # the state port's copy, without its calc
        _derived_truth(plant, wind is not None),
        Probe.of("estimator", estimator.GetOutputPort("navigation_estimate"), estimate),
        Probe.of("estimator_status", estimator.GetOutputPort("estimator_status"), ESTIMATOR_STATUS),
        Probe.of("estimator_covariance", estimator.GetOutputPort("navigation_covariance_local"),
                 NAVIGATION_COVARIANCE_LOCAL),
        Probe.of("reference", reference.flat_reference_port, avionics.FLAT_REFERENCE),
        Probe.of("mission", reference.mission_status_port, WAYPOINT_MISSION_STATUS),
        Probe.of("controller", controller.rotor_command_port, controller.rotor_command_layout),
        Probe.of("imu", sensors["imu"].GetOutputPort(avionics.IMU_SAMPLE.name), avionics.IMU_SAMPLE),
    ]
    if mission.navigation_source != "truth":
        probes.append(Probe.of(aid, sensors[aid].GetOutputPort(layout.name), layout))
    probes.append(StateProbe.of("plant.rotor_speed", plant, plant.rotor_speed_layout, first=rigid_body.STATE_SIZE,
                                scale=plant_params.max_rotor_speed_rad_s))  # the rotor_speed port's scaling
    periods = [controller.guidance_period_s, reference.period_s, estimator.period_s, REACH_HORIZON_S,
               *(sensor.period_s for sensor in sensors.values())]
    systems = {"plant": plant, "reference": reference, "controller": controller, "estimator": estimator,
               **sensors}
    if wind is not None:
        probes.extend(wind_probes(wind))
        systems["wind"] = wind
        periods.append(wind.config.sample_period_s)
    return MissionDiagram(mission, vehicle, diagram, systems, (), tuple(probes), x0, suite, config,
                          event_grid_s=event_grid(controller.rate_period_s, periods),
                          kernel_modules=BACKENDS[mission.estimator].kernel_modules)
