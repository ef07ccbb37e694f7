"""The parameterised multirotor plant: rigid body, first-order motors, drag, rate damping and landing gear.

:class:`QuadrotorParameters` is the template's parameter record (any rotor count
``n >= 4``, rotor positions and yaw ratios in command order, any set of gear
points); a named vehicle is one instance of it (``vehicles.rdd2.params.RDD2``).
:class:`QuadrotorPlant` is the scalar-templated Drake LeafSystem over the pure
functions :func:`loads` and :func:`time_derivative`; :func:`systems.simulation.make_simulator`
sets up a simulator with the accuracy and step the landing gear needs, and
:func:`linearize_hover` is Drake's ``Linearize`` at hover.
Reference: ``Vehicles/Templates/QuadrotorPlant.mo`` of CogniPilot/modelica_models
(rdd2.md §3.2).

The model's state layout, frames, units and equations are in the
:class:`QuadrotorPlant` docstring.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass, field, fields

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector_, LeafSystem_, ValueProducer
from pydrake.systems.primitives import Linearize

from geometry import quaternion
from geometry.checks import nonnegative, positive, real
from systems import contact as gear_contact
from systems import contact_kernel
from systems import rigid_body as rb
from systems import rigid_body_kernel
from systems import navigation_kernel
from systems.avionics import NAVIGATION_ESTIMATE, rotor_command_layout
from systems.layouts import Field, VectorLayout
from systems.rigid_body import SPECIFIC_FORCE, STATE, STATE_SIZE, WORLD_VELOCITY, WRENCH
from systems.template_system import TemplateSystem
from systems.truth_navigation import truth_navigation
from systems.wind import WIND_WORLD

from . import quadrotor_kernel

AIRSPEED_REGULARISATION_M2_S2 = 1e-12
"""Added to |v_b|^2 under the drag speed's square root (m^2/s^2), as in the reference."""

GEAR_FASTEST_TIME_CONSTANT_S = 1.3e-3
"""The RDD2 gear's fastest mode (roll/pitch on the legs, -780 1/s; rdd2.md §3.2)."""


# --- parameters ---------------------------------------------------------------------------


