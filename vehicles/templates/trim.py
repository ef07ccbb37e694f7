"""Level-flight trim of a :class:`~vehicles.templates.fixed_wing.FixedWingPlant` and its linearisation.

:func:`trim_level_flight` finds the steady, wings-level, straight and level flight at a
given airspeed, gear off: the world velocity is ``(V, 0, 0)`` (due East), the attitude a
pure pitch, the body rates zero, aileron and rudder zero. The unknowns are the fuselage
pitch (equal to the body angle of attack in level flight), the elevator and the
throttle; the residual is the body-frame acceleration ``v_b'`` and angular acceleration
``omega'`` that the plant's own ``CalcTimeDerivatives`` returns (6 entries, of which the
symmetric flight leaves 3 non-trivial). The commands are bounded by their travel
(elevator in [-1, 1], throttle in [0, 1]), so an airspeed that needs more than full
travel leaves a residual and raises ``ValueError`` (cubs2.md §2.6: the CUBS2 elevator
saturates below about 3.91 m/s).

:func:`linearize_at_trim` applies Drake's ``Linearize`` (AutoDiffXd inside) at a trim
point and reduces the result to the longitudinal modes (phugoid, short period).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.primitives import Linearize
from scipy.optimize import least_squares

from geometry.checks import readonly
from systems import rigid_body as rb

from .fixed_wing import FixedWingPlant, wheel_heights

TRIM_TOLERANCE = 1e-9
"""Largest accepted Euclidean norm of the 6 body accelerations at a trim (m/s^2 and rad/s^2 mixed)."""

_PITCH_BOUND_RAD = 0.7
"""Search bound on the fuselage pitch (rad): inside the wind-axis switch at |alpha_body| = 45 deg."""


def _read_only(a) -> np.ndarray:
    return readonly(np.array(a, dtype=float))


@dataclass(frozen=True, eq=False)
class LevelTrim:
    """A level-flight trim point (immutable).

    ``state`` is the 13-entry rigid-body state, ``controls`` the 4 normalised commands
    ``[aileron, elevator, rudder, throttle]`` (see :data:`~vehicles.templates.fixed_wing.CONTROLS`).
    """

    airspeed_m_s: float
    """The requested airspeed |v_b| (m/s); the plant's ``air_data`` adds eps = 1e-6."""
    state: np.ndarray
    """Rigid-body state (13): position ``(0, 0, altitude)``, ``v_b = R^T (V, 0, 0)``, pure-pitch q, zero rates."""
    controls: np.ndarray
    """Normalised commands (4): ``[0, elevator, 0, throttle]``."""
    alpha_rad: float
    """Angle of attack incl. wing incidence (rad)."""
    pitch_rad: float
    """B321 pitch (rad), positive nose-down (cubs2.md §3); the fuselage pitch is ``-pitch_rad`` nose-up."""
    residual_norm: float
    """Euclidean norm of the body accelerations ``(v_b', omega')`` at the trim (m/s^2, rad/s^2)."""
    converged: bool
    """Whether ``residual_norm <= tolerance`` with the commands inside their travel."""

    @property
    def elevator(self) -> float:
        """Normalised elevator command."""
        return float(self.controls[1])

    @property
    def throttle(self) -> float:
        """Normalised throttle command."""
        return float(self.controls[3])

    @property
    def fuselage_pitch_up_rad(self) -> float:
        """Nose-up fuselage pitch (rad) = the body angle of attack in level flight."""
        return -self.pitch_rad


def _check_plant(plant) -> None:
    if not isinstance(plant, FixedWingPlant):
        raise ValueError(f"plant must be a float FixedWingPlant, got {type(plant).__name__}: {plant!r}")


def level_state(airspeed_m_s: float, fuselage_pitch_up_rad: float, altitude_m: float) -> np.ndarray:
    """The rigid-body state of level flight due East at ``airspeed_m_s`` with the nose ``fuselage_pitch_up_rad`` up."""
    args = (airspeed_m_s, fuselage_pitch_up_rad, altitude_m)
    try:
        ok = all(math.isfinite(float(a)) for a in args)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"level_state needs finite airspeed_m_s, fuselage_pitch_up_rad and altitude_m, got {args!r}")
    t = -fuselage_pitch_up_rad  # B321 pitch: a rotation about body y (left), positive nose-down
    c, s = math.cos(t), math.sin(t)
    q = (math.cos(0.5 * t), 0.0, math.sin(0.5 * t), 0.0)
    # v_b = R^T (V, 0, 0) with R = Ry(t).
    return rb.initial_state(position_world=(0.0, 0.0, altitude_m),
                            velocity_body=(airspeed_m_s * c, 0.0, airspeed_m_s * s), attitude=q)


