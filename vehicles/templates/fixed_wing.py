"""The fixed-wing template plant: rigid body, aerodynamics, thrust and a wheeled landing gear.

Reference: ``Vehicles/Templates/FixedWingPlant.mo`` of CogniPilot/modelica_models (cubs2.md §2),
whose force model follows ``cubs2_dynamics/sportcub.py``. One parameter record,
:class:`FixedWingParameters`, describes an airframe; the HobbyZone Sport Cub S2 is one
instance (:data:`vehicles.cubs2.params.CUBS2`). The math is pure functions first
(:func:`aerodynamic_coefficients`, :func:`aerodynamic_wrench`, :func:`ground_wrench`,
:func:`total_wrench`, :func:`state_derivative`), then :class:`FixedWingPlant`, the Drake
LeafSystem over them.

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

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from geometry import quaternion
from geometry._scalar import unit_quaternion, vector
from systems import contact
from systems import rigid_body as rb
from systems.layouts import Field, VectorLayout

# --- validation helpers ----------------------------------------------------------------------


def _real(owner: str, name: str, value, *, lo=None, lo_open=False, hi=None, unit: str = "") -> float:
    """``value`` as a finite float within the bounds; ValueError naming ``owner.name`` and the value."""
    where = f"{owner}.{name}"
    if isinstance(value, bool):
        raise ValueError(f"{where} must be a real number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{where} must be a real number{' in ' + unit if unit else ''}, got {value!r}") from None
    bounds = []
    if lo is not None:
        bounds.append(f"{'>' if lo_open else '>='} {lo:g}")
    if hi is not None:
        bounds.append(f"<= {hi:g}")
    need = f"finite and {' and '.join(bounds)}" if bounds else "finite"
    ok = math.isfinite(x)
    if ok and lo is not None:
        ok = x > lo if lo_open else x >= lo
    if ok and hi is not None:
        ok = x <= hi
    if not ok:
        raise ValueError(f"{where} must be {need}{' (' + unit + ')' if unit else ''}, got {value!r}")
    return x


def _coerce(obj, specs) -> None:
    """Validate and store float fields of a frozen dataclass: ``specs`` maps name -> bound kwargs."""
    owner = type(obj).__name__
    for name, kwargs in specs.items():
        object.__setattr__(obj, name, _real(owner, name, getattr(obj, name), **kwargs))


_POSITIVE = {"lo": 0.0, "lo_open": True}
_NONNEGATIVE = {"lo": 0.0}
_FINITE: dict = {}


# --- parameter records -----------------------------------------------------------------------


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
        _coerce(self, {"mass_kg": _POSITIVE, "jx_kg_m2": _POSITIVE, "jy_kg_m2": _POSITIVE,
                       "jz_kg_m2": _POSITIVE, "jxz_kg_m2": _FINITE, "gravity_m_s2": _NONNEGATIVE,
                       "quaternion_norm_gain": _NONNEGATIVE})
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
        specs = {name: _FINITE for name in _AERO_FIELDS}
        specs.update(air_density_kg_m3=_POSITIVE, wing_area_m2=_POSITIVE, span_m=_POSITIVE, chord_m=_POSITIVE,
                     blend_width_rad=_POSITIVE, eps=_POSITIVE)
        _coerce(self, specs)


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
        _coerce(self, {"max_aileron_rad": _POSITIVE, "max_elevator_rad": _POSITIVE, "max_rudder_rad": _POSITIVE})


@dataclass(frozen=True)
class Propulsion:
    """A thrust along body +x proportional to the clipped throttle: no moment, no speed dependence, no lag."""

    max_thrust_n: float
    """Thrust at throttle 1 (N), >= 0."""

    def __post_init__(self):
        _coerce(self, {"max_thrust_n": _NONNEGATIVE})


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
        _coerce(self, {"natural_frequency_rad_s": _POSITIVE, "damping_ratio": _NONNEGATIVE,
                       "lateral_damping_n_s_m": _NONNEGATIVE, "friction_coefficient": _NONNEGATIVE,
                       "max_normal_force_n": _POSITIVE, "tailwheel_steer_gain": _FINITE})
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
            arrays[name] = tuple(_real("LandingGear", f"{name}[{i}]", v) for i, v in enumerate(arrays[name]))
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


def _check_type(owner: str, name: str, value, cls) -> None:
    if not isinstance(value, cls):
        raise ValueError(f"{owner}.{name} must be a {cls.__name__}, got {type(value).__name__}: {value!r}")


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
            _check_type(owner, name, getattr(self, name), cls)
        _coerce(self, {"disable_aero": {"lo": 0.0, "hi": 1.0}, "disable_ground": {"lo": 0.0, "hi": 1.0}})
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


def _parameters(params) -> FixedWingParameters:
    if not isinstance(params, FixedWingParameters):
        raise ValueError(f"params must be a FixedWingParameters, got {type(params).__name__}: {params!r}")
    return params


# --- port layouts ----------------------------------------------------------------------------

CONTROLS = VectorLayout(
    "controls",
    [
        Field("aileron", 1, "1", "normalised aileron command, [-1, 1] (clipped); positive rolls right"),
        Field("elevator", 1, "1", "normalised elevator command, [-1, 1] (clipped); positive pitches nose up"),
        Field("rudder", 1, "1", "normalised rudder command, [-1, 1] (clipped); positive yaws nose left"),
        Field("throttle", 1, "1", "normalised throttle command, [0, 1] (clipped)"),
    ],
)
"""The ``controls`` input: the reference's ``ail, elev, rud, thr``."""

