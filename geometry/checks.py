"""Argument checks shared by every layer: one wording for every "bad input" error.

Each check returns the converted value or raises ``ValueError`` naming the
argument, the expected range with its unit, and the value received.
"""

from __future__ import annotations

import math

import numpy as np


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def real(name: str, value, unit: str = "") -> float:
    """``value`` as a finite float (bools refused)."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a real number{_unit(unit)}, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number{_unit(unit)}, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    return x


def positive(name: str, value, unit: str = "") -> float:
    """``value`` as a finite float > 0."""
    x = real(name, value, unit)
    if not x > 0.0:
        raise ValueError(f"{name} must be > 0{_unit(unit)}, got {x}")
    return x


def nonnegative(name: str, value, unit: str = "") -> float:
    """``value`` as a finite float >= 0."""
    x = real(name, value, unit)
    if not x >= 0.0:
        raise ValueError(f"{name} must be >= 0{_unit(unit)}, got {x}")
    return x


def finite_array(name: str, value) -> np.ndarray:
    """``value`` as an owned float array whose entries are all finite (the first bad index is named)."""
    try:
        a = np.asarray(value)
    except ValueError:  # ragged nested sequences
        raise ValueError(f"{name} must be a rectangular array of real numbers, got {value!r}") from None
    if a.dtype.kind not in "biuf":
        raise ValueError(f"{name} must be real numbers, got dtype {a.dtype}: {value!r}")
    a = np.array(a, dtype=float)
    bad = ~np.isfinite(a)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"{name} must be finite; {name}[{', '.join(map(str, idx))}] = {a[idx]}")
    return a


def readonly(a: np.ndarray) -> np.ndarray:
    """``a`` with its write flag cleared (returned for chaining)."""
    a.setflags(write=False)
    return a


def vector(name: str, value, n: int) -> np.ndarray:
    """``value`` as an owned float array of exactly ``n`` finite entries."""
    a = finite_array(name, value)
    if a.shape != (n,):
        raise ValueError(f"{name} must have {n} entries, got shape {a.shape}: {a.tolist()}")
    return a


def store(obj, name: str, value) -> None:
    """Set attribute ``name`` of a frozen dataclass instance (its ``__post_init__`` storing a checked value)."""
    object.__setattr__(obj, name, value)
