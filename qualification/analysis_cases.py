"""The vehicle cases of ``flight-diagrams analyze``: the RDD2 hover and the CUBS2 level-flight trim.

Each case returns ``(summary, series)``: the summary (schema :data:`SCHEMA`, written by
:mod:`qualification.analyze`) and the pole sets of the pole map. The LTI tools (modes, ranks,
LQR, gain comparison) are :mod:`controllers.lti`'s.

What is linearised (every matrix comes from Drake's ``Linearize``, reduced to tangent coordinates):

``rdd2-hover``
    *Plant*: :func:`vehicles.templates.quadrotor.linearize_hover` (airborne, rotors at the hover
    speed, hover command fixed), reduced with :func:`controllers.analysis.tangent_reduction` to
    ``[p, v_b, theta, omega, rotor speeds]`` (16; the quaternion-norm mode ``-2 k_q`` drops
    out). Inputs: the 4 normalised rotor commands. *Closed loop*: the continuous-time equivalent of
    the RDD2 cascade with truth feedback (:func:`vehicles.rdd2.controller.linearize_hover`, 19
    states with the position integral), checked against the sampled-data loop
    (:func:`controllers.analysis.sampled_hover_eigenvalues`: 1 ms rate tick, 5 ms guidance tick).
    The shipped law's full-state gain ``K`` (``du = K dx``) is read off the closed loop's
    rotor rows: ``K = B_r^-1 (A_cl - A_aug)_r`` (the rotor rows are the only ones the law
    enters; the other rows must agree with the plant, which is checked).
    *LQR*: Drake's ``LinearQuadraticRegulator`` on the plant augmented with the shipped integral
    rows (``I' = zeta_p``), Bryson weights (stated in the summary); it feeds back every state,
    rotor speeds included, which the shipped law does not measure.
    *Region of attraction* of the hover attitude loop: :mod:`controllers.region_of_attraction`.

``cubs2-trim``
    *Plant*: the gear-free CUBS2 trimmed in level flight (:func:`vehicles.templates.trim.trim_level_flight`)
    and linearised (:func:`vehicles.templates.trim.linearize_at_trim`), reduced to
    ``[p, v_b, theta_w, omega]`` (12) with a *world-frame* attitude perturbation
    ``q = Exp(theta_w) ⊗ q0``: the dynamics do not depend on position or on a rotation about
    world z, so those four states are neutral (zero eigenvalues, not fed back) and the
    *regulated* subsystem is ``[v_b, theta_w.x, theta_w.y, omega]`` (8). Inputs
    ``[aileron, elevator, rudder, throttle]``. *Closed loop*: the plant with the continuous-time
    equivalent of :class:`vehicles.cubs2.surrogate.OnboardStabilizerSurrogate` (the law
    :func:`~vehicles.cubs2.surrogate.surrogate_law` evaluated continuously, no 5 ms hold), the
    sticks held at the values that reproduce the trim controls (the 50 Hz outer loop is open).
    The surrogate is float-only (Drake's ``Linearize`` cannot take it), so its Jacobian is a
    central difference (step 1e-6) with no clip active at trim (checked). *LQR*: the regulated
    subsystem, the three surfaces (throttle held, as the surrogate holds it), Bryson weights.
    The surrogate is a simulation fixture standing in for the unavailable onboard stabilizer,
    not flight code.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import brentq

from controllers import lti
from controllers import region_of_attraction as roa
from controllers.analysis import sampled_hover_eigenvalues, tangent_reduction
from geometry import quaternion as quat
from vehicles.cubs2 import params as cubs2
from vehicles.cubs2.surrogate import SurrogateParameters, surrogate_law, vehicle_signals
from vehicles.rdd2 import controller, gains
from vehicles.rdd2.params import RDD2
from vehicles.templates import quadrotor as qt
from vehicles.templates import trim as tr
from vehicles.templates.fixed_wing import FixedWingPlant

__all__ = [
    "DEFAULT_AIRSPEED_M_S",
    "DEFAULT_ROA_SAMPLES",
    "SCHEMA",
    "cubs2_trim",
    "rdd2_attitude_loop",
    "rdd2_hover",
]

SCHEMA = "flight-diagrams-analysis-v1"
DEFAULT_AIRSPEED_M_S = 5.0
"""The CUBS2 trim airspeed (m/s): inside the surrogate loop's closed-loop cruise band 4.8-5.5 m/s (cubs2.md §2.6)."""
DEFAULT_ROA_SAMPLES = 48

