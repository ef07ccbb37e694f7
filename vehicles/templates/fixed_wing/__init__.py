"""The fixed-wing template plant: rigid body, aerodynamics, thrust and a wheeled landing gear.

Reference: ``Vehicles/Templates/FixedWingPlant.mo`` of CogniPilot/modelica_models (cubs2.md §2),
whose force model follows ``cubs2_dynamics/sportcub.py``. One parameter record,
:class:`FixedWingParameters`, describes an airframe; the HobbyZone Sport Cub S2 is one
instance (:data:`vehicles.cubs2.params.CUBS2`). The math is pure functions first
(:func:`aerodynamic_coefficients`, :func:`aerodynamic_wrench`, :func:`ground_wrench`,
:func:`total_wrench`, :func:`state_derivative`), then :class:`FixedWingPlant`, the Drake
LeafSystem over them. This package exports all of it; the modules are:

``parameters``
    The records :class:`MassProperties`, :class:`Aerodynamics`, :class:`ControlSurfaces`,
    :class:`Propulsion`, :class:`LandingGear` and :class:`FixedWingParameters`.
``layouts``
    The port layouts :data:`CONTROLS`, :data:`AIR_DATA` and :func:`contact_force_layout`.
``aerodynamics``
    :func:`control_deflections`, :func:`stall_blend`, :func:`aerodynamic_coefficients`,
    :func:`aerodynamic_wrench`.
``gear``
    :func:`ground_wrench`, :func:`wheel_heights`.
``dynamics``
    :func:`total_wrench`, :func:`state_derivative`.
``plant``
    ``FixedWingPlant_`` (float and AutoDiffXd) and :class:`FixedWingPlant` (float).

Frames and units: world ENU (m), body FLU (x forward, y left, z up), quaternion
``[w, x, y, z]`` body to world, angular velocity in the body frame (rad/s), SI units and
radians. The aerodynamics are computed in FRD (as the reference does) and converted back
to FLU. The rigid-body field is :func:`systems.rigid_body.state_derivative`; the contact
geometry is :func:`systems.contact.point_kinematics` and :func:`systems.contact.body_wrench`.

Sign conventions (settled by ``tests/vehicles/test_fixed_wing_plant.py``):

* positive **elevator** command -> nose **up**: FRD ``Cm > 0``, FLU ``M_y < 0``, body pitch
  rate ``omega_y < 0`` and the B321 pitch *decreases* (B321 pitch is positive nose-down in
  FLU; cubs2.md §3 keeps that reference sign).
* positive **aileron** command -> roll **right** (right wing down): ``omega_x > 0``, B321
  roll increases.
* positive **rudder** command -> nose **left** (``omega_z > 0``, B321 yaw increases), both
  aerodynamically (where the command is flipped into an FRD deflection
  ``delta_r = -max_rudder * rud`` that meets FRD ``Cn_dr > 0``) and on the tail wheel (where
  the unflipped ``0.3491 * rud`` multiplies a yaw moment already written in FLU). The two
  therefore agree: positive rudder is a positive FLU yaw moment.
"""

from .aerodynamics import aerodynamic_coefficients, aerodynamic_wrench, control_deflections, stall_blend
from .dynamics import state_derivative, total_wrench
from .gear import ground_wrench, wheel_heights
from .layouts import AIR_DATA, CONTROLS, contact_force_layout
from .parameters import (
    Aerodynamics,
    ControlSurfaces,
    FixedWingParameters,
    LandingGear,
    MassProperties,
    Propulsion,
)
from .plant import FixedWingPlant, FixedWingPlant_

__all__ = [
    "AIR_DATA",
    "CONTROLS",
    "Aerodynamics",
    "ControlSurfaces",
    "FixedWingParameters",
    "FixedWingPlant",
    "FixedWingPlant_",
    "LandingGear",
    "MassProperties",
    "Propulsion",
    "aerodynamic_coefficients",
    "aerodynamic_wrench",
    "contact_force_layout",
    "control_deflections",
    "ground_wrench",
    "stall_blend",
    "state_derivative",
    "total_wrench",
    "wheel_heights",
]