AIR_DATA = VectorLayout(
    "air_data",
    [
        Field("airspeed", 1, "m/s", "|v_body| + eps (no wind)"),
        Field("alpha", 1, "rad", "angle of attack incl. wing incidence (the reference outputs it in degrees)"),
        Field("beta", 1, "rad", "sideslip atan2(V, sqrt(U^2 + W^2) + eps), FRD components"),
        Field("aileron", 1, "rad", "aileron deflection"),
        Field("elevator", 1, "rad", "elevator deflection"),
        Field("rudder", 1, "rad", "rudder deflection in the FRD sign (-max_rudder * command)"),
        Field("throttle", 1, "1", "clipped throttle, [0, 1]"),
    ],
)
"""The ``air_data`` output (airspeed, alpha, beta from the state; deflections from the input)."""



def contact_force_layout(wheel_names) -> VectorLayout:
    """The ``contact_force_world`` layout: one 3-vector (N, ENU world frame) per wheel."""
    return VectorLayout(
        "contact_force_world", [Field(name, 3, "N", "ground force on the wheel, ENU world frame") for name in wheel_names]
    )


# --- pure math -------------------------------------------------------------------------------

_FLOAT_MATH = SimpleNamespace(sqrt=math.sqrt, atan2=math.atan2, sin=math.sin, cos=math.cos, tanh=math.tanh)
_ARRAY_MATH = SimpleNamespace(sqrt=np.sqrt, atan2=np.arctan2, sin=np.sin, cos=np.cos, tanh=np.tanh)
"""numpy ufuncs, elementwise on float arrays (e.g. a coefficient sweep over alpha)."""


def _ad(x) -> AutoDiffXd:
    return x if isinstance(x, AutoDiffXd) else AutoDiffXd(float(x))


_SCALAR_MATH = SimpleNamespace(
    sqrt=lambda x: _ad(x).sqrt(), atan2=lambda y, x: _ad(y).atan2(x), sin=lambda x: _ad(x).sin(),
    cos=lambda x: _ad(x).cos(), tanh=lambda x: _ad(x).tanh())
"""AutoDiffXd's own methods (floats mixed in are promoted): no numpy floating-point flags, e.g. at sqrt(0)."""


def _math(x) -> SimpleNamespace:
    if isinstance(x, (float, int)):
        return _FLOAT_MATH
    return _ARRAY_MATH if isinstance(x, np.ndarray) else _SCALAR_MATH


def _clip(x, lo, hi):
    # Comparisons read an AutoDiffXd's value; a clipped result is the (constant) bound.
    return lo if x < lo else (hi if x > hi else x)


def control_deflections(aileron, elevator, rudder, throttle, params: FixedWingParameters):
    """``(delta_a, delta_e, delta_r, throttle)``: deflections (rad) and clipped throttle (cubs2.md §2.3 item 6).

    ``delta = clip(max * command, -max, max)``; the rudder is flipped into an FRD deflection,
    ``delta_r = clip(-max_rudder * rudder, -max_rudder, max_rudder)``; ``throttle`` is clipped to [0, 1].
    """
    return _deflections(aileron, elevator, rudder, throttle, _parameters(params))