def _lqr_record(design_model: str, weights, K_lqr, A_lqr, K_shipped, shipped_source: dict, groups: dict, names,
                eig_shipped, slowest_shipped) -> dict:
    """The summary's ``lqr`` record: the design (``weights = (Q, Q text, R, R text)``) against the shipped gain.

    ``A_lqr`` is the design model closed by ``K_lqr``; ``eig_shipped`` and ``slowest_shipped`` the
    shipped closed loop's eigenvalues and its slowest one; ``shipped_source`` says where
    ``K_shipped`` came from (keys placed after ``shipped_gain``).
    """
    Q, q_text, R, r_text = weights
    eig_lqr = lti.eigenvalues(A_lqr)
    return {
        "design_model": design_model,
        "Q": {"diagonal": np.diag(Q).tolist(), "bryson": q_text},
        "R": {"diagonal": np.diag(R).tolist(), "bryson": r_text},
        "convention": "du = K dx (Drake's LinearQuadraticRegulator returns -K)",
        "gain": K_lqr.tolist(),
        "shipped_gain": K_shipped.tolist(),
        **shipped_source,
        "comparison": lti.gain_comparison(K_lqr, K_shipped, groups),
        "closed_loop_eigenvalues_lqr": lti.modes(A_lqr, names),
        "closed_loop_eigenvalues_shipped": [lti.mode(e) for e in eig_shipped],
        "slowest_lqr": lti.mode(lti.slowest(eig_lqr)),
        "slowest_shipped": lti.mode(slowest_shipped),
        "stable_lqr": bool(np.all(eig_lqr.real < 0.0)),
    }


# --- rdd2-hover -----------------------------------------------------------------------------


_RDD2_GROUPS = {"position": range(0, 3), "velocity": range(3, 6), "attitude": range(6, 9),
                "body_rate": range(9, 12), "rotor_speed": range(12, 16), "integral": range(16, 19)}


def rdd2_attitude_loop() -> roa.HoverAttitudeLoop:
    """The RDD2 hover attitude loop (:class:`controllers.region_of_attraction.HoverAttitudeLoop`): the shipped
    gains, the plant's :func:`~vehicles.templates.quadrotor.time_derivative`, hovering at 1000 m (airborne)."""
    return roa.HoverAttitudeLoop(RDD2, gains.log_linear(RDD2), gains.rate_loop(RDD2), gains.allocation(RDD2),
                                 dynamics=lambda x, u: qt.time_derivative(x, u, RDD2),
                                 hover_state=qt.hover_state(RDD2, (0.0, 0.0, 1000.0)))


