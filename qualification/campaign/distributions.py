"""The distributions a campaign draws its dispersions from: parsed from a TOML value, drawn from a generator.

A dispersion is a plain number (a constant) or a table naming its ``distribution``::

    { distribution = "normal", mean = 2.0, std = 0.1, low = 1.7, high = 2.3 }   # low/high: truncation
    { distribution = "uniform", low = 0.9, high = 1.1 }
    { distribution = "choice", values = [0.0, 5.0, 10.0], weights = [2, 1, 1] }   # weights optional
    { distribution = "integer", low = 0, high = 4294967295 }                      # inclusive

A vector parameter (three axes) takes one of these for every axis (drawn independently) or a list of three,
one per axis (:func:`parse_vector`), e.g. ``[0.0, { distribution = "uniform", low = -0.1, high = 0.1 }, 0.0]``.

A truncated normal is drawn by inversion (one uniform per value: ``x = mean + std Phi^-1(u')`` with ``u'``
uniform between ``Phi(a)`` and ``Phi(b)``), so a draw costs the same whatever the truncation. Every
distribution knows its support (:meth:`support`): the campaign checks it against the physical range of the
parameter it disperses, so a normal mass without a lower truncation is an error, not a negative mass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr, ndtri

DISTRIBUTIONS = ("normal", "uniform", "choice", "integer")
MIN_TRUNCATED_MASS = 1e-9
"""A truncated normal keeps at least this probability mass (otherwise its bounds are an error)."""


class DistributionError(ValueError):
    """A bad distribution; ``key`` is the offending field (None: the whole value), ``value`` what was given."""

    def __init__(self, key, message: str, value):
        super().__init__(message)
        self.key, self.message, self.value = key, message, value


def _number(table: dict, key: str, default=...) -> float:
    if key not in table:
        if default is ...:
            raise DistributionError(key, "is missing", None)
        return default
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise DistributionError(key, "must be a finite number", value)
    return float(value)


@dataclass(frozen=True)
class Constant:
    value: float

    def support(self) -> tuple[float, float]:
        return self.value, self.value

    def draw(self, rng: np.random.Generator, size: int) -> list:
        return [self.value] * size


@dataclass(frozen=True)
class Normal:
    mean: float
    std: float
    low: float = -math.inf
    high: float = math.inf

    def support(self) -> tuple[float, float]:
        return self.low, self.high

    def draw(self, rng: np.random.Generator, size: int) -> list:
        a, b = ndtr((self.low - self.mean) / self.std), ndtr((self.high - self.mean) / self.std)
        u = a + (b - a) * rng.random(size)
        x = self.mean + self.std * ndtri(u)
        return np.clip(x, self.low, self.high).tolist()


@dataclass(frozen=True)
class Uniform:
    low: float
    high: float

    def support(self) -> tuple[float, float]:
        return self.low, self.high

    def draw(self, rng: np.random.Generator, size: int) -> list:
        return (self.low + (self.high - self.low) * rng.random(size)).tolist()


@dataclass(frozen=True)
class Choice:
    values: tuple
    weights: tuple

    def support(self) -> tuple[float, float]:
        return min(self.values), max(self.values)

    def draw(self, rng: np.random.Generator, size: int) -> list:
        index = rng.choice(len(self.values), size=size, p=np.asarray(self.weights))
        return [self.values[i] for i in index.tolist()]


@dataclass(frozen=True)
class Integer:
    low: int
    high: int

    def support(self) -> tuple[float, float]:
        return self.low, self.high

    def draw(self, rng: np.random.Generator, size: int) -> list:
        return [int(v) for v in rng.integers(self.low, self.high, size=size, endpoint=True, dtype=np.uint64)]


@dataclass(frozen=True)
class PerAxis:
    """One distribution per component of a vector parameter (a TOML list of numbers and tables)."""

    axes: tuple

    def support(self) -> tuple[float, float]:
        return min(d.support()[0] for d in self.axes), max(d.support()[1] for d in self.axes)

    def draw(self, rng: np.random.Generator, size: int) -> list:
        return [d.draw(rng, 1)[0] for d in self.axes]


def parse_vector(value, size: int):
    """A vector parameter's distribution: one for every component, or a list of ``size``, one per component."""
    if not isinstance(value, list):
        return parse(value)
    if len(value) != size:
        raise DistributionError(None, f"must be one distribution for all {size} components or a list of {size}", value)
    axes = []
    for i, item in enumerate(value):
        try:
            axes.append(parse(item))
        except DistributionError as err:
            raise DistributionError(f"[{i}]" if err.key is None else f"[{i}].{err.key}", err.message, err.value) from None
    return PerAxis(tuple(axes))


