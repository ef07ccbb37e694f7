"""The fixed-wing template's parameter records: mass, aerodynamics, surfaces, propulsion, gear, and the whole airframe.

Every record is a frozen dataclass validated on construction (:func:`geometry.checks.validate_fields`):
a bad value raises ``ValueError`` naming ``Record.field`` and the value. :class:`FixedWingParameters`
also caches the plain-float tuples the hot path reads (``_aero``, ``_limits``, ``_gear``, ``_gains``,
``_clearance_m``); :func:`check_parameters` is the type check every public function applies.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from geometry import checks
from geometry.checks import FINITE, NONNEGATIVE, POSITIVE, UNIT_INTERVAL
from systems import contact
from systems import rigid_body as rb


@dataclass(frozen=True)
class MassProperties:
    """Mass, inertia and field constants of the airframe (FLU body frame, about the centre of mass)."""

    mass_kg: float
    """Vehicle mass (kg), > 0."""
    jx_kg_m2: float
    """Roll moment of inertia J_xx (kg m^2), > 0."""
    jy_kg_m2: float
    """Pitch moment of inertia J_yy (kg m^2), > 0."""
    jz_kg_m2: float
    """Yaw moment of inertia J_zz (kg m^2), > 0."""
    jxz_kg_m2: float
    """Product of inertia J_xz (kg m^2), entered as is into the FLU matrix (as the reference does);
    ``J_xx J_zz - J_xz^2 > 0`` is required."""
    gravity_m_s2: float
    """Gravity magnitude (m/s^2), >= 0, acting along world -z."""
    quaternion_norm_gain: float = 1.0
    """Quaternion-norm stabilisation gain k_q (1/s), >= 0 (the reference's ``qnorm_gain``)."""
    rigid_body: rb.RigidBodyParameters = field(init=False, repr=False, compare=False)
    """The derived :class:`systems.rigid_body.RigidBodyParameters` (inertia [[Jx,0,Jxz],[0,Jy,0],[Jxz,0,Jz]])."""

    def __post_init__(self):
        checks.validate_fields(self, {
            "mass_kg": POSITIVE, "jx_kg_m2": POSITIVE, "jy_kg_m2": POSITIVE, "jz_kg_m2": POSITIVE,
            "jxz_kg_m2": FINITE, "gravity_m_s2": NONNEGATIVE, "quaternion_norm_gain": NONNEGATIVE})
        det_xz = self.jx_kg_m2 * self.jz_kg_m2 - self.jxz_kg_m2 ** 2
        if not det_xz > 0.0:
            raise ValueError(
                f"MassProperties.jxz_kg_m2 = {self.jxz_kg_m2!r} kg m^2 makes the inertia not positive definite: "
                f"J_xx J_zz - J_xz^2 = {det_xz:.6g} <= 0 (J_xx = {self.jx_kg_m2:g}, J_zz = {self.jz_kg_m2:g})"
            )
        J = np.array([[self.jx_kg_m2, 0.0, self.jxz_kg_m2],
                      [0.0, self.jy_kg_m2, 0.0],
                      [self.jxz_kg_m2, 0.0, self.jz_kg_m2]])
        object.__setattr__(self, "rigid_body", rb.RigidBodyParameters(
            mass_kg=self.mass_kg, inertia_kg_m2=J, gravity_m_s2=self.gravity_m_s2,
            quaternion_norm_gain=self.quaternion_norm_gain))


_AERO_FIELDS = (
    "air_density_kg_m3", "wing_area_m2", "span_m", "chord_m", "wing_incidence_rad",
    "CL0", "CLa", "CD0", "k_ind", "CD0_fp", "CY_fp", "Cm0", "Cma", "Cmq", "Cmde",
    "CYb", "CYda", "CYdr", "CYp", "CYr", "Clb", "Clp", "Clr", "Clda", "Cldr",
    "Cnb", "Cnp", "Cnr", "Cndr", "Cnda", "alpha_stall_rad", "blend_width_rad", "eps",
)


@dataclass(frozen=True)
class Aerodynamics:
    """Air, reference geometry and the coefficient model of cubs2.md §2.3 (coefficient names as the reference).

    Coefficients are dimensionless and per radian where they multiply an angle
    (alpha, beta, a deflection) or a normalised rate (``b/(2 Vt) P``, ``c/(2 Vt) Q``); all
    are in the FRD convention of the reference. ``alpha`` includes the wing incidence.
    """

    air_density_kg_m3: float
    """Air density rho (kg/m^3), > 0."""
    wing_area_m2: float
    """Reference wing area S (m^2), > 0."""
    span_m: float
    """Wing span b (m), > 0."""
    chord_m: float
    """Mean aerodynamic chord c (m), > 0."""
    wing_incidence_rad: float
    """Wing incidence i_w (rad), added to the body angle of attack."""
    CL0: float
    """Lift coefficient at alpha = 0 (1)."""
    CLa: float
    """Lift slope (1/rad)."""
    CD0: float
    """Zero-lift drag coefficient (1)."""
    k_ind: float
    """Induced-drag factor on the linear CL squared (1)."""
    CD0_fp: float
    """Flat-plate (post-stall) drag offset (1)."""
    CY_fp: float
    """Flat-plate (post-stall) side-force coefficient (1)."""
    Cm0: float
    """Pitch moment at alpha = 0 (1)."""
    Cma: float
    """Pitch stiffness (1/rad)."""
    Cmq: float
    """Pitch damping per normalised rate c Q/(2 Vt) (1/rad)."""
    Cmde: float
    """Pitch moment per elevator deflection (1/rad)."""
    CYb: float
    """Side force per sideslip (1/rad)."""
    CYda: float
    """Side force per aileron deflection (1/rad)."""
    CYdr: float
    """Side force per (FRD) rudder deflection (1/rad)."""
    CYp: float
    """Side force per normalised roll rate (1/rad)."""
    CYr: float
    """Side force per normalised yaw rate (1/rad)."""
    Clb: float
    """Roll moment per sideslip (1/rad)."""
    Clp: float
    """Roll damping (1/rad)."""
    Clr: float
    """Roll moment per normalised yaw rate (1/rad)."""
    Clda: float
    """Roll moment per aileron deflection (1/rad)."""
    Cldr: float
    """Roll moment per rudder deflection (1/rad)."""
    Cnb: float
    """Yaw moment per sideslip (1/rad)."""
    Cnp: float
    """Yaw moment per normalised roll rate (1/rad)."""
    Cnr: float
    """Yaw damping (1/rad)."""
    Cndr: float
    """Yaw moment per (FRD) rudder deflection (1/rad)."""
    Cnda: float
    """Yaw moment per aileron deflection (1/rad)."""
    alpha_stall_rad: float
    """Centre of the stall blend, alpha incl. incidence (rad)."""
    blend_width_rad: float
    """Width of the tanh stall blend (rad), > 0."""
    eps: float = 1e-6
    """Regularisation of the speeds and the wind-axis norm (m/s and 1), > 0; keep 1e-6 for parity."""

    def __post_init__(self):
        spec = {name: FINITE for name in _AERO_FIELDS}
        spec.update(air_density_kg_m3=POSITIVE, wing_area_m2=POSITIVE, span_m=POSITIVE, chord_m=POSITIVE,
                    blend_width_rad=POSITIVE, eps=POSITIVE)
        checks.validate_fields(self, spec)


@dataclass(frozen=True)
class ControlSurfaces:
    """Surface travel: a normalised command ``c`` gives the deflection ``clip(max c, -max, max)`` (rad)."""

    max_aileron_rad: float
    """Aileron deflection at command 1 (rad), > 0."""
    max_elevator_rad: float
    """Elevator deflection at command 1 (rad), > 0."""
    max_rudder_rad: float
    """Rudder deflection at command 1 (rad), > 0; also the tail-wheel steering angle at command 1."""

    def __post_init__(self):
        checks.validate_fields(self, {"max_aileron_rad": POSITIVE, "max_elevator_rad": POSITIVE,
                                      "max_rudder_rad": POSITIVE})


@dataclass(frozen=True)
class Propulsion:
    """A thrust along body +x proportional to the clipped throttle: no moment, no speed dependence, no lag."""

    max_thrust_n: float
    """Thrust at throttle 1 (N), >= 0."""

    def __post_init__(self):
        checks.validate_fields(self, {"max_thrust_n": NONNEGATIVE})


@dataclass(frozen=True)
class LandingGear:
    """Wheels as spring-damper points on the ground plane z = 0 (cubs2.md §2.4).

    The normal stiffness and damping follow from the vehicle mass:
    ``k = m wn^2`` and ``c_v = 2 zeta m wn`` (:attr:`FixedWingParameters.ground_stiffness_n_m`).
    """

    natural_frequency_rad_s: float
    """Per-wheel natural frequency wn (rad/s), > 0 (reference ``ground_wn``)."""
    damping_ratio: float
    """Normal damping ratio zeta (1), >= 0 (``ground_zeta``)."""
    lateral_damping_n_s_m: float
    """Viscous tangential coefficient c_xy (N s/m), >= 0 (``ground_c_xy``)."""
    friction_coefficient: float
    """Coulomb cap mu on the tangential force, |f_t| <= mu N (1), >= 0 (``ground_mu``)."""
    max_normal_force_n: float
    """Clip of each wheel's normal force (N), > 0 (``ground_max_force_per_wheel``)."""
    tailwheel_steer_gain: float
    """Tail-wheel steering gain (N m per rad per unit of ``sqrt(v_x^2 + 1) - 1``, v_x in m/s), finite."""
    wheel_x_m: tuple[float, ...]
    """Wheel x positions (m, FLU body frame, from the centre of mass)."""
    wheel_y_m: tuple[float, ...]
    """Wheel y positions (m, FLU body frame)."""
    wheel_z_m: tuple[float, ...]
    """Wheel z positions (m, FLU body frame)."""
    wheel_names: tuple[str, ...]
    """One Python identifier per wheel (port field and witness names)."""
    tail_wheel_index: int | None
    """Index of the steered tail wheel in the wheel arrays, or None for no steering."""
    points_body: np.ndarray = field(init=False, repr=False, compare=False)
    """The (n, 3) read-only array of wheel positions (m, FLU body frame), derived."""

    def __post_init__(self):
        checks.validate_fields(self, {
            "natural_frequency_rad_s": POSITIVE, "damping_ratio": NONNEGATIVE, "lateral_damping_n_s_m": NONNEGATIVE,
            "friction_coefficient": NONNEGATIVE, "max_normal_force_n": POSITIVE, "tailwheel_steer_gain": FINITE})
        arrays = {}
        for name in ("wheel_x_m", "wheel_y_m", "wheel_z_m", "wheel_names"):
            value = getattr(self, name)
            if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
                raise ValueError(f"LandingGear.{name} must be a sequence with one entry per wheel, got {value!r}")
            arrays[name] = tuple(value)
        lengths = {name: len(v) for name, v in arrays.items()}
        if len(set(lengths.values())) != 1 or lengths["wheel_x_m"] == 0:
            raise ValueError(f"LandingGear wheel arrays must have one common, non-zero length; got lengths {lengths}")
        for name in ("wheel_x_m", "wheel_y_m", "wheel_z_m"):
            arrays[name] = tuple(checks.bounded(f"LandingGear.{name}[{i}]", v) for i, v in enumerate(arrays[name]))
        names = arrays["wheel_names"]
        if not all(isinstance(n, str) and n.isidentifier() for n in names) or len(set(names)) != len(names):
            raise ValueError(f"LandingGear.wheel_names must be distinct Python identifiers, got {names!r}")
        tail = self.tail_wheel_index
        if tail is not None and not (isinstance(tail, int) and not isinstance(tail, bool) and 0 <= tail < len(names)):
            raise ValueError(f"LandingGear.tail_wheel_index must be None or an int in [0, {len(names)}), got {tail!r}")
        for name, v in arrays.items():
            object.__setattr__(self, name, v)
        points = np.column_stack([arrays["wheel_x_m"], arrays["wheel_y_m"], arrays["wheel_z_m"]])
        object.__setattr__(self, "points_body", contact.contact_points(points, "LandingGear wheel positions"))

    def __reduce__(self):
        # Rebuild through __init__ so an unpickled copy is validated and its points read-only again.
        return (type(self), tuple(getattr(self, f.name) for f in dataclasses.fields(self) if f.init))


@dataclass(frozen=True)
class FixedWingParameters:
    """The template's parameter record: an airframe (mass, aerodynamics, surfaces, propulsion, gear) and the switches.

    ``disable_aero`` and ``disable_ground`` are the reference's multipliers (``disable_aero``,
    ``disable_gf``): the plant uses ``(1 - flag) * force``. ``disable_ground = 1`` removes the
    gear altogether in :class:`FixedWingPlant` (no witness functions, no counter state), so the
    plant has only continuous state, as Drake's ``Linearize`` requires, and trim and free-flight
    runs pay nothing for the gear.
    """

    mass: MassProperties
    aerodynamics: Aerodynamics
    surfaces: ControlSurfaces
    propulsion: Propulsion
    gear: LandingGear
    disable_aero: float = 0.0
    """Aerodynamics multiplier flag in [0, 1] (1 switches the aerodynamic wrench off)."""
    disable_ground: float = 0.0
    """Ground-contact multiplier flag in [0, 1] (1 removes the gear)."""

    def __post_init__(self):
        owner = "FixedWingParameters"
        for name, cls in (("mass", MassProperties), ("aerodynamics", Aerodynamics), ("surfaces", ControlSurfaces),
                          ("propulsion", Propulsion), ("gear", LandingGear)):
            checks.instance_of(f"{owner}.{name}", getattr(self, name), cls)
        checks.validate_fields(self, {"disable_aero": UNIT_INTERVAL, "disable_ground": UNIT_INTERVAL})
        a, s, g, m = self.aerodynamics, self.surfaces, self.gear, self.mass
        # Plain float tuples for the hot path (cached once; no attribute lookups per call).
        object.__setattr__(self, "_aero", (
            a.air_density_kg_m3, a.wing_area_m2, a.span_m, a.chord_m, a.wing_incidence_rad,
            a.CL0, a.CLa, a.CD0, a.k_ind, a.CD0_fp, a.CY_fp, a.Cm0, a.Cma, a.Cmq, a.Cmde,
            a.CYb, a.CYda, a.CYdr, a.CYp, a.CYr, a.Clb, a.Clp, a.Clr, a.Clda, a.Cldr,
            a.Cnb, a.Cnp, a.Cnr, a.Cndr, a.Cnda, a.alpha_stall_rad, 1.0 / a.blend_width_rad, a.eps,
        ))
        object.__setattr__(self, "_limits", (
            s.max_aileron_rad, s.max_elevator_rad, s.max_rudder_rad, self.propulsion.max_thrust_n))
        object.__setattr__(self, "_gear", (
            self.ground_stiffness_n_m, self.ground_damping_n_s_m, g.lateral_damping_n_s_m,
            g.friction_coefficient, g.max_normal_force_n, g.tailwheel_steer_gain, g.tail_wheel_index,
        ))
        object.__setattr__(self, "_gains", (1.0 - self.disable_aero, 1.0 - self.disable_ground, 1.0 / m.mass_kg))
        # No wheel can touch while p_z exceeds the farthest wheel's distance from the centre of mass
        # (|R r| = |q|^2 |r|; 1 % margin for the integrated quaternion norm): the gear is skipped there.
        object.__setattr__(self, "_clearance_m", 1.01 * float(np.max(np.linalg.norm(g.points_body, axis=1))))

    @property
    def ground_stiffness_n_m(self) -> float:
        """Per-wheel normal stiffness ``k = m wn^2`` (N/m)."""
        return self.mass.mass_kg * self.gear.natural_frequency_rad_s ** 2

    @property
    def ground_damping_n_s_m(self) -> float:
        """Per-wheel normal damping ``c_v = 2 zeta m wn`` (N s/m)."""
        return 2.0 * self.gear.damping_ratio * self.mass.mass_kg * self.gear.natural_frequency_rad_s

    @property
    def has_gear(self) -> bool:
        """False when ``disable_ground == 1``: the plant then has no contact events and no counters."""
        return self.disable_ground != 1.0

    def replace(self, **changes) -> "FixedWingParameters":
        """A validated copy with ``changes`` to the top-level fields (``dataclasses.replace``)."""
        names = [f.name for f in dataclasses.fields(self)]
        unknown = sorted(set(changes) - set(names))
        if unknown:
            raise ValueError(f"FixedWingParameters has no field(s) {unknown}; fields: {names}")
        return dataclasses.replace(self, **changes)



def check_parameters(params) -> FixedWingParameters:
    """``params`` when it is a :class:`FixedWingParameters`; ValueError naming ``params`` otherwise."""
    return checks.instance_of("params", params, FixedWingParameters)
