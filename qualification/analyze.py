"""Linear analysis of the shipped loops: ``flight-diagrams analyze rdd2-hover|cubs2-trim``.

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

Outputs (``--out``, default ``artifacts/analysis/<case>/``): ``summary.json`` (schema
``flight-diagrams-analysis-v1``), ``poles.png`` and ``summary.md``. Exit codes: 0, 1 when the
shipped closed loop is unstable, 2 on usage errors (from the CLI).

Numerics. Ranks are those of the Kalman matrices ``[B AB ... A^(n-1) B]`` and ``[C; CA; ...]``
built by Drake (``ControllabilityMatrix``, ``ObservabilityMatrix``) from ``A / a`` and ``B / b``
(``a`` the spectral radius, ``b`` the largest entry; the rank is unchanged and the powers stay
representable), decided by numpy's default SVD tolerance. The singular-value gap and a
Kalman decomposition (which modes are uncontrollable or unobservable) are reported with each rank.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from . import artifacts

__all__ = [
    "CASES",
    "SCHEMA",
    "controllability",
    "cubs2_trim",
    "gain_comparison",
    "kalman_rank",
    "mode",
    "modes",
    "observability",
    "rdd2_hover",
    "run",
]

CASES = ("rdd2-hover", "cubs2-trim")
SCHEMA = "flight-diagrams-analysis-v1"
JSON_NAME, PNG_NAME, MARKDOWN_NAME = "summary.json", "poles.png", "summary.md"
DEFAULT_AIRSPEED_M_S = 5.0
"""The CUBS2 trim airspeed (m/s): inside the surrogate loop's closed-loop cruise band 4.8-5.5 m/s (cubs2.md §2.6)."""
DEFAULT_ROA_SAMPLES = 48

# --- modes ----------------------------------------------------------------------------------


def mode(eigenvalue) -> dict:
    """Real and imaginary part, natural frequency ``|lambda|`` (rad/s), damping ``-Re / |lambda|``, time constant,
    period.

    A zero eigenvalue has no damping ratio (None); a real pole has damping +-1; the time constant
    ``-1 / Re`` (s) is None when ``Re = 0`` and negative for an unstable mode (its e-folding time is
    ``|tau|``); the period ``2 pi / |Im|`` (s) only for an oscillatory mode.
    """
    lam = complex(eigenvalue)
    wn = abs(lam)
    return {
        "real": lam.real,
        "imag": lam.imag,
        "natural_frequency_rad_s": wn,
        "damping_ratio": None if wn == 0.0 else -lam.real / wn,
        "time_constant_s": None if lam.real == 0.0 else -1.0 / lam.real,
        "period_s": None if lam.imag == 0.0 else 2.0 * math.pi / abs(lam.imag),
    }


def _snap(values, scale: float, relative: float = 1e-12) -> np.ndarray:
    """Real and imaginary parts below ``relative * max(1, scale)`` set to 0 (round-off on structural zeros)."""
    values = np.asarray(values, dtype=complex)
    tiny = relative * max(1.0, scale)
    return (np.where(np.abs(values.real) < tiny, 0.0, values.real)
            + 1j * np.where(np.abs(values.imag) < tiny, 0.0, values.imag))


def _sorted_eig(A):
    """Eigenvalues (slowest first, round-off zeros snapped), right and left eigenvectors (Drake-free: scipy)."""
    from scipy.linalg import eig as scipy_eig

    A = np.asarray(A, dtype=float)
    lam, vl, vr = scipy_eig(A, left=True, right=True)
    lam = _snap(lam, float(np.max(np.abs(lam))) if lam.size else 1.0)
    order = np.lexsort((-lam.imag, -lam.real))  # slowest (largest real part) first
    return lam[order], vr[:, order], vl[:, order]


def _participation(v, w, names, count: int) -> list:
    """The ``count`` states with the largest participation ``|v_k w_k|`` (right and left eigenvectors; shares sum to 1).

    For a defective eigenvalue (``w`` nearly orthogonal to ``v``) the shares fall back to ``|v_k|``
    normalised (a labelling hint only).
    """
    p = np.abs(v * np.conj(w))
    if not p.sum() > 1e-6 * np.linalg.norm(v) * np.linalg.norm(w):
        p = np.abs(v)
    shares = p / p.sum()
    order = np.argsort(-shares, kind="stable")[:count]
    return [[names[i], round(float(shares[i]), 4)] for i in order]


def modes(A, names=None, count: int = 2) -> list:
    """Every eigenvalue of ``A`` (slowest first) as :func:`mode`, with its ``count`` dominant states when ``names``."""
    lam, vr, vl = _sorted_eig(A)
    out = []
    for i, e in enumerate(lam):
        m = mode(e)
        if names is not None:
            m["dominant_states"] = _participation(vr[:, i], vl[:, i], names, count)
        out.append(m)
    return out


