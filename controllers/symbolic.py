"""The math namespace of pydrake symbolic ``Expression`` scalars: the laws' branches as ``if_then_else``.

The control laws pick their math namespace by scalar type (``geometry._scalar``: floats and
AutoDiffXd branch in Python, evaluating one side). For ``Expression`` (and ``Variable``) scalars
:data:`SYMBOLIC_MATH` evaluates both sides and joins them with Drake's ``if_then_else``,
element by element for tuples, so a law instantiated on Variables is one branch-free Expression
per output (the RDD2 controller's C export, :mod:`qualification.export.c_law`, is made from it).
"""

from __future__ import annotations

from types import SimpleNamespace

from pydrake import symbolic

__all__ = ["SYMBOLIC_MATH", "is_symbolic", "select"]


def is_symbolic(x) -> bool:
    """Whether ``x`` is a pydrake symbolic scalar (``Expression`` or ``Variable``)."""
    return isinstance(x, (symbolic.Expression, symbolic.Variable))


def _join(condition, a, b):
    if isinstance(a, (tuple, list)):
        return type(a)(_join(condition, x, y) for x, y in zip(a, b))
    return symbolic.if_then_else(condition, symbolic.Expression(a), symbolic.Expression(b))


def select(condition, then, otherwise):
    """``if_then_else(condition, then(), otherwise())`` for a symbolic ``condition`` (a plain branch otherwise)."""
    if isinstance(condition, symbolic.Formula):
        return _join(condition, then(), otherwise())
    return then() if condition else otherwise()


SYMBOLIC_MATH = SimpleNamespace(
    select=select,
    sin=symbolic.sin,
    cos=symbolic.cos,
    tan=symbolic.tan,
    sqrt=symbolic.sqrt,
    atan=symbolic.atan,
    atan2=symbolic.atan2,
    acos=symbolic.acos,
    asin=symbolic.asin,
)
"""The namespace of :mod:`geometry._scalar`'s shape (``select`` and the elementary functions) for Expressions."""
