"""Region of attraction of the multirotor hover attitude loop: an SOS certificate on a Taylor model, and samples.

The loop
--------
The *hover attitude loop* is the inner part of the RDD2 cascade with the outer loop open:
the attitude setpoint held level at yaw 0 (``q_sp = 1``), the collective thrust held at
the weight, the log-linear law's attitude loop
(:func:`~controllers.multirotor.log_linear.attitude_control`: ``e = Log(q^-1 q_sp)``,
``omega_sp = J_l(e) (k_att ⊙ e)``), the rate loop with its gyroscopic feed-forward and
moment limits (:meth:`~controllers.multirotor.rate_loop.RateLoopParameters.moment`), the
allocation with its command clip (:meth:`~controllers.multirotor.allocation.RotorAllocation.commands`)
and the plant (rigid body, motors with their spin-up/down law, rate damping). The plant is
what the caller passes to :class:`HoverAttitudeLoop`: its time derivative ``dynamics(x, u)``
(state ``[p_world, v_body, q_wxyz, omega_body, rotor speeds]``, normalised rotor commands
``u``; e.g. :func:`vehicles.templates.quadrotor.time_derivative` with the vehicle's
parameters bound) and an airborne hover state. The plant's rotational dynamics do not depend on
position or velocity (drag acts through the centre of mass, the gear is off in the air), so
the loop is autonomous in ``(q, omega, rotor speeds)``.

The polynomial model (what is certified)
----------------------------------------
State ``x = [theta (3, rad), omega (3, rad/s)]`` with ``q = Exp(theta)`` (body to world,
so ``e = -theta``). Assumptions: the motors are instantaneous (the commanded moment is the
delivered one; the real motors lag at 60 1/s), no moment or rotor saturation, the gyroscopic
feed-forward cancels ``omega x J omega`` exactly (the rate loop's inertia is the plant's),
``|theta| < pi``. Then, exactly, ``omega' = k_r ⊙ (omega_sp - omega) + (D / J) ⊙ omega`` and
``theta' = J_r^-1(theta) omega``; the model is their Taylor polynomial of degree ``d``::

    theta' = omega + 1/2 theta x omega [+ 1/12 theta x (theta x omega)]
    omega_sp = -k ⊙ theta + 1/2 theta x (k ⊙ theta) [- 1/6 theta x (theta x (k ⊙ theta))]

(the bracketed terms for ``d = 3``). :meth:`HoverAttitudeLoop.steady_motor_rates` evaluates
the true loop with the motors in steady state, against which the Taylor remainder is tested.

Certificate
-----------
(The generic tools, candidate, SOS programme and samples, are :mod:`controllers.lyapunov`'s.)
The Lyapunov candidate is ``V = x' P x`` with ``A' P + P A = -I`` (Drake's
``RealContinuousLyapunovEquation``; ``A`` the model's linearisation), as Drake's
``RegionOfAttraction`` chooses it. The level ``rho`` is the one of Drake's
``RegionOfAttraction`` formulation: maximise ``rho`` subject to ``(V - rho) (x'x)^m -
lambda(x) V'`` SOS, with ``lambda`` a free polynomial. Drake fixes ``deg lambda = deg V'``
(3 for the degree-2 model), which on this 6-state model took 50 s with SCS (200 s in balanced
coordinates) and had not finished after 100 s with CSDP or 300 s with Clarabel (two shared
cores; Mosek is not licensed here). ``sos="fast"`` solves the same programme with
``deg lambda = 2`` (about 0.2 s with Clarabel; its level, 206.77, agreed with Drake's SCS result
to 1e-4), and ``sos="drake"`` calls ``pydrake.systems.analysis.RegionOfAttraction`` itself on the
model written as a ``SymbolicVectorSystem``. The certified level is then cut down to where the
model's assumptions hold: the first-order moment command inside the rate loop's moment limits
and every rotor thrust inside ``[Ct (lo omega_max)^2, Ct (hi omega_max)^2]`` (the linear moment
map's extreme over the ellipsoid, ``max c'x = sqrt(rho c' P^-1 c)``), and ``|theta| <= pi``.

Sampled estimate (the nonlinear loop)
-------------------------------------
Initial states are drawn with ``V(x0)`` uniform in ``(0, rho_max]`` (``rho_max`` the chart
level, where the ellipsoid touches ``|theta| = pi``) and directions uniform in the
coordinates where ``V = |z|^2``; the rotors start at the hover speed. Each is simulated
(``scipy.integrate.solve_ivp``, RK45) until ``V <= converged_level`` (converged), ``|omega|``
exceeds ``diverged_rate_rad_s`` or the horizon ends (not converged). The estimate is the
lowest ``V(x0)`` of a sample that did not converge (or ``rho_max`` when all converged): a
sampled estimate, not a certificate; its sample count is reported with it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from controllers.lyapunov import (
    SosLevel,
    boundary_states,
    drake_region_of_attraction,
    linear_bound_level,
    lyapunov_candidate,
    sample_initial_states,
    sos_level,
)
from controllers.multirotor.allocation import RotorAllocation
from controllers.multirotor.log_linear import LogLinearParameters, attitude_control
from controllers.multirotor.rate_loop import RateLoopParameters
from geometry import checks
from geometry import quaternion as quat

__all__ = [
    "STATE_NAMES",
    "HoverAttitudeLoop",
    "RegionOfAttractionEstimate",
    "SampledEstimate",
    "chart_level",
    "estimate_region_of_attraction",
]

STATE_NAMES = ("theta.x", "theta.y", "theta.z", "omega.x", "omega.y", "omega.z")
"""The model state: rotation vector of the attitude (rad, body to world) and body rate (rad/s)."""

_SOS_CHOICES = ("fast", "drake", None)


def _cross(a, b) -> list:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _diag3(name: str, value) -> np.ndarray:
    a = checks.finite_array(name, value)
    if a.shape == (3, 3):
        if np.max(np.abs(a - np.diag(np.diag(a)))) > 0.0:
            raise ValueError(f"{name} must be diagonal for the per-axis attitude loop, got {a.tolist()}")
        a = np.diag(a)
    if a.shape != (3,):
        raise ValueError(f"{name} must have 3 entries (body x, y, z), got shape {a.shape}")
    return a


@dataclass(frozen=True, eq=False)
class HoverAttitudeLoop:
    """The hover attitude loop of a multirotor (module docstring): model, linearisation and the nonlinear loop.

    ``plant`` holds the plant's parameters that the model needs (``inertia_kg_m2``,
    ``rate_damping_n_m_s_rad``, ``rotor_count`` and ``weight_n``, e.g. a
    :class:`~vehicles.templates.quadrotor.QuadrotorParameters`), ``log_linear`` supplies the
    attitude gain, ``rate_loop`` and ``allocation`` are the inner loop's. The rate loop's
    inertia must be the plant's (diagonal). The nonlinear loop integrates ``dynamics(x, u)``,
    the plant's time derivative (``13 + n`` state, ``n`` normalised rotor commands), from
    ``hover_state`` (``13 + n``: an airborne hover, at rest, rotors at the hover speed) with
    the attitude and body rate replaced.
    """

    plant: object
    log_linear: LogLinearParameters
    rate_loop: RateLoopParameters
    allocation: RotorAllocation
    dynamics: Callable
    hover_state: np.ndarray
    attitude_gain: np.ndarray = field(init=False, repr=False)
    rate_gain: np.ndarray = field(init=False, repr=False)
    inertia: np.ndarray = field(init=False, repr=False)
    damping_over_inertia: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        for name, value, cls in (("log_linear", self.log_linear, LogLinearParameters),
                                 ("rate_loop", self.rate_loop, RateLoopParameters),
                                 ("allocation", self.allocation, RotorAllocation)):
            if not isinstance(value, cls):
                raise ValueError(f"{name} must be {cls.__name__}, got {type(value).__name__}")
        inertia = _diag3("plant.inertia_kg_m2", self.plant.inertia_kg_m2)
        if not np.allclose(inertia, self.rate_loop.inertia_kg_m2, rtol=1e-12, atol=0.0):
            raise ValueError(f"rate_loop.inertia_kg_m2 {self.rate_loop.inertia_kg_m2.tolist()} must be the plant's "
                             f"{inertia.tolist()} (the model assumes the gyroscopic feed-forward cancels exactly)")
        if self.allocation.rotor_count != self.plant.rotor_count:
            raise ValueError(f"allocation has {self.allocation.rotor_count} rotors, the plant "
                             f"{self.plant.rotor_count}")
        if not callable(self.dynamics):
            raise ValueError(f"dynamics must be a callable dynamics(x, u), got {type(self.dynamics).__name__}")
        hover = checks.finite_array("hover_state", self.hover_state)
        if hover.shape != (13 + self.plant.rotor_count,):
            raise ValueError(f"hover_state must have {13 + self.plant.rotor_count} entries (13 rigid-body + "
                             f"{self.plant.rotor_count} rotor speeds), got shape {hover.shape}")
        set_ = object.__setattr__
        set_(self, "hover_state", checks.readonly(hover))
        set_(self, "attitude_gain", checks.readonly(np.array(self.log_linear.attitude_gain_1_s, dtype=float)))
        set_(self, "rate_gain", checks.readonly(np.array(self.rate_loop.rate_gain_1_s, dtype=float)))
        set_(self, "inertia", checks.readonly(inertia))
        set_(self, "damping_over_inertia",
             checks.readonly(np.array(self.plant.rate_damping_n_m_s_rad, dtype=float) / inertia))

    # --- the polynomial model ---------------------------------------------------------

    def polynomial_dynamics(self, x, degree: int = 2) -> np.ndarray:
        """``x'`` of the Taylor model of ``degree`` (1, 2 or 3) at ``x`` (6; floats or symbolic Variables)."""
        if degree not in (1, 2, 3):
            raise ValueError(f"degree must be 1, 2 or 3, got {degree!r}")
        x = list(x)
        if len(x) != 6:
            raise ValueError(f"x must have 6 entries [theta, omega], got {len(x)}")
        theta, omega = x[0:3], x[3:6]
        k, kr, d = self.attitude_gain.tolist(), self.rate_gain.tolist(), self.damping_over_inertia.tolist()
        kt = [k[i] * theta[i] for i in range(3)]
        theta_dot = list(omega)
        w_sp = [-v for v in kt]
        if degree >= 2:
            c1, c2 = _cross(theta, omega), _cross(theta, kt)
            theta_dot = [theta_dot[i] + 0.5 * c1[i] for i in range(3)]
            w_sp = [w_sp[i] + 0.5 * c2[i] for i in range(3)]
        if degree >= 3:
            c1, c2 = _cross(theta, _cross(theta, omega)), _cross(theta, _cross(theta, kt))
            theta_dot = [theta_dot[i] + c1[i] / 12.0 for i in range(3)]
            w_sp = [w_sp[i] - c2[i] / 6.0 for i in range(3)]
        omega_dot = [kr[i] * (w_sp[i] - omega[i]) + d[i] * omega[i] for i in range(3)]
        return np.array(theta_dot + omega_dot)

    def linear_matrix(self) -> np.ndarray:
        """``A`` (6 x 6) of the model at the origin: ``[[0, I], [-diag(k_r k), diag(D/J - k_r)]]``."""
        A = np.zeros((6, 6))
        A[0:3, 3:6] = np.eye(3)
        A[3:6, 0:3] = -np.diag(self.rate_gain * self.attitude_gain)
        A[3:6, 3:6] = np.diag(self.damping_over_inertia - self.rate_gain)
        return A

    def symbolic_system(self, degree: int = 2):
        """``(system, x)``: the Taylor model as a Drake ``SymbolicVectorSystem`` and its state Variables."""
        from pydrake.symbolic import MakeVectorContinuousVariable
        from pydrake.systems.primitives import SymbolicVectorSystem

        x = MakeVectorContinuousVariable(6, "x")
        return SymbolicVectorSystem(state=x, dynamics=self.polynomial_dynamics(x, degree)), x

    def moment_map(self) -> np.ndarray:
        """``L`` (3 x 6): the first-order moment command ``M = J k_r (omega_sp - omega) ~ L x`` (N m)."""
        jk = self.inertia * self.rate_gain
        return np.hstack([-np.diag(jk * self.attitude_gain), -np.diag(jk)])

    # --- the nonlinear loop -----------------------------------------------------------

    @property
    def thrust_n(self) -> float:
        """The collective thrust held by the loop (N): the plant's weight."""
        return float(self.plant.weight_n)

    def _command(self, q, omega):
        w_sp = attitude_control(q, (1.0, 0.0, 0.0, 0.0), self.attitude_gain)
        moment = self.rate_loop.moment(w_sp.tolist(), list(omega))
        return self.allocation.commands(self.thrust_n, moment)

    def full_state(self, theta, omega) -> np.ndarray:
        """:attr:`hover_state` with attitude ``Exp(theta)`` and rate ``omega`` (at rest, rotors at the hover speed)."""
        x = np.array(self.hover_state, dtype=float)
        x[6:10] = quat.exp(theta)
        x[10:13] = omega
        return x

    def closed_loop_derivative(self, full_state) -> np.ndarray:
        """The plant state's derivative under the loop (the true nonlinear loop, motors included)."""
        x = np.asarray(full_state, dtype=float)
        q = x[6:10] / math.sqrt(float(x[6:10] @ x[6:10]))
        return self.dynamics(x, self._command(q, x[10:13]))

    def steady_motor_rates(self, x) -> np.ndarray:
        """``(theta', omega')`` of the true loop at ``x`` with every rotor at its commanded speed (no motor lag).

        ``theta' = d Log(q(t)) / dt`` by a central difference (step 1e-7 s) of ``Exp(theta)``
        advanced along the plant's ``q'``; the quaternion-norm term vanishes on a unit ``q``.
        """
        x = checks.finite_array("x", x)
        if x.shape != (6,):
            raise ValueError(f"x must have 6 entries [theta, omega], got shape {x.shape}")
        s = self.full_state(x[0:3], x[3:6])
        u = self._command(s[6:10], s[10:13])
        s[13:] = np.array(u)  # every rotor at its commanded speed: the state holds speed / omega_max
        d = self.dynamics(s, u)
        h = 1e-7
        theta_dot = (quat.log(s[6:10] + h * d[6:10]) - quat.log(s[6:10] - h * d[6:10])) / (2.0 * h)
        return np.concatenate([theta_dot, d[10:13]])

    def simulate(self, theta0, omega0, P, converged_level: float = 1e-4, horizon_s: float = 10.0,
                 diverged_rate_rad_s: float = 50.0):
        """``(converged, time_s, final_V)`` of the nonlinear loop from ``(theta0, omega0)``, rotors at hover speed."""
        from scipy.integrate import solve_ivp

        P = np.asarray(P, dtype=float)

        def V(s):
            z = np.concatenate([quat.log(s[6:10]), s[10:13]])
            return float(z @ P @ z)

        def inside(_t, s):
            return V(s) - converged_level

        def runaway(_t, s):
            return diverged_rate_rad_s - math.sqrt(float(s[10:13] @ s[10:13]))

        inside.terminal = runaway.terminal = True
        inside.direction = runaway.direction = -1.0
        s0 = self.full_state(theta0, omega0)
        if V(s0) <= converged_level:
            return True, 0.0, V(s0)
        sol = solve_ivp(lambda _t, s: self.closed_loop_derivative(s), (0.0, horizon_s), s0, method="RK45",
                        rtol=1e-5, atol=1e-6, events=(inside, runaway))
        end = sol.y[:, -1]
        converged = bool(sol.status == 1 and len(sol.t_events[0]) > 0)
        return converged, float(sol.t[-1]), V(end)


