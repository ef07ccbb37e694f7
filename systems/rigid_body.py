"""The 6-DOF rigid body: state layout, parameters, vector field, energy and passivity.

State (13 entries): ``[p_world(3), v_body(3), q_wxyz(4), omega_body(3)]``:
``p`` the position in the ENU world frame (x East, y North, z Up; m), ``v_b`` the
velocity in the FLU body frame (x Forward, y Left, z Up; m/s), ``q`` the Hamilton
quaternion ``[w, x, y, z]`` rotating body vectors to world (active, scalar first)
and ``omega`` the body angular velocity (rad/s). The wrench ``(F_b, M_b)`` is in
the body frame (N, N m) and excludes gravity.

Equations: ``p' = R(q) v_b``; ``v_b' = F_b/m + R(q)^T (0, 0, -g) - omega x v_b``;
``q' = 1/2 q ⊗ [0, omega] - k_q (q.q - 1) q``; ``J omega' = M_b - omega x (J omega)``,
with ``R(q)`` the raw (un-normalised) Hamilton matrix :func:`geometry.quaternion.to_matrix`
and ``k_q >= 0`` a norm-stabilisation gain (0 gives the pure physical field). The
mechanical energy ``1/2 m v_b.v_b + 1/2 omega.J omega + m g p_z`` changes at exactly
the wrench power ``F_b.v_b + M_b.omega`` (the gyroscopic, transport and gravity terms
cancel, also for a non-unit ``q``, and the norm term does not enter the energy):
:func:`power_balance_residual` is that lossless passivity certificate.

The functions run on float arrays and on numpy object arrays of pydrake
``AutoDiffXd`` or symbolic ``Expression`` (no branch depends on a value) and need
no Drake; :class:`RigidBody6DOF` is the Drake LeafSystem over them, with the
port layouts :data:`STATE`, :data:`WRENCH` and :data:`WORLD_VELOCITY`.
Reference: ``RigidBody/*`` of CogniPilot/modelica_models.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.symbolic import Expression
from pydrake.systems.framework import BasicVector_, ContinuousStateIndex, LeafSystem_

from geometry import checks, quaternion
from geometry._scalar import vector

from .layouts import Field, VectorLayout
from .template_system import TemplateSystem

STATE_SIZE = 13
POSITION = slice(0, 3)
"""World position p (ENU, m)."""
VELOCITY = slice(3, 6)
"""Body velocity v_b (FLU, m/s)."""
ATTITUDE = slice(6, 10)
"""Quaternion q = [w, x, y, z], body to world."""
ANGULAR_VELOCITY = slice(10, 13)
"""Body angular velocity omega (rad/s)."""

STANDARD_GRAVITY_M_S2 = 9.80665
INERTIA_SYMMETRY_TOLERANCE = 1e-12
"""Allowed |J_ij - J_ji| (kg m^2), as in the reference's validParameters."""


