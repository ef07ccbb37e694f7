"""Closed-loop linearisation of a multirotor hover: plant, allocation, rate loop and log-linear law, truth feedback.

Drake's ``Linearize`` refuses (and in pydrake 1.51 kills the process on) a system with both
continuous and discrete state, so the sampled cascade is never linearised whole. Two
analyses are offered instead, both built on Drake's ``Linearize``:

* :func:`linearize_hover_closed_loop`, the **continuous-time equivalent**: the plant (a
  continuous-only multirotor such as ``QuadrotorPlant(params, contact_events=False)``) in
  feedback with :class:`ContinuousCascade`, which evaluates the very same law functions
  continuously (no sample and hold) and integrates the position error continuously,
  ``I' = zeta_p`` (the bound is inactive at hover). The whole diagram is linearised at the
  hover equilibrium.
* :func:`sampled_hover_eigenvalues`, the **sampled-data loop** as the RDD2 cascade runs it:
  Drake linearises the plant and :class:`ContinuousCascade` separately; the plant is
  discretised exactly (zero-order hold over the rate tick ``h``), the law is applied at
  every rate tick, the integral stepped ``I <- I + T_g zeta_p`` at every guidance tick
  (``T_g = N h``), and the eigenvalues of the map over one guidance period are returned as
  continuous-time equivalents ``log(mu) / T_g``.

Equilibrium. The vehicle hovers at the reference, level at the reference yaw, with its
rotors at the hover speed. When the design gravity differs from the plant's (RDD2: 9.8
against 9.80665), the trim thrust is short of the weight and the integral holds the
difference, ``I_z = (W - T_trim) / k_I,z`` (RDD2: 0.1330 m s for 0.0133 N).

Coordinates. The plant integrates all four quaternion entries, so its linearisation carries
the norm-restoring mode ``-2 k_q`` besides the physical ones. The matrices reported here are
reduced to the tangent coordinates ``delta q = q0 ⊗ [0, delta theta / 2]`` (the tangent
subspace is invariant at hover; :attr:`HoverLinearization.invariance_residual` says how
exactly), so the reduced state is ``[p (3), v_b (3), theta (3), omega (3), rotor speeds (n),
integral (3)]``.

Requirements on the plant system: scalar-convertible to AutoDiffXd, continuous state only,
an input port ``rotor_command`` (n) and an output port ``state`` (the 13-entry rigid-body
state ``[p_world, v_body, q_wxyz, omega_body]``, :data:`systems.rigid_body.STATE`), and
its continuous state beginning with those 13 entries.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import (
    BasicVector_,
    DiagramBuilder_,
    InputPortSelection,
    LeafSystem_,
    OutputPortSelection,
)
from pydrake.systems.primitives import ConstantVectorSource_, Linearize

from controllers import lti
from controllers.multirotor.allocation import RotorAllocation
from controllers.multirotor.log_linear import FLAT_REFERENCE, LogLinearParameters, log_linear_law
from controllers.multirotor.rate_loop import RateLoopParameters
from geometry import checks
from systems.template_system import TemplateSystem

__all__ = [
    "ContinuousCascade",
    "ContinuousCascade_",
    "HoverLinearization",
    "hover_integral",
    "linearize_hover_closed_loop",
    "sampled_hover_eigenvalues",
    "tangent_reduction",
]

_RIGID = 13


@TemplateSystem.define("ContinuousCascade_", T_list=(float, AutoDiffXd))
def ContinuousCascade_(T):
    class Impl(LeafSystem_[T]):
        """The continuous-time equivalent of the sampled cascade (truth feedback), for linearisation.

        ::

            state ──────────▶ ┌───────────────────┐
                              │ ContinuousCascade │ ──▶ rotor_command
            flat_reference ─▶ └───────────────────┘

        .. pydrake_system::

            name: ContinuousCascade
            input_ports:
            - state
            - flat_reference
            output_ports:
            - rotor_command

        Input ``state`` (13: the plant's rigid-body state ``[p_world m, v_body m/s,
        q_wxyz, omega_body rad/s]``, read as truth navigation with ``v_world = R v_body``)
        and ``flat_reference`` (:data:`~controllers.multirotor.log_linear.FLAT_REFERENCE`).
        Continuous state: the position integral ``I`` (3, m s), ``I' = zeta_p``, held at
        its bound when it would leave it. Output ``rotor_command`` (n, normalised), an
        algebraic function of the inputs and ``I``: the law
        (:func:`~controllers.multirotor.log_linear.log_linear_law`), the rate loop
        (:meth:`~controllers.multirotor.rate_loop.RateLoopParameters.moment`) and the
        allocation (:meth:`~controllers.multirotor.allocation.RotorAllocation.commands`)
        evaluated continuously, with no sample and hold. Scalar types float and
        AutoDiffXd (Expression is left out: the law branches on values).
        """

        def _construct(self, log_linear: LogLinearParameters, rate_loop: RateLoopParameters,
                       allocation: RotorAllocation, integral0=(0.0, 0.0, 0.0), converter=None):
            LeafSystem_[T].__init__(self, converter)
            for name, value, cls in (("log_linear", log_linear, LogLinearParameters),
                                     ("rate_loop", rate_loop, RateLoopParameters),
                                     ("allocation", allocation, RotorAllocation)):
                if not isinstance(value, cls):
                    raise ValueError(f"{name} must be {cls.__name__}, got {type(value).__name__}")
            self.log_linear, self.rate_loop, self.allocation = log_linear, rate_loop, allocation
            self.integral0 = checks.finite_array("integral0", integral0)
            if self.integral0.shape != (3,):
                raise ValueError(f"integral0 must have shape (3,), got {self.integral0.shape}")
            self.state_port = self.DeclareVectorInputPort("state", _RIGID)
            self.flat_reference_port = self.DeclareVectorInputPort(FLAT_REFERENCE.name, FLAT_REFERENCE.size)
            self.DeclareContinuousState(BasicVector_[T](self.integral0.tolist()))
            self.rotor_command_port = self.DeclareVectorOutputPort(
                "rotor_command", allocation.rotor_count, self._calc_command)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.log_linear, other.rate_loop, other.allocation, other.integral0,
                            converter=converter)

        def _law(self, context):
            x = self.state_port.Eval(context).tolist()
            ref = self.flat_reference_port.Eval(context).tolist()
            integral = context.get_continuous_state_vector().CopyToVector().tolist()
            q = x[6:10]
            a, b, c, d = q
            u, v, w = x[3:6]
            R = ((a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c)),
                 (2 * (b * c + a * d), a * a - b * b + c * c - d * d, 2 * (c * d - a * b)),
                 (2 * (b * d - a * c), 2 * (c * d + a * b), a * a - b * b - c * c + d * d))
            v_world = [r[0] * u + r[1] * v + r[2] * w for r in R]
            return x, log_linear_law(x[0:3], v_world, q, ref, integral, self.log_linear), integral

        def DoCalcTimeDerivatives(self, context, derivatives):
            _, out, integral = self._law(context)
            rates = []
            for i, lim in enumerate(self.log_linear.integral_limit.tolist()):
                r = out.state_error[i]
                if (integral[i] >= lim and r > 0) or (integral[i] <= -lim and r < 0):
                    r = r - r
                rates.append(r)
            derivatives.get_mutable_vector().SetFromVector(np.array(rates))

        def _calc_command(self, context, output):
            x, out, _ = self._law(context)
            moment = self.rate_loop.moment(out.body_rate, x[10:13])
            output.SetFromVector(np.array(self.allocation.commands(out.thrust_n, moment)))

    return Impl


ContinuousCascade = ContinuousCascade_[None]
"""The float instantiation of :class:`ContinuousCascade_`."""


def hover_integral(log_linear: LogLinearParameters, weight_n: float) -> np.ndarray:
    """The integral (3, m s) that holds a level hover: ``(0, 0, (W - T_trim) / k_I,z)``; ValueError beyond its bound."""
    W = checks.positive("weight_n", weight_n, "N")
    kz = float(log_linear.integral_gain_n_m_s[2])
    iz = (W - log_linear.trim_n) / kz
    lim = float(log_linear.integral_limit[2])
    if abs(iz) > lim:
        raise ValueError(f"weight_n {W} N needs an integral of {iz:.6g} m s, beyond the bound {lim:.6g} m s: "
                         "the trim thrust cannot hold this vehicle")
    return np.array([0.0, 0.0, iz])


def tangent_reduction(q0, rotor_count: int, extra: int = 3) -> np.ndarray:
    """``T`` (full x reduced): full-state perturbation of a reduced one, ``delta q = q0 ⊗ [0, delta theta / 2]``.

    Full state ``[p, v_b, q (4), omega, rotors (n), extra]``, reduced ``[p, v_b, theta (3),
    omega, rotors (n), extra]``.
    """
    w, x, y, z = (float(c) for c in q0)
    # q0 ⊗ [0, t] / 2 as a 4 x 3 matrix of t
    Q = 0.5 * np.array([[-x, -y, -z], [w, -z, y], [z, w, -x], [-y, x, w]])
    n_full = _RIGID + rotor_count + extra
    Tm = np.zeros((n_full, n_full - 1))
    Tm[0:6, 0:6] = np.eye(6)
    Tm[6:10, 6:9] = Q
    Tm[10:, 9:] = np.eye(n_full - 10)
    return Tm


def _state_names(rotor_count: int) -> list[str]:
    return (["p.x", "p.y", "p.z", "v_b.x", "v_b.y", "v_b.z", "theta.x", "theta.y", "theta.z",
             "omega.x", "omega.y", "omega.z"] + [f"rotor{i + 1}" for i in range(rotor_count)]
            + ["I.x", "I.y", "I.z"])


@dataclass(frozen=True, eq=False)
class HoverLinearization:
    """The closed-loop hover linearisation (continuous-time equivalent), reduced to tangent coordinates."""

    A: np.ndarray
    """Reduced closed-loop matrix (1/s), state order :attr:`state_names`."""
    state_names: tuple[str, ...]
    """``p (m), v_b (m/s), theta (rad), omega (rad/s), rotor speeds (rad/s), I (m s)``."""
    eigenvalues: np.ndarray
    """Eigenvalues of :attr:`A` (1/s), sorted by real part, largest (slowest or unstable) first."""
    eigenvectors: np.ndarray
    """Columns in :attr:`eigenvalues` order."""
    full: object
    """Drake's ``LinearSystem`` of the whole diagram (plant state with four quaternion entries, then the integral)."""
    invariance_residual: float
    """``max |(I - T T^+) A_full T|``: how exactly the tangent subspace is invariant (0 up to round-off)."""
    equilibrium_integral: np.ndarray
    """The integral at the equilibrium (m s)."""

    @property
    def is_stable(self) -> bool:
        """Every eigenvalue has a negative real part."""
        return bool(np.all(self.eigenvalues.real < 0.0))

    @property
    def slowest(self) -> complex:
        """The eigenvalue with the largest real part (for a complex pair, the one with positive imaginary part)."""
        return lti.slowest(self.eigenvalues)

    def participation(self, index: int, count: int = 3) -> list[tuple[str, float]]:
        """The ``count`` states that participate most in mode ``index``, with their shares.

        Participation factors ``|v_k w_k|`` (right eigenvector times left eigenvector,
        ``W = V^-1``), normalised to sum to one: dimensionless, so independent of the
        states' units.
        """
        V = self.eigenvectors
        v = np.abs(V[:, index] * np.linalg.inv(V)[index, :])
        v = v / v.sum()
        order = np.argsort(-v)[:count]
        return [(self.state_names[i], float(v[i])) for i in order]