def rdd2_hover(roa_samples: int = DEFAULT_ROA_SAMPLES, roa_sos: str | None = "fast") -> tuple[dict, dict]:
    """``(summary, series)``: the rdd2-hover analysis (module docstring); ``series`` the pole sets for the map."""
    timings = {}
    t = time.perf_counter()
    position = (0.0, 0.0, 10.0)
    x_h = qt.hover_state(RDD2, position)
    n = RDD2.rotor_count
    plant = qt.linearize_hover(RDD2, position)
    Tm = tangent_reduction(x_h[6:10], n, extra=0)
    A, B, invariance = lti.restrict(Tm, plant.A(), plant.B())
    timings["plant_linearisation_s"] = time.perf_counter() - t

    t = time.perf_counter()
    closed = controller.linearize_hover(position_world=position)
    names = list(closed.state_names)
    plant_names = names[:12 + n]
    sampled = sampled_hover_eigenvalues(qt.QuadrotorPlant(RDD2, contact_events=False), x_h, RDD2.weight_n,
                                        gains.log_linear(RDD2), gains.rate_loop(RDD2), gains.allocation(RDD2))
    timings["closed_loop_linearisation_s"] = time.perf_counter() - t

    t = time.perf_counter()
    nx, na = 12 + n, 12 + n + 3
    A_aug = np.zeros((na, na))
    A_aug[:nx, :nx] = A
    A_aug[nx:, :] = closed.A[nx:, :]  # the shipped integral I' = zeta_p (controller structure, kept for the LQR)
    B_aug = np.zeros((na, n))
    B_aug[:nx] = B
    rotor = slice(12, 12 + n)
    K_shipped = np.linalg.solve(B[rotor], closed.A[rotor] - A_aug[rotor])
    extraction_residual = float(np.max(np.abs(A_aug + B_aug @ K_shipped - closed.A)))
    Q, q_text = lti.bryson([("position", 3, 1.0), ("velocity", 3, 1.0), ("attitude", 3, 0.2), ("body_rate", 3, 1.0),
                         ("rotor_speed", n, None), ("integral", 3, 10.0)])
    R, r_text = lti.bryson([("rotor_command", n, 0.1)])
    K_lqr = lti.lqr(A_aug, B_aug, Q, R)
    A_lqr = A_aug + B_aug @ K_lqr
    timings["lqr_s"] = time.perf_counter() - t

    t = time.perf_counter()
    E = np.eye(nx)
    sel = {name: E[i] for i, name in enumerate(plant_names)}
    C_state = plant.C() @ Tm  # the plant's `state` port (13) in tangent coordinates
    ctrb = lti.controllability(A, B, {"rotor_command (all 4)": range(n), "rotors 2-4 (rotor 1 out)": range(1, n),
                                      "collective only (every rotor the same command)": B @ np.ones((n, 1))})
    outputs = {
        "state port (p, v_b, q, omega; 13)": C_state,
        "position (3)": [sel["p.x"], sel["p.y"], sel["p.z"]],
        "position + yaw (4)": [sel["p.x"], sel["p.y"], sel["p.z"], sel["theta.z"]],
        "attitude + body rate (6)": [sel[k] for k in ("theta.x", "theta.y", "theta.z", "omega.x", "omega.y",
                                                      "omega.z")],
        "body rate (3)": [sel["omega.x"], sel["omega.y"], sel["omega.z"]],
    }
    obsv = lti.observability(A, outputs)
    timings["ranks_s"] = time.perf_counter() - t

    t = time.perf_counter()
    region = roa.estimate_region_of_attraction(rdd2_attitude_loop(), samples=roa_samples, sos=roa_sos)
    timings["region_of_attraction_s"] = time.perf_counter() - t

    eig_closed = lti.eigenvalues(closed.A)
    eig_lqr = lti.eigenvalues(A_lqr)
    sampled_stable = bool(np.all(sampled.real < 0.0))
    stable = bool(closed.is_stable and sampled_stable)
    summary = {
        "schema": SCHEMA,
        "case": "rdd2-hover",
        "title": "RDD2 hover: poles of the plant, the shipped loop and the LQR design",
        "operating_point": {
            "description": "RDD2 level hover at rest, position (0, 0, 10) m, yaw 0, rotors at the hover speed",
            "hover_rotor_speed_rad_s": RDD2.hover_rotor_speed_rad_s, "hover_command": RDD2.hover_command,
            "weight_n": RDD2.weight_n, "equilibrium_integral_m_s": closed.equilibrium_integral.tolist()},
        "plant": {
            "what": "QuadrotorPlant(RDD2, contact_events=False) linearised by Drake at hover, reduced to tangent "
                    "coordinates (the quaternion-norm mode -2 k_q drops out)",
            "state_names": plant_names, "input_names": [f"rotor_command.{i + 1}" for i in range(n)],
            "tangent_invariance_residual": invariance,
            "eigenvalues": lti.modes(A, plant_names),
            "controllability": ctrb,
            "observability": obsv,
        },
        "closed_loop": {
            "what": "plant + continuous-time equivalent of the RDD2 cascade (log-linear law with the shipped LQR "
                    "gain, rate loop, allocation), truth feedback, linearised by Drake at hover",
            "state_names": names,
            "eigenvalues": lti.modes(closed.A, names),
            "slowest": lti.mode(closed.slowest),
            "stable": bool(closed.is_stable),
            "tangent_invariance_residual": closed.invariance_residual,
            "sampled_data_check": {
                "what": "the sampled loop (zero-order hold on the 1 ms rate tick, integral stepped every 5 ms guidance "
                        "tick); eigenvalues as continuous-time equivalents log(mu) / T_g",
                "slowest": [lti.mode(e) for e in sampled[:4]], "stable": sampled_stable},
        },
        "lqr": {
            **_lqr_record(
                "the 16-state plant augmented with the shipped integral rows (I' = zeta_p), 19 states, the 4 rotor "
                "commands", (Q, q_text, R, r_text), K_lqr, A_lqr, K_shipped,
                {"shipped_gain_source": "read off the closed loop's rotor rows, K = B_r^-1 (A_cl - A_aug)_r",
                 "shipped_gain_extraction_residual": extraction_residual},
                _RDD2_GROUPS, names, eig_closed, closed.slowest),
            "note": "the LQR feeds back the rotor speeds, which the shipped law does not measure (its rotor-speed "
                    "columns are zero)",
        },
        "region_of_attraction": region.to_dict(),
        "stable": stable,
        "timings_s": timings,
        "assumptions": [
            "continuous-time equivalent of the sampled cascade (no sample and hold); the sampled loop is checked",
            "truth feedback: no estimator, no sensor noise, no delays",
            "airborne: no gear contact; the plant linearised with contact_events=False",
            "design gravity 9.8 m/s^2 in the law vs 9.80665 in the plant: the integral holds the difference",
        ],
    }
    series = {"open-loop plant": lti.eigenvalues(A), "shipped closed loop": eig_closed, "LQR closed loop": eig_lqr}
    return summary, series


