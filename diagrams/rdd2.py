"""RDD2 waypoint missions as Drake diagrams: plant, sensors, estimator, truth, reference, controller.

::

    WaypointReferenceSource ──flat_reference, armed──▶ controller ──rotor_command──▶ plant
                                                          ▲                           │ state,
              navigation (truth or estimate) ─────────────┘                           │ specific force
    plant ──▶ truth (TruthNavigation)                                                  │
    plant ──▶ imu, gps | optical_flow ──▶ estimator (ESKF or UKF) ◀────────────────────┘

One builder, :func:`build`, serves the five missions of ``vehicles/rdd2/missions``:
the navigation source selects what the controller flies on (``truth``: the plant
truth, the estimator runs unused; ``gps`` or ``optical_flow``: the estimate of the
estimator aided by that sensor). Subsystems are named (``plant``, ``reference``,
``controller``, ``truth``, ``imu``, ``gps``/``optical_flow``, ``estimator``). Every
mission takes off, flies the box, lands through the contact events and disarms.
The diagram names in the issue map onto missions: ``TruthWaypointMission`` =
``truth``, ``WaypointMission`` = ``eskf_optical_flow``, ``GlobalWaypointMission`` =
``eskf_gps``, ``UkfWaypointMission`` = ``ukf_optical_flow``, ``UkfGlobalWaypointMission``
= ``ukf_gps``.

Task periods (README era, rdd2.md §5.5 and §7.2): rate loop 1 ms, guidance 5 ms,
planner 20 ms, truth navigation continuous, IMU at the estimator tick, GPS 20 ms,
optical flow 10 ms, estimator 10 ms (flow) or 20 ms (GPS).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

from pydrake.systems.framework import DiagramBuilder

from estimators.config import EstimatorConfig, InitialVariances, ProcessNoise, TerrainPlane
from estimators.status import ESTIMATOR_STATUS, NAVIGATION_COVARIANCE_LOCAL
from estimators.eskf import EskfEstimator
from estimators.ukf import UkfEstimator
from estimators.system import StrapdownEstimatorSystem
from planning.sources import MISSION_STATUS, WaypointReferenceSource
from planning.waypoints import WaypointTrajectory
from systems import avionics, rigid_body
from systems.sensor_config import GpsConfig, ImuConfig, OpticalFlowConfig
from systems.sensor_suite import SensorSuite
from systems.sensor_systems import add_sensors
from systems.truth_navigation import TruthNavigation
from systems.simulation import make_simulator
from vehicles.missions import Rdd2Mission
from vehicles.rdd2.controller import rdd2_controller
from vehicles.rdd2.params import RDD2
from vehicles.templates import quadrotor

from .recording import Probe, output_times, record

ESTIMATOR_PERIOD_S = {"optical_flow": 0.01, "gps": 0.02, "truth": 0.01}
"""README-era estimator ticks by aiding source (s)."""


@dataclass(frozen=True)
class Rdd2MissionDiagram:
    """A built mission: the diagram, its named subsystems and the probes recorded on the output grid."""

    mission: Rdd2Mission
    diagram: object
    systems: dict = field(repr=False)
    probes: tuple = field(repr=False)
    sensor_suite: SensorSuite = field(repr=False)


def sensor_suite(mission: Rdd2Mission, noise: bool = True, seed: int | None = None) -> SensorSuite:
    """The mission's sensors: IMU at the estimator tick, GPS at 20 ms about the mission origin, flow at 10 ms."""
    period = ESTIMATOR_PERIOD_S[mission.navigation_source]
    return SensorSuite(
        imu=ImuConfig(period_s=period), gps=GpsConfig(period_s=0.02, origin=mission.origin),
        optical_flow=OpticalFlowConfig(period_s=0.01), seed=mission.seed if seed is None else seed,
        enable_sensor_noise=mission.noise_enabled and noise,
    )


MISSION_PRIOR = InitialVariances(
    position_m2=0.04, velocity_m2_s2=0.01, attitude_rad2=0.007615435494667714,
    gyroscope_bias_rad2_s2=1e-5, accelerometer_bias_m2_s4=1e-3,
)
"""The missions' initial variances (rdd2.md §7.1: 20 cm, 0.1 m/s, 5 deg, ...)."""


def estimator_backend(mission: Rdd2Mission, suite: SensorSuite):
    """The mission's ESKF or UKF, told exactly the noise the sensors generate (rdd2.md §7.1, §7.4).

    The prior position is the plant's initial position plus the mission's
    ``initial_position_error_m`` (a witness that feedback follows the estimate).
    """
    imu = suite.imu
    plane = suite.optical_flow.plane
    start = quadrotor.initial_state(RDD2)[:3]
    config = EstimatorConfig(
        sample_period_s=ESTIMATOR_PERIOD_S[mission.navigation_source],
        gravity_world_m_s2=(0.0, 0.0, -RDD2.gravity_m_s2),
        initial_position_world_m=tuple(float(a + b) for a, b in zip(start, mission.initial_position_error_m)),
        initial_variances=MISSION_PRIOR,
        process_noise=ProcessNoise(
            gyroscope_rad2_s=imu.gyro_noise_density_rad2_s, accelerometer_m2_s3=imu.accel_noise_density_m2_s3,
            gyroscope_bias_rad2_s3=imu.gyro_bias_density_rad2_s3, accelerometer_bias_m2_s5=imu.accel_bias_density_m2_s5),
        terrain_plane=TerrainPlane(normal_world=plane.normal, offset_m=plane.offset_m),
    )
    return (EskfEstimator if mission.estimator == "eskf" else UkfEstimator)(config)