def _reference_vector(position_world, yaw_rad: float) -> np.ndarray:
    half = 0.5 * float(yaw_rad)
    return FLAT_REFERENCE.pack(position_world=position_world, velocity_world=np.zeros(3),
                               acceleration_world=np.zeros(3),
                               heading=[math.cos(half), 0.0, 0.0, math.sin(half)])


def _yaw(q0) -> float:
    """The heading (rad) of the attitude ``q0`` (w, x, y, z): ``atan2(2 (w z + x y), 1 - 2 (y^2 + z^2))``."""
    return math.atan2(2.0 * (q0[0] * q0[3] + q0[1] * q0[2]), 1.0 - 2.0 * (q0[2] ** 2 + q0[3] ** 2))


def _check_plant(plant, hover_state, rotor_count):
    x = checks.finite_array("hover_state", hover_state)
    if x.shape != (_RIGID + rotor_count,):
        raise ValueError(f"hover_state must have {_RIGID + rotor_count} entries (13 rigid-body + {rotor_count} "
                         f"rotor speeds), got shape {x.shape}")
    if plant.num_discrete_state_groups() or plant.num_abstract_states():
        raise ValueError("plant must have continuous state only (e.g. QuadrotorPlant(..., contact_events=False)): "
                         "Drake's Linearize cannot take a system with continuous and discrete state")
    return x


