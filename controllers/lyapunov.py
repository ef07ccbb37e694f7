"""Quadratic Lyapunov functions: the candidate, sublevel sets, SOS region-of-attraction levels, samples on ellipsoids.

Generic tools for ``V = x' P x`` about a fixed point at the origin (the caller's coordinates):

* :func:`lyapunov_candidate`: ``A' P + P A = -I`` (Drake's ``RealContinuousLyapunovEquation``),
  as Drake's ``RegionOfAttraction`` chooses its candidate.
* :func:`linear_bound_level`: the largest level on which a linear function stays within a bound.
* :func:`sos_level`: Drake's ``RegionOfAttraction`` programme (maximise ``rho`` subject to
  ``(V - rho) (x'x)^m - lambda(x) V'`` SOS) for polynomial dynamics ``x' = f(x)``, with the
  multiplier degree ``deg lambda`` chosen by the caller; :func:`drake_region_of_attraction`
  calls ``pydrake.systems.analysis.RegionOfAttraction`` itself. Both return a :class:`SosLevel`.
* :func:`sample_initial_states` and :func:`boundary_states`: states drawn inside and on
  ``{V <= level}``, directions uniform in the coordinates where ``V = |z|^2``.

:mod:`controllers.region_of_attraction` applies them to the multirotor hover attitude loop.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from geometry import checks

__all__ = [
    "SosLevel",
    "boundary_states",
    "drake_region_of_attraction",
    "linear_bound_level",
    "lyapunov_candidate",
    "sample_initial_states",
    "sos_level",
]


def _quadratic(x, P):
    """``x' P x`` in Python arithmetic (numpy's object ufuncs raise spurious floating-point flags on symbolics)."""
    n = len(x)
    return sum(float(P[i][j]) * x[i] * x[j] for i in range(n) for j in range(n))

# --- Lyapunov candidate and levels ----------------------------------------------------------


def lyapunov_candidate(A) -> np.ndarray:
    """``P`` with ``A' P + P A = -I`` (Drake's ``RealContinuousLyapunovEquation``); ValueError unless A is Hurwitz."""
    from pydrake.math import RealContinuousLyapunovEquation

    A = checks.finite_array("A", A)
    eig = np.linalg.eigvals(A)
    if not np.all(eig.real < 0.0):
        raise ValueError(f"A must be Hurwitz for a quadratic Lyapunov candidate, eigenvalues {eig.tolist()}")
    P = RealContinuousLyapunovEquation(A, np.eye(A.shape[0]))
    return 0.5 * (P + P.T)


def linear_bound_level(P, c, bound: float) -> float:
    """The largest ``rho`` with ``|c' x| <= bound`` on ``{x' P x <= rho}``: ``bound^2 / (c' P^-1 c)``."""
    c = np.asarray(c, dtype=float)
    g = float(c @ np.linalg.solve(P, c))
    return math.inf if g <= 0.0 else float(bound) ** 2 / g


@dataclass(frozen=True)
class SosLevel:
    """The SOS programme's outcome."""

    status: str
    """``"solved"``, ``"failed"`` (with ``reason``) or ``"skipped"``."""
    rho: float | None
    """The certified level of ``V`` (for the polynomial dynamics given), or None."""
    method: str
    """What was solved (formulation, multiplier degree)."""
    solver: str | None
    time_s: float
    reason: str = ""


def sos_level(x, f, P, multiplier_degree: int = 2) -> SosLevel:
    """Drake's ``RegionOfAttraction`` programme for ``V = x' P x`` and ``x' = f(x)`` with ``deg lambda`` given.

    maximise ``rho`` s.t. ``(V - rho) (x'x)^m - lambda V'`` is SOS, ``m = floor((deg lambda +
    deg V' - 2) / 2)``; Drake's ``MathematicalProgram`` and ``Solve`` (its best available solver).
    """
    from pydrake.solvers import MathematicalProgram, Solve
    from pydrake.symbolic import Polynomial, Variables

    t0 = time.perf_counter()
    method = f"FixedLyapunovConvex (Drake's RegionOfAttraction programme), deg lambda = {multiplier_degree}"
    prog = MathematicalProgram()
    prog.AddIndeterminates(x)
    V = Polynomial(_quadratic(x, np.asarray(P)))
    grad = V.ToExpression().Jacobian(x)
    Vdot = Polynomial(sum(grad[i] * f[i] for i in range(len(f))))
    lam = prog.NewFreePolynomial(Variables(x), multiplier_degree)
    rho = prog.NewContinuousVariables(1, "rho")[0]
    m = (multiplier_degree + Vdot.TotalDegree() - V.TotalDegree()) // 2
    xx = sum(v * v for v in x)
    prog.AddSosConstraint(((V - Polynomial(rho)) * Polynomial(xx ** m) - lam * Vdot).ToExpression())
    prog.AddCost(-rho)
    try:
        result = Solve(prog)
    except (RuntimeError, ValueError) as err:  # no SDP solver, or the solver raised
        return SosLevel("failed", None, method, None, time.perf_counter() - t0, str(err).splitlines()[0])
    solver = result.get_solver_id().name()
    elapsed = time.perf_counter() - t0
    if not result.is_success():
        return SosLevel("failed", None, method, solver, elapsed, f"solver result {result.get_solution_result()}")
    value = float(result.GetSolution(rho))
    if not value > 0.0:
        return SosLevel("failed", None, method, solver, elapsed, f"rho = {value:.3g} <= 0")
    return SosLevel("solved", value, method, solver, elapsed)


def drake_region_of_attraction(system, P) -> SosLevel:
    """``pydrake.systems.analysis.RegionOfAttraction`` on a system at its default state, candidate ``V = x' P x``.

    ``system`` must be convertible to ``Expression`` (e.g. a ``SymbolicVectorSystem``) with
    its fixed point as the default state. Drake returns ``V / rho``; ``rho`` is read back from
    the Hessian at the fixed point.
    """
    from pydrake.symbolic import Evaluate, Jacobian, MakeVectorContinuousVariable
    from pydrake.systems.analysis import RegionOfAttraction, RegionOfAttractionOptions

    t0 = time.perf_counter()
    method = "pydrake.systems.analysis.RegionOfAttraction (deg lambda = deg V')"
    context = system.CreateDefaultContext()
    x0 = context.get_continuous_state_vector().CopyToVector()
    P = np.asarray(P, dtype=float)
    x = MakeVectorContinuousVariable(x0.size, "v")
    options = RegionOfAttractionOptions()
    options.lyapunov_candidate = _quadratic([x[i] - float(x0[i]) for i in range(x0.size)], P)
    options.state_variables = x
    try:
        V = RegionOfAttraction(system, context, options)
    except (RuntimeError, ValueError) as err:
        return SosLevel("failed", None, method, None, time.perf_counter() - t0, str(err).splitlines()[0])
    H = 0.5 * Evaluate(Jacobian(V.Jacobian(x), x), {v: float(x0[i]) for i, v in enumerate(x)})
    rho = float(np.max(np.abs(P)) / np.max(np.abs(H)))
    return SosLevel("solved", rho, method, "Drake's choice", time.perf_counter() - t0)


# --- sampling -------------------------------------------------------------------------------


def sample_initial_states(P, count: int, max_level: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``(x0, V0)``: ``count`` states with ``V0 = x0' P x0`` uniform in ``(0, max_level]``, directions uniform in ``z``.

    ``z = L' x`` with ``P = L L'`` (so ``V = |z|^2``); a fixed ``seed`` makes the draw reproducible.
    """
    count = int(count)
    if count < 1:
        raise ValueError(f"count must be >= 1, got {count}")
    rng = np.random.default_rng(seed)
    L = np.linalg.cholesky(P)
    d = rng.standard_normal((count, P.shape[0]))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    levels = max_level * (1.0 - rng.random(count))  # (0, max_level]
    z = d * np.sqrt(levels)[:, None]
    x = np.linalg.solve(L.T, z.T).T
    return x, levels


def boundary_states(P, count: int, level: float, seed: int = 1) -> np.ndarray:
    """``count`` states on ``{x' P x = level}``, directions uniform in ``z`` (see :func:`sample_initial_states`)."""
    rng = np.random.default_rng(seed)
    L = np.linalg.cholesky(P)
    d = rng.standard_normal((int(count), P.shape[0]))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.linalg.solve(L.T, (d * math.sqrt(level)).T).T
