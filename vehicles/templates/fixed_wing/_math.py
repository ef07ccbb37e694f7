"""Scalar-type dispatch of the fixed-wing math: floats, numpy float arrays (sweeps) and AutoDiffXd."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from pydrake.autodiffutils import AutoDiffXd

_FLOAT_MATH = SimpleNamespace(sqrt=math.sqrt, atan2=math.atan2, sin=math.sin, cos=math.cos, tanh=math.tanh)
_ARRAY_MATH = SimpleNamespace(sqrt=np.sqrt, atan2=np.arctan2, sin=np.sin, cos=np.cos, tanh=np.tanh)
"""numpy ufuncs, elementwise on float arrays (e.g. a coefficient sweep over alpha)."""


def _ad(x) -> AutoDiffXd:
    return x if isinstance(x, AutoDiffXd) else AutoDiffXd(float(x))


_SCALAR_MATH = SimpleNamespace(
    sqrt=lambda x: _ad(x).sqrt(), atan2=lambda y, x: _ad(y).atan2(x), sin=lambda x: _ad(x).sin(),
    cos=lambda x: _ad(x).cos(), tanh=lambda x: _ad(x).tanh())
"""AutoDiffXd's own methods (floats mixed in are promoted): no numpy floating-point flags, e.g. at sqrt(0)."""


def math_of(x) -> SimpleNamespace:
    """The function namespace for the scalar ``x``: math (float, int), numpy (arrays), AutoDiffXd methods."""
    if isinstance(x, (float, int)):
        return _FLOAT_MATH
    return _ARRAY_MATH if isinstance(x, np.ndarray) else _SCALAR_MATH