# --- levels --------------------------------------------------------------------------------


def chart_level(P, limit_rad: float = math.pi) -> float:
    """The largest ``rho`` with ``|theta| <= limit_rad`` on ``{x' P x <= rho}`` (theta the first three entries)."""
    Pi = np.linalg.inv(P)
    return float(limit_rad) ** 2 / float(np.max(np.linalg.eigvalsh(Pi[0:3, 0:3])))


@dataclass(frozen=True)
class SampledEstimate:
    """The sampled estimate on the nonlinear loop."""

    level: float
    """The lowest ``V(x0)`` that did not converge, or :attr:`max_level` when every sample converged."""
    max_level: float
    samples: int
    converged: int
    limited_by: str
    """``"failure"`` (a sample did not converge) or ``"max_level"`` (none failed up to the largest level drawn)."""
    failures: tuple
    """``(V0, theta0, omega0, reason)`` of every sample that did not converge, lowest ``V0`` first."""
    slowest_time_s: float
    """The longest time a converged sample took to reach the converged level (s)."""


@dataclass(frozen=True)
class RegionOfAttractionEstimate:
    """Everything :func:`estimate_region_of_attraction` found (see :meth:`to_dict`)."""

    P: np.ndarray
    model_degree: int
    model_eigenvalues: np.ndarray
    sos: SosLevel
    rho_unsaturated: float
    saturation_binding: str
    rho_chart: float
    certified_level: float | None
    validation: dict
    sampled: SampledEstimate
    converged_level: float
    horizon_s: float
    time_s: float
    assumptions: tuple

    @property
    def level(self) -> float:
        """The reported estimate: the sampled level on the nonlinear loop."""
        return self.sampled.level

    @property
    def method(self) -> str:
        return "sos+sampled" if self.sos.status == "solved" else "sampled"

    def inner_ball_radius(self, level: float | None = None) -> float:
        """The radius of the largest ball ``|x| <= r`` inside ``{V <= level}`` (mixed rad and rad/s)."""
        level = self.level if level is None else level
        return math.sqrt(level / float(np.max(np.linalg.eigvalsh(self.P))))

    def semi_axes(self, level: float | None = None) -> dict:
        """Per-state extremes ``max |x_i|`` over ``{V <= level}``: ``sqrt(level (P^-1)_ii)``."""
        level = self.level if level is None else level
        d = np.diag(np.linalg.inv(self.P))
        return {name: math.sqrt(level * float(v)) for name, v in zip(STATE_NAMES, d)}

    def to_dict(self) -> dict:
        s = self.sampled
        cert = self.certified_level
        return {
            "method": self.method,
            "level": self.level,
            "level_meaning": "V(x0) below which every sampled initial state of the nonlinear loop converged "
                             "(a sampled estimate, not a certificate)",
            "state": list(STATE_NAMES),
            "lyapunov_candidate": "V = x' P x, A' P + P A = -I, A the linearised attitude-loop model",
            "P": self.P.tolist(),
            "model": {"kind": f"degree-{self.model_degree} Taylor polynomial of the attitude-loop closed loop",
                      "eigenvalues": _complex_list(self.model_eigenvalues)},
            "inner_ball_radius": self.inner_ball_radius(),
            "semi_axes": self.semi_axes(),
            "sos": {"status": self.sos.status, "rho_polynomial_model": self.sos.rho, "method": self.sos.method,
                    "solver": self.sos.solver, "time_s": self.sos.time_s, "reason": self.sos.reason},
            "rho_unsaturated": self.rho_unsaturated,
            "saturation_binding": self.saturation_binding,
            "rho_chart": self.rho_chart,
            "certified_level": cert,
            "certified_for": None if cert is None else
            "the polynomial model, inside the unsaturated set and the chart |theta| <= pi",
            "certified_inner_ball_radius": None if cert is None else self.inner_ball_radius(cert),
            "certified_semi_axes": None if cert is None else self.semi_axes(cert),
            "validation": self.validation,
            "sampled": {"samples": s.samples, "converged": s.converged, "max_level": s.max_level,
                        "level": s.level, "limited_by": s.limited_by, "slowest_time_s": s.slowest_time_s,
                        "failures": [{"V0": v, "theta0": list(t), "omega0": list(w), "reason": r}
                                     for v, t, w, r in s.failures]},
            "converged_when": f"V <= {self.converged_level:g} within {self.horizon_s:g} s",
            "time_s": self.time_s,
            "assumptions": list(self.assumptions),
        }