def build(mission: Rdd2Mission, noise: bool = True, seed: int | None = None) -> Rdd2MissionDiagram:
    """Assemble ``mission`` as one Drake Diagram (see the module docstring)."""
    if not isinstance(mission, Rdd2Mission):
        raise ValueError(f"mission must be an Rdd2Mission, got {type(mission).__name__}")
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", quadrotor.QuadrotorPlant(RDD2, quadrotor.initial_state(RDD2)))
    trajectory = WaypointTrajectory(mission.waypoints_enu_m, nominal_speed=mission.nominal_speed_m_s,
                                    minimum_duration=mission.minimum_segment_duration_s)
    reference = builder.AddNamedSystem(
        "reference", WaypointReferenceSource(trajectory, mission.arm_time_s, mission.disarm_delay_s))
    controller = builder.AddNamedSystem("controller", rdd2_controller())
    truth = builder.AddNamedSystem("truth", TruthNavigation(period_s=None, gravity_m_s2=RDD2.gravity_m_s2))
    aid = "optical_flow" if mission.navigation_source == "truth" else mission.navigation_source
    suite = sensor_suite(mission, noise, seed)
    sensors = add_sensors(builder, plant, suite, ("imu", aid))
    estimator = builder.AddNamedSystem("estimator", StrapdownEstimatorSystem(estimator_backend(mission, suite)))

    builder.Connect(plant.GetOutputPort("state"), truth.state_port)
    builder.Connect(plant.GetOutputPort("specific_force_body"), truth.specific_force_body_port)
    builder.Connect(reference.reference_port, controller.reference_port)
    builder.Connect(reference.armed_port, controller.armed_port)
    builder.Connect(controller.rotor_command_port, plant.GetInputPort("rotor_command"))
    builder.Connect(sensors["imu"].GetOutputPort(avionics.IMU_SAMPLE.name), estimator.GetInputPort("imu_sample"))
    if mission.navigation_source != "truth":
        layout = avionics.GPS_SAMPLE if aid == "gps" else avionics.OPTICAL_FLOW_SAMPLE
        builder.Connect(sensors[aid].GetOutputPort(layout.name), estimator.GetInputPort(layout.name))
        navigation = estimator.GetOutputPort("navigation_estimate")
    else:
        navigation = truth.navigation_estimate_port
    builder.Connect(navigation, controller.navigation_port)
    diagram = builder.Build()
    diagram.set_name(f"rdd2_{mission.name}")

    estimate = avionics.NAVIGATION_ESTIMATE
    probes = [
        Probe.of("plant.state", plant.GetOutputPort("state"), rigid_body.STATE),
        Probe.of("truth", truth.navigation_estimate_port, estimate),
        Probe.of("estimator", estimator.GetOutputPort("navigation_estimate"), estimate),
        Probe.of("estimator_status", estimator.GetOutputPort("estimator_status"), ESTIMATOR_STATUS),
        Probe.of("estimator_covariance", estimator.GetOutputPort("navigation_covariance_local"),
                 NAVIGATION_COVARIANCE_LOCAL),
        Probe.of("reference", reference.reference_port, avionics.FLAT_REFERENCE),
        Probe.of("mission", reference.status_port, MISSION_STATUS),
        Probe.of("controller", controller.rotor_command_port, controller.rotor_command_layout),
        Probe.of("imu", sensors["imu"].GetOutputPort(avionics.IMU_SAMPLE.name), avionics.IMU_SAMPLE),
    ]
    if mission.navigation_source != "truth":
        probes.append(Probe.of(aid, sensors[aid].GetOutputPort(layout.name), layout))
    systems = {"plant": plant, "reference": reference, "controller": controller, "truth": truth,
               "estimator": estimator, **sensors}
    return Rdd2MissionDiagram(mission, diagram, systems, tuple(probes), suite)


def fly(mission: Rdd2Mission, duration_s: float | None = None, noise: bool = True, seed: int | None = None,
        progress=None):
    """Simulate ``mission`` (or its first ``duration_s``) and return ``(built, columns, data, wall_s)``."""
    built = build(mission, noise, seed)
    simulator = make_simulator(built.diagram)
    times = output_times(mission.duration_s if duration_s is None else duration_s, mission.output_step_s)
    start = time.perf_counter()
    columns, data = record(simulator, built.probes, times, progress)
    return built, columns, data, time.perf_counter() - start


def shortened(mission: Rdd2Mission, duration_s: float) -> Rdd2Mission:
    """The same mission cut to ``duration_s`` (for the fast test tier)."""
    return replace(mission, duration_s=duration_s)
