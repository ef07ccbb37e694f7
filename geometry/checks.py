"""Argument checks shared by every layer: bad input raises ``ValueError`` saying what and why.

Each check returns the converted value or raises ``ValueError`` naming the
argument, the expected range with its unit, and the value received:
:func:`real`, :func:`positive`, :func:`nonnegative` and :func:`finite_array` for
arguments, :func:`instance_of` for typed arguments, and :func:`validate_fields` (with
:class:`Bound` and :func:`bounded`) for the real fields of the parameter records.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def _float(name: str, value, unit: str) -> float:
    """``value`` as a float, bools refused: ``"<name> must be a real number[ <unit>], got <value!r>"``."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a real number{_unit(unit)}, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number{_unit(unit)}, got {value!r}") from None


def real(name: str, value, unit: str = "") -> float:
    """``value`` as a finite float (bools refused)."""
    x = _float(name, value, unit)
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


def instance_of(name: str, value, cls):
    """``value`` itself when it is a ``cls``; ValueError naming ``name``, the type and the value otherwise."""
    if not isinstance(value, cls):
        article = "an" if cls.__name__[:1].lower() in ("a", "e", "i", "o", "u") else "a"
        raise ValueError(f"{name} must be {article} {cls.__name__}, got {type(value).__name__}: {value!r}")
    return value


# --- validated dataclass fields ----------------------------------------------------------------


class Bound(NamedTuple):
    """The accepted range of a real field: ``lo`` (open when ``lo_open``) up to ``hi``, either side optional."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False

    def describe(self) -> str:
        """``"finite"``, or e.g. ``"finite and > 0"``, ``"finite and >= 0 and <= 1"``."""
        parts = ["finite"]
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {self.lo:g}")
        if self.hi is not None:
            parts.append(f"<= {self.hi:g}")
        return " and ".join(parts)

    def contains(self, x: float) -> bool:
        """Whether the float ``x`` is finite and within the bound."""
        if not math.isfinite(x):
            return False
        if self.lo is not None and not (x > self.lo if self.lo_open else x >= self.lo):
            return False
        return self.hi is None or x <= self.hi


FINITE = Bound()
"""Any finite real."""
POSITIVE = Bound(lo=0.0, lo_open=True)
"""Finite and > 0."""
NONNEGATIVE = Bound(lo=0.0)
"""Finite and >= 0."""
UNIT_INTERVAL = Bound(lo=0.0, hi=1.0)
"""Finite and in [0, 1]."""


def bounded(name: str, value, bound: Bound = FINITE, unit: str = "") -> float:
    """``value`` as a finite float within ``bound`` (bools refused).

    The wording of the parameter records: ``"<name> must be a real number[ <unit>], got <value!r>"``
    (as :func:`real`) and ``"<name> must be finite and > 0[ (<unit>)], got <value!r>"``, the value as given.
    """
    x = _float(name, value, unit)
    if not bound.contains(x):
        raise ValueError(f"{name} must be {bound.describe()}{' (' + unit + ')' if unit else ''}, got {value!r}")
    return x


def validate_fields(obj, spec, owner: str | None = None) -> None:
    """Check and store the real fields of a (frozen) dataclass instance, in ``spec`` order.

    ``spec`` maps a field name to a :class:`Bound`, or to ``(Bound, unit)``. Each field is
    converted with :func:`bounded` under the name ``"<owner>.<field>"`` (``owner`` defaults to
    the class name; ``""`` names the bare field) and written back with ``object.__setattr__``,
    so it works in ``__post_init__`` of a frozen dataclass. The first bad field raises.
    """
    owner = type(obj).__name__ if owner is None else owner
    prefix = f"{owner}." if owner else ""
    for name, entry in spec.items():
        bound, unit = entry if isinstance(entry, tuple) and not isinstance(entry, Bound) else (entry, "")
        object.__setattr__(obj, name, bounded(prefix + name, getattr(obj, name), bound, unit))


def vector(name: str, value, n: int) -> np.ndarray:
    """``value`` as an owned float array of exactly ``n`` finite entries."""
    a = finite_array(name, value)
    if a.shape != (n,):
        raise ValueError(f"{name} must have {n} entries, got shape {a.shape}: {a.tolist()}")
    return a


def store(obj, name: str, value) -> None:
    """Set attribute ``name`` of a frozen dataclass instance (its ``__post_init__`` storing a checked value)."""
    object.__setattr__(obj, name, value)
