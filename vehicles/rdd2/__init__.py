"""RDD2 quadrotor: parameters, avionics, gains, the controller, the mission files, and its registration.

:mod:`vehicles.rdd2.params` holds the plant parameter set ``RDD2`` (an instance of
:class:`vehicles.templates.quadrotor.QuadrotorParameters`), its ``RotorGeometry``
record and the derived quantities (hover speed 757.353 rad/s, command 0.688503,
static gear compression 1.6344 mm). Rotor command order: 1 front-right, 2 rear-right,
3 rear-left, 4 front-left, yaw signs (-k, +k, -k, +k).
:mod:`vehicles.rdd2.avionics` holds the sensor suite, estimator ticks and prior, noise seed
and mission origin; :mod:`vehicles.rdd2.gains` computes the controller gains from a
parameter set and :mod:`vehicles.rdd2.controller` builds the generic cascade with them.
``missions/*.toml`` are the five waypoint missions. Importing this package registers
:data:`VEHICLE` (:mod:`vehicles.registry`).
"""

from functools import partial
from pathlib import Path

from vehicles.registry import Vehicle, register
from vehicles.templates.visuals import quadrotor_parts

from . import avionics, controller, params

VEHICLE = register(Vehicle(
    name="rdd2",
    description="RDD2 quadrotor (2.0 kg Quad-X): waypoint missions on truth, optical-flow or GPS aided ESKF/UKF",
    mission_kind="multirotor",
    parameters=params.RDD2,
    avionics=avionics.AVIONICS,
    controller=controller.rdd2_controller,
    missions_dir=Path(__file__).resolve().parent / "missions",
    builder="diagrams.rdd2:build",
    criteria="qualification.rdd2:qualify",
    playback_geometry=partial(quadrotor_parts, params.GEOMETRY.arm_m, params.GEAR_POINTS_M),
    trace_marker="controller.rotor_command",
    analyses={"hover": "qualification.analysis_cases:rdd2_hover"},
))
"""The registered RDD2."""