def _eigs(A) -> np.ndarray:
    return _sorted_eig(A)[0]


def _slowest(eig) -> complex:
    top = max(e.real for e in eig)
    pair = [e for e in eig if abs(e.real - top) <= 1e-9 * max(1.0, abs(top))]
    return complex(max(pair, key=lambda e: e.imag))


# --- controllability and observability ------------------------------------------------------


def _linear_system(A, B, C):
    from pydrake.systems.primitives import LinearSystem

    n = A.shape[0]
    B = np.zeros((n, 1)) if B is None else B
    C = np.zeros((1, n)) if C is None else C
    return LinearSystem(A, B, C, np.zeros((C.shape[0], B.shape[1])))


def _scales(A, M):
    rho = float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0
    a = rho if rho > 0.0 else 1.0
    b = float(np.max(np.abs(M))) if M.size and np.max(np.abs(M)) > 0.0 else 1.0
    return a, b


def _group(eig, scale: float) -> list:
    """``[[re, im], multiplicity]`` of eigenvalues equal within ``1e-6 (1 + |lambda|)``, slowest first.

    Parts below ``1e-9 max(1, scale)`` (``1e-7`` for the group means: a defective block's computed
    eigenvalues spread like ``sqrt(eps)``) are round-off and set to 0.
    """
    groups: list[list[complex]] = []
    for lam in sorted(_snap(eig, scale, 1e-9), key=lambda e: (-e.real, -e.imag)):
        for g in groups:
            if abs(lam - g[0]) <= 1e-6 * (1.0 + abs(g[0])):
                g.append(lam)
                break
        else:
            groups.append([lam])
    means = _snap([np.mean(g) for g in groups], scale, 1e-7)  # a defective block's eigenvalues spread ~ sqrt(eps)
    return [[[float(m.real), float(m.imag)], len(g)] for m, g in zip(means, groups)]


def kalman_rank(A, B=None, C=None) -> dict:
    """Rank of Drake's ``ControllabilityMatrix`` (``B`` given) or ``ObservabilityMatrix`` (``C`` given), lost modes.

    Built from ``A / a`` and ``B / b`` (or ``C / b``), ``a`` the spectral radius and ``b`` the largest
    entry: mathematically the rank of the unscaled ``[B AB ...]``, numerically decidable (numpy's
    default SVD tolerance). Returns ``rank``, ``of`` (n), the singular-value gap around the rank,
    Drake's ``IsControllable`` / ``IsObservable`` on the scaled system, and the ``n - rank``
    uncontrollable (unobservable) eigenvalues with multiplicity: those of ``A`` on the complement of
    the controllable subspace (on the unobservable subspace), the Kalman decomposition.
    """
    from pydrake.systems.primitives import ControllabilityMatrix, IsControllable, IsObservable, ObservabilityMatrix

    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    if (B is None) == (C is None):
        raise ValueError("give exactly one of B (controllability) and C (observability)")
    if B is not None:
        B = np.asarray(B, dtype=float)
        a, b = _scales(A, B)
        sys_ = _linear_system(A / a, B / b, None)
        M = ControllabilityMatrix(sys_)
        drake = {"drake_is_controllable": bool(IsControllable(sys_))}
    else:
        C = np.asarray(C, dtype=float)
        a, b = _scales(A, C)
        sys_ = _linear_system(A / a, None, C / b)
        M = ObservabilityMatrix(sys_)
        drake = {"drake_is_observable": bool(IsObservable(sys_))}
    U, s, Vh = np.linalg.svd(M)
    r = int(np.linalg.matrix_rank(M))
    basis = U[:, r:] if B is not None else Vh[r:].T  # complement of range(M) / null space of M, both A-invariant
    lost = _group(np.linalg.eigvals(basis.T @ A @ basis), a) if r < n else []
    return {"rank": r, "of": n,
            "sigma_kept_min_over_max": float(s[r - 1] / s[0]) if r > 0 else None,
            "sigma_next_over_max": float(s[r] / s[0]) if r < len(s) else None,
            **drake, ("uncontrollable_modes" if B is not None else "unobservable_modes"): lost}


def controllability(A, B, input_sets: dict) -> list:
    """One :func:`kalman_rank` record per named input set (``name -> column indices of B``, or an n x m matrix)."""
    out = []
    for name, columns in input_sets.items():
        Bs = columns if isinstance(columns, np.ndarray) else np.asarray(B)[:, list(columns)]
        out.append({"inputs": name, **kalman_rank(A, B=Bs)})
    return out


