"""RDD2 quadrotor parameters: the values of ``Vehicles/Rdd2/Plant.mo`` and its RotorGeometry (rdd2.md §1-3).

The plant parameter set :data:`RDD2` is one instance of the template's
:class:`~vehicles.templates.quadrotor.QuadrotorParameters`; :func:`parameters`
builds a validated variant (``parameters(drag_area_m2=(0, 0, 0))``).
:class:`RotorGeometry` is the reference's geometry record, and
:class:`DerivedQuantities` (:data:`DERIVED`) the numbers that follow from the
set (hover speed and command, maximum thrust, gear compression).

Rotor (command) order, body FLU, ``d = arm / sqrt(2)``, yaw moment per thrust
``k``::

    rotor 1  (+d, -d)  front-right  -k        4 ●   ● 1      x forward (up the page)
    rotor 2  (-d, -d)  rear-right   +k          ╲ ╱          y left
    rotor 3  (-d, +d)  rear-left    -k          ╱ ╲
    rotor 4  (+d, +d)  front-left   +k        3 ●   ● 2

The landing-gear points are in the template's order, front-right, rear-left,
front-left, rear-right (rdd2.md §3.2). The guidance law's thrust constant
41.3749272 N (2e-4 N below ``n Ct omega_max^2``) belongs to the guidance
parameters, not to the plant.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from geometry import checks
from vehicles.templates.quadrotor import QuadrotorParameters

MASS_KG = 2.0
"""Mass (kg)."""
GRAVITY_M_S2 = 9.80665
"""Plant gravity (m/s^2). The log-linear controller was tuned with 9.8."""
INERTIA_KG_M2 = (0.02166666666666667, 0.02166666666666667, 0.04000000000000001)
"""Principal inertia diag(Ixx, Iyy, Izz) (kg m^2); products of inertia are zero."""
THRUST_COEFFICIENT_N_S2_RAD2 = 8.54858e-6
"""Ct (N/(rad/s)^2): f = Ct omega^2."""
MAX_ROTOR_SPEED_RAD_S = 1100.0
"""omega_max (rad/s): command 1.0."""
SPIN_UP_TIME_CONSTANT_S = 0.0125
"""tau_up (s): 80 1/s for large positive speed errors."""
SPIN_DOWN_TIME_CONSTANT_S = 0.025
"""tau_down (s): 40 1/s for large negative speed errors."""
MOTOR_SMOOTHING_RAD_S = 1.0
"""Width of the spin-up/down blend e / sqrt(e^2 + w^2) (rad/s)."""
DRAG_AREA_M2 = (0.06, 0.08, 0.12)
"""Cd A per body axis (m^2)."""
LINEAR_DRAG_N_S_M = (0.12, 0.12, 0.18)
"""Linear drag per body axis (N/(m/s))."""
AIR_DENSITY_KG_M3 = 1.225
"""rho (kg/m^3)."""
RATE_DAMPING_COEFFICIENTS = (-0.2, -0.2, -0.1)
"""Cl_p, Cm_q, Cn_r (dimensionless) of the template."""
RATE_DAMPING_REFERENCE_AREA_M2 = 0.1
"""S (m^2) of the rate-damping law."""
GEAR_POINTS_M = ((0.17, -0.17, -0.10), (-0.17, 0.17, -0.10), (0.17, 0.17, -0.10), (-0.17, -0.17, -0.10))
"""Landing-gear contact points, body FLU (m): front-right, rear-left, front-left, rear-right."""
GEAR_STIFFNESS_N_M = 3000.0
"""Normal spring per point (N/m)."""
GEAR_NORMAL_DAMPING_N_S_M = 150.0
"""Normal damper per point (N s/m)."""
GEAR_TANGENTIAL_DAMPING_N_S_M = 25.0
"""Tangential damper per point (N s/m)."""
GROUND_Z_M = 0.0
"""Ground plane height (m)."""
INITIAL_CLEARANCE_M = 0.02
"""Gear clearance in the initial state (m): CG z = 0 - (-0.10) + 0.02 = 0.12 m."""


@dataclass(frozen=True)
class RotorGeometry:
    """The Quad-X rotor geometry record (``Vehicles/Rdd2/package.mo``), in command order."""

    arm_m: float = 0.25
    """Hub distance from the centre of mass (m), > 0."""
    yaw_ratio_m: float = 0.016
    """Rotor torque/thrust ratio k (m), > 0; the signs alternate -k, +k, -k, +k."""

    def __post_init__(self):
        checks.validate_fields(self, {"arm_m": checks.POSITIVE, "yaw_ratio_m": checks.POSITIVE}, owner="")

    @property
    def lever_m(self) -> float:
        """d = arm / sqrt(2) (m): the roll and pitch lever of every rotor."""
        return self.arm_m / math.sqrt(2.0)

    @property
    def positions_m(self) -> np.ndarray:
        """(4, 3) hub positions, body FLU (m): FR (+d, -d), RR (-d, -d), RL (-d, +d), FL (+d, +d), z = 0."""
        d = self.lever_m
        return np.array([(d, -d, 0.0), (-d, -d, 0.0), (-d, d, 0.0), (d, d, 0.0)])

    @property
    def yaw_ratios_m(self) -> np.ndarray:
        """(4,) signed yaw moment per thrust (m): (-k, +k, -k, +k)."""
        k = self.yaw_ratio_m
        return np.array([-k, k, -k, k])


GEOMETRY = RotorGeometry()
"""The RDD2 geometry: arm 0.25 m, k = 0.016 m."""


def rate_damping_n_m_s_rad(coefficients=RATE_DAMPING_COEFFICIENTS, area_m2=RATE_DAMPING_REFERENCE_AREA_M2,
                           arm_m=GEOMETRY.arm_m) -> tuple[float, float, float]:
    """The template's damping vector 4 S arm (Cl_p, Cm_q, Cn_r) (N m/(rad/s)): (-0.02, -0.02, -0.01) for RDD2."""
    return tuple(4.0 * area_m2 * arm_m * c for c in coefficients)