# --- cubs2-trim -----------------------------------------------------------------------------

_CUBS2_NAMES = ["p.x", "p.y", "p.z", "v_b.x", "v_b.y", "v_b.z", "theta_w.x", "theta_w.y", "theta_w.z",
                "omega.x", "omega.y", "omega.z"]
_REGULATED = [3, 4, 5, 6, 7, 9, 10, 11]
_NEUTRAL = [0, 1, 2, 8]
_CONTROL_NAMES = ["aileron", "elevator", "rudder", "throttle"]


def _right_product_matrix(q) -> np.ndarray:
    """``M(q)`` with ``p ⊗ q = M(q) p`` (Hamilton, [w, x, y, z])."""
    w, x, y, z = q
    return np.array([[w, -x, -y, -z], [x, w, z, -y], [y, -z, w, x], [z, y, -x, w]])


def _world_tangent(q0) -> np.ndarray:
    """``G`` (13 x 12): full-state perturbation of ``[p, v_b, theta_w, omega]``, ``dq = 1/2 [0, dtheta_w] ⊗ q0``."""
    G = np.zeros((13, 12))
    G[0:6, 0:6] = np.eye(6)
    G[6:10, 6:9] = 0.5 * _right_product_matrix(q0)[:, 1:]
    G[10:13, 9:12] = np.eye(3)
    return G