def _complex_list(values) -> list:
    return [[float(np.real(v)), float(np.imag(v))] for v in values]


ASSUMPTIONS = (
    "outer (position/velocity) loop open: attitude setpoint level at yaw 0, collective thrust held at the weight",
    "truth feedback (no estimator, no sensor noise); continuous law, no sample and hold",
    "the rotational dynamics do not depend on position or velocity (airborne: drag acts at the centre of mass)",
    "polynomial model: degree-2 Taylor expansion of theta' = J_r^-1(theta) omega and of the attitude law; "
    "motors instantaneous; no moment or rotor saturation; gyroscopic feed-forward cancels exactly",
    "the certified level is cut to the unsaturated set (first-order moment command) and to |theta| <= pi",
    "sampled estimate: the full nonlinear loop (motor law, moment limits, rotor clip, exact Log and J_l), "
    "rotors starting at the hover speed; convergence is judged on a finite horizon",
)


def _saturation_level(loop: HoverAttitudeLoop, P) -> tuple[float, str]:
    L = loop.moment_map()
    best, why = math.inf, ""
    for i, lim in enumerate(loop.rate_loop.moment_limit_n_m.tolist()):
        r = linear_bound_level(P, L[i], lim)
        if r < best:
            best, why = r, f"moment limit M_{'xyz'[i]} = {lim:g} N m"
    alloc = loop.allocation
    W = alloc.inverse
    f_h = W @ np.array([loop.thrust_n, 0.0, 0.0, 0.0])
    lo, hi = alloc.command_range
    ct, w_max = alloc.thrust_coefficient_n_s2_rad2, alloc.max_rotor_speed_rad_s
    for i in range(alloc.rotor_count):
        c = W[i, 1:] @ L
        for name, margin in (("upper", ct[i] * (hi * w_max[i]) ** 2 - f_h[i]),
                             ("lower", f_h[i] - ct[i] * (lo * w_max[i]) ** 2)):
            r = linear_bound_level(P, c, margin)
            if r < best:
                best, why = r, f"rotor {i + 1} thrust at its {name} command bound"
    return best, why


