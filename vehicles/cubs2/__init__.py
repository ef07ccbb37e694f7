"""CUBS2 fixed-wing: parameters, outer loop, stabilizer surrogate, and the scenario files.

:mod:`vehicles.cubs2.params` holds the plant's parameter set (cubs2.md §2.1) as one
:class:`vehicles.templates.fixed_wing.FixedWingParameters` instance, ``CUBS2``, and the
reference's initial state (level at ``p_z = 0.1`` m: the mains on the ground, the tail 0.1 m
up). The plant is :class:`vehicles.templates.fixed_wing.FixedWingPlant`; level-flight trim and
linearisation are in :mod:`vehicles.templates.trim`. Signs: positive elevator pitches the nose
up (the B321 pitch decreases; B321 pitch is positive nose-down), positive aileron rolls right,
positive rudder yaws the nose left (aerodynamically and on the tail wheel).

The deployable outer loop (cubs2.md §4, §10) is :class:`vehicles.cubs2.outer_loop.OuterLoop`:
a 50 Hz LeafSystem over the pure tick :func:`vehicles.cubs2.outer_loop.outer_loop_tick`, which
composes the generic laws of :mod:`controllers.fixed_wing` (mocap smoother, cross-track guidance,
total-energy control with anti-windup, attitude and stick mapping) on the CUBS2 parameter set
:mod:`vehicles.cubs2.gains` with the takeoff phase :mod:`vehicles.cubs2.takeoff` (ground roll at
full throttle, rotation above 1.2 x the 3.44 m/s stall speed, a climb-out at a fixed flight-path
angle, a 1 s blended hand-over to TECS). It takes a
:data:`systems.avionics.NAVIGATION_ESTIMATE` and puts out pilot-style sticks
``(roll, pitch, yaw, throttle)``.

:class:`vehicles.cubs2.surrogate.OnboardStabilizerSurrogate` is a **simulation fixture**: a
proportional-only stand-in for the proprietary onboard stabilizer that this project does not
have, held at 200 Hz, mapping the sticks and the plant state to the plant's ``controls``. Closed
loops through it verify the outer loop and the stick boundary it assumes, nothing more.

Pitch sign (cubs2.md §3): every pitch angle of the outer loop and the surrogate is a B321 pitch
in ENU/FLU, **positive nose-down**, and a **positive pitch stick moves the nose down**; from the
5 m/s trim, 0.5 s of stick +0.3 leaves the B321 pitch at 0.155 rad against 0.088 rad with the
stick neutral and 0.023 rad with -0.3 (``test_pitch_sign_in_simulation_positive_stick_moves_the_nose_down``
in ``tests/vehicles/test_cubs2_surrogate.py``). The reference math is kept as written (TECS asks
for nose-down pitch when it wants more climb; harmless at its tiny pitch gain); the reference's
"nose-up authority" and "protective dive" are named by what they do (nose-down authority,
nose-up protection); changing the sign is a lead decision.

Importing this package registers :data:`VEHICLE` (:mod:`vehicles.registry`).
"""

from functools import partial
from pathlib import Path

from vehicles.registry import Vehicle, register
from vehicles.templates.visuals import high_wing_parts

from . import params


def _planned_path(mission):
    from .outer_loop import planned_path  # on use: registering the vehicle stays light

    return planned_path(mission)


VEHICLE = register(Vehicle(
    name="cubs2",
    description="CUBS2 (HobbyZone Sport Cub S2, 65 g): outer loop through the stabilizer surrogate, five scenarios",
    mission_kind="fixed_wing",
    parameters=params.CUBS2,
    missions_dir=Path(__file__).resolve().parent / "missions",
    builder="diagrams.cubs2:build",
    criteria="qualification.cubs2:qualify",
    playback_geometry=partial(high_wing_parts, params.CUBS2),
    trace_marker="surrogate.controls",
    analyses={"trim": "qualification.analysis_cases:cubs2_trim"},
    planned_path=_planned_path,
))
"""The registered CUBS2."""
