"""Rotor allocation: the effectiveness matrix, its inverse, and rotor speed commands with saturation.

Reference: ``Control/Multirotor/Allocation/package.mo`` of CogniPilot/modelica_models
(rdd2.md §2.2). Frames and units: rotor positions in the FLU body frame about the
centre of mass (m); thrusts in N along body +z; moments in N m about body x, y, z;
rotor speeds in rad/s; commands normalised (1 = ``omega_max``). Rotors are in command
order (for RDD2: 1 front-right, 2 rear-right, 3 rear-left, 4 front-left).

Effectiveness. Rotor ``i`` at ``(x_i, y_i)`` with signed yaw ratio ``k_i`` (N m per N)
contributes column ``[1, y_i, -x_i, k_i]`` to the 4 x n matrix ``E`` that maps the
rotor thrusts ``f`` to ``[T, Mx, My, Mz]``. For the RDD2 Quad-X (lever
``d = 0.25 / sqrt 2``, ``k = 0.016``) the rows are orthogonal and
``E^-1 = E^T diag(1/4, 1/(4 d^2), 1/(4 d^2), 1/(4 k^2))``.

Saturation rule (the reference's ``rotorCommands``, nothing more): the demanded thrusts
``f = W [T, M]`` (``W = E^-1``; for ``n > 4`` the minimum-norm right inverse) are
turned into speeds ``omega_i = sqrt(max(0, f_i) / Ct_i)`` (a negative demand is
clipped to zero thrust) and commands ``u_i = clip(omega_i / omega_max_i, lo, hi)`` with
``[lo, hi] = [0, 1]`` by default. Each rotor saturates on its own: there is no
priority between thrust and moments and no rescaling (the body moment is limited
per axis before allocation, :mod:`controllers.multirotor.rate_loop`), so a
saturated rotor changes the delivered wrench.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from geometry import checks

from ..symbolic import SYMBOLIC_MATH, is_symbolic, select


def _sqrt(s):
    """sqrt for floats, AutoDiffXd and symbolic scalars."""
    if type(s) is float:
        return math.sqrt(s)
    return SYMBOLIC_MATH.sqrt(s) if is_symbolic(s) else np.sqrt(s)

__all__ = [
    "RotorAllocation",
    "effectiveness_matrix",
    "wrench_to_thrust",
    "rotor_thrusts",
    "rotor_commands",
]


def _rows3(name: str, value) -> np.ndarray:
    a = checks.finite_array(name, value)
    if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] < 4:
        raise ValueError(f"{name} must have shape (n, 3) with n >= 4 rotors, got shape {a.shape}")
    return a


def effectiveness_matrix(rotor_positions_m, rotor_yaw_ratios_m) -> np.ndarray:
    """The 4 x n map from rotor thrusts (N) to ``[T (N), Mx, My, Mz (N m)]``: column i is ``[1, y_i, -x_i, k_i]``.

    ``rotor_positions_m`` is (n, 3), body FLU (m), n >= 4; ``rotor_yaw_ratios_m`` (n,)
    the signed yaw moment per unit thrust (m).
    """
    p = _rows3("rotor_positions_m", rotor_positions_m)
    k = checks.finite_array("rotor_yaw_ratios_m", rotor_yaw_ratios_m).reshape(-1)
    if k.shape != (p.shape[0],):
        raise ValueError(
            f"rotor_yaw_ratios_m must have shape ({p.shape[0]},) (one per rotor), got {k.shape[0]} entries"
        )
    return np.vstack([np.ones(p.shape[0]), p[:, 1], -p[:, 0], k])


def wrench_to_thrust(effectiveness) -> np.ndarray:
    """``W`` (n x 4) with ``E W = I``: the exact inverse for n = 4, the minimum-norm right inverse for n > 4.

    ValueError when ``E`` has no independent thrust, roll, pitch and yaw authority
    (rank < 4), as the reference's assertion.
    """
    E = checks.finite_array("effectiveness", effectiveness)
    if E.ndim != 2 or E.shape[0] != 4 or E.shape[1] < 4:
        raise ValueError(f"effectiveness must have shape (4, n) with n >= 4, got shape {E.shape}")
    s = np.linalg.svd(E, compute_uv=False)
    if not s[-1] > 1e-9 * s[0]:
        raise ValueError(
            "effectiveness has no independent thrust, roll, pitch and yaw authority "
            f"(singular values {s.tolist()}): {E.tolist()}"
        )
    if E.shape[1] == 4:
        return np.linalg.solve(E, np.eye(4))
    return E.T @ np.linalg.solve(E @ E.T, np.eye(4))


def rotor_thrusts(thrust_n, moment_n_m, inverse) -> np.ndarray:
    """The demanded rotor thrusts ``f = W [T, Mx, My, Mz]`` (N), before any clipping."""
    W = checks.finite_array("inverse", inverse)
    m = checks.finite_array("moment_n_m", moment_n_m).reshape(-1)
    if m.shape != (3,):
        raise ValueError(f"moment_n_m must have shape (3,), got {m.shape}")
    if W.ndim != 2 or W.shape[1] != 4:
        raise ValueError(f"inverse must have shape (n, 4), got shape {W.shape}")
    return W @ np.concatenate([[checks.real("thrust_n", thrust_n, "N")], m])


def _per_rotor(name: str, value, n: int) -> np.ndarray:
    a = checks.finite_array(name, value).reshape(-1)
    if a.size == 1:
        a = np.full(n, float(a[0]))
    if a.shape != (n,):
        raise ValueError(f"{name} must be one value or one per rotor ({n}), got {a.size} entries")
    if not np.all(a > 0.0):
        i = int(np.argmin(a > 0.0))
        raise ValueError(f"{name} must be > 0 for every rotor; {name}[{i}] = {a[i]}")
    return a


def _command_range(value) -> tuple[float, float]:
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"command_range must be a pair (lower, upper), got {value!r}") from None
    lo, hi = checks.real("command_range[0]", lo), checks.real("command_range[1]", hi)
    if not 0.0 <= lo < hi:
        raise ValueError(f"command_range must satisfy 0 <= lower < upper, got ({lo}, {hi})")
    return lo, hi


def rotor_commands(thrust_n, moment_n_m, inverse, thrust_coefficient_n_s2_rad2, max_rotor_speed_rad_s,
                   command_range=(0.0, 1.0)) -> np.ndarray:
    """Normalised rotor commands ``clip(sqrt(max(0, f_i) / Ct_i) / omega_max_i, lo, hi)`` for ``f = W [T, M]``.

    ``thrust_n`` (N), ``moment_n_m`` (3, N m, body FLU), ``inverse`` the n x 4 ``W``,
    ``thrust_coefficient_n_s2_rad2`` and ``max_rotor_speed_rad_s`` one value or one per
    rotor (> 0), ``command_range`` ``(lower, upper)`` with ``0 <= lower < upper``.
    """
    f = rotor_thrusts(thrust_n, moment_n_m, inverse)
    n = f.shape[0]
    ct = _per_rotor("thrust_coefficient_n_s2_rad2", thrust_coefficient_n_s2_rad2, n)
    w_max = _per_rotor("max_rotor_speed_rad_s", max_rotor_speed_rad_s, n)
    lo, hi = _command_range(command_range)
    return np.clip(np.sqrt(np.maximum(f, 0.0) / ct) / w_max, lo, hi)


@dataclass(frozen=True, eq=False)
class RotorAllocation:
    """A multirotor's allocation: effectiveness ``E``, inverse ``W``, rotor constants and command range.

    Immutable and validated (ValueError naming the field). Build it from rotor
    geometry (``RotorAllocation(positions, yaw_ratios, Ct, omega_max)``) or from a
    plant's parameters with :meth:`from_plant`. :meth:`commands` is the hot-path
    form of :func:`rotor_commands` (scalar arithmetic on cached floats; runs on
    AutoDiffXd scalars too).
    """

    rotor_positions_m: np.ndarray
    """(n, 3) rotor hub positions, body FLU (m), command order."""
    rotor_yaw_ratios_m: np.ndarray
    """(n,) signed yaw moment per unit thrust (m)."""
    thrust_coefficient_n_s2_rad2: np.ndarray
    """(n,) Ct per rotor (N/(rad/s)^2), > 0 (a scalar is broadcast)."""
    max_rotor_speed_rad_s: np.ndarray
    """(n,) omega_max per rotor (rad/s), > 0: the speed of command 1 (a scalar is broadcast)."""
    command_range: tuple[float, float] = (0.0, 1.0)
    """(lower, upper) normalised command clip, 0 <= lower < upper."""
    effectiveness: np.ndarray = field(init=False, repr=False)
    """Derived: the 4 x n effectiveness matrix E."""
    inverse: np.ndarray = field(init=False, repr=False)
    """Derived: the n x 4 W with E W = I."""

    def __post_init__(self):
        set_ = object.__setattr__
        E = effectiveness_matrix(self.rotor_positions_m, self.rotor_yaw_ratios_m)
        n = E.shape[1]
        W = wrench_to_thrust(E)
        set_(self, "rotor_positions_m", checks.readonly(_rows3("rotor_positions_m", self.rotor_positions_m)))
        set_(self, "rotor_yaw_ratios_m", checks.readonly(E[3].copy()))
        ct = _per_rotor("thrust_coefficient_n_s2_rad2", self.thrust_coefficient_n_s2_rad2, n)
        w_max = _per_rotor("max_rotor_speed_rad_s", self.max_rotor_speed_rad_s, n)
        set_(self, "thrust_coefficient_n_s2_rad2", checks.readonly(ct))
        set_(self, "max_rotor_speed_rad_s", checks.readonly(w_max))
        set_(self, "command_range", _command_range(self.command_range))
        set_(self, "effectiveness", checks.readonly(E))
        set_(self, "inverse", checks.readonly(W))
        # Hot path: W rows as float tuples, 1 / (Ct omega_max^2) per rotor (u^2 = f / (Ct omega_max^2)).
        set_(self, "_rows", tuple(tuple(r) for r in W.tolist()))
        set_(self, "_inv_full", tuple((1.0 / (c * w * w)) for c, w in zip(ct.tolist(), w_max.tolist())))

    @classmethod
    def from_plant(cls, params, command_range=(0.0, 1.0)) -> "RotorAllocation":
        """The allocation of a multirotor plant's parameters (``QuadrotorParameters``: geometry, Ct, omega_max)."""
        return cls(params.rotor_positions_m, params.rotor_yaw_ratios_m, params.thrust_coefficient_n_s2_rad2,
                   params.max_rotor_speed_rad_s, command_range)

    @property
    def rotor_count(self) -> int:
        """n."""
        return len(self._rows)

    def thrusts(self, thrust_n, moment_n_m) -> list:
        """The demanded rotor thrusts ``W [T, M]`` (N) as a list (no clipping)."""
        mx, my, mz = moment_n_m
        return [a * thrust_n + b * mx + c * my + d * mz for a, b, c, d in self._rows]

    def commands(self, thrust_n, moment_n_m) -> list:
        """The normalised rotor commands (list of n) for collective ``thrust_n`` (N) and body ``moment_n_m`` (N m).

        The saturation rule of the module docstring: negative demanded thrust gives
        zero speed, and each command is clipped to ``command_range``.
        """
        lo, hi = self.command_range
        mx, my, mz = moment_n_m
        out = []
        for (a, b, c, d), k in zip(self._rows, self._inv_full):
            f = a * thrust_n + b * mx + c * my + d * mz
            zero = f - f  # 0 of f's scalar type (AutoDiffXd keeps a zero gradient)
            u = select(f > 0.0, lambda: _sqrt(f * k), lambda: zero)
            out.append(select(u < lo, lambda: zero + lo, lambda: select(u > hi, lambda: zero + hi, lambda: u)))
        return out