def closed_loop_diagram(plant, log_linear, rate_loop, allocation, position_world, yaw_rad, integral0):
    """``(diagram, controller)``: the plant in truth feedback with :class:`ContinuousCascade`, reference constant."""
    builder = DiagramBuilder_[float]()
    builder.AddNamedSystem("plant", plant)
    controller = builder.AddNamedSystem("controller", ContinuousCascade(log_linear, rate_loop, allocation, integral0))
    reference = builder.AddNamedSystem("reference",
                                       ConstantVectorSource_[float](_reference_vector(position_world, yaw_rad)))
    builder.Connect(plant.GetOutputPort("state"), controller.state_port)
    builder.Connect(reference.get_output_port(), controller.flat_reference_port)
    builder.Connect(controller.rotor_command_port, plant.GetInputPort("rotor_command"))
    return builder.Build(), controller


def linearize_hover_closed_loop(plant, hover_state, weight_n: float, log_linear: LogLinearParameters,
                                rate_loop: RateLoopParameters, allocation: RotorAllocation,
                                equilibrium_check_tolerance: float = 1e-6) -> HoverLinearization:
    """Drake's ``Linearize`` of the continuous-time-equivalent hover closed loop (see the module docstring).

    ``plant`` is a continuous-only multirotor LeafSystem (it is added to a new diagram,
    so pass a fresh one), ``hover_state`` its hover equilibrium state (the reference is
    its position and yaw), ``weight_n`` the plant's ``m g`` (N).
    """
    n = allocation.rotor_count
    x_h = _check_plant(plant, hover_state, n)
    integral = hover_integral(log_linear, weight_n)
    q0 = x_h[6:10]
    yaw = _yaw(q0)
    diagram, controller = closed_loop_diagram(plant, log_linear, rate_loop, allocation, x_h[0:3], yaw, integral)
    context = diagram.CreateDefaultContext()
    plant.GetMyMutableContextFromRoot(context).SetContinuousState(x_h)
    x0 = context.get_continuous_state_vector().CopyToVector()
    if not (x0.shape == (x_h.size + 3,) and np.array_equal(x0[: x_h.size], x_h)
            and np.array_equal(x0[x_h.size:], integral)):
        raise RuntimeError("unexpected diagram state order (plant state, then the integral)")
    linear = Linearize(diagram, context, input_port_index=InputPortSelection.kNoInput,
                       output_port_index=OutputPortSelection.kNoOutput,
                       equilibrium_check_tolerance=equilibrium_check_tolerance)
    A, _, residual = lti.restrict(tangent_reduction(q0, n), linear.A())
    eig, vec = np.linalg.eig(A)
    order = np.lexsort((-eig.imag, -eig.real))
    return HoverLinearization(checks.readonly(A), tuple(_state_names(n)), eig[order], vec[:, order], linear,
                              residual, integral)