def observability(A, output_sets: dict) -> list:
    """One :func:`kalman_rank` record per named output set (``name -> C rows``)."""
    return [{"outputs": name, **kalman_rank(A, C=np.atleast_2d(np.asarray(rows, dtype=float)))}
            for name, rows in output_sets.items()]


# --- LQR and gain comparison ----------------------------------------------------------------


def _lqr(A, B, Q, R) -> np.ndarray:
    """Drake's ``LinearQuadraticRegulator``; returned in the shipped convention ``du = K dx`` (Drake's ``-K``)."""
    from pydrake.systems.controllers import LinearQuadraticRegulator

    K, _ = LinearQuadraticRegulator(A, B, Q, R)
    return -np.asarray(K)


def gain_comparison(K_lqr, K_shipped, groups: dict) -> dict:
    """Frobenius norms of ``K_lqr``, ``K_shipped`` and their difference, overall and per state group (columns)."""
    K_lqr, K_shipped = np.asarray(K_lqr, dtype=float), np.asarray(K_shipped, dtype=float)
    D = K_lqr - K_shipped
    n_s = float(np.linalg.norm(K_shipped))
    out = {"norm_lqr": float(np.linalg.norm(K_lqr)), "norm_shipped": n_s, "norm_difference": float(np.linalg.norm(D)),
           "relative_difference": float(np.linalg.norm(D)) / n_s if n_s > 0 else None, "by_state_group": {}}
    for name, cols in groups.items():
        cols = list(cols)
        out["by_state_group"][name] = {"norm_lqr": float(np.linalg.norm(K_lqr[:, cols])),
                                       "norm_shipped": float(np.linalg.norm(K_shipped[:, cols])),
                                       "norm_difference": float(np.linalg.norm(D[:, cols]))}
    return out


def _bryson(names_and_scales) -> tuple[np.ndarray, list]:
    """A diagonal weight ``1 / max^2`` (0 where max is None) and its description."""
    diag, text = [], []
    for name, count, scale in names_and_scales:
        w = 0.0 if scale is None else 1.0 / scale**2
        diag += [w] * count
        text.append({"states": name, "count": count, "max_deviation": scale, "weight": w})
    return np.diag(diag), text


# --- rdd2-hover -----------------------------------------------------------------------------


_RDD2_GROUPS = {"position": range(0, 3), "velocity": range(3, 6), "attitude": range(6, 9),
                "body_rate": range(9, 12), "rotor_speed": range(12, 16), "integral": range(16, 19)}