def estimate_region_of_attraction(loop: HoverAttitudeLoop, samples: int = 48, validation_samples: int = 12,
                                  sos: str | None = "fast", seed: int = 0, converged_level: float = 1e-4,
                                  horizon_s: float = 10.0, degree: int = 2) -> RegionOfAttractionEstimate:
    """The certificate (``sos`` ``"fast"``, ``"drake"`` or None) and the sampled estimate (module docstring).

    ``validation_samples`` states on the boundary of the certified level are simulated on the
    nonlinear loop (none when nothing was certified).
    """
    if sos not in _SOS_CHOICES:
        raise ValueError(f"sos must be one of {_SOS_CHOICES}, got {sos!r}")
    t0 = time.perf_counter()
    A = loop.linear_matrix()
    P = lyapunov_candidate(A)
    if sos is None:
        result = SosLevel("skipped", None, "none", None, 0.0, "not requested")
    elif sos == "drake":
        system, _ = loop.symbolic_system(degree)
        result = drake_region_of_attraction(system, P)
    else:
        from pydrake.symbolic import MakeVectorContinuousVariable

        x = MakeVectorContinuousVariable(6, "x")
        result = sos_level(x, loop.polynomial_dynamics(x, degree), P)
    rho_sat, binding = _saturation_level(loop, P)
    rho_chart = chart_level(P)
    certified = None if result.rho is None else min(result.rho, rho_sat, rho_chart)

    validation = {"samples": 0, "converged": 0, "level": certified}
    if certified is not None and validation_samples > 0:
        ok = 0
        for x0 in boundary_states(P, validation_samples, certified, seed + 1):
            ok += loop.simulate(x0[0:3], x0[3:6], P, converged_level, horizon_s)[0]
        validation = {"samples": int(validation_samples), "converged": int(ok), "level": certified,
                      "where": "on the boundary V = certified_level, nonlinear loop"}

    x0s, levels = sample_initial_states(P, samples, rho_chart, seed)
    failures, slowest, converged = [], 0.0, 0
    for x0, v0 in zip(x0s, levels):
        ok, t_end, v_end = loop.simulate(x0[0:3], x0[3:6], P, converged_level, horizon_s)
        if ok:
            converged += 1
            slowest = max(slowest, t_end)
        else:
            reason = (f"V = {v_end:.3g} at the {horizon_s:g} s horizon" if t_end >= horizon_s
                      else f"|omega| beyond the divergence bound at {t_end:.3g} s")
            failures.append((float(v0), tuple(x0[0:3].tolist()), tuple(x0[3:6].tolist()), reason))
    failures.sort(key=lambda f: f[0])
    level = failures[0][0] if failures else rho_chart
    sampled = SampledEstimate(level, rho_chart, int(samples), converged, "failure" if failures else "max_level",
                              tuple(failures), slowest)
    eig = np.linalg.eigvals(A)
    eig = eig[np.lexsort((-eig.imag, -eig.real))]
    return RegionOfAttractionEstimate(checks.readonly(P), degree, eig, result, rho_sat, binding, rho_chart,
                                      certified, validation, sampled, converged_level, horizon_s,
                                      time.perf_counter() - t0, ASSUMPTIONS)
