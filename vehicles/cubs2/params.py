"""The CUBS2 (HobbyZone Sport Cub S2) parameter set: one instance of the fixed-wing template.

Values from ``Vehicles/Cubs2/Plant.mo`` / ``Vehicles/Templates/FixedWingPlant.mo`` of
CogniPilot/modelica_models (cubs2.md §2.1). The records, their units and their validation
are those of :mod:`vehicles.templates.fixed_wing`; build a variant with
``CUBS2.replace(...)`` or :func:`parameters`, e.g. ``parameters(disable_ground=1.0)`` for a
gear-free trim or free-flight plant. Every record is frozen and validated on construction:
a bad value raises ``ValueError`` naming the field and the value.

Note the reference's gravity 9.81 m/s^2 (not the project's standard 9.80665) and that the
outer loop's flight-tuned mass (0.063 kg, cubs2.md §4.2; :data:`vehicles.cubs2.gains.VEHICLE`) is
not the plant's 0.065 kg.
"""

from __future__ import annotations

import math

import numpy as np

from systems import rigid_body as rb
from vehicles.templates.fixed_wing import (
    Aerodynamics,
    ControlSurfaces,
    FixedWingParameters,
    LandingGear,
    MassProperties,
    Propulsion,
)

MASS = MassProperties(
    mass_kg=0.065,
    jx_kg_m2=8.0e-4,
    jy_kg_m2=1.2e-3,
    jz_kg_m2=1.8e-3,
    jxz_kg_m2=1.0e-4,  # straight into the FLU inertia as ixz (ixy = iyz = 0), as the reference does
    gravity_m_s2=9.81,
    quaternion_norm_gain=1.0,
)
"""Mass 0.065 kg; J = diag(8.0e-4, 1.2e-3, 1.8e-3) kg m^2 with J_xz = 1.0e-4; g = 9.81 m/s^2; k_q = 1 1/s."""

AERODYNAMICS = Aerodynamics(
    air_density_kg_m3=1.225,
    wing_area_m2=0.055,
    span_m=0.617,
    chord_m=0.09,
    wing_incidence_rad=0.10471975511965977,  # 6 deg
    CL0=0.5, CLa=4.7, CD0=0.06, k_ind=0.09, CD0_fp=0.30, CY_fp=0.50,
    Cm0=0.0, Cma=-0.8, Cmq=-12.0, Cmde=0.3,
    CYb=-0.50, CYda=0.004, CYdr=-0.015, CYp=-0.15, CYr=0.20,
    Clb=-0.25, Clp=-0.50, Clr=0.15, Clda=0.05, Cldr=0.006,
    Cnb=0.06, Cnp=0.010, Cnr=-0.15, Cndr=0.015, Cnda=0.006,
    alpha_stall_rad=0.3490658503988659,  # 20 deg
    blend_width_rad=0.08726646259971647,  # 5 deg
    eps=1e-6,
)
"""rho 1.225 kg/m^3, S 0.055 m^2, b 0.617 m, c 0.09 m, i_w 6 deg, the §2.1 coefficients, stall at 20 deg +- 5 deg."""

SURFACES = ControlSurfaces(
    max_aileron_rad=0.5235987755982988,  # 30 deg
    max_elevator_rad=0.41887902047863906,  # 24 deg
    max_rudder_rad=0.3490658503988659,  # 20 deg
)
"""Surface travel at command 1: aileron 30 deg, elevator 24 deg, rudder 20 deg."""

PROPULSION = Propulsion(max_thrust_n=0.30)
"""0.30 N at full throttle."""

LANDING_GEAR = LandingGear(
    natural_frequency_rad_s=350.0,
    damping_ratio=0.6,
    lateral_damping_n_s_m=0.05,
    friction_coefficient=0.15,
    max_normal_force_n=20.0,
    tailwheel_steer_gain=0.03,
    wheel_x_m=(0.1, 0.1, -0.4),
    wheel_y_m=(0.1, -0.1, 0.0),
    wheel_z_m=(-0.1, -0.1, 0.0),
    wheel_names=("left_main", "right_main", "tail"),
    tail_wheel_index=2,
)
"""Left main, right main and tail wheel (body FLU, m); k = m wn^2 = 7962.5 N/m, c_v = 2 zeta m wn = 27.3 N s/m."""

CUBS2 = FixedWingParameters(
    mass=MASS,
    aerodynamics=AERODYNAMICS,
    surfaces=SURFACES,
    propulsion=PROPULSION,
    gear=LANDING_GEAR,
    disable_aero=0.0,
    disable_ground=0.0,
)
"""The CUBS2 plant parameters (aerodynamics and gear on)."""

INITIAL_POSITION_M = (0.0, 0.0, 0.1)
"""The reference's ``p_start`` (ENU, m): level, the main wheels exactly on z = 0, the tail wheel 0.1 m up."""

TAILDRAGGER_PITCH_RAD = -math.atan(0.1 / 0.5)
"""B321 pitch at rest on three wheels (rad): about 11.3 deg nose-up (B321 pitch is positive nose-down)."""


def parameters(**changes) -> FixedWingParameters:
    """:data:`CUBS2` with ``changes`` to the top-level fields (e.g. ``disable_ground=1.0``), validated."""
    return CUBS2.replace(**changes)


def initial_state(position_world=INITIAL_POSITION_M) -> np.ndarray:
    """The reference's initial state: at ``position_world`` (default ``p_start``), level, at rest."""
    return rb.initial_state(position_world=position_world)
