"""Qualification criteria: one record per check, with the measured value, the limit and a verdict.

Every stage is checked even when an earlier one fails: checks are values, not
assertions, and a check that cannot be evaluated (a missing signal, a NaN) is a
failing check with that reason, never an exception.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class Check:
    """One criterion: ``passed`` when ``value`` satisfies ``relation limit``."""

    stage: str
    name: str
    passed: bool
    value: float | None
    limit: float | None
    relation: str
    unit: str = ""
    detail: str = ""

    def as_dict(self) -> dict:
        d = asdict(self)
        for key in ("value", "limit"):
            if d[key] is not None and not math.isfinite(d[key]):
                d[key] = str(d[key])  # JSON has no NaN/inf
        return d

    def describe(self) -> str:
        if self.value is None:
            return self.detail
        limit = "" if self.limit is None else f" {self.relation} {self.limit:g}"
        return f"{self.value:.6g}{(' ' + self.unit) if self.unit else ''}{limit}" + (f" ({self.detail})" if self.detail else "")


_RELATIONS = {
    "<=": lambda v, l: v <= l,
    "<": lambda v, l: v < l,
    ">=": lambda v, l: v >= l,
    ">": lambda v, l: v > l,
    "==": lambda v, l: v == l,
}


def compare(stage: str, name: str, value, relation: str, limit, unit: str = "", detail: str = "") -> Check:
    """A numeric check; a non-finite value fails with that reason."""
    v = float(value)
    if not math.isfinite(v):
        return Check(stage, name, False, v, float(limit), relation, unit, detail or "value is not finite")
    return Check(stage, name, bool(_RELATIONS[relation](v, float(limit))), v, float(limit), relation, unit, detail)


def within(stage: str, name: str, value, low, high, unit: str = "", detail: str = "") -> Check:
    """``low <= value <= high``."""
    v = float(value)
    ok = bool(math.isfinite(v) and low <= v <= high)
    return Check(stage, name, ok, v, None, f"in [{low:g}, {high:g}]", unit, detail or f"band [{low:g}, {high:g}]")


def condition(stage: str, name: str, passed: bool, detail: str) -> Check:
    """A yes/no check with a human-readable reason."""
    return Check(stage, name, bool(passed), None, None, "", "", detail)


def guarded(stage: str, name: str, evaluate) -> Check:
    """``evaluate()`` (returning a Check), or a failing check naming the error it raised."""
    try:
        return evaluate()
    except Exception as err:  # a check must never stop the others
        return Check(stage, name, False, None, None, "", "", f"could not evaluate: {type(err).__name__}: {err}")
