"""A third vehicle defined outside ``vehicles/``: RDD2 with a 2.6 kg airframe (30% heavier), one mission.

Proof that adding a vehicle is one package and nothing else: this package registers a
:class:`vehicles.registry.Vehicle` of its own parameters (mass 2.6 kg, everything else RDD2's),
RDD2's avionics and controller factory (so its gains follow from the 2.6 kg), its own missions
folder, and the multirotor builder and criteria by name. Importing it registers it; the CLI
finds it through ``FLIGHT_DIAGRAMS_VEHICLES=heavy_rdd2`` with this folder's parent on the path.
"""

from functools import partial
from pathlib import Path

from vehicles.rdd2 import avionics, controller, params
from vehicles.registry import Vehicle, register
from vehicles.templates.visuals import quadrotor_parts

MASS_KG = 2.6
PARAMETERS = params.parameters(mass_kg=MASS_KG)

VEHICLE = register(Vehicle(
    name="rdd2_heavy",
    description="RDD2 with a 2.6 kg airframe (test vehicle)",
    mission_kind="multirotor",
    parameters=PARAMETERS,
    avionics=avionics.AVIONICS,
    controller=controller.rdd2_controller,
    missions_dir=Path(__file__).resolve().parent / "missions",
    builder="diagrams.rdd2:build",
    criteria="qualification.rdd2:qualify",
    playback_geometry=partial(quadrotor_parts, params.GEOMETRY.arm_m, params.GEAR_POINTS_M),
    trace_marker="controller.rotor_command",
))