def _array(name: str, value, shape, sign: str = "") -> np.ndarray:
    """``value`` as a read-only finite float array of ``shape`` (None = any count); ``sign`` '>=0' or '<=0'."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be real numbers, got {value!r}") from None
    ok = a.ndim == len(shape) and all(s is None or s == t for s, t in zip(shape, a.shape))
    if not ok:
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
        raise ValueError(f"{name} must have shape {want}, got shape {a.shape}: {value!r}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    if sign == ">=0" and not np.all(a >= 0.0):
        raise ValueError(f"{name} must be >= 0 entry by entry, got {a.tolist()}")
    if sign == "<=0" and not np.all(a <= 0.0):
        raise ValueError(f"{name} must be <= 0 entry by entry (it damps), got {a.tolist()}")
    a.setflags(write=False)
    return a


def _rebuild(cls, kwargs):
    return cls(**kwargs)


_Hot = namedtuple(
    "_Hot",
    "n ct omega_max omega_min motor_a motor_b smoothing2 rotor_moment "
    "half_rho_cda linear_drag rate_damping inv_mass ground_z",
)


@dataclass(frozen=True, eq=False)
class QuadrotorParameters:
    """The multirotor template's parameters (immutable, validated; compared by identity).

    Frames: rotor and gear positions in the FLU body frame about the centre of
    mass; vectors of three are body (x, y, z) components. Rotors are listed in
    command order: entry ``i`` of ``rotor_command``, ``rotor_speed`` and the
    effectiveness matrix is rotor ``i``. Bad values raise ``ValueError`` naming
    the field and the value. ``dataclasses.replace`` makes a validated variant.
    """

    mass_kg: float
    """Mass m (kg), > 0."""
    inertia_kg_m2: np.ndarray
    """3x3 inertia J about the centre of mass, body frame (kg m^2), symmetric positive definite."""
    rotor_positions_m: np.ndarray
    """(n, 3) rotor hub positions r_i, body FLU (m), n >= 4, in command order."""
    rotor_yaw_ratios_m: np.ndarray
    """(n,) yaw reaction moment per unit thrust k_i (m; N m per N), signed: Mz_i = k_i f_i."""
    thrust_coefficient_n_s2_rad2: float
    """Ct (N/(rad/s)^2), > 0: f_i = Ct omega_i^2."""
    max_rotor_speed_rad_s: float
    """omega_max (rad/s): the speed commanded by u = 1."""
    spin_up_time_constant_s: float
    """tau_up (s), > 0: motor time constant for large positive speed errors."""
    spin_down_time_constant_s: float
    """tau_down (s) >= tau_up: motor time constant for large negative errors (the rotor coasts down)."""
    motor_smoothing_rad_s: float
    """Smoothing width w of the spin-up/down blend e / sqrt(e^2 + w^2) (rad/s), > 0."""
    drag_area_m2: np.ndarray
    """(3,) quadratic drag areas Cd A per body axis (m^2), >= 0."""
    linear_drag_n_s_m: np.ndarray
    """(3,) linear drag coefficients per body axis (N/(m/s)), >= 0."""
    air_density_kg_m3: float
    """rho (kg/m^3), >= 0."""
    rate_damping_n_m_s_rad: np.ndarray
    """(3,) aerodynamic rate damping D per body axis (N m/(rad/s)), <= 0: M_rate = D ⊙ omega."""
    gear_points_m: np.ndarray
    """(m, 3) landing-gear contact points, body FLU (m)."""
    gear_stiffness_n_m: float
    """Normal spring k per gear point (N/m), > 0."""
    gear_normal_damping_n_s_m: float
    """Normal damper c per gear point (N s/m), >= 0."""
    gear_tangential_damping_n_s_m: float
    """Viscous tangential damper c_t per gear point (N s/m), >= 0."""
    ground_z_m: float = 0.0
    """Ground plane height (m, world z)."""
    initial_clearance_m: float = 0.02
    """Height of the lowest gear point above the ground in the default initial state (m), >= 0."""
    min_rotor_speed_rad_s: float = 0.0
    """omega_min (rad/s), 0 <= omega_min < omega_max: the commanded speed never drops below it (idle)."""
    gravity_m_s2: float = rb.STANDARD_GRAVITY_M_S2
    """g (m/s^2), >= 0, along world -z."""
    quaternion_norm_gain: float = 1.0
    """Quaternion-norm stabilisation gain of the rigid body (1/s), >= 0."""

    rigid_body: rb.RigidBodyParameters = field(init=False, repr=False)
    """Derived: the rigid body's parameters (mass, inertia, gravity, norm gain)."""
    contact: gear_contact.LegContactParameters = field(init=False, repr=False)
    """Derived: the gear points' contact law."""

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "rigid_body", rb.RigidBodyParameters(
            self.mass_kg, self.inertia_kg_m2, self.gravity_m_s2, self.quaternion_norm_gain))
        body = self.rigid_body
        for name in ("mass_kg", "inertia_kg_m2", "gravity_m_s2", "quaternion_norm_gain"):
            set_(self, name, getattr(body, name))

        positions = _array("rotor_positions_m", self.rotor_positions_m, (None, 3))
        n = positions.shape[0]
        if n < 4:
            raise ValueError(f"rotor_positions_m must list at least 4 rotors, got {n}: {positions.tolist()}")
        try:
            yaw = np.array(self.rotor_yaw_ratios_m, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ValueError(f"rotor_yaw_ratios_m must be real numbers, got {self.rotor_yaw_ratios_m!r}") from None
        if yaw.size != n:
            raise ValueError(
                f"rotor_yaw_ratios_m has {yaw.size} entries but rotor_positions_m lists {n} rotors: "
                f"{yaw.tolist()}"
            )
        yaw = _array("rotor_yaw_ratios_m", yaw, (n,))
        set_(self, "rotor_positions_m", positions)
        set_(self, "rotor_yaw_ratios_m", yaw)

        ct = positive("thrust_coefficient_n_s2_rad2", self.thrust_coefficient_n_s2_rad2)
        w_max = positive("max_rotor_speed_rad_s", self.max_rotor_speed_rad_s)
        w_min = nonnegative("min_rotor_speed_rad_s", self.min_rotor_speed_rad_s)
        if not w_min < w_max:
            raise ValueError(
                f"min_rotor_speed_rad_s must be < max_rotor_speed_rad_s, got {w_min!r} >= {w_max!r}"
            )
        tau_up = positive("spin_up_time_constant_s", self.spin_up_time_constant_s)
        tau_down = positive("spin_down_time_constant_s", self.spin_down_time_constant_s)
        if not tau_up <= tau_down:
            raise ValueError(
                "spin_up_time_constant_s must be <= spin_down_time_constant_s (a motor is driven up and "
                f"coasts down), got {tau_up!r} > {tau_down!r}"
            )
        smoothing = positive("motor_smoothing_rad_s", self.motor_smoothing_rad_s)
        cda = _array("drag_area_m2", self.drag_area_m2, (3,), ">=0")
        lin = _array("linear_drag_n_s_m", self.linear_drag_n_s_m, (3,), ">=0")
        rho = nonnegative("air_density_kg_m3", self.air_density_kg_m3)
        damping = _array("rate_damping_n_m_s_rad", self.rate_damping_n_m_s_rad, (3,), "<=0")
        clearance = nonnegative("initial_clearance_m", self.initial_clearance_m)
        set_(self, "thrust_coefficient_n_s2_rad2", ct)
        set_(self, "max_rotor_speed_rad_s", w_max)
        set_(self, "min_rotor_speed_rad_s", w_min)
        set_(self, "spin_up_time_constant_s", tau_up)
        set_(self, "spin_down_time_constant_s", tau_down)
        set_(self, "motor_smoothing_rad_s", smoothing)
        set_(self, "drag_area_m2", cda)
        set_(self, "linear_drag_n_s_m", lin)
        set_(self, "air_density_kg_m3", rho)
        set_(self, "rate_damping_n_m_s_rad", damping)
        set_(self, "initial_clearance_m", clearance)

        E = self.effectiveness_matrix()
        rank = int(np.linalg.matrix_rank(E))
        if rank < 4:
            raise ValueError(
                "rotor_positions_m and rotor_yaw_ratios_m give no independent thrust, roll, pitch and yaw "
                f"authority (effectiveness rank {rank} < 4): positions {positions.tolist()}, yaw ratios "
                f"{yaw.tolist()}"
            )

        try:
            gear = gear_contact.contact_points(self.gear_points_m, "gear_points_m")
        except (TypeError, ValueError) as exc:
            raise ValueError(str(exc)) from None
        set_(self, "gear_points_m", gear)
        gear_law = (
            positive("gear_stiffness_n_m", self.gear_stiffness_n_m),
            nonnegative("gear_normal_damping_n_s_m", self.gear_normal_damping_n_s_m),
            nonnegative("gear_tangential_damping_n_s_m", self.gear_tangential_damping_n_s_m),
            real("ground_z_m", self.ground_z_m),
        )
        set_(self, "contact", gear_contact.LegContactParameters(*gear_law))
        for name, value in zip(("gear_stiffness_n_m", "gear_normal_damping_n_s_m",
                                "gear_tangential_damping_n_s_m", "ground_z_m"), gear_law):
            set_(self, name, value)
        c = self.contact

        # Plain Python floats for the hot path.
        set_(self, "_hot", _Hot(
            n=n, ct=ct, omega_max=w_max, omega_min=w_min,
            motor_a=0.5 * (1.0 / tau_up + 1.0 / tau_down), motor_b=0.5 * (1.0 / tau_up - 1.0 / tau_down),
            smoothing2=smoothing * smoothing,
            rotor_moment=tuple((y, -x, k) for (x, y, _z), k in zip(positions.tolist(), yaw.tolist())),
            half_rho_cda=tuple((0.5 * rho * cda).tolist()), linear_drag=tuple(lin.tolist()),
            rate_damping=tuple(damping.tolist()), inv_mass=1.0 / body.mass_kg, ground_z=float(c.ground_z_m),
        ))

    def __reduce__(self):
        return (_rebuild, (type(self), {f.name: getattr(self, f.name) for f in fields(self) if f.init}))

    # --- derived quantities -------------------------------------------------------------

    @property
    def rotor_count(self) -> int:
        """n, the number of rotors."""
        return self._hot.n

    @property
    def gear_point_count(self) -> int:
        """The number of landing-gear points."""
        return self.gear_points_m.shape[0]

    def effectiveness_matrix(self) -> np.ndarray:
        """The 4 x n map from rotor thrusts f to [T, Mx, My, Mz]: column i is [1, y_i, -x_i, k_i]."""
        p = self.rotor_positions_m
        return np.vstack([np.ones(p.shape[0]), p[:, 1], -p[:, 0], self.rotor_yaw_ratios_m])

    @property
    def weight_n(self) -> float:
        """m g (N)."""
        return self.mass_kg * self.gravity_m_s2

    @property
    def hover_rotor_speed_rad_s(self) -> float:
        """sqrt(m g / (n Ct)) (rad/s): every rotor's speed in a level, still hover.

        Equal speeds hold the hover when the rotors' thrust centre is the centre of
        mass and the yaw ratios sum to zero, as for RDD2 and any symmetric layout.
        """
        return math.sqrt(self.weight_n / (self.rotor_count * self.thrust_coefficient_n_s2_rad2))

    @property
    def hover_command(self) -> float:
        """The normalised command holding the hover rotor speed; ValueError when the vehicle cannot hover."""
        w = self.hover_rotor_speed_rad_s
        if not self.min_rotor_speed_rad_s <= w <= self.max_rotor_speed_rad_s:
            raise ValueError(
                f"hover rotor speed {w:.6g} rad/s is outside [min_rotor_speed_rad_s, max_rotor_speed_rad_s] = "
                f"[{self.min_rotor_speed_rad_s!r}, {self.max_rotor_speed_rad_s!r}]"
            )
        return w / self.max_rotor_speed_rad_s

    @property
    def max_collective_thrust_n(self) -> float:
        """n Ct omega_max^2 (N)."""
        return self.rotor_count * self.thrust_coefficient_n_s2_rad2 * self.max_rotor_speed_rad_s**2

    @property
    def initial_cg_z_m(self) -> float:
        """Centre-of-mass height with the lowest gear point ``initial_clearance_m`` above ground, level (m)."""
        return self.ground_z_m - float(np.min(self.gear_points_m[:, 2])) + self.initial_clearance_m

    @property
    def static_gear_compression_m(self) -> float:
        """m g / (m_points k) (m): the compression of each point when all share the weight equally."""
        return self.weight_n / (self.gear_point_count * self.gear_stiffness_n_m)

    @property
    def resting_cg_z_m(self) -> float:
        """Centre-of-mass height at rest, level, rotors off (m); exact when the points share the load equally."""
        return self.ground_z_m - float(np.min(self.gear_points_m[:, 2])) - self.static_gear_compression_m


# --- layouts ------------------------------------------------------------------------------


def _labels(n: int) -> tuple[str, ...]:
    return tuple(str(i + 1) for i in range(n))


def rotor_speed_layout(n: int) -> VectorLayout:
    """The ``rotor_speed`` output: the n motor speeds (rad/s) in command order."""
    return VectorLayout("rotor_speed", [Field("rotor_speed", n, "rad/s", "motor speed", _labels(n))])




def contact_force_layout(m: int) -> VectorLayout:
    """The ``contact_force_world`` output: one ENU world force per gear point, in gear-point order."""
    return VectorLayout("contact_force_world", [
        Field(f"leg{i + 1}_force_world", 3, "N", f"ground force on gear point {i + 1}, ENU world frame")
        for i in range(m)])


def state_layout(n: int) -> VectorLayout:
    """The plant's continuous state: the rigid-body :data:`~systems.rigid_body.STATE` then the n rotor speeds
    as fractions of ``omega_max`` (see :class:`QuadrotorPlant`: why the state is scaled)."""
    return VectorLayout("quadrotor_state", [*STATE.fields, Field(
        "rotor_speed_fraction", n, "1", "motor speed / omega_max", _labels(n))])


def initial_state(params: QuadrotorParameters, position_world=None, velocity_body=(0.0, 0.0, 0.0),
                  attitude=(1.0, 0.0, 0.0, 0.0), angular_velocity_body=(0.0, 0.0, 0.0),
                  rotor_speed=0.0) -> np.ndarray:
    """A packed (13 + n,) plant state; default: level, still, rotors stopped, gear ``initial_clearance_m`` up.

    ``rotor_speed`` is one value for all rotors or n values (rad/s); the state holds them as
    fractions of ``omega_max``.
    """
    n = params.rotor_count
    if position_world is None:
        position_world = (0.0, 0.0, params.initial_cg_z_m)
    speeds = np.asarray(rotor_speed, dtype=float)
    if speeds.ndim == 0:
        speeds = np.full(n, float(speeds))
    return state_layout(n).pack(position_world=position_world, velocity_body=velocity_body, attitude=attitude,
                                angular_velocity_body=angular_velocity_body,
                                rotor_speed_fraction=speeds / params.max_rotor_speed_rad_s)


def hover_state(params: QuadrotorParameters, position_world=(0.0, 0.0, 10.0), yaw_rad: float = 0.0) -> np.ndarray:
    """The hover equilibrium state: still at ``position_world``, level at ``yaw_rad``, rotors at hover speed."""
    half = 0.5 * yaw_rad
    return initial_state(params, position_world, attitude=(math.cos(half), 0.0, 0.0, math.sin(half)),
                         rotor_speed=params.hover_rotor_speed_rad_s)


# --- pure functions -----------------------------------------------------------------------

Loads = namedtuple("Loads", "state R heights leg_forces_world force_body moment_body")
"""State-dependent loads of the plant (everything except gravity and the motor law).

``state`` the (13 + n) state as a list; ``R`` body-to-world rows (nested list);
``heights`` of the gear points (m); ``leg_forces_world`` one (3,) tuple per gear
point (N, ENU); ``force_body``, ``moment_body`` the total non-gravity wrench
(N, N m, FLU) as lists.
"""


def loads(state, params: QuadrotorParameters, wind_world=None) -> Loads:
    """Thrust, rotor moments, drag, rate damping and gear contact at ``state`` in the ENU ``wind_world``
    (3, m/s; None: still air). The drag acts on the air-relative body velocity ``v_b - R^T wind``."""
    x = state.tolist() if isinstance(state, np.ndarray) else list(state)
    hot = params._hot
    px, py, pz, u, v, w, qw, qx, qy, qz, p, q, r = x[:STATE_SIZE]
    ct = hot.ct

    # Rotors: f_i = Ct w_i^2 along body +z; moment (y_i, -x_i, k_i) f_i.
    thrust = mx = my = mz = 0.0
    omega_max = hot.omega_max
    for fraction, (roll, pitch, yaw) in zip(x[STATE_SIZE:], hot.rotor_moment):
        wi = fraction * omega_max
        f = ct * wi * wi
        thrust = thrust + f
        mx, my, mz = mx + roll * f, my + pitch * f, mz + yaw * f

    # One R for the wind, the gear's point kinematics, the wrench and the world-velocity output
    # (systems.rigid_body.state_derivative forms its own from q).
    R = quaternion.to_matrix(x[6:10]).tolist()
    ua, va, wa = u, v, w
    if wind_world is not None:
        we, wn, wu = (wind_world.tolist() if isinstance(wind_world, np.ndarray) else list(wind_world))
        ua = u - (R[0][0] * we + R[1][0] * wn + R[2][0] * wu)
        va = v - (R[0][1] * we + R[1][1] * wn + R[2][1] * wu)
        wa = w - (R[0][2] * we + R[1][2] * wn + R[2][2] * wu)

    # Drag (air-relative body axes) and rate damping.
    speed2 = ua * ua + va * va + wa * wa + AIRSPEED_REGULARISATION_M2_S2
    speed = math.sqrt(speed2) if isinstance(speed2, float) else np.sqrt(speed2)
    (ax, ay, az), (lx, ly, lz), (dp, dq, dr) = hot.half_rho_cda, hot.linear_drag, hot.rate_damping
    fx = -(ax * speed + lx) * ua
    fy = -(ay * speed + ly) * va
    fz = thrust - (az * speed + lz) * wa
    mx, my, mz = mx + dp * p, my + dq * q, mz + dr * r

    # Landing gear (systems.contact), on the ground velocity.
    points = params.gear_points_m
    heights, velocities = gear_contact.point_kinematics(R, (px, py, pz), (u, v, w), (p, q, r), points)
    forces = gear_contact.leg_forces_world(heights, velocities, params.contact)
    ground = hot.ground_z
    if any(h < ground for h in heights):
        (gx, gy, gz), (gmx, gmy, gmz) = gear_contact.body_wrench(R, points, forces)
        fx, fy, fz = fx + gx, fy + gy, fz + gz
        mx, my, mz = mx + gmx, my + gmy, mz + gmz
    return Loads(x, R, heights, forces, [fx, fy, fz], [mx, my, mz])


def motor_speed_rates(rotor_speed_fraction, rotor_command, params: QuadrotorParameters) -> list:
    """``omega_m' / omega_max`` per rotor (1/s): the spin-up/down blend toward ``max(omega_min, omega_max
    clip(u, 0, 1))``, for speeds given as fractions of ``omega_max``."""
    hot = params._hot
    a, b, s2, w_max, w_min = hot.motor_a, hot.motor_b, hot.smoothing2, hot.omega_max, hot.omega_min
    out = []
    for fraction, uc in zip(rotor_speed_fraction, rotor_command):
        if uc < 0.0:
            uc = 0.0
        elif uc > 1.0:
            uc = 1.0
        wc = w_max * uc
        if wc < w_min:
            wc = w_min
        e = wc - fraction * w_max
        e2 = e * e + s2
        root = math.sqrt(e2) if isinstance(e2, float) else np.sqrt(e2)
        out.append((a + b * e / root) * e / w_max)
    return out


def _derivative_list(ld: Loads, rotor_command, params: QuadrotorParameters) -> list:
    x = ld.state
    body = rb.state_derivative(np.array(x[:STATE_SIZE]), ld.force_body, ld.moment_body, params.rigid_body, ld.R)
    return body.tolist() + motor_speed_rates(x[STATE_SIZE:], rotor_command, params)


def time_derivative(state, rotor_command, params: QuadrotorParameters, wind_world=None) -> np.ndarray:
    """The (13 + n,) time derivative of the plant state under the normalised ``rotor_command`` (n) in the
    ENU ``wind_world`` (3, m/s; None: still air)."""
    n = params.rotor_count
    x = np.asarray(state)
    if x.shape != (STATE_SIZE + n,):
        raise ValueError(f"state must have shape ({STATE_SIZE + n},), got shape {x.shape}")
    u = np.asarray(rotor_command)
    if u.shape != (n,):
        raise ValueError(f"rotor_command must have shape ({n},), got shape {u.shape}")
    if wind_world is not None and np.shape(wind_world) != (3,):
        raise ValueError(f"wind_world must have shape (3,), got shape {np.shape(wind_world)}")
    return np.array(_derivative_list(loads(x, params, wind_world), u.tolist(), params))


STILL_AIR = np.zeros(3)
STILL_AIR.setflags(write=False)
"""The kernels' wind when the plant's ``wind_world`` input is not connected."""


def _compiled_loads(x: np.ndarray, kernel, wind=STILL_AIR) -> Loads:
    """:func:`loads` of a float state in the ENU ``wind`` by the compiled kernel (the same arithmetic)."""
    scalars, rotor_moment, gear, _ = kernel
    force, moment, leg_forces = np.empty(3), np.empty(3), np.empty((gear.shape[0], 3))
    R = quadrotor_kernel.loads(x, wind, scalars, rotor_moment, gear, force, moment, leg_forces)
    heights = contact_kernel.point_heights(x, gear, np.empty(gear.shape[0]))
    return Loads(x.tolist(), R.tolist(), heights.tolist(), [tuple(f) for f in leg_forces.tolist()], force.tolist(),
                 moment.tolist())


# --- the Drake system ---------------------------------------------------------------------


@TemplateSystem.define("QuadrotorPlant_", T_list=(float, AutoDiffXd))
def QuadrotorPlant_(T):
    class Impl(LeafSystem_[T]):
        """A multirotor plant in one LeafSystem: rigid body, n motors, drag, rate damping, landing gear.

        ::

                            ┌────────────────┐ ──▶ state
                            │                │ ──▶ rotor_speed
            rotor_command ─▶│ QuadrotorPlant │ ──▶ specific_force_body
            wind_world ────▶│                │ ──▶ world_velocity
                            │                │ ──▶ contact_force_world
                            │                │ ──▶ wrench
                            └────────────────┘ ──▶ navigation_truth

        .. pydrake_system::

            name: QuadrotorPlant
            input_ports:
            - rotor_command
            - wind_world
            output_ports:
            - state
            - rotor_speed
            - specific_force_body
            - world_velocity
            - contact_force_world
            - wrench
            - navigation_truth

        Port attributes: ``rotor_command_port``, ``wind_world_port``, ``state_port``, ``rotor_speed_port``,
        ``specific_force_body_port``, ``world_velocity_port``, ``contact_force_world_port``,
        ``wrench_port``, ``navigation_truth_port``.

        Input ``rotor_command`` (n, :func:`rotor_command_layout`): normalised,
        ``omega_cmd = max(omega_min, omega_max clip(u, 0, 1))``. Input ``wind_world``
        (3, :data:`systems.wind.WIND_WORLD`, ENU m/s; optional: unconnected is still air, at today's
        cost): the drag acts on the air-relative body velocity ``v_a = v_b - R^T wind``; the gear
        and the kinematics keep the ground velocity. Continuous state
        (13 + n, :func:`state_layout`): ``[p_world (m, ENU), v_body (m/s, FLU),
        q_wxyz (body to world), omega_body (rad/s, FLU), rotor speeds / omega_max]``.
        The rotor speeds are held as fractions of ``omega_max`` because Drake's error
        control measures the state change in an absolute (unweighted) norm: in rad/s
        (hundreds, under 1 kHz commands) they would set every step, where as fractions
        they weigh like the metres and radians of the rigid body (about 5x fewer steps
        on a GPS mission; pydrake does not expose the integrator's state weights).
        Outputs: ``state``, ``rotor_speed`` and ``world_velocity`` are functions of the state
        alone; ``specific_force_body``, ``contact_force_world`` and ``wrench`` also of the wind
        (the drag), never of the command (no algebraic loop can form through the controller):
        ``state`` (13, :data:`systems.rigid_body.STATE`),
        ``rotor_speed`` (n, rad/s), ``specific_force_body`` (3, m/s^2, FLU: the
        non-gravity force over mass, about +g on z at rest on the legs),
        ``world_velocity`` (3, m/s, ENU), ``contact_force_world`` (3 per gear
        point, N, ENU), ``wrench`` (6, :data:`systems.rigid_body.WRENCH`: the
        total non-gravity body force and moment that the rigid body integrates) and
        ``navigation_truth`` (:data:`systems.avionics.NAVIGATION_ESTIMATE` at the context time, ``sequence`` 0:
        the continuous truth record of :func:`systems.truth_navigation.truth_navigation` from ``state``,
        ``specific_force_body`` and the plant's gravity, what
        :class:`~systems.truth_navigation.TruthNavigation` with ``period_s=None`` gives on those two ports, in
        one evaluation: what a truth-feedback controller reads every tick).

        Equations. The command gives ``omega_cmd,i = max(omega_min, omega_max
        clip(u_i, 0, 1))``; with ``e = omega_cmd - omega_m`` each motor follows the
        asymmetric first-order blend ``omega_m' = (a + b e / sqrt(e^2 + w^2)) e``,
        ``a = (1/tau_up + 1/tau_down)/2``, ``b = (1/tau_up - 1/tau_down)/2``, width
        ``w`` (RDD2: ``60 + 20 e / sqrt(e^2 + 1)`` 1/s, so 80 1/s spinning up and
        40 1/s spinning down for large errors). Rotor ``i`` at body ``r_i = (x_i,
        y_i, z_i)`` thrusts ``f_i = Ct omega_m,i^2`` along body +z with moment
        ``r_i x (0, 0, f_i) + (0, 0, k_i f_i) = (y_i, -x_i, k_i) f_i``. Body drag is
        ``-1/2 rho V (CdA ⊙ v_b) - c_lin ⊙ v_b`` with ``V = sqrt(|v_b|^2 + 1e-12)``
        and rate damping ``D ⊙ omega``. A gear point at height ``h_i = p_z +
        (R r_i)_z`` below the ground pushes with the world force
        ``(-c_t v_x, -c_t v_y, max(0, k (z_g - h_i) - c v_z))`` of its world
        velocity ``R (v_b + omega x r_i)`` (:mod:`systems.contact`), moved to the
        body as ``R^T F`` with moment ``r_i x R^T F``. The non-gravity wrench
        ``F_b = (0, 0, sum f) + drag + F_ground``, ``M_b = M_rotor + D ⊙ omega +
        M_ground`` drives :func:`systems.rigid_body.state_derivative` (gravity
        ``(0, 0, -g)`` and the quaternion-norm term inside).

        Contact events (``contact_events=True``): the float instantiation declares
        a touchdown and a lift-off witness per gear point
        (:class:`systems.contact.GroundContactEvents`), so the integrator
        localises each crossing of the force discontinuity; every instantiation
        declares the touchdown/lift-off counters (discrete state) so scalar
        conversion keeps the state layout. Drake's ``Linearize`` refuses a
        system with both continuous and discrete state, so
        ``contact_events=False`` builds the same dynamics without counters or
        witnesses (used by :func:`linearize_hover`).

        Scalar types: float and AutoDiffXd. ``Expression`` is left out on
        purpose. The contact gate (``h < ground`` and ``max(0, k d - c v)``) and
        the command clip in front of the motor blend are Python branches on
        values; a symbolic ``Formula`` cannot be decided there (Drake raises on
        ``__bool__``), and ``Linearize`` would take the symbolic path whenever it
        is offered (architecture.md §7). The blend ``e / sqrt(e^2 + w^2)`` itself
        is smooth, but rewriting the clip and the gate with ``if_then_else`` would
        slow the float hot path for no gain: AutoDiffXd already gives exact
        Jacobians for ``Linearize`` and LQR.

        Performance: the float instantiation evaluates the derivative and the gear
        heights (witnesses) with the compiled kernels of
        :mod:`vehicles.templates.quadrotor_kernel` straight from the state (the
        same arithmetic as :func:`loads` and :func:`time_derivative`, which stay
        the AutoDiffXd path); one cache entry (state prerequisite) holds the
        :class:`Loads` that the outputs share, so a state is evaluated once however
        many outputs ask.
        """

        def _construct(self, params: QuadrotorParameters, x0=None, contact_events: bool = True,
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            if not isinstance(params, QuadrotorParameters):
                raise ValueError(f"params must be QuadrotorParameters, got {type(params).__name__}")
            self.params = params
            n, m = params.rotor_count, params.gear_point_count
            self.x0 = initial_state(params) if x0 is None else np.asarray(x0, dtype=float)
            if self.x0.shape != (STATE_SIZE + n,):
                raise ValueError(f"x0 must be a {STATE_SIZE + n}-entry plant state, got shape {self.x0.shape}")
            self.contact_events = bool(contact_events)
            self.state_layout = state_layout(n)
            self.command_layout = rotor_command_layout(n)
            self.rotor_speed_layout = rotor_speed_layout(n)
            self.contact_force_layout = contact_force_layout(m)

            self.DeclareContinuousState(BasicVector_[T](self.x0.tolist()))
            self.rotor_command_port = self.command_layout.declare_input(self)
            self.wind_world_port = WIND_WORLD.declare_input(self)
            state_only = {self.xc_ticket()}
            with_wind = {self.xc_ticket(), self.input_port_ticket(self.wind_world_port.get_index())}
            if T is float:
                self._kernel = quadrotor_kernel.pack(params, AIRSPEED_REGULARISATION_M2_S2)
                self._derivative = np.empty(STATE_SIZE + n)
                self._specific_force_buffer = np.empty(3)
                self._navigation = np.empty(NAVIGATION_ESTIMATE.size)
                self._heights = self.DeclareCacheEntry(
                    "gear heights", ValueProducer(allocate=lambda: AbstractValue.Make(None),
                                                  calc=self._calc_heights), {self.xc_ticket()})
            self._loads = self.DeclareCacheEntry(
                "quadrotor loads", ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_loads),
                with_wind)

            self.state_port = STATE.declare_output(self, self._calc_state, "state", state_only)
            self.rotor_speed_port = self.rotor_speed_layout.declare_output(
                self, self._calc_rotor_speed, "rotor_speed", state_only)
            self.specific_force_body_port = SPECIFIC_FORCE.declare_output(
                self, self._calc_specific_force, "specific_force_body", with_wind)
            self.world_velocity_port = WORLD_VELOCITY.declare_output(
                self, self._calc_world_velocity, "world_velocity", state_only)
            self.contact_force_world_port = self.contact_force_layout.declare_output(
                self, self._calc_contact_force, "contact_force_world", with_wind)
            self.wrench_port = WRENCH.declare_output(self, self._calc_wrench, "wrench", with_wind)
            self.navigation_truth_port = NAVIGATION_ESTIMATE.declare_output(
                self, self._calc_navigation_truth, "navigation_truth", with_wind | {self.time_ticket()})

            self._events = None
            if self.contact_events:
                self._events = gear_contact.GroundContactEvents(
                    self, [f"leg{i + 1}" for i in range(m)], self.leg_heights, params.ground_z_m,
                    declare_events=T is float, points_body=params.gear_points_m)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.x0, other.contact_events, converter=converter)

        # --- evaluation ---

        def _wind(self, context):
            """The ENU wind at the plant (zeros when ``wind_world`` is not connected; None on the generic path)."""
            if self.wind_world_port.HasValue(context):
                return self.wind_world_port.Eval(context)
            return STILL_AIR if T is float else None

        def _calc_loads(self, context, value):
            x = context.get_continuous_state_vector().CopyToVector()
            wind = self._wind(context)
            value.set_value(_compiled_loads(x, self._kernel, wind) if T is float else loads(x, self.params, wind))

        def eval_loads(self, context) -> Loads:
            """The cached :class:`Loads` at the context's state."""
            return self._loads.Eval(context)

        def _calc_heights(self, context, value):
            x = context.get_continuous_state_vector().CopyToVector()
            value.set_value(contact_kernel.point_heights(x, self._kernel[2]).tolist())

        def leg_heights(self, context) -> list:
            """Gear-point heights (m, world z) at the context's state (cached: the witnesses share them)."""
            if T is float:
                return self._heights.Eval(context)
            return self._loads.Eval(context).heights

        def DoCalcTimeDerivatives(self, context, derivatives):
            if T is float:
                out = self._derivative
                quadrotor_kernel.derivative(context.get_continuous_state_vector().CopyToVector(),
                                            self.rotor_command_port.Eval(context), self._wind(context), *self._kernel,
                                            out)
                derivatives.SetFromVector(out)
                return
            ld = self._loads.Eval(context)
            u = self.rotor_command_port.Eval(context).tolist()
            derivatives.SetFromVector(np.array(_derivative_list(ld, u, self.params)))

        def DoGetWitnessFunctions(self, context):
            return self._events.active(context) if self._events is not None else []

        def contact_counts(self, context):
            """``(touchdowns, liftoffs)`` per gear point so far (int arrays)."""
            if self._events is None:
                raise ValueError("this plant was built with contact_events=False: it counts no contacts")
            return self._events.counts(context)

        # --- outputs ---

        def _calc_state(self, context, output):
            output.SetFromVector(context.get_continuous_state_vector().CopyToVector()[:STATE_SIZE])

        def _calc_rotor_speed(self, context, output):
            fractions = context.get_continuous_state_vector().CopyToVector()[STATE_SIZE:]
            output.SetFromVector(fractions * self.params.max_rotor_speed_rad_s)

        def _specific_force(self, context, x):
            """The ``specific_force_body`` at the context's state ``x`` (m/s^2, FLU): the compiled kernel into a
            buffer for floats, the cached loads otherwise."""
            inv_m = self.params._hot.inv_mass
            if T is float:
                scalars, rotor_moment, gear, _ = self._kernel
                quadrotor_kernel.specific_force(x, self._wind(context), scalars, rotor_moment, gear, inv_m,
                                                self._specific_force_buffer)
                return self._specific_force_buffer
            return np.array([f * inv_m for f in self._loads.Eval(context).force_body])

        def _calc_specific_force(self, context, output):
            output.SetFromVector(self._specific_force(context, context.get_continuous_state_vector().CopyToVector()))

        def _calc_navigation_truth(self, context, output):
            x = context.get_continuous_state_vector().CopyToVector()
            force, t, g = self._specific_force(context, x), context.get_time(), self.params.gravity_m_s2
            if T is float:
                navigation_kernel.truth_navigation(t, x, force, g, 0.0, self._navigation)
                output.SetFromVector(self._navigation)
            else:
                output.SetFromVector(truth_navigation(t, x[:STATE_SIZE], force, g))

        def specific_force_rows(self, states, rotor_speeds_rad_s, winds_world=None) -> np.ndarray:
            """The ``specific_force_body`` output (m/s^2, FLU) of each row, ``(N, 3)``, from rigid-body states
            ``(N, 13)``, rotor speeds ``(N, n)`` (rad/s, the ``rotor_speed`` output) and ENU winds ``(N, 3)``
            (None: still air); float only (the compiled kernel of the output port)."""
            if T is not float:
                raise ValueError("specific_force_rows needs the float plant")
            scalars, rotor_moment, gear, _ = self._kernel
            x = np.empty(STATE_SIZE + self.params.rotor_count)
            out = np.empty((len(states), 3))
            for k in range(len(states)):
                x[:STATE_SIZE] = states[k]
                x[STATE_SIZE:] = rotor_speeds_rad_s[k] / self.params.max_rotor_speed_rad_s
                wind = STILL_AIR if winds_world is None else np.ascontiguousarray(winds_world[k], dtype=float)
                quadrotor_kernel.specific_force(x, wind, scalars, rotor_moment, gear, self.params._hot.inv_mass,
                                                out[k])
            return out

        def _calc_world_velocity(self, context, output):
            x = context.get_continuous_state_vector().CopyToVector()
            R = (rigid_body_kernel.rotation(x) if T is float else quaternion.to_matrix(x[6:10])).tolist()
            u, v, w = x[3:6].tolist()
            output.SetFromVector(np.array([a * u + b * v + c * w for a, b, c in R]))

        def _calc_contact_force(self, context, output):
            output.SetFromVector(np.array([c for f in self._loads.Eval(context).leg_forces_world for c in f]))

        def _calc_wrench(self, context, output):
            ld = self._loads.Eval(context)
            output.SetFromVector(np.array(ld.force_body + ld.moment_body))

    return Impl