def _surrogate_at_trim(trim, params):
    """The held sticks that reproduce the trim controls, the surrogate's Jacobian (4 x 12) and its checks."""
    x0 = np.array(trim.state)
    gyro, up, airspeed = vehicle_signals(x0)
    throttle = float(trim.controls[3])

    def law(state, sticks):
        g, u, v = vehicle_signals(state)
        return surrogate_law(params, sticks, 1.0, g, u, v)

    def elevator_error(s):
        return law(x0, (0.0, s, 0.0, throttle)).controls[1] - float(trim.controls[1])

    if elevator_error(-1.0) * elevator_error(1.0) > 0.0:
        raise ValueError(f"the surrogate cannot hold the trim elevator {trim.controls[1]:.4g} with any pitch stick "
                         f"at {trim.airspeed_m_s:g} m/s")
    sticks = (0.0, float(brentq(elevator_error, -1.0, 1.0, xtol=1e-15, rtol=1e-15)), 0.0, throttle)
    out = law(x0, sticks)
    mismatch = float(np.max(np.abs(np.array(out.controls) - np.array(trim.controls))))

    def perturbed(d):
        s = x0.copy()
        s[0:6] += d[0:6]
        s[6:10] = quat.product(quat.exp(d[6:9]), x0[6:10])
        s[10:13] += d[9:12]
        return np.array(law(s, sticks).controls)

    h = 1e-6
    K = np.zeros((4, 12))
    one_sided = 0.0
    base = np.array(out.controls)
    for j in range(12):
        d = np.zeros(12)
        d[j] = h
        plus, minus = perturbed(d), perturbed(-d)
        K[:, j] = (plus - minus) / (2.0 * h)
        one_sided = max(one_sided, float(np.max(np.abs((plus - base) / h - K[:, j]))))
    p = params
    limits_clear = bool(np.all(np.abs(out.controls[0:3]) < 1.0)
                        and abs(out.rate_setpoint[0]) < p.max_roll_rate_rad_s
                        and abs(out.rate_setpoint[1]) < p.max_pitch_rate_rad_s
                        and abs(out.pitch_setpoint) < p.max_pitch_setpoint_rad
                        and airspeed > p.protection_speed_high_m_s)
    checks_ = {"controls_mismatch": mismatch, "no_clip_active": limits_clear,
               "one_sided_vs_central_max": one_sided, "step": h}
    return sticks, K, checks_


