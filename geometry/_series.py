"""Even trigonometric coefficient functions with exact small-angle series.

The Lie-group closed forms are ratios such as ``(1 - cos t) / t**2`` whose
numerators cancel catastrophically near ``t = 0``. Each :class:`TrigCoefficient`
is declared once, as ``sum(c * t**p * f(t)) / (d * t**n)`` with ``f`` one of
``1``, ``sin`` and ``cos``; its Taylor series in ``s = t**2`` is derived from that
declaration with exact fractions, so the series and the closed form cannot
disagree. Below ``SERIES_T2`` (``t < 0.5`` rad) the series is used, with enough
terms that its truncation error is below 1e-19; above it the closed form, whose
cancellation error there is below about 1e-12 relative.

Both branches are smooth functions of ``s``, so AutoDiffXd derivatives are right
on both sides, and the series branch never takes ``sqrt(0)``.
"""

from __future__ import annotations

from fractions import Fraction
from math import factorial

SERIES_T2 = 0.25
"""Squared angle (rad^2) below which the series branch is used."""

SERIES_TERMS = 9


def _taylor(kind: str, power: int, order: int) -> dict[int, Fraction]:
    """Taylor coefficients {exponent: coefficient} of t**power * f(t) up to t**order."""
    out: dict[int, Fraction] = {}
    if kind == "1":
        out[power] = Fraction(1)
        return out
    start = 1 if kind == "sin" else 0
    for k in range(start, order + 1, 2):
        sign = -1 if (k // 2) % 2 else 1
        out[k + power] = Fraction(sign, factorial(k))
    return out


class TrigCoefficient:
    """``sum(c * t**p * f(t)) / (denominator * t**n)``, an even function of ``t``.

    ``terms`` is a sequence of ``(c, p, kind)`` with ``kind`` in ``"1"``,
    ``"sin"``, ``"cos"``. Call it with ``(t2, t, sin_t, cos_t)``; ``t``, ``sin_t``
    and ``cos_t`` are only read on the closed-form branch (pass ``None`` below
    ``SERIES_T2``). :meth:`series_derivative` gives ``dC/ds`` with ``s = t**2``.
    """

    def __init__(self, name: str, terms, t_power: int, denominator: int = 1):
        self.name = name
        self.terms = tuple((Fraction(c), p, k) for c, p, k in terms)
        self.t_power = t_power
        self.denominator = denominator
        order = t_power + 2 * SERIES_TERMS + 2
        total: dict[int, Fraction] = {}
        for c, p, kind in self.terms:
            for e, v in _taylor(kind, p, order).items():
                total[e] = total.get(e, Fraction(0)) + c * v
        coeffs = []
        for e in sorted(total):
            v = total[e]
            if v == 0:
                continue
            shifted = e - t_power
            if shifted < 0 or shifted % 2:
                raise ValueError(f"{name}: not an even function regular at 0 (term t^{shifted})")
            coeffs.append((shifted // 2, v / denominator))
        series = [0.0] * SERIES_TERMS
        for k, v in coeffs:
            if k < SERIES_TERMS:
                series[k] = float(v)
        self.series = tuple(series)
        self.derivative_series = tuple(k * c for k, c in enumerate(series))[1:]

    def __call__(self, t2, t=None, sin_t=None, cos_t=None):
        if t2 < SERIES_T2:
            return self.series_value(t2)
        return self.closed_form(t2, t, sin_t, cos_t)

    def series_value(self, t2):
        """The series branch (valid below ``SERIES_T2``)."""
        return _horner(self.series, t2)

    def closed_form(self, t2, t, sin_t, cos_t):
        """The closed-form branch (``t = sqrt(t2) > 0``)."""
        num = 0.0
        for c, p, kind in self.terms:
            f = 1.0 if kind == "1" else (sin_t if kind == "sin" else cos_t)
            num = num + float(c) * t**p * f
        return num / (self.denominator * t**self.t_power)

    def series_derivative(self, t2):
        """dC/d(t^2) from the series (valid below ``SERIES_T2``)."""
        return _horner(self.derivative_series, t2)

    def derivative_over_t(self, t2, t=None, sin_t=None, cos_t=None):
        """``C'(t) / t`` = ``2 dC/d(t^2)``, an even function of ``t``."""
        if t2 < SERIES_T2:
            return 2.0 * self.series_derivative(t2)
        n = self.t_power
        dnum = 0.0
        num = 0.0
        for c, p, kind in self.terms:
            c = float(c)
            if kind == "1":
                f, df = 1.0, 0.0
            elif kind == "sin":
                f, df = sin_t, cos_t
            else:
                f, df = cos_t, -sin_t
            num = num + c * t**p * f
            dnum = dnum + c * (p * t ** (p - 1) * f + t**p * df)
        # d/dt [num / t^n] = dnum / t^n - n num / t^(n+1)
        return (dnum / t**n - n * num / t ** (n + 1)) / (self.denominator * t)


def _bernoulli(count: int) -> list[Fraction]:
    """Bernoulli numbers B_0 .. B_{count-1} (B_1 = -1/2), exact."""
    b = [Fraction(1)]
    for m in range(1, count):
        b.append(-sum(Fraction(factorial(m + 1), factorial(k) * factorial(m + 1 - k)) * b[k] for k in range(m)) / (m + 1))
    return b


class HalfCotCoefficient:
    """``1/t^2 - cot(t/2) / (2 t)``: the second-order coefficient of the inverse SO(3) Jacobians.

    Its series is ``sum_{n>=1} (-1)^(n+1) B_2n t^(2n-2) / (2n)!`` (Bernoulli
    numbers); the closed form uses ``cot(t/2) = sin t / (1 - cos t)``, finite up
    to, not including, ``t = 2 pi`` where the Jacobian is singular.
    """

    def __init__(self):
        b = _bernoulli(2 * SERIES_TERMS + 2)
        self.series = tuple(
            float((-1) ** (n + 1) * b[2 * n] / factorial(2 * n)) for n in range(1, SERIES_TERMS + 1)
        )

    def __call__(self, t2, t=None, sin_t=None, cos_t=None):
        if t2 < SERIES_T2:
            return self.series_value(t2)
        return self.closed_form(t2, t, sin_t, cos_t)

    def series_value(self, t2):
        """The series branch (valid below ``SERIES_T2``)."""
        return _horner(self.series, t2)

    def closed_form(self, t2, t, sin_t, cos_t):
        """The closed-form branch (``0 < t < 2 pi``)."""
        return 1.0 / t2 - sin_t / ((1.0 - cos_t) * 2.0 * t)


def _horner(coeffs, x):
    acc = coeffs[-1]
    for c in reversed(coeffs[:-1]):
        acc = acc * x + c
    return acc


# sin t / t
SINC = TrigCoefficient("sin(t)/t", [(1, 0, "sin")], 1)
# (1 - cos t) / t^2
ONE_MINUS_COS = TrigCoefficient("(1-cos t)/t^2", [(1, 0, "1"), (-1, 0, "cos")], 2)
# (t - sin t) / t^3
T_MINUS_SIN = TrigCoefficient("(t-sin t)/t^3", [(1, 1, "1"), (-1, 0, "sin")], 3)
# (t^2/2 + cos t - 1) / t^4, which is also Barfoot's (t^2 + 2 cos t - 2) / (2 t^4)
COS_REMAINDER = TrigCoefficient(
    "(t^2/2+cos t-1)/t^4", [(Fraction(1, 2), 2, "1"), (1, 0, "cos"), (-1, 0, "1")], 4
)
# Barfoot's SE(3) Q-matrix third coefficient (the first two are T_MINUS_SIN and COS_REMAINDER)
Q3 = TrigCoefficient(
    "(t cos t+2t-3sin t)/(2t^5)", [(1, 1, "cos"), (2, 1, "1"), (-3, 0, "sin")], 5, 2
)
# 1/t^2 - cot(t/2)/(2t)
HALF_COT = HalfCotCoefficient()