QuadrotorPlant = QuadrotorPlant_[None]
"""The float instantiation; ``QuadrotorPlant_[AutoDiffXd]`` for AutoDiffXd (or ``plant.ToAutoDiffXd()``)."""


# --- simulation and linearisation ---------------------------------------------------------


def linearize_hover(params: QuadrotorParameters, position_world=(0.0, 0.0, 10.0), yaw_rad: float = 0.0,
                    equilibrium_check_tolerance: float = 1e-6):
    """Drake's ``Linearize`` of the plant at hover: airborne, rotors at hover speed, hover command fixed.

    Returns the ``LinearSystem`` ``x' = A dx + B du``, ``y = C dx + D du`` over
    the (13 + n) plant state and the n normalised commands; the output is the
    ``state`` port (13). The linearised plant is built with
    ``contact_events=False`` (``Linearize`` refuses discrete state, which the
    contact counters are); airborne, the contact law contributes nothing. The
    quaternion appears with all four entries, so ``A`` carries the norm mode
    ``-2 k_q`` as well as the physical ones.
    """
    plant = QuadrotorPlant(params, contact_events=False)
    context = plant.CreateDefaultContext()
    context.SetContinuousState(hover_state(params, position_world, yaw_rad))
    plant.rotor_command_port.FixValue(context, np.full(params.rotor_count, params.hover_command))
    return Linearize(plant, context, input_port_index=plant.rotor_command_port.get_index(),
                     output_port_index=plant.state_port.get_index(),
                     equilibrium_check_tolerance=equilibrium_check_tolerance)