def rdd2_hover(roa_samples: int = DEFAULT_ROA_SAMPLES, roa_sos: str | None = "fast") -> tuple[dict, dict]:
    """``(summary, series)``: the rdd2-hover analysis (module docstring); ``series`` the pole sets for the map."""
    from controllers import region_of_attraction as roa
    from controllers.analysis import sampled_hover_eigenvalues, tangent_reduction
    from vehicles.rdd2 import controller, gains
    from vehicles.rdd2.params import RDD2
    from vehicles.templates import quadrotor as qt

    timings = {}
    t = time.perf_counter()
    position = (0.0, 0.0, 10.0)
    x_h = qt.hover_state(RDD2, position)
    n = RDD2.rotor_count
    plant = qt.linearize_hover(RDD2, position)
    Tm = tangent_reduction(x_h[6:10], n, extra=0)
    Tp = np.linalg.pinv(Tm)
    A = Tp @ plant.A() @ Tm
    B = Tp @ plant.B()
    invariance = float(np.max(np.abs(plant.A() @ Tm - Tm @ A)))
    timings["plant_linearisation_s"] = time.perf_counter() - t

    t = time.perf_counter()
    closed = controller.linearize_hover(position_world=position)
    names = list(closed.state_names)
    plant_names = names[:12 + n]
    sampled = sampled_hover_eigenvalues(qt.QuadrotorPlant(RDD2, contact_events=False), x_h, RDD2.weight_n,
                                        gains.LOG_LINEAR, gains.RATE_LOOP, gains.ALLOCATION)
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
    Q, q_text = _bryson([("position", 3, 1.0), ("velocity", 3, 1.0), ("attitude", 3, 0.2), ("body_rate", 3, 1.0),
                         ("rotor_speed", n, None), ("integral", 3, 10.0)])
    R, r_text = _bryson([("rotor_command", n, 0.1)])
    K_lqr = _lqr(A_aug, B_aug, Q, R)
    A_lqr = A_aug + B_aug @ K_lqr
    timings["lqr_s"] = time.perf_counter() - t

    t = time.perf_counter()
    E = np.eye(nx)
    sel = {name: E[i] for i, name in enumerate(plant_names)}
    C_state = plant.C() @ Tm  # the plant's `state` port (13) in tangent coordinates
    ctrb = controllability(A, B, {"rotor_command (all 4)": range(n), "rotors 2-4 (rotor 1 out)": range(1, n),
                                  "collective only (every rotor the same command)": B @ np.ones((n, 1))})
    outputs = {
        "state port (p, v_b, q, omega; 13)": C_state,
        "position (3)": [sel["p.x"], sel["p.y"], sel["p.z"]],
        "position + yaw (4)": [sel["p.x"], sel["p.y"], sel["p.z"], sel["theta.z"]],
        "attitude + body rate (6)": [sel[k] for k in ("theta.x", "theta.y", "theta.z", "omega.x", "omega.y",
                                                      "omega.z")],
        "body rate (3)": [sel["omega.x"], sel["omega.y"], sel["omega.z"]],
    }
    obsv = observability(A, outputs)
    timings["ranks_s"] = time.perf_counter() - t

    t = time.perf_counter()
    loop = roa.HoverAttitudeLoop(RDD2, gains.LOG_LINEAR, gains.RATE_LOOP, gains.ALLOCATION)
    region = roa.estimate_region_of_attraction(loop, samples=roa_samples, sos=roa_sos)
    timings["region_of_attraction_s"] = time.perf_counter() - t

    eig_closed = _eigs(closed.A)
    eig_lqr = _eigs(A_lqr)
    sampled_stable = bool(np.all(sampled.real < 0.0))
    stable = bool(closed.is_stable and sampled_stable)
    summary = {
        "schema": SCHEMA,
        "case": "rdd2-hover",
        "operating_point": {
            "description": "RDD2 level hover at rest, position (0, 0, 10) m, yaw 0, rotors at the hover speed",
            "hover_rotor_speed_rad_s": RDD2.hover_rotor_speed_rad_s, "hover_command": RDD2.hover_command,
            "weight_n": RDD2.weight_n, "equilibrium_integral_m_s": closed.equilibrium_integral.tolist()},
        "plant": {
            "what": "QuadrotorPlant(RDD2, contact_events=False) linearised by Drake at hover, reduced to tangent "
                    "coordinates (the quaternion-norm mode -2 k_q drops out)",
            "state_names": plant_names, "input_names": [f"rotor_command.{i + 1}" for i in range(n)],
            "tangent_invariance_residual": invariance,
            "eigenvalues": modes(A, plant_names),
            "controllability": ctrb,
            "observability": obsv,
        },
        "closed_loop": {
            "what": "plant + continuous-time equivalent of the RDD2 cascade (log-linear law with the shipped LQR "
                    "gain, rate loop, allocation), truth feedback, linearised by Drake at hover",
            "state_names": names,
            "eigenvalues": modes(closed.A, names),
            "slowest": mode(closed.slowest),
            "stable": bool(closed.is_stable),
            "tangent_invariance_residual": closed.invariance_residual,
            "sampled_data_check": {
                "what": "the sampled loop (zero-order hold on the 1 ms rate tick, integral stepped every 5 ms guidance "
                        "tick); eigenvalues as continuous-time equivalents log(mu) / T_g",
                "slowest": [mode(e) for e in sampled[:4]], "stable": sampled_stable},
        },
        "lqr": {
            "design_model": "the 16-state plant augmented with the shipped integral rows (I' = zeta_p), 19 states, "
                            "the 4 rotor commands",
            "Q": {"diagonal": np.diag(Q).tolist(), "bryson": q_text},
            "R": {"diagonal": np.diag(R).tolist(), "bryson": r_text},
            "convention": "du = K dx (Drake's LinearQuadraticRegulator returns -K)",
            "gain": K_lqr.tolist(),
            "shipped_gain": K_shipped.tolist(),
            "shipped_gain_source": "read off the closed loop's rotor rows, K = B_r^-1 (A_cl - A_aug)_r",
            "shipped_gain_extraction_residual": extraction_residual,
            "comparison": gain_comparison(K_lqr, K_shipped, _RDD2_GROUPS),
            "closed_loop_eigenvalues_lqr": modes(A_lqr, names),
            "closed_loop_eigenvalues_shipped": [mode(e) for e in eig_closed],
            "slowest_lqr": mode(_slowest(eig_lqr)),
            "slowest_shipped": mode(closed.slowest),
            "stable_lqr": bool(np.all(eig_lqr.real < 0.0)),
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
    series = {"open-loop plant": _eigs(A), "shipped closed loop": eig_closed, "LQR closed loop": eig_lqr}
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
    from scipy.optimize import brentq

    from geometry import quaternion as quat
    from vehicles.cubs2.surrogate import surrogate_law, vehicle_signals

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
    from vehicles.cubs2 import params as cubs2
    from vehicles.cubs2.surrogate import SurrogateParameters
    from vehicles.templates import trim as tr
    from vehicles.templates.fixed_wing import FixedWingPlant

    timings = {}
    t = time.perf_counter()
    plant = FixedWingPlant(cubs2.parameters(disable_ground=1.0))
    trim = tr.trim_level_flight(plant, airspeed_m_s)
    lin = tr.linearize_at_trim(plant, trim)
    timings["trim_s"] = time.perf_counter() - t

    t = time.perf_counter()
    G = _world_tangent(trim.state[6:10])
    Gp = np.linalg.pinv(G)
    A = Gp @ lin.A @ G
    B = Gp @ lin.B
    invariance = float(np.max(np.abs(lin.A @ G - G @ A)))
    neutral_coupling = float(np.max(np.abs(A[np.ix_(_REGULATED, _NEUTRAL)])))
    surrogate = SurrogateParameters()
    sticks, K_full, jac_checks = _surrogate_at_trim(trim, surrogate)
    A_cl = A + B @ K_full
    timings["closed_loop_linearisation_s"] = time.perf_counter() - t

    t = time.perf_counter()
    reg_names = [_CUBS2_NAMES[i] for i in _REGULATED]
    Ar, Br = A[np.ix_(_REGULATED, _REGULATED)], B[_REGULATED][:, 0:3]
    K_shipped = K_full[0:3][:, _REGULATED]
    Q, q_text = _bryson([("v_b", 3, 1.0), ("tilt theta_w.x, theta_w.y", 2, 0.1), ("omega", 3, 1.0)])
    R, r_text = _bryson([("aileron, elevator, rudder", 3, 0.3)])
    K_lqr = _lqr(Ar, Br, Q, R)
    A_lqr = Ar + Br @ K_lqr
    A_ship = A_cl[np.ix_(_REGULATED, _REGULATED)]
    timings["lqr_s"] = time.perf_counter() - t

    t = time.perf_counter()
    E = np.eye(12)
    ctrb = controllability(A, B, {"all four controls": range(4), "elevator + throttle": (1, 3),
                                  "aileron + rudder": (0, 2), "aileron": (0,), "rudder": (2,)})
    obsv = observability(A, {
        "mocap pose: position + attitude (6)": E[[0, 1, 2, 6, 7, 8]],
        "position (3)": E[[0, 1, 2]],
        "attitude + body rate (6)": E[[6, 7, 8, 9, 10, 11]],
        "body rate (3)": E[[9, 10, 11]],
    })
    timings["ranks_s"] = time.perf_counter() - t

    eig_reg_open = _eigs(Ar)
    eig_ship = _eigs(A_ship)
    eig_lqr = _eigs(A_lqr)
    stable = bool(np.all(eig_ship.real < 0.0))
    longitudinal = {"phugoid": [mode(e) for e in lin.phugoid], "short_period": [mode(e) for e in lin.short_period],
                    "source": "vehicles.templates.trim.linearize_at_trim (4 x 4 over u, w, omega_y, theta_y)"}
    summary = {
        "schema": SCHEMA,
        "case": "cubs2-trim",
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
            "eigenvalues": modes(A, _CUBS2_NAMES),
            "regulated_eigenvalues": modes(Ar, reg_names),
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
            "eigenvalues": modes(A_ship, reg_names),
            "neutral_eigenvalues": [mode(e) for e in _eigs(A_cl[np.ix_(_NEUTRAL, _NEUTRAL)])],
            "slowest": mode(_slowest(eig_ship)),
            "stable": stable,
            "stability_scope": "the regulated subsystem; position and heading are neutral (not fed back by the "
                               "inner loop, zero eigenvalues)",
        },
        "lqr": {
            "design_model": "the regulated 8-state subsystem, inputs aileron, elevator, rudder (throttle held)",
            "Q": {"diagonal": np.diag(Q).tolist(), "bryson": q_text},
            "R": {"diagonal": np.diag(R).tolist(), "bryson": r_text},
            "convention": "du = K dx (Drake's LinearQuadraticRegulator returns -K)",
            "gain": K_lqr.tolist(),
            "shipped_gain": K_shipped.tolist(),
            "shipped_gain_source": "the surrogate's Jacobian, surface rows, regulated columns",
            "comparison": gain_comparison(K_lqr, K_shipped, {"v_b": range(0, 3), "tilt": range(3, 5),
                                                              "body_rate": range(5, 8)}),
            "closed_loop_eigenvalues_lqr": modes(A_lqr, reg_names),
            "closed_loop_eigenvalues_shipped": [mode(e) for e in eig_ship],
            "slowest_lqr": mode(_slowest(eig_lqr)),
            "slowest_shipped": mode(_slowest(eig_ship)),
            "stable_lqr": bool(np.all(eig_lqr.real < 0.0)),
        },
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


# --- outputs --------------------------------------------------------------------------------


def pole_map(path, series: dict, title: str) -> Path:
    """The pole map: every series on the full plane and, beside it, a zoom on the slow poles; damping rays and grid."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    styles = {"open-loop plant": dict(marker="x", color="0.35", s=46, linewidths=1.4),
              "shipped closed loop": dict(marker="o", facecolors="none", edgecolors="tab:blue", s=52, linewidths=1.4),
              "LQR closed loop": dict(marker="+", color="tab:red", s=70, linewidths=1.6)}
    every = np.concatenate([np.asarray(v) for v in series.values()])
    closed = np.concatenate([np.asarray(v) for k, v in series.items() if k != "open-loop plant"])
    slow = sorted(abs(e.real) for e in closed if abs(e.real) > 0)
    zoom = max(1.0, 4.0 * (slow[min(3, len(slow) - 1)] if slow else 1.0))
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5))
    for ax, (xmin, label) in zip(axes, ((None, "all poles"), (zoom, f"slow poles (|Re| <= {zoom:.3g} 1/s)"))):
        for name, eig in series.items():
            eig = np.asarray(eig)
            if xmin is not None:
                eig = eig[np.abs(eig.real) <= xmin]
            ax.scatter(eig.real, eig.imag, label=f"{name} ({len(series[name])})", zorder=3, **styles[name])
        if xmin is None:
            r = 1.1 * max(1.0, float(np.max(np.abs(every))))
            x_lo, x_hi = -r, max(0.1 * r, 1.1 * float(np.max(every.real)) if every.real.max() > 0 else 0.1 * r)
            y = 1.1 * max(1.0, float(np.max(np.abs(every.imag))))
        else:
            x_lo, x_hi = -1.05 * xmin, 0.25 * xmin
            inside = closed[np.abs(closed.real) <= xmin]
            y = 1.2 * max(0.1 * xmin, float(np.max(np.abs(inside.imag))) if inside.size else 0.1 * xmin)
        ray = max(abs(x_lo), y) * 2.0
        placed = []
        for zeta in (0.1, 0.3, 0.5, 0.7, 0.9):
            th = math.acos(zeta)
            for sign in (1.0, -1.0):
                ax.plot([0.0, -ray * math.cos(th)], [0.0, sign * ray * math.sin(th)], ls="--", lw=0.7, color="0.7",
                        zorder=1)
            # label where the upper ray leaves 88 % of the box, unless it would overlap a previous label
            t = min(0.88 * abs(x_lo) / max(math.cos(th), 1e-12), 0.88 * y / max(math.sin(th), 1e-12))
            lx, ly = -t * math.cos(th), t * math.sin(th)
            fx, fy = (lx - x_lo) / (x_hi - x_lo), (ly + y) / (2.0 * y)
            if all(abs(fx - px) > 0.07 or abs(fy - py) > 0.05 for px, py in placed):
                placed.append((fx, fy))
                ax.annotate(f"ζ={zeta:g}", (lx, ly), fontsize=7, color="0.45")
        ax.axvline(0.0, color="k", lw=0.8)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xlim(x_lo, x_hi)
        ax.set_ylim(-y, y)
        ax.grid(True, lw=0.4, alpha=0.6)
        ax.set_xlabel("Re λ (1/s)")
        ax.set_ylabel("Im λ (rad/s)")
        ax.set_title(label)
        ax.legend(loc="upper left", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    try:
        return artifacts.save_figure(fig, path, dpi=120)
    finally:
        plt.close(fig)


def _clean(obj):
    """JSON-safe: non-finite floats become None, numpy scalars and arrays become Python values."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, complex):
        return [obj.real, obj.imag]
    return obj


def _c(m: dict) -> str:
    re, im = m["real"], m["imag"]
    return f"{re:.4g}" if im == 0.0 else f"{re:.4g} {'+' if im > 0 else '-'} {abs(im):.4g}j"


def _mode_table(ms, limit: int | None = None) -> list[str]:
    rows = ["| eigenvalue (1/s) | ωn (rad/s) | ζ | dominant states |", "|---|---|---|---|"]
    shown = [m for m in ms if m["imag"] >= 0.0]
    for m in shown[:limit]:
        zeta = "–" if m["damping_ratio"] is None else f"{m['damping_ratio']:.3f}"
        dom = ", ".join(f"{n} {s:.2f}" for n, s in m.get("dominant_states", []))
        rows.append(f"| {_c(m)} | {m['natural_frequency_rad_s']:.4g} | {zeta} | {dom} |")
    if limit is not None and len(shown) > limit:
        rows.append(f"| … {len(shown) - limit} more in summary.json | | | |")
    return rows


def _lost(entries) -> str:
    return "; ".join(f"{_c({'real': e[0][0], 'imag': e[0][1]})} ×{e[1]}" for e in entries) or "none"


def _roa_markdown(r: dict) -> list[str]:
    sos, sa, cert = r["sos"], r["sampled"], r["certified_level"]
    if sos["rho_polynomial_model"]:
        sos_text = f"{sos['status']}, ρ = {sos['rho_polynomial_model']:.4g} for the polynomial model"
    else:
        sos_text = f"{sos['status']} ({sos['reason']})"
    if cert is None:
        cert_text = "none"
    else:
        val = r["validation"]
        cert_text = (f"{cert:.4g} (inner ball radius {r['certified_inner_ball_radius']:.3g}); nonlinear check on its "
                     f"boundary: {val['converged']}/{val['samples']} converged")
    extremes = ", ".join(f"{k} {v:.3g}" for k, v in r["semi_axes"].items())
    return ["", "## Region of attraction (hover attitude loop)", "",
            f"Method: {r['method']}. Candidate: {r['lyapunov_candidate']}; state {', '.join(r['state'])}.", "",
            f"- SOS ({sos['method']}, {sos['solver']}): {sos_text}.",
            f"- Unsaturated level ρ = {r['rho_unsaturated']:.4g} ({r['saturation_binding']}); chart level "
            f"(|θ| ≤ π) ρ = {r['rho_chart']:.4g}.",
            f"- Certified level: {cert_text}.",
            f"- **Sampled estimate: V ≤ {r['level']:.4g}** ({sa['converged']}/{sa['samples']} samples converged, "
            f"up to level {sa['max_level']:.4g}; limited by {sa['limited_by']}); inner ball radius "
            f"{r['inner_ball_radius']:.3g}; extremes {extremes}; {r['converged_when']}.",
            "", "Assumptions:", ""] + [f"- {a}" for a in r["assumptions"]]


def summary_markdown(s: dict) -> str:
    """A short human summary of :func:`rdd2_hover` / :func:`cubs2_trim`'s summary."""
    cl, lqr, plant = s["closed_loop"], s["lqr"], s["plant"]
    lines = [f"# Linear analysis: {s['case']}", "", s["operating_point"]["description"] + ".", "",
             f"**Shipped closed loop: {'stable' if s['stable'] else 'UNSTABLE'}**, slowest mode "
             f"{_c(cl['slowest'])} 1/s.", "", "## Plant (open loop)", "", plant["what"] + ".", ""]
    lines += _mode_table(plant.get("regulated_eigenvalues", plant["eigenvalues"]))
    if "longitudinal" in plant:
        sp, ph = plant["longitudinal"]["short_period"][0], plant["longitudinal"]["phugoid"][0]
        lines += ["", f"Short period {_c(sp)} 1/s (ζ {sp['damping_ratio']:.3f}, ωn "
                      f"{sp['natural_frequency_rad_s']:.3g} rad/s); phugoid {_c(ph)} 1/s (ζ {ph['damping_ratio']:.3f}, "
                      f"ωn {ph['natural_frequency_rad_s']:.3g} rad/s). Neutral: {', '.join(plant['neutral_states'])}."]
    lines += ["", "| inputs | controllability rank | uncontrollable modes |", "|---|---|---|"]
    lines += [f"| {r['inputs']} | {r['rank']} / {r['of']} | {_lost(r['uncontrollable_modes'])} |"
              for r in plant["controllability"]]
    lines += ["", "| outputs | observability rank | unobservable modes |", "|---|---|---|"]
    lines += [f"| {r['outputs']} | {r['rank']} / {r['of']} | {_lost(r['unobservable_modes'])} |"
              for r in plant["observability"]]
    lines += ["", "## Shipped closed loop", "", cl["what"] + ".", ""]
    lines += _mode_table(cl["eigenvalues"], 12)
    if "sampled_data_check" in cl:
        sd = cl["sampled_data_check"]
        lines += ["", f"Sampled-data check: {'stable' if sd['stable'] else 'UNSTABLE'}, slowest "
                      f"{', '.join(_c(m) for m in sd['slowest'][:3])} 1/s."]
    cmp_ = lqr["comparison"]
    q = ", ".join(f"{w:g}" for w in lqr["Q"]["diagonal"])
    r_ = ", ".join(f"{w:g}" for w in lqr["R"]["diagonal"])
    lines += ["", "## LQR design vs shipped gains", "",
              f"Design model: {lqr['design_model']}. Q = diag({q}), R = diag({r_}) "
              "(Bryson: 1 / max deviation²).", "",
              f"‖K_lqr‖ = {cmp_['norm_lqr']:.4g}, ‖K_shipped‖ = {cmp_['norm_shipped']:.4g}, ‖K_lqr − K_shipped‖ = "
              f"{cmp_['norm_difference']:.4g} (relative {cmp_['relative_difference']:.3g}).", "",
              "| state group | ‖K_lqr‖ | ‖K_shipped‖ | ‖difference‖ |", "|---|---|---|---|"]
    for name, g in cmp_["by_state_group"].items():
        lines.append(f"| {name} | {g['norm_lqr']:.4g} | {g['norm_shipped']:.4g} | {g['norm_difference']:.4g} |")
    lines += ["", f"Slowest closed-loop mode: LQR {_c(lqr['slowest_lqr'])} 1/s, shipped "
                  f"{_c(lqr['slowest_shipped'])} 1/s."]
    if "note" in lqr:
        lines += ["", lqr["note"][0].upper() + lqr["note"][1:] + "."]
    if "region_of_attraction" in s:
        lines += _roa_markdown(s["region_of_attraction"])
    lines += ["", "## Assumptions", ""] + [f"- {a}" for a in s["assumptions"]]
    lines += ["", "## Timings", ""] + [f"- {k}: {v:.3f} s" for k, v in s["timings_s"].items()]
    return "\n".join(lines) + "\n"


def run(case: str, out=None, airspeed_m_s: float | None = None, roa_samples: int | None = None,
        roa_sos: str | None = None, *, stream=None) -> int:
    """Analyse ``case``, write ``summary.json``, ``poles.png`` and ``summary.md`` into ``out``; 0, or 1 if unstable.

    ``roa_sos`` (rdd2-hover): ``"fast"`` (the default), ``"drake"`` (Drake's ``RegionOfAttraction``
    itself: minutes) or ``"off"``. Usage errors (unknown case, an option that does not apply, a
    folder that is a file, an airspeed that cannot be trimmed) raise ``ValueError`` before
    anything is written.
    """
    stream = stream or sys.stdout
    if case not in CASES:
        raise ValueError(f"unknown case {case!r}; choose one of {', '.join(CASES)}")
    if case == "rdd2-hover" and airspeed_m_s is not None:
        raise ValueError("--airspeed applies to cubs2-trim only")
    if case == "cubs2-trim" and (roa_samples is not None or roa_sos is not None):
        raise ValueError("--roa-samples and --roa-sos apply to rdd2-hover only")
    if roa_sos not in (None, "fast", "drake", "off"):
        raise ValueError(f"--roa-sos must be fast, drake or off, got {roa_sos!r}")
    if roa_samples is not None and (isinstance(roa_samples, bool) or int(roa_samples) != roa_samples
                                    or roa_samples < 1):
        raise ValueError(f"--roa-samples must be an integer >= 1, got {roa_samples!r}")
    if airspeed_m_s is not None and not (isinstance(airspeed_m_s, (int, float)) and math.isfinite(airspeed_m_s)
                                         and airspeed_m_s > 0):
        raise ValueError(f"--airspeed must be a finite airspeed > 0 m/s, got {airspeed_m_s!r}")
    out = Path(f"artifacts/analysis/{case}" if out is None else out).expanduser()
    if out.exists() and not out.is_dir():
        raise ValueError(f"output folder {out} exists and is not a folder")
    t0 = time.perf_counter()
    if case == "rdd2-hover":
        sos = {None: "fast", "fast": "fast", "drake": "drake", "off": None}[roa_sos]
        summary, series = rdd2_hover(DEFAULT_ROA_SAMPLES if roa_samples is None else int(roa_samples), sos)
        title = "RDD2 hover: poles of the plant, the shipped loop and the LQR design"
    else:
        v = DEFAULT_AIRSPEED_M_S if airspeed_m_s is None else float(airspeed_m_s)
        summary, series = cubs2_trim(v)
        title = f"CUBS2 trim at {v:g} m/s: poles of the regulated plant, the surrogate loop and the LQR design"
    summary["timings_s"]["total_s"] = time.perf_counter() - t0
    summary["exit_code"] = 0 if summary["stable"] else 1
    payload = json.dumps(_clean(summary), indent=2, allow_nan=False) + "\n"
    written = [artifacts.write_text(out / JSON_NAME, payload), pole_map(out / PNG_NAME, series, title),
               artifacts.write_text(out / MARKDOWN_NAME, summary_markdown(_clean(summary)))]
    for path in written:
        print(f"wrote {path}", file=stream)
    cl = summary["closed_loop"]
    print(f"{case}: shipped closed loop {'stable' if summary['stable'] else 'UNSTABLE'}, slowest "
          f"{_c(cl['slowest'])} 1/s (analysis took {summary['timings_s']['total_s']:.2f} s)", file=stream)
    return summary["exit_code"]