def parameters(geometry: RotorGeometry = GEOMETRY, **overrides) -> QuadrotorParameters:
    """The RDD2 plant parameters, with any :class:`QuadrotorParameters` field overridden (validated)."""
    values = dict(
        mass_kg=MASS_KG,
        inertia_kg_m2=np.diag(INERTIA_KG_M2),
        rotor_positions_m=geometry.positions_m,
        rotor_yaw_ratios_m=geometry.yaw_ratios_m,
        thrust_coefficient_n_s2_rad2=THRUST_COEFFICIENT_N_S2_RAD2,
        max_rotor_speed_rad_s=MAX_ROTOR_SPEED_RAD_S,
        spin_up_time_constant_s=SPIN_UP_TIME_CONSTANT_S,
        spin_down_time_constant_s=SPIN_DOWN_TIME_CONSTANT_S,
        motor_smoothing_rad_s=MOTOR_SMOOTHING_RAD_S,
        drag_area_m2=DRAG_AREA_M2,
        linear_drag_n_s_m=LINEAR_DRAG_N_S_M,
        air_density_kg_m3=AIR_DENSITY_KG_M3,
        rate_damping_n_m_s_rad=rate_damping_n_m_s_rad(arm_m=geometry.arm_m),
        gear_points_m=GEAR_POINTS_M,
        gear_stiffness_n_m=GEAR_STIFFNESS_N_M,
        gear_normal_damping_n_s_m=GEAR_NORMAL_DAMPING_N_S_M,
        gear_tangential_damping_n_s_m=GEAR_TANGENTIAL_DAMPING_N_S_M,
        ground_z_m=GROUND_Z_M,
        initial_clearance_m=INITIAL_CLEARANCE_M,
        gravity_m_s2=GRAVITY_M_S2,
    )
    known = {f.name for f in dataclasses.fields(QuadrotorParameters) if f.init}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ValueError(f"unknown RDD2 parameter(s) {unknown}; fields: {sorted(known)}")
    values.update(overrides)
    return QuadrotorParameters(**values)


RDD2 = parameters()
"""The RDD2 plant parameter set."""


@dataclass(frozen=True)
class DerivedQuantities:
    """Numbers that follow from a parameter set (rdd2.md §1, §3.2 review checks for RDD2)."""

    hover_rotor_speed_rad_s: float
    """sqrt(m g / (n Ct)): 757.353 rad/s."""
    hover_command: float
    """hover speed / omega_max: 0.688503."""
    max_collective_thrust_n: float
    """n Ct omega_max^2: 41.3751272 N."""
    thrust_to_weight: float
    """max collective thrust / (m g): 2.11."""
    static_gear_compression_m: float
    """m g / (4 k): 1.6344 mm."""
    initial_cg_z_m: float
    """0.12 m."""
    resting_cg_z_m: float
    """0.1 m minus the static compression: 0.098366 m."""

    @classmethod
    def of(cls, params: QuadrotorParameters) -> "DerivedQuantities":
        return cls(
            hover_rotor_speed_rad_s=params.hover_rotor_speed_rad_s,
            hover_command=params.hover_command,
            max_collective_thrust_n=params.max_collective_thrust_n,
            thrust_to_weight=params.max_collective_thrust_n / params.weight_n,
            static_gear_compression_m=params.static_gear_compression_m,
            initial_cg_z_m=params.initial_cg_z_m,
            resting_cg_z_m=params.resting_cg_z_m,
        )


DERIVED = DerivedQuantities.of(RDD2)
"""The RDD2 derived quantities."""
