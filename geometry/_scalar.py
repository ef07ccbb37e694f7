"""Scalar-type dispatch and argument checking shared by the geometry modules.

Every geometry function runs on float arrays and on numpy object arrays whose
entries are pydrake ``AutoDiffXd`` (and symbolic ``Expression`` wherever no
branch depends on a value), so that Drake can linearise through it. The math is
written on Python scalars taken out of the array with ``tolist()``: arithmetic
operators work for all scalar types, and the transcendental functions come from
the namespace :func:`scalar_math` picks once per call (``math`` for floats, numpy
ufuncs, which call the element's own method, for objects). Nothing here imports
Drake.

Branches compare values (``if t2 < 1e-8``): AutoDiffXd compares its value, so
derivatives stay right on both sides of a series branch; ``Expression`` cannot
be compared and raises there.

Two scalar helpers serve the control laws as well: :func:`clip` (any scalar type
that compares, so floats and AutoDiffXd) and :func:`wrap_angle` (floats).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

def select(condition, then, otherwise):
    """``then()`` if ``condition`` else ``otherwise()``: a value branch that evaluates one side only.

    Laws write their branches through ``m.select`` of their math namespace, so a symbolic
    namespace (pydrake ``Expression``, outside this package) can turn them into ``if_then_else``.
    """
    return then() if condition else otherwise()


def share(values):
    """``values`` unchanged: the point where a symbolic namespace names shared intermediate values."""
    return values


FUNCTIONS = ("sin", "cos", "tan", "sqrt", "atan", "atan2", "acos", "asin")
"""The elementary functions every math namespace provides (beside ``select`` and ``share``)."""

FLOAT_MATH = SimpleNamespace(
    select=select,
    share=share,
    sin=math.sin,
    cos=math.cos,
    tan=math.tan,
    sqrt=math.sqrt,
    atan=math.atan,
    atan2=math.atan2,
    acos=math.acos,
    asin=math.asin,
)

OBJECT_MATH = SimpleNamespace(
    select=select,
    share=share,
    sin=np.sin,
    cos=np.cos,
    tan=np.tan,
    sqrt=np.sqrt,
    atan=np.arctan,
    atan2=np.arctan2,
    acos=np.arccos,
    asin=np.arcsin,
)


def clip(x, lo, hi):
    """``x`` limited to ``[lo, hi]``: ``lo`` below, ``hi`` above, ``x`` itself otherwise.

    Plain comparisons, so it runs on floats and on AutoDiffXd (which compares its value; a
    clipped result is the constant bound, with zero derivative). No check that ``lo <= hi``.
    """
    return lo if x < lo else (hi if x > hi else x)


def wrap_angle(angle: float) -> float:
    """``atan2(sin a, cos a)``: the float angle in [-pi, pi] (rad)."""
    return math.atan2(math.sin(angle), math.cos(angle))


def scalar_math(*arrays: np.ndarray) -> SimpleNamespace:
    """The function namespace for the scalar type of ``arrays`` (floats unless any is object)."""
    for a in arrays:
        if a.dtype == object:
            return OBJECT_MATH
    return FLOAT_MATH


def _as_array(x, name: str) -> np.ndarray:
    a = np.asarray(x)
    if a.dtype == object:
        return a
    if a.dtype.kind not in "biuf":
        raise ValueError(f"{name} must be real numbers, got dtype {a.dtype}")
    return a.astype(float, copy=False)


def vector(x, n: int, name: str) -> np.ndarray:
    """``x`` as a length-``n`` array (float, or object for AutoDiffXd); ValueError naming ``name`` otherwise."""
    a = _as_array(x, name)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got shape {a.shape}: {x!r}")
    return a


def matrix(x, rows: int, cols: int, name: str) -> np.ndarray:
    """``x`` as a ``rows`` x ``cols`` array; ValueError naming ``name`` otherwise."""
    a = _as_array(x, name)
    if a.shape != (rows, cols):
        raise ValueError(f"{name} must have shape ({rows}, {cols}), got shape {a.shape}")
    return a


def value_of(s) -> float:
    """The float value of a scalar (AutoDiffXd's ``value()``, else ``float``)."""
    get = getattr(s, "value", None)
    return float(get()) if callable(get) else float(s)


def values(a: np.ndarray) -> np.ndarray:
    """A float array of the values of ``a`` (the array itself when it is already float)."""
    return a if a.dtype != object else np.vectorize(value_of, otypes=[float])(a)


UNIT_QUATERNION_TOLERANCE = 1e-6
"""Allowed | |q|^2 - 1 | for a quaternion that must be unit."""

ROTATION_MATRIX_TOLERANCE = 1e-6
"""Allowed max |R^T R - I| entry for a matrix that must be a rotation."""


def unit_quaternion(q, name: str = "q") -> np.ndarray:
    """``q`` as a (4,) unit quaternion [w, x, y, z]; ValueError naming ``name`` and the norm otherwise."""
    a = vector(q, 4, name)
    w, x, y, z = a.tolist()
    n2 = value_of(w * w + x * x + y * y + z * z)
    if not abs(n2 - 1.0) <= UNIT_QUATERNION_TOLERANCE:
        raise ValueError(
            f"{name} must be a unit quaternion [w, x, y, z]; got {[value_of(c) for c in (w, x, y, z)]}"
            f" with |q|^2 = {n2:.9g}"
        )
    return a


def rotation_matrix(R, name: str = "R") -> np.ndarray:
    """``R`` as a 3x3 rotation matrix; ValueError naming ``name`` when not orthonormal with det +1."""
    a = matrix(R, 3, 3, name)
    v = values(a)
    err = float(np.max(np.abs(v.T @ v - np.eye(3))))
    if not err <= ROTATION_MATRIX_TOLERANCE or not np.linalg.det(v) > 0.0:
        raise ValueError(
            f"{name} must be a rotation matrix (orthonormal, det +1); max |R^T R - I| = {err:.3g}, "
            f"det = {float(np.linalg.det(v)):.6g}"
        )
    return a