def _deflections(aileron, elevator, rudder, throttle, params):
    ma, me, mr, _ = params._limits
    return (_clip(ma * aileron, -ma, ma), _clip(me * elevator, -me, me), _clip(-mr * rudder, -mr, mr),
            _clip(throttle, 0.0, 1.0))


def stall_blend(alpha, params: FixedWingParameters):
    """``sigma = (1 + tanh((alpha - alpha_stall) / blend_width)) / 2`` (alpha incl. incidence, rad)."""
    return _blend(alpha, _parameters(params))


def _blend(alpha, params):
    a = params._aero
    return 0.5 * (1.0 + _math(alpha).tanh((alpha - a[30]) * a[31]))


def aerodynamic_coefficients(alpha, beta, airspeed, P, Q, R, delta_a, delta_e, delta_r, params: FixedWingParameters):
    """``(CL, CD, CY, Cl, Cm, Cn)`` of cubs2.md §2.3 items 7-9 (FRD convention).

    ``alpha`` includes the incidence (rad), ``beta`` (rad), ``airspeed`` Vt (m/s, > 0), FRD body
    rates ``P, Q, R`` (rad/s), deflections (rad, rudder in the FRD sign). Branch-free: runs
    elementwise on numpy float arrays (e.g. an alpha sweep) and on AutoDiffXd.
    """
    return _coefficients(alpha, beta, airspeed, P, Q, R, delta_a, delta_e, delta_r, _parameters(params))


def _coefficients(alpha, beta, airspeed, P, Q, R, delta_a, delta_e, delta_r, params):
    (_rho, _S, b, c, _iw, CL0, CLa, CD0, k_ind, CD0_fp, CY_fp, Cm0, Cma, Cmq, Cmde,
     CYb, CYda, CYdr, CYp, CYr, Clb, Clp, Clr, Clda, Cldr,
     Cnb, Cnp, Cnr, Cndr, Cnda, _a_stall, _inv_width, _eps) = params._aero
    m = _math(alpha)
    sa, ca, sb = m.sin(alpha), m.cos(alpha), m.sin(beta)
    sigma = _blend(alpha, params)
    lin = 1.0 - sigma
    cl_lin = CL0 + CLa * alpha
    hb = b / (2.0 * airspeed)
    hc = c / (2.0 * airspeed)
    cy_lin = CYb * beta + CYda * delta_a + CYdr * delta_r + hb * (CYp * P + CYr * R)
    CL = lin * cl_lin + sigma * (2.0 * sa * ca)
    CD = lin * (CD0 + k_ind * cl_lin * cl_lin) + sigma * (CD0_fp + 2.0 * sa * sa)
    CY = lin * cy_lin + sigma * (CY_fp * sb * ca)
    Cl = Clda * delta_a + Cldr * delta_r + Clb * beta + hb * (Clp * P + Clr * R)
    Cm = Cm0 + Cma * alpha + Cmde * delta_e + Cmq * hc * Q
    Cn = Cnb * beta + Cndr * delta_r + Cnda * delta_a + hb * (Cnp * P + Cnr * R)
    return CL, CD, CY, Cl, Cm, Cn


def _air_data(u, v, w, params):
    """``(Vt, alpha, beta, U, V, W)`` from FLU body velocity components."""
    eps, iw = params._aero[32], params._aero[4]
    U, V, W = u, -v, -w
    m = _math(U)
    vt = m.sqrt(U * U + V * V + W * W) + eps
    alpha = m.atan2(W, U) + iw
    beta = m.atan2(V, m.sqrt(U * U + W * W) + eps)
    return vt, alpha, beta, U, V, W