def trim_level_flight(plant, airspeed_m_s, *, altitude_m: float = 10.0, tolerance: float = TRIM_TOLERANCE,
                      check: bool = True) -> LevelTrim:
    """Trim ``plant`` (a float FixedWingPlant) for level flight at ``airspeed_m_s``.

    Solves ``v_b' = 0`` and ``omega' = 0`` over (fuselage pitch, elevator, throttle) with
    ``scipy.optimize.least_squares`` (bounded: pitch within +-0.7 rad, elevator [-1, 1],
    throttle [0, 1]) at ``altitude_m``, where every wheel must be clear of the ground (gear off).
    With ``check`` (the default) a residual above ``tolerance`` raises ``ValueError`` that
    names the airspeed and the saturated command; ``check=False`` returns the best point with
    ``converged=False`` instead.
    """
    _check_plant(plant)
    if isinstance(airspeed_m_s, bool):
        raise ValueError(f"airspeed_m_s must be a real number > 0, got {airspeed_m_s!r}")
    try:
        V = float(airspeed_m_s)
    except (TypeError, ValueError):
        raise ValueError(f"airspeed_m_s must be a real number > 0 (m/s), got {airspeed_m_s!r}") from None
    if not (math.isfinite(V) and V > 0.0):
        raise ValueError(f"airspeed_m_s must be finite and > 0 (m/s), got {airspeed_m_s!r}")
    try:
        h = float(altitude_m)
        tol = float(tolerance)
    except (TypeError, ValueError):
        raise ValueError(f"altitude_m and tolerance must be real numbers, got {altitude_m!r}, {tolerance!r}") from None
    if not (math.isfinite(tol) and tol > 0.0):
        raise ValueError(f"tolerance must be finite and > 0, got {tolerance!r}")
    if not math.isfinite(h):
        raise ValueError(f"altitude_m must be finite, got {altitude_m!r}")

    params = plant.params
    context = plant.CreateDefaultContext()
    derivatives = plant.AllocateTimeDerivatives()

    def accelerations(z) -> np.ndarray:
        x = level_state(V, z[0], h)
        context.SetContinuousState(x)
        plant.controls_port.FixValue(context, np.array([0.0, z[1], 0.0, z[2]]))
        plant.CalcTimeDerivatives(context, derivatives)
        d = derivatives.CopyToVector()
        return np.concatenate([d[rb.VELOCITY], d[rb.ANGULAR_VELOCITY]])

    for pitch_probe in (-_PITCH_BOUND_RAD, _PITCH_BOUND_RAD):
        lowest = min(wheel_heights(level_state(V, pitch_probe, h), params))
        if params.has_gear and not lowest > 0.0:
            raise ValueError(
                f"altitude_m = {altitude_m!r} m puts a wheel on the ground at the trim search's pitch bound "
                f"(lowest wheel height {lowest:.3g} m); trim is gear-off: choose a higher altitude")

    result = least_squares(
        lambda z: accelerations(z)[[0, 2, 4]],  # v_x', v_z', omega_y'; the lateral entries vanish by symmetry
        x0=np.array([0.05, 0.3, 0.3]),
        bounds=([-_PITCH_BOUND_RAD, -1.0, 0.0], [_PITCH_BOUND_RAD, 1.0, 1.0]),
        method="trf", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=1000,
    )
    z = result.x
    residual = float(np.linalg.norm(accelerations(z)))
    converged = residual <= tol
    if check and not converged:
        saturated = []
        for name, value, (lo, hi) in (("elevator", z[1], (-1.0, 1.0)), ("throttle", z[2], (0.0, 1.0)),
                                      ("fuselage pitch (rad)", z[0], (-_PITCH_BOUND_RAD, _PITCH_BOUND_RAD))):
            if value <= lo + 5e-3 or value >= hi - 5e-3:  # at (or, stopped short, next to) the bound
                saturated.append(f"{name} at {value:+.3f}")
        why = f"saturated: {', '.join(saturated)}" if saturated else f"solver: {result.message}"
        raise ValueError(
            f"airspeed_m_s = {V:g} m/s cannot be trimmed in level flight ({why}; "
            f"residual {residual:.3g} > tolerance {tol:g})")
    state = level_state(V, z[0], h)
    return LevelTrim(
        airspeed_m_s=V,
        state=_read_only(state),
        controls=_read_only([0.0, z[1], 0.0, z[2]]),
        alpha_rad=float(z[0] + params.aerodynamics.wing_incidence_rad),
        pitch_rad=float(-z[0]),
        residual_norm=residual,
        converged=converged,
    )


