"""Generic tools for a linear time-invariant model ``x' = A x + B u``, ``y = C x``: modes, ranks, LQR, gain comparison.

Nothing here knows a vehicle: the matrices (and the names of their states) come from the
caller, e.g. the linearisations of :mod:`controllers.analysis` or of a vehicle's trim.

Modes. :func:`mode` describes one eigenvalue (natural frequency, damping ratio, time
constant, period); :func:`modes` every eigenvalue of ``A``, slowest first, with the states
that participate most (right and left eigenvectors); :func:`eigenvalues` and
:func:`slowest` are the sorted spectrum and its slowest member.

Ranks. :func:`kalman_rank` is the rank of the Kalman matrices ``[B AB ... A^(n-1) B]`` and
``[C; CA; ...]`` built by Drake (``ControllabilityMatrix``, ``ObservabilityMatrix``) from
``A / a`` and ``B / b`` (``a`` the spectral radius, ``b`` the largest entry; the rank is
unchanged and the powers stay representable), decided by numpy's default SVD tolerance. The
singular-value gap and a Kalman decomposition (which modes are uncontrollable or
unobservable) are reported with each rank; :func:`controllability` and
:func:`observability` do it for named input and output sets.

Design. :func:`lqr` is Drake's ``LinearQuadraticRegulator`` in the convention ``du = K dx``,
:func:`bryson` the diagonal Bryson weights ``1 / max^2`` with their description and
:func:`gain_comparison` the Frobenius norms of two gains and of their difference, overall and
per state group.

Coordinates. :func:`restrict` restricts a model to an invariant subspace ``x = T z`` (e.g. the
tangent coordinates of a quaternion state) and says how exactly the subspace is invariant.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.controllers import LinearQuadraticRegulator
from pydrake.systems.primitives import (
    ControllabilityMatrix,
    IsControllable,
    IsObservable,
    LinearSystem,
    ObservabilityMatrix,
)
from scipy.linalg import eig as scipy_eig

__all__ = [
    "bryson",
    "controllability",
    "eigenvalues",
    "gain_comparison",
    "kalman_rank",
    "lqr",
    "mode",
    "modes",
    "observability",
    "restrict",
    "slowest",
]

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
    """Eigenvalues (slowest first, round-off zeros snapped), right and left eigenvectors (scipy)."""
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


def eigenvalues(A) -> np.ndarray:
    """The eigenvalues of ``A``, slowest (largest real part) first, round-off zeros snapped to 0."""
    return _sorted_eig(A)[0]


def slowest(eig) -> complex:
    """The eigenvalue with the largest real part (for a complex pair, the one with positive imaginary part)."""
    top = max(e.real for e in eig)
    pair = [e for e in eig if abs(e.real - top) <= 1e-9 * max(1.0, abs(top))]
    return complex(max(pair, key=lambda e: e.imag))


# --- controllability and observability ------------------------------------------------------


def _linear_system(A, B, C):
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


def lqr(A, B, Q, R) -> np.ndarray:
    """Drake's ``LinearQuadraticRegulator``; returned in the convention ``du = K dx`` (Drake's ``-K``)."""
    K, _ = LinearQuadraticRegulator(A, B, Q, R)
    return -np.asarray(K)


def bryson(names_and_scales) -> tuple[np.ndarray, list]:
    """A diagonal weight ``1 / max^2`` (0 where max is None) and its description.

    ``names_and_scales``: ``(name, count, max deviation or None)`` per block of states (or inputs).
    """
    diag, text = [], []
    for name, count, scale in names_and_scales:
        w = 0.0 if scale is None else 1.0 / scale**2
        diag += [w] * count
        text.append({"states": name, "count": count, "max_deviation": scale, "weight": w})
    return np.diag(diag), text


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


# --- coordinates ----------------------------------------------------------------------------


def restrict(T, A, B=None) -> tuple[np.ndarray, np.ndarray | None, float]:
    """``(T^+ A T, T^+ B, residual)``: the model on the subspace ``x = T z`` (``T`` full x reduced, full column rank).

    ``residual = max |A T - T (T^+ A T)|`` says how exactly ``range(T)`` is ``A``-invariant (0 up to
    round-off when the reduction drops a mode, such as a quaternion's norm, without changing the
    others). ``B`` may be None (then so is the second entry).
    """
    T = np.asarray(T, dtype=float)
    A = np.asarray(A, dtype=float)
    Tp = np.linalg.pinv(T)
    A_r = Tp @ A @ T
    B_r = None if B is None else Tp @ np.asarray(B, dtype=float)
    return A_r, B_r, float(np.max(np.abs(A @ T - T @ A_r)))