@dataclass(frozen=True, eq=False)
class RigidBodyParameters:
    """Mass properties and field constants of a rigid body (immutable; compared by identity).

    ``inertia_inverse_kg_m2`` is derived and cached, so the vector field multiplies
    instead of solving; both matrices are stored read-only.
    """

    mass_kg: float
    """Mass (kg), finite and > 0."""
    inertia_kg_m2: np.ndarray
    """3x3 inertia about the centre of mass, body frame (kg m^2); symmetric positive definite."""
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2
    """Gravity magnitude (m/s^2), >= 0; it acts along world -z."""
    quaternion_norm_gain: float = 1.0
    """k_q (1/s), >= 0: the quaternion-norm stabilisation gain; 0 gives the pure physical field."""
    inertia_inverse_kg_m2: np.ndarray = field(init=False, repr=False)
    """J^-1 (1/(kg m^2)), derived."""

    def __post_init__(self) -> None:
        m = checks.positive("mass_kg", self.mass_kg, "kg")
        g = checks.nonnegative("gravity_m_s2", self.gravity_m_s2, "m/s^2")
        k = checks.nonnegative("quaternion_norm_gain", self.quaternion_norm_gain, "1/s")

        try:
            J = np.array(self.inertia_kg_m2, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(
                f"inertia_kg_m2 must be a 3x3 real matrix, got {self.inertia_kg_m2!r}"
            ) from None
        if J.shape != (3, 3) or not np.all(np.isfinite(J)):
            raise ValueError(
                f"inertia_kg_m2 must be a finite 3x3 matrix, got shape {J.shape}: {J.tolist()}"
            )
        asym = float(np.max(np.abs(J - J.T)))
        if not asym < INERTIA_SYMMETRY_TOLERANCE:
            raise ValueError(
                "inertia_kg_m2 must be symmetric "
                f"(|J_ij - J_ji| < {INERTIA_SYMMETRY_TOLERANCE:g}); "
                f"max asymmetry {asym:.3g} in {J.tolist()}"
            )
        eig = np.linalg.eigvalsh(J)
        if not eig[0] > 0.0:
            raise ValueError(
                "inertia_kg_m2 must be positive definite; "
                f"eigenvalues {eig.tolist()} of {J.tolist()}"
            )
        J_inv = np.linalg.inv(J)

        set_ = object.__setattr__
        set_(self, "mass_kg", m)
        set_(self, "gravity_m_s2", g)
        set_(self, "quaternion_norm_gain", k)
        set_(self, "inertia_kg_m2", checks.readonly(J))
        set_(self, "inertia_inverse_kg_m2", checks.readonly(J_inv))
        # Plain Python floats for the hot path (no numpy calls per evaluation).
        hot = (m, 1.0 / m, g, k, tuple(J.ravel().tolist()), tuple(J_inv.ravel().tolist()))
        set_(self, "_hot", hot)

    def __reduce__(self):
        # Rebuild through __init__ so an unpickled copy is validated and read-only again.
        args = (self.mass_kg, self.inertia_kg_m2, self.gravity_m_s2, self.quaternion_norm_gain)
        return (type(self), args)


def state_derivative(state, force_body, moment_body, params: RigidBodyParameters, R=None) -> np.ndarray:
    """The (13,) time derivative of ``state`` under the body wrench (gravity excluded).

    ``R``, when given, is the raw matrix ``quaternion.to_matrix(q)`` of the state's
    quaternion (3x3 array or nested rows), already computed by the caller.
    """
    s = vector(state, STATE_SIZE, "state")
    _px, _py, _pz, u, v, w, qw, qx, qy, qz, wx, wy, wz = s.tolist()
    fx, fy, fz = vector(force_body, 3, "force_body").tolist()
    mx, my, mz = vector(moment_body, 3, "moment_body").tolist()
    _, inv_m, g, k, (j00, j01, j02, j10, j11, j12, j20, j21, j22), (
        i00, i01, i02, i10, i11, i12, i20, i21, i22
    ) = params._hot
    if R is None:
        R = quaternion.to_matrix(s[ATTITUDE])
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist() if isinstance(R, np.ndarray) else R

    # Translation: p' = R v_b; v_b' = F/m + R^T (0, 0, -g) - omega x v_b.
    pdx = r00 * u + r01 * v + r02 * w
    pdy = r10 * u + r11 * v + r12 * w
    pdz = r20 * u + r21 * v + r22 * w
    vdx = fx * inv_m - g * r20 - (wy * w - wz * v)
    vdy = fy * inv_m - g * r21 - (wz * u - wx * w)
    vdz = fz * inv_m - g * r22 - (wx * v - wy * u)

    # Attitude: q' = 1/2 q ⊗ [0, omega] - k (q.q - 1) q.
    c = k * (qw * qw + qx * qx + qy * qy + qz * qz - 1.0)
    qdw = -0.5 * (qx * wx + qy * wy + qz * wz) - c * qw
    qdx = 0.5 * (qw * wx - qz * wy + qy * wz) - c * qx
    qdy = 0.5 * (qz * wx + qw * wy - qx * wz) - c * qy
    qdz = 0.5 * (-qy * wx + qx * wy + qw * wz) - c * qz

    # Rotation: omega' = J^-1 (M - omega x J omega).
    hx = j00 * wx + j01 * wy + j02 * wz
    hy = j10 * wx + j11 * wy + j12 * wz
    hz = j20 * wx + j21 * wy + j22 * wz
    tx = mx - (wy * hz - wz * hy)
    ty = my - (wz * hx - wx * hz)
    tz = mz - (wx * hy - wy * hx)
    return np.array(
        [
            pdx, pdy, pdz,
            vdx, vdy, vdz,
            qdw, qdx, qdy, qdz,
            i00 * tx + i01 * ty + i02 * tz,
            i10 * tx + i11 * ty + i12 * tz,
            i20 * tx + i21 * ty + i22 * tz,
        ]
    )  # fmt: skip


def _quadratic(J, a, b, c):
    """a, b, c . J (a, b, c) for a 3x3 tuple J in row-major order."""
    j00, j01, j02, j10, j11, j12, j20, j21, j22 = J
    return (
        a * (j00 * a + j01 * b + j02 * c)
        + b * (j10 * a + j11 * b + j12 * c)
        + c * (j20 * a + j21 * b + j22 * c)
    )


def kinetic_energy(state, params: RigidBodyParameters):
    """``1/2 m v_b.v_b + 1/2 omega.J omega`` (J)."""
    s = vector(state, STATE_SIZE, "state").tolist()
    u, v, w = s[VELOCITY]
    wx, wy, wz = s[ANGULAR_VELOCITY]
    m, _, _, _, J, _ = params._hot
    return 0.5 * m * (u * u + v * v + w * w) + 0.5 * _quadratic(J, wx, wy, wz)


def potential_energy(state, params: RigidBodyParameters):
    """``m g p_z`` (J), zero at world z = 0 (z up)."""
    pz = vector(state, STATE_SIZE, "state").tolist()[2]
    return params.mass_kg * params.gravity_m_s2 * pz


def mechanical_energy(state, params: RigidBodyParameters):
    """Kinetic plus potential energy (J)."""
    return kinetic_energy(state, params) + potential_energy(state, params)


def wrench_power(state, force_body, moment_body):
    """``F_b.v_b + M_b.omega`` (W): the power the body wrench delivers."""
    s = vector(state, STATE_SIZE, "state").tolist()
    fx, fy, fz = vector(force_body, 3, "force_body").tolist()
    mx, my, mz = vector(moment_body, 3, "moment_body").tolist()
    u, v, w = s[VELOCITY]
    wx, wy, wz = s[ANGULAR_VELOCITY]
    return fx * u + fy * v + fz * w + mx * wx + my * wy + mz * wz


def power_balance_residual(state, state_dot, force_body, moment_body, params: RigidBodyParameters):
    """``m v_b.v_b' + omega.(J omega') + m g p_z' - wrench power`` (W).

    ``dE/dt - P`` along ``state_dot``: identically zero (to rounding) for
    ``state_dot = state_derivative(state, force_body, moment_body, params)``, for
    any quaternion norm and any ``quaternion_norm_gain``.
    """
    s = vector(state, STATE_SIZE, "state").tolist()
    d = vector(state_dot, STATE_SIZE, "state_dot").tolist()
    m, _, g, _, (j00, j01, j02, j10, j11, j12, j20, j21, j22), _ = params._hot
    u, v, w = s[VELOCITY]
    wx, wy, wz = s[ANGULAR_VELOCITY]
    du, dv, dw = d[VELOCITY]
    ax, ay, az = d[ANGULAR_VELOCITY]
    translational = m * (u * du + v * dv + w * dw)
    # omega . (J omega') with J symmetric, so also (J omega) . omega'.
    rotational = (
        wx * (j00 * ax + j01 * ay + j02 * az)
        + wy * (j10 * ax + j11 * ay + j12 * az)
        + wz * (j20 * ax + j21 * ay + j22 * az)
    )
    return translational + rotational + m * g * d[2] - wrench_power(state, force_body, moment_body)


# --- the Drake system ------------------------------------------------------------------------

STATE = VectorLayout(
    "rigid_body_state",
    [
        Field("position_world", 3, "m", "centre of mass, ENU world frame"),
        Field("velocity_body", 3, "m/s", "centre-of-mass velocity, FLU body frame"),
        Field("attitude", 4, "1", "Hamilton quaternion [w, x, y, z], body to world"),
        Field("angular_velocity_body", 3, "rad/s", "FLU body frame"),
    ],
)
"""The 13-entry rigid-body state, in the order of :data:`STATE_SIZE` and the slices above."""

WRENCH = VectorLayout(
    "wrench",
    [
        Field("force_body", 3, "N", "non-gravity force, FLU body frame"),
        Field("moment_body", 3, "N m", "moment about the centre of mass, FLU body frame"),
    ],
)

SPECIFIC_FORCE = VectorLayout("specific_force_body", [
    Field("specific_force_body", 3, "m/s^2", "F_b / m: non-gravity force per unit mass, FLU body frame (+g on z at rest)"),
])
"""What an accelerometer senses: the plants' ``specific_force_body`` output and the IMU's input."""

WORLD_VELOCITY = VectorLayout("world_velocity", [Field("velocity_world", 3, "m/s", "ENU world frame")])


def initial_state(position_world=(0.0, 0.0, 0.0), velocity_body=(0.0, 0.0, 0.0),
                  attitude=(1.0, 0.0, 0.0, 0.0), angular_velocity_body=(0.0, 0.0, 0.0)) -> np.ndarray:
    """A packed 13-entry state; defaults: at the origin, at rest, level (identity attitude)."""
    return STATE.pack(position_world=position_world, velocity_body=velocity_body, attitude=attitude,
                      angular_velocity_body=angular_velocity_body)


@TemplateSystem.define("RigidBody6DOF_", T_list=(float, AutoDiffXd, Expression))
def RigidBody6DOF_(T):
    class Impl(LeafSystem_[T]):
        """A 6-DOF rigid body under a body-frame wrench, with gravity inside.

        ::

                     ┌────────────────┐ ──▶ state
            wrench ─▶│ RigidBody6DOF  │
                     └────────────────┘ ──▶ world_velocity

        .. pydrake_system::

            name: RigidBody6DOF
            input_ports:
            - wrench
            output_ports:
            - state
            - world_velocity

        Port attributes: ``wrench_port``, ``state_port``, ``world_velocity_port``.

        Input ``wrench`` (6): :data:`WRENCH`, force and moment in the FLU body
        frame, gravity excluded. Continuous state (13) and output ``state`` (a
        state output port, the continuous state itself): :data:`STATE` =
        ``[p_world, v_body, q_wxyz, omega_body]``. Output
        ``world_velocity`` (3): ``R(q) v_body`` in ENU. The vector field is
        :func:`state_derivative` (gravity ``(0, 0, -g)``, quaternion-norm
        stabilisation); scalar types float, AutoDiffXd and Expression.
        """

        def _construct(self, params: RigidBodyParameters, x0=None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.params = params
            self.x0 = initial_state() if x0 is None else np.asarray(x0, dtype=float)
            if self.x0.shape != (STATE_SIZE,):
                raise ValueError(f"x0 must be a {STATE_SIZE}-entry rigid-body state, got shape {self.x0.shape}")
            self.DeclareContinuousState(BasicVector_[T](self.x0.tolist()), 3, 3, 7)
            self.wrench_port = WRENCH.declare_input(self)
            state_only = {self.xc_ticket()}
            self.state_port = self.DeclareStateOutputPort("state", ContinuousStateIndex(0))
            self.world_velocity_port = WORLD_VELOCITY.declare_output(
                self, self._calc_world_velocity, "world_velocity", state_only
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.x0, converter=converter)

        def DoCalcTimeDerivatives(self, context, derivatives):
            x = context.get_continuous_state_vector().CopyToVector()
            w = self.wrench_port.Eval(context)
            derivatives.get_mutable_vector().SetFromVector(state_derivative(x, w[:3], w[3:], self.params))

        def _calc_world_velocity(self, context, output):
            x = context.get_continuous_state_vector().CopyToVector()
            output.SetFromVector(quaternion.to_matrix(x[ATTITUDE]) @ x[VELOCITY])

    return Impl


RigidBody6DOF = RigidBody6DOF_[None]
"""The float instantiation; ``RigidBody6DOF_[AutoDiffXd]`` etc. for other scalars."""