def _aero(u, v, w, p, q, r, da, de, dr, params):
    """FLU aerodynamic force and moment lists and ``(Vt, alpha, beta)``; the body of :func:`aerodynamic_wrench`."""
    vt, alpha, beta, U, V, W = _air_data(u, v, w, params)
    rho, S, b, c = params._aero[:4]
    eps = params._aero[32]
    P, Q, Rr = p, -q, -r
    CL, CD, CY, Cl, Cm, Cn = _coefficients(alpha, beta, vt, P, Q, Rr, da, de, dr, params)
    # Wind axes (FRD): wx along the air velocity, wz by Gram-Schmidt on e_z (or e_x), wy = wz x wx.
    x1, x2, x3 = U / vt, V / vt, W / vt
    if x3 * x3 < x1 * x1:  # noEvent in the reference: a value branch, no witness
        d = x3
        t1, t2, t3 = -d * x1, -d * x2, 1.0 - d * x3
    else:
        d = x1
        t1, t2, t3 = 1.0 - d * x1, -d * x2, -d * x3
    n = _math(t1).sqrt(t1 * t1 + t2 * t2 + t3 * t3) + eps
    z1, z2, z3 = t1 / n, t2 / n, t3 / n
    y1, y2, y3 = z2 * x3 - z3 * x2, z3 * x1 - z1 * x3, z1 * x2 - z2 * x1
    qs = 0.5 * rho * vt * vt * S
    f1 = qs * (-CD * x1 + CY * y1 - CL * z1)
    f2 = qs * (-CD * x2 + CY * y2 - CL * z2)
    f3 = qs * (-CD * x3 + CY * y3 - CL * z3)
    # FRD -> FLU: flip the y and z components.
    return [f1, -f2, -f3], [qs * b * Cl, -(qs * c * Cm), -(qs * b * Cn)], (vt, alpha, beta)


def aerodynamic_wrench(velocity_body, angular_velocity_body, deflections, params: FixedWingParameters):
    """``(F_aero, M_aero, (Vt, alpha, beta))``: the FLU body aerodynamic force (N) and moment (N m), cubs2.md §2.3.

    ``velocity_body`` (m/s) and ``angular_velocity_body`` (rad/s) are FLU; ``deflections`` are
    ``(delta_a, delta_e, delta_r)`` (rad, rudder in the FRD sign, see :func:`control_deflections`).
    """
    p = _parameters(params)
    u, v, w = vector(velocity_body, 3, "velocity_body").tolist()
    wx, wy, wz = vector(angular_velocity_body, 3, "angular_velocity_body").tolist()
    da, de, dr = vector(deflections, 3, "deflections").tolist()
    return _aero(u, v, w, wx, wy, wz, da, de, dr, p)


def _ground(R, s, rudder, params):
    """Body force and moment lists, world wheel forces and heights: the body of :func:`ground_wrench`."""
    k, cv, cxy, mu, nmax, steer, tail = params._gear
    points = params.gear.points_body
    heights, velocities = contact.point_kinematics(R, s[0:3], s[3:6], s[10:13], points)
    forces = []
    for h, (vx, vy, vz) in zip(heights, velocities):
        if h < 0.0:  # the contact gate; localised by the touchdown / lift-off witnesses
            normal = _clip(k * (-h) - cv * vz, 0.0, nmax)
            fx, fy = -cxy * vx, -cxy * vy
            scale = mu * normal / (_math(fx).sqrt(fx * fx + fy * fy) + 1e-9)
            if scale > 1.0:
                scale = 1.0
            forces.append((scale * fx, scale * fy, normal))
        else:
            forces.append((0.0, 0.0, 0.0))
    if not any(h < 0.0 for h in heights):  # in the air: skip the (zero) wrench sum
        return [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], forces, heights
    force, moment = contact.body_wrench(R, points, forces)
    if tail is not None and heights[tail] < 0.0:
        vtx = velocities[tail][0]  # world-x velocity only: a reference quirk kept for parity
        steer_angle = params._limits[2] * _clip(rudder, -1.0, 1.0)  # FLU sign, not flipped
        moment[2] = moment[2] + steer * steer_angle * (_math(vtx).sqrt(vtx * vtx + 1.0) - 1.0)
    return force, moment, forces, heights