def sampled_hover_eigenvalues(plant, hover_state, weight_n: float, log_linear: LogLinearParameters,
                              rate_loop: RateLoopParameters, allocation: RotorAllocation) -> np.ndarray:
    """Eigenvalues ``log(mu) / T_g`` (1/s, continuous-time equivalents) of the sampled hover loop, largest first.

    The loop as the RDD2 cascade runs it: zero-order hold of the rotor command over the
    rate tick ``h = rate_loop.sample_period_s``, the law evaluated at every rate tick,
    the integral stepped at every guidance tick ``T_g = log_linear.sample_period_s``
    (an integer multiple of ``h``). Reduced coordinates as in
    :func:`linearize_hover_closed_loop`. Drake linearises the plant and
    :class:`ContinuousCascade` (its ``D`` is the law's state feedback, its ``C`` the
    integral's gain and its ``B`` the integrand's Jacobian); ``scipy.linalg.expm``
    discretises the plant.
    """
    from scipy.linalg import expm

    n = allocation.rotor_count
    x_h = _check_plant(plant, hover_state, n)
    h = rate_loop.sample_period_s
    ratio = log_linear.sample_period_s / h
    N = int(round(ratio))
    if N < 1 or abs(ratio - N) > 1e-9 * max(1.0, ratio):
        raise ValueError(f"log_linear.sample_period_s ({log_linear.sample_period_s} s) must be an integer multiple "
                         f"of rate_loop.sample_period_s ({h} s)")
    integral = hover_integral(log_linear, weight_n)
    q0 = x_h[6:10]
    yaw = _yaw(q0)

    plant_context = plant.CreateDefaultContext()
    plant_context.SetContinuousState(x_h)
    controller = ContinuousCascade(log_linear, rate_loop, allocation, integral)
    c_context = controller.CreateDefaultContext()
    controller.state_port.FixValue(c_context, x_h[:_RIGID])
    controller.flat_reference_port.FixValue(c_context, _reference_vector(x_h[0:3], yaw))
    u0 = controller.rotor_command_port.Eval(c_context)
    plant.GetInputPort("rotor_command").FixValue(plant_context, u0)
    lp = Linearize(plant, plant_context, input_port_index=plant.GetInputPort("rotor_command").get_index(),
                   output_port_index=OutputPortSelection.kNoOutput)
    lc = Linearize(controller, c_context, input_port_index=controller.state_port.get_index(),
                   output_port_index=controller.rotor_command_port.get_index())
    # Reduce the plant to tangent coordinates (the extra block is empty here).
    Tm = tangent_reduction(q0, n, extra=0)
    Ap, Bp, _ = lti.restrict(Tm, lp.A(), lp.B())
    Tr = Tm[:_RIGID, :]  # the rigid-body part of the plant state -> the controller's input
    Bc, Cc, Dc = lc.B() @ Tr, lc.C(), lc.D() @ Tr
    nx = Ap.shape[0]
    M = np.zeros((nx + n, nx + n))
    M[:nx, :nx], M[:nx, nx:] = Ap * h, Bp * h
    E = expm(M)
    Phi, Gam = E[:nx, :nx], E[:nx, nx:]
    # One rate tick: u = Dc x + Cc I, x <- Phi x + Gam u; the integral is held.
    F = np.eye(nx + 3)
    F[:nx, :nx] = Phi + Gam @ Dc
    F[:nx, nx:] = Gam @ Cc
    G = np.eye(nx + 3)
    G[nx:, :nx] = log_linear.sample_period_s * Bc  # the guidance tick first steps the integral
    frame = np.linalg.matrix_power(F, N) @ G
    mu = np.linalg.eigvals(frame).astype(complex)
    lam = np.log(mu) / log_linear.sample_period_s
    order = np.lexsort((-lam.imag, -lam.real))
    return lam[order]