KEYS = {"normal": ("mean", "std", "low", "high"), "uniform": ("low", "high"), "choice": ("values", "weights"),
        "integer": ("low", "high")}
"""The keys of each distribution's table (besides ``distribution``)."""


def parse(value):
    """The distribution of one dispersion's TOML value; :class:`DistributionError` when it is not one."""
    if isinstance(value, bool) or isinstance(value, str):
        raise DistributionError(None, "must be a number or a distribution table", value)
    if isinstance(value, (int, float)):
        if not math.isfinite(float(value)):
            raise DistributionError(None, "must be finite", value)
        return Constant(value if isinstance(value, int) else float(value))
    if not isinstance(value, dict):
        raise DistributionError(None, "must be a number or a distribution table", value)
    kind = value.get("distribution")
    if kind not in DISTRIBUTIONS:
        raise DistributionError("distribution", f"must be one of {', '.join(DISTRIBUTIONS)}", kind)
    for key in value:
        if key != "distribution" and key not in KEYS[kind]:
            raise DistributionError(key, f"is not a parameter of a {kind} distribution (valid: "
                                         f"{', '.join(KEYS[kind])})", value[key])
    if kind == "normal":
        std = _number(value, "std")
        if not std > 0:
            raise DistributionError("std", "must be > 0", value["std"])
        d = Normal(_number(value, "mean"), std, _number(value, "low", -math.inf), _number(value, "high", math.inf))
        if not d.low < d.high:
            raise DistributionError("high", f"must be > low = {d.low:g}", value.get("high"))
        mass = ndtr((d.high - d.mean) / std) - ndtr((d.low - d.mean) / std)
        if not mass >= MIN_TRUNCATED_MASS:
            raise DistributionError("low", f"and high keep a probability of {mass:.3g} of the normal (at least "
                                           f"{MIN_TRUNCATED_MASS:g}): the truncation is too far from the mean",
                                    [value.get("low"), value.get("high")])
        return d
    if kind == "uniform":
        d = Uniform(_number(value, "low"), _number(value, "high"))
        if not d.low < d.high:
            raise DistributionError("high", f"must be > low = {d.low:g}", value["high"])
        return d
    if kind == "integer":
        bounds = []
        for key in ("low", "high"):
            v = value.get(key)
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < 2 ** 64:
                raise DistributionError(key, "must be an integer in [0, 2^64)", v)
            bounds.append(v)
        if not bounds[0] <= bounds[1]:
            raise DistributionError("high", f"must be >= low = {bounds[0]}", bounds[1])
        return Integer(*bounds)
    values = value.get("values")
    if not isinstance(values, list) or not values:
        raise DistributionError("values", "must be a non-empty list of numbers", values)
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise DistributionError("values", "must hold finite numbers only", values)
    weights = value.get("weights", [1.0] * len(values))
    if (not isinstance(weights, list) or len(weights) != len(values)
            or any(isinstance(w, bool) or not isinstance(w, (int, float)) or not (math.isfinite(w) and w >= 0)
                   for w in weights) or not sum(weights) > 0):
        raise DistributionError("weights", f"must be {len(values)} finite numbers >= 0 with a positive sum", weights)
    total = math.fsum(weights)
    return Choice(tuple(values), tuple(w / total for w in weights))