@dataclass(frozen=True, eq=False)
class TrimLinearization:
    """Drake's linearisation at a trim point and its longitudinal reduction (immutable)."""

    system: object
    """The ``pydrake.systems.primitives.LinearSystem`` from ``Linearize`` (state in, ``state`` out)."""
    A: np.ndarray
    """d x'/d x (13 x 13) over the rigid-body state."""
    B: np.ndarray
    """d x'/d u (13 x 4) over the normalised controls."""
    longitudinal_A: np.ndarray
    """4 x 4 over ``(u, w, omega_y, theta_y)``: body x and z velocity, pitch rate, body-y rotation."""
    longitudinal_eigenvalues: np.ndarray
    """Eigenvalues of ``longitudinal_A`` (1/s), sorted by magnitude."""

    @property
    def phugoid(self) -> np.ndarray:
        """The two slow longitudinal eigenvalues (1/s)."""
        return self.longitudinal_eigenvalues[:2]

    @property
    def short_period(self) -> np.ndarray:
        """The two fast longitudinal eigenvalues (1/s)."""
        return self.longitudinal_eigenvalues[2:]


def _left_matrix(q) -> np.ndarray:
    """L(q) with q ⊗ p = L(q) p (Hamilton, [w, x, y, z])."""
    w, x, y, z = q
    return np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])


def linearize_at_trim(plant, trim: LevelTrim) -> TrimLinearization:
    """Linearise ``plant`` at ``trim`` with Drake's ``Linearize`` (input ``controls``, output ``state``).

    Drake's ``Linearize`` needs a context with only continuous state, but a plant with its gear
    carries the contact counters (discrete state), on which Drake aborts the process. Trim points
    are gear-off (every wheel above ground), so such a plant is linearised through its gear-free
    twin ``FixedWingPlant(params.replace(disable_ground=1.0))``, whose derivative is the same there.
    The trim point is not an equilibrium of the position (it flies on), so no equilibrium check is
    made. The longitudinal block maps the quaternion to a body rotation ``q0 ⊗ Exp(phi)``
    (``dq = 1/2 L(q0) [0, dphi]``, ``dphi = 2 [L(q0)^T dq]_xyz``) and keeps ``(u, w, omega_y, phi_y)``.
    """
    _check_plant(plant)
    if not isinstance(trim, LevelTrim):
        raise ValueError(f"trim must be a LevelTrim from trim_level_flight, got {type(trim).__name__}: {trim!r}")
    params = plant.params
    if params.has_gear:
        heights = wheel_heights(trim.state, params)
        if not min(heights) > 0.0:
            raise ValueError(f"trim state has a wheel on the ground (heights {heights}); linearize_at_trim is gear-off")
        plant = FixedWingPlant(params.replace(disable_ground=1.0), trim.state)
    context = plant.CreateDefaultContext()
    context.SetContinuousState(trim.state)
    plant.controls_port.FixValue(context, trim.controls)
    system = Linearize(plant, context, input_port_index=plant.controls_port.get_index(),
                       output_port_index=plant.state_port.get_index(), equilibrium_check_tolerance=math.inf)
    A, B = np.array(system.A()), np.array(system.B())

    L = _left_matrix(trim.state[rb.ATTITUDE])
    G = np.zeros((13, 12))
    T = np.zeros((12, 13))
    for rows, cols in ((slice(0, 3), slice(0, 3)), (slice(3, 6), slice(3, 6))):
        G[rows, cols] = np.eye(3)
        T[cols, rows] = np.eye(3)
    G[6:10, 6:9] = 0.5 * L[:, 1:]
    T[6:9, 6:10] = 2.0 * L.T[1:, :]
    G[10:13, 9:12] = np.eye(3)
    T[9:12, 10:13] = np.eye(3)
    A12 = T @ A @ G
    index = [3, 5, 10, 7]  # u, w, omega_y, phi_y in the 12 tangent coordinates
    A_lon = A12[np.ix_(index, index)]
    eig = np.linalg.eigvals(A_lon)
    eig = eig[np.argsort(np.abs(eig), kind="stable")]
    return TrimLinearization(system=system, A=_read_only(A), B=_read_only(B), longitudinal_A=_read_only(A_lon),
                             longitudinal_eigenvalues=eig)