def cubs2_trim(airspeed_m_s: float = DEFAULT_AIRSPEED_M_S) -> tuple[dict, dict]:
    """``(summary, series)``: the cubs2-trim analysis (module docstring)."""
    timings = {}
    t = time.perf_counter()
    plant = FixedWingPlant(cubs2.parameters(disable_ground=1.0))
    trim = tr.trim_level_flight(plant, airspeed_m_s)
    lin = tr.linearize_at_trim(plant, trim)
    timings["trim_s"] = time.perf_counter() - t

    t = time.perf_counter()
    G = _world_tangent(trim.state[6:10])
    A, B, invariance = lti.restrict(G, lin.A, lin.B)
    neutral_coupling = float(np.max(np.abs(A[np.ix_(_REGULATED, _NEUTRAL)])))
    surrogate = SurrogateParameters()
    sticks, K_full, jac_checks = _surrogate_at_trim(trim, surrogate)
    A_cl = A + B @ K_full
    timings["closed_loop_linearisation_s"] = time.perf_counter() - t

    t = time.perf_counter()
    reg_names = [_CUBS2_NAMES[i] for i in _REGULATED]
    Ar, Br = A[np.ix_(_REGULATED, _REGULATED)], B[_REGULATED][:, 0:3]
    K_shipped = K_full[0:3][:, _REGULATED]
    Q, q_text = lti.bryson([("v_b", 3, 1.0), ("tilt theta_w.x, theta_w.y", 2, 0.1), ("omega", 3, 1.0)])
    R, r_text = lti.bryson([("aileron, elevator, rudder", 3, 0.3)])
    K_lqr = lti.lqr(Ar, Br, Q, R)
    A_lqr = Ar + Br @ K_lqr
    A_ship = A_cl[np.ix_(_REGULATED, _REGULATED)]
    timings["lqr_s"] = time.perf_counter() - t

    t = time.perf_counter()
    E = np.eye(12)
    ctrb = lti.controllability(A, B, {"all four controls": range(4), "elevator + throttle": (1, 3),
                                      "aileron + rudder": (0, 2), "aileron": (0,), "rudder": (2,)})
    obsv = lti.observability(A, {
        "mocap pose: position + attitude (6)": E[[0, 1, 2, 6, 7, 8]],
        "position (3)": E[[0, 1, 2]],
        "attitude + body rate (6)": E[[6, 7, 8, 9, 10, 11]],
        "body rate (3)": E[[9, 10, 11]],
    })
    timings["ranks_s"] = time.perf_counter() - t

    eig_reg_open = lti.eigenvalues(Ar)
    eig_ship = lti.eigenvalues(A_ship)
    eig_lqr = lti.eigenvalues(A_lqr)
    stable = bool(np.all(eig_ship.real < 0.0))
    longitudinal = {"phugoid": [lti.mode(e) for e in lin.phugoid],
                    "short_period": [lti.mode(e) for e in lin.short_period],
                    "source": "vehicles.templates.trim.linearize_at_trim (4 x 4 over u, w, omega_y, theta_y)"}
    summary = {
        "schema": SCHEMA,
        "case": "cubs2-trim",
        "title": f"CUBS2 trim at {airspeed_m_s:g} m/s: poles of the regulated plant, the surrogate loop and the LQR design",
        "operating_point": {
            "description": f"CUBS2 (gear off) in level flight at {trim.airspeed_m_s:g} m/s, 10 m, due East",
            "airspeed_m_s": trim.airspeed_m_s, "alpha_rad": trim.alpha_rad,
            "fuselage_pitch_up_rad": trim.fuselage_pitch_up_rad, "controls": dict(zip(_CONTROL_NAMES,
                                                                                       trim.controls.tolist())),
            "trim_residual": trim.residual_norm},
        "plant": {
            "what": "FixedWingPlant(CUBS2, disable_ground=1) linearised by Drake at the trim, reduced to tangent "
                    "coordinates with a world-frame attitude perturbation q = Exp(theta_w) ⊗ q0",
            "state_names": _CUBS2_NAMES, "input_names": _CONTROL_NAMES,
            "tangent_invariance_residual": invariance,
            "neutral_states": [_CUBS2_NAMES[i] for i in _NEUTRAL],
            "neutral_coupling_into_regulated": neutral_coupling,
            "eigenvalues": lti.modes(A, _CUBS2_NAMES),
            "regulated_eigenvalues": lti.modes(Ar, reg_names),
            "longitudinal": longitudinal,
            "controllability": ctrb,
            "observability": obsv,
        },
        "closed_loop": {
            "what": "plant + continuous-time equivalent of the onboard-stabilizer surrogate (a simulation fixture), "
                    "sticks held at their trim values, outer loop open; the surrogate's Jacobian by central "
                    "differences (it is float-only)",
            "held_sticks": dict(zip(("roll", "pitch", "yaw", "throttle"), sticks)),
            "surrogate_jacobian": K_full.tolist(),
            "surrogate_jacobian_checks": jac_checks,
            "state_names": reg_names,
            "eigenvalues": lti.modes(A_ship, reg_names),
            "neutral_eigenvalues": [lti.mode(e) for e in lti.eigenvalues(A_cl[np.ix_(_NEUTRAL, _NEUTRAL)])],
            "slowest": lti.mode(lti.slowest(eig_ship)),
            "stable": stable,
            "stability_scope": "the regulated subsystem; position and heading are neutral (not fed back by the "
                               "inner loop, zero eigenvalues)",
        },
        "lqr": _lqr_record(
            "the regulated 8-state subsystem, inputs aileron, elevator, rudder (throttle held)",
            (Q, q_text, R, r_text), K_lqr, A_lqr, K_shipped,
            {"shipped_gain_source": "the surrogate's Jacobian, surface rows, regulated columns"},
            {"v_b": range(0, 3), "tilt": range(3, 5), "body_rate": range(5, 8)}, reg_names, eig_ship,
            lti.slowest(eig_ship)),
        "stable": stable,
        "timings_s": timings,
        "assumptions": [
            "gear off (every wheel clear of the ground); no wind; constant air density",
            "the onboard stabilizer is the simulation surrogate (proportional only), evaluated continuously (no 5 ms "
            "hold); the 50 Hz outer loop (TECS, heading PID, estimator) is open, its sticks held",
            "the trim is the plant's level-flight trim at the stated airspeed, not the closed-loop cruise equilibrium",
        ],
    }
    series = {"open-loop plant": eig_reg_open, "shipped closed loop": eig_ship, "LQR closed loop": eig_lqr}
    return summary, series