def ground_wrench(state, rudder_command, params: FixedWingParameters):
    """``(F_ground, M_ground, wheel_forces_world, heights)`` of the landing gear, cubs2.md §2.4.

    Per wheel at ``r_i`` (FLU body): height ``h = p_z + (R r_i)_z``; while ``h < 0`` the world
    force is ``(s f_x, s f_y, clip(-k h - c_v v_z, 0, N_max))`` with the viscous tangential force
    ``f = -c_xy (v_x, v_y)`` capped by ``s = min(1, mu N / (|f| + 1e-9))``; otherwise zero. The
    body wrench sums ``R^T F_i`` and ``r_i x R^T F_i``; while the tail wheel is down its steering
    adds the body yaw moment ``gain * max_rudder * clip(rud, -1, 1) * (sqrt(v_x^2 + 1) - 1)``, with
    ``v_x`` the tail wheel's world-x velocity. The multiplier ``disable_ground`` is not applied here.
    """
    p = _parameters(params)
    s = vector(state, rb.STATE_SIZE, "state")
    rudder = vector([rudder_command], 1, "rudder_command").tolist()[0]
    return _ground(quaternion.to_matrix(s[rb.ATTITUDE]), s.tolist(), rudder, p)


def _wrench(s, c, params):
    """Total body force and moment lists, plus what the outputs need; ``s``, ``c`` are lists."""
    aero_gain, ground_gain, _ = params._gains
    da, de, dr, thr = _deflections(c[0], c[1], c[2], c[3], params)
    fa, ma, air = _aero(s[3], s[4], s[5], s[10], s[11], s[12], da, de, dr, params)
    force = [aero_gain * fa[0] + params._limits[3] * thr, aero_gain * fa[1], aero_gain * fa[2]]
    moment = [aero_gain * ma[0], aero_gain * ma[1], aero_gain * ma[2]]
    wheels = None
    if params.has_gear and s[2] < params._clearance_m:
        R = quaternion.to_matrix(np.array(s[6:10]))  # once per call
        fg, mg, wheels, _ = _ground(R, s, c[2], params)
        for i in range(3):
            force[i] = force[i] + ground_gain * fg[i]
            moment[i] = moment[i] + ground_gain * mg[i]
    return force, moment, air, (da, de, dr, thr), wheels


def total_wrench(state, controls, params: FixedWingParameters):
    """``(F_b, M_b)``: the total non-gravity body force (N) and moment (N m), FLU, cubs2.md §2.3 item 13.

    ``F_b = (1 - disable_aero) F_aero + (1 - disable_ground) F_ground + (thr_max thr, 0, 0)``;
    ``M_b = (1 - disable_aero) M_aero + (1 - disable_ground) M_ground``. ``controls`` follows
    :data:`CONTROLS`.
    """
    p = _parameters(params)
    s = vector(state, rb.STATE_SIZE, "state").tolist()
    c = vector(controls, CONTROLS.size, "controls").tolist()
    force, moment, *_ = _wrench(s, c, p)
    return np.array(force), np.array(moment)


def state_derivative(state, controls, params: FixedWingParameters) -> np.ndarray:
    """The (13,) time derivative of the rigid-body ``state`` under :func:`total_wrench` and gravity."""
    p = _parameters(params)
    s = vector(state, rb.STATE_SIZE, "state").tolist()
    c = vector(controls, CONTROLS.size, "controls").tolist()
    force, moment, *_ = _wrench(s, c, p)
    return rb.state_derivative(s, force, moment, p.mass.rigid_body)


def wheel_heights(state, params: FixedWingParameters) -> list:
    """Height of each wheel above the ground plane z = 0 (m): ``p_z + (R r_i)_z``."""
    p = _parameters(params)
    s = vector(state, rb.STATE_SIZE, "state")
    heights, _ = contact.point_kinematics(
        quaternion.to_matrix(s[rb.ATTITUDE]), s[rb.POSITION].tolist(), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
        p.gear.points_body)
    return heights


# --- the Drake system ------------------------------------------------------------------------


