"""The math namespace of pydrake symbolic ``Expression`` scalars: the laws' branches as ``if_then_else``.

The control laws pick their math namespace by scalar type (``geometry._scalar``: floats and
AutoDiffXd branch in Python, evaluating one side). For ``Expression`` (and ``Variable``) scalars
:data:`SYMBOLIC_MATH` evaluates both sides and joins them with Drake's ``if_then_else``,
element by element for tuples, so a law instantiated on Variables is one branch-free Expression
per output (the RDD2 controller's C export, :mod:`qualification.export.c_law`, is made from it).

A law's Expression is a DAG: a selected value feeds many later terms. Written out as a tree it
grows exponentially with the number of branches in a row, so code generation records each
selected value as a named temporary instead: inside ``with temporaries() as tape:`` every
``select`` returns fresh Variables ``t<k>`` and appends ``(t<k>, if_then_else(...))`` to the
tape, in evaluation order, and ``share`` (called by the laws on intermediate values that many later
terms read) does the same for its values; outside the block both return the Expressions themselves.
"""

from __future__ import annotations

import contextlib
from types import SimpleNamespace

from pydrake import symbolic

from geometry._scalar import FUNCTIONS

__all__ = ["SYMBOLIC_MATH", "expression", "is_symbolic", "select", "share", "temporaries"]

_TAPES: list[list] = []


def is_symbolic(x) -> bool:
    """Whether ``x`` is a pydrake symbolic scalar (``Expression`` or ``Variable``)."""
    return isinstance(x, (symbolic.Expression, symbolic.Variable))


def expression(x) -> symbolic.Expression:
    """``x`` as an Expression (floats and Variables converted)."""
    return x if isinstance(x, symbolic.Expression) else symbolic.Expression(x)


@contextlib.contextmanager
def temporaries():
    """Record every symbolic ``select`` inside the block as a temporary; yields the tape ``[(Variable, Expression)]``."""
    tape: list = []
    _TAPES.append(tape)
    try:
        yield tape
    finally:
        _TAPES.pop()


def _join(condition, a, b):
    if isinstance(a, (tuple, list)):
        return type(a)(_join(condition, x, y) for x, y in zip(a, b))
    return _bind(symbolic.if_then_else(condition, expression(a), expression(b)))


def _bind(value):
    if not _TAPES or not isinstance(value, symbolic.Expression) or value.get_kind() in (
            symbolic.ExpressionKind.Constant, symbolic.ExpressionKind.Var):
        return value
    tape = _TAPES[-1]
    name = symbolic.Variable(f"t{len(tape)}")
    tape.append((name, value))
    return expression(name)


def share(values):
    """``values`` (a tuple or list), each recorded as a temporary inside :func:`temporaries`: the laws
    call it on intermediate values that many later terms read (``geometry._scalar.share``)."""
    return type(values)(_bind(v) for v in values)


def select(condition, then, otherwise):
    """``if_then_else(condition, then(), otherwise())`` for a symbolic ``condition`` (a plain branch otherwise)."""
    if isinstance(condition, symbolic.Formula):
        return _join(condition, then(), otherwise())
    return then() if condition else otherwise()


SYMBOLIC_MATH = SimpleNamespace(select=select, share=share, **{name: getattr(symbolic, name) for name in FUNCTIONS})
"""The namespace of :mod:`geometry._scalar`'s shape (``select`` and the elementary functions) for Expressions."""