@TemplateSystem.define("FixedWingPlant_", T_list=(float, AutoDiffXd))
def FixedWingPlant_(T):
    class Impl(LeafSystem_[T]):
        """A fixed-wing aircraft: rigid body, aerodynamics, thrust and an eventful wheeled gear.

        ::

                        ┌────────────────┐ ──▶ state                (13)
                        │                │ ──▶ air_data              (7)
            controls ─▶ │ FixedWingPlant │ ──▶ specific_force_body   (3)
              (4)       │                │ ──▶ world_velocity        (3)
                        └────────────────┘ ──▶ contact_force_world (3 n)

        Input ``controls`` (:data:`CONTROLS`): aileron, elevator, rudder in [-1, 1] and throttle
        in [0, 1], all clipped. Continuous state (13) and output ``state``: :data:`systems.rigid_body.STATE`
        ``[p_world (ENU, m), v_body (FLU, m/s), q_wxyz (body to world), omega_body (rad/s)]``.
        Outputs: ``air_data`` (:data:`AIR_DATA`: airspeed m/s, alpha incl. incidence in rad —
        the reference's ``alpha_deg`` is this times 57.29577951308232 — beta rad, deflections rad,
        clipped throttle); ``specific_force_body`` (:data:`systems.rigid_body.SPECIFIC_FORCE`, ``F_b/m`` in m/s^2,
        FLU); ``world_velocity`` (``R v_b``, ENU m/s); ``contact_force_world``
        (:func:`contact_force_layout`, N per wheel, ENU). ``state``, ``world_velocity`` and
        ``contact_force_world`` depend on the state only; ``air_data`` and ``specific_force_body``
        also on ``controls`` (deflections, thrust, control forces), so only they feed through.

        Equations: with ``R = R(q)`` and the FRD air-relative velocity ``(U, V, W) = (u, -v, -w)``,
        ``Vt = |(U, V, W)| + eps``, ``alpha = atan2(W, U) + i_w``, ``beta = atan2(V, |(U, W)| + eps)``,
        the aerodynamic force ``q S (-CD wx + CY wy - CL wz)`` (wind axes, FRD) and moment
        ``q S (b Cl, c Cm, b Cn)`` with ``q = rho Vt^2/2`` and the stall-blended coefficients of
        :func:`aerodynamic_coefficients` are flipped back to FLU, the thrust ``thr_max * thr`` acts
        along body x, and each wheel adds the clipped spring-damper and capped viscous force of
        :func:`ground_wrench` while its height ``p_z + (R r_i)_z`` is negative (plus the tail-wheel
        steering moment); the sum drives :func:`systems.rigid_body.state_derivative` (gravity
        ``(0, 0, -g)``, quaternion-norm gain).

        Events: the contact gate ``h_i < 0`` is a value branch, localised by one touchdown and one
        lift-off witness per wheel (:class:`systems.contact.GroundContactEvents`; the float
        instantiation declares the witnesses, every instantiation declares the counter state, so
        scalar conversion keeps the state layout). ``disable_ground = 1`` removes the gear, the
        witnesses and the counters. A simulation with witnesses needs ``context.SetAccuracy``
        (e.g. RK3, accuracy 1e-6, max step 1 ms: the gear's fastest mode is 0.26 ms).

        Scalar types: float and AutoDiffXd. Expression is left out on purpose: the model has
        value branches — the wind-axis reference switch (``W^2 < U^2``), the contact gate
        ``h < 0``, the normal-force, Coulomb-cap and deflection clips — which a symbolic
        ``Formula`` cannot decide (``__bool__`` raises), and rewriting them with ``if_then_else``
        would cost the float hot path for no user (``Linearize`` and LQR use AutoDiffXd).

        Sign conventions: positive elevator pitches the nose up (B321 pitch decreases), positive
        aileron rolls right, positive rudder yaws the nose left, aerodynamically and on the tail
        wheel (see the module docstring).

        Hot path: one ``tolist()`` of the state and input, plain-float arithmetic on
        parameters cached as tuples, ``R(q)`` computed once per call for the gear (the rigid-body
        field evaluates its own), and the gear skipped while ``p_z`` exceeds the farthest wheel's
        distance from the centre of mass. Measured per ``CalcTimeDerivatives`` (this machine,
        pydrake 1.51.1): about 15 us in the air (with or without the gear), 24 us on three wheels.

        At exactly zero airspeed the values are regular (eps) but the AutoDiffXd derivatives of
        ``sqrt(U^2 + V^2 + W^2)`` are not: do not linearise at rest.
        """

        def _construct(self, params: FixedWingParameters, x0=None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.params = _parameters(params)
            if x0 is None:
                x0 = rb.initial_state()
            x = vector(x0, rb.STATE_SIZE, "x0")
            if not np.all(np.isfinite(x)):
                raise ValueError(f"x0 must be finite, got {x.tolist()}")
            unit_quaternion(x[rb.ATTITUDE], "x0 attitude")
            self.x0 = np.array(x, dtype=float)
            self.x0.setflags(write=False)
            self.DeclareContinuousState(BasicVector_[T](self.x0.tolist()), 3, 3, 7)
            self.controls_port = CONTROLS.declare_input(self)

            gear = self.params.gear
            self.contact_force_layout = contact_force_layout(gear.wheel_names)
            self._witnesses = []
            self.contact_events = None
            if self.params.has_gear:
                self._height_key = None
                self._height_value = None
                self.contact_events = contact.GroundContactEvents(
                    self, gear.wheel_names, self._witness_heights, 0.0, declare_events=T is float)
                self._witnesses = list(self.contact_events.witnesses)

            state_only = {self.xc_ticket()}
            with_input = {self.xc_ticket(), self.input_port_ticket(self.controls_port.get_index())}
            self.state_port = rb.STATE.declare_output(self, self._calc_state, "state", state_only)
            self.air_data_port = AIR_DATA.declare_output(self, self._calc_air_data, "air_data", with_input)
            self.specific_force_port = rb.SPECIFIC_FORCE.declare_output(
                self, self._calc_specific_force, "specific_force_body", with_input)
            self.world_velocity_port = rb.WORLD_VELOCITY.declare_output(
                self, self._calc_world_velocity, "world_velocity", state_only)
            self.contact_force_port = self.contact_force_layout.declare_output(
                self, self._calc_contact_force, "contact_force_world", state_only)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.x0, converter=converter)

        # -- events --
        def DoGetWitnessFunctions(self, context):
            return self._witnesses

        def _witness_heights(self, context):
            # The 2 n witnesses of one step all read the same state: compute the heights once.
            s = context.get_continuous_state_vector().CopyToVector()
            key = (s[2], s[6], s[7], s[8], s[9])
            if key != self._height_key:
                heights, _ = contact.point_kinematics(
                    quaternion.to_matrix(s[6:10]), s[0:3].tolist(), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                    self.params.gear.points_body)
                self._height_key, self._height_value = key, heights
            return self._height_value

        # -- dynamics --
        def _evaluate(self, context):
            s = context.get_continuous_state_vector().CopyToVector().tolist()
            c = self.controls_port.Eval(context).tolist()
            return s, _wrench(s, c, self.params)

        def DoCalcTimeDerivatives(self, context, derivatives):
            x = context.get_continuous_state_vector().CopyToVector()
            s = x.tolist()
            force, moment, *_ = _wrench(s, self.controls_port.Eval(context).tolist(), self.params)
            derivatives.get_mutable_vector().SetFromVector(
                rb.state_derivative(x, force, moment, self.params.mass.rigid_body))

        # -- outputs --
        def _calc_state(self, context, output):
            output.SetFromVector(context.get_continuous_state_vector().CopyToVector())

        def _calc_air_data(self, context, output):
            s = context.get_continuous_state_vector().CopyToVector().tolist()
            c = self.controls_port.Eval(context).tolist()
            vt, alpha, beta, *_ = _air_data(s[3], s[4], s[5], self.params)
            da, de, dr, thr = _deflections(c[0], c[1], c[2], c[3], self.params)
            output.SetFromVector(np.array([vt, alpha, beta, da, de, dr, thr]))

        def _calc_specific_force(self, context, output):
            _, (force, *_) = self._evaluate(context)
            inv_m = self.params._gains[2]
            output.SetFromVector(np.array([force[0] * inv_m, force[1] * inv_m, force[2] * inv_m]))

        def _calc_world_velocity(self, context, output):
            x = context.get_continuous_state_vector().CopyToVector()
            output.SetFromVector(quaternion.to_matrix(x[rb.ATTITUDE]) @ x[rb.VELOCITY])

        def _calc_contact_force(self, context, output):
            n = self.contact_force_layout.size
            if not self.params.has_gear:
                output.SetFromVector(np.zeros(n))
                return
            s = context.get_continuous_state_vector().CopyToVector()
            # The steering moment does not change the forces: no input dependence.
            _, _, wheels, _ = _ground(quaternion.to_matrix(s[rb.ATTITUDE]), s.tolist(), 0.0, self.params)
            gain = self.params._gains[1]
            output.SetFromVector(np.array([gain * f for wheel in wheels for f in wheel], dtype=s.dtype))

    return Impl


FixedWingPlant = FixedWingPlant_[None]
"""The float instantiation; ``FixedWingPlant_[AutoDiffXd]`` or ``plant.ToAutoDiffXd()`` for derivatives."""
