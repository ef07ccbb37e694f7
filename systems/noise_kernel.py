"""The sensors' normal deviates, compiled: :class:`systems.noise.NormalSource` draws through :func:`normals`.

The same integers as :func:`systems.noise.standard_normal` (SplitMix64 at the channel's precomputed base plus
``2 index GOLDEN``, numba's ``uint64`` arithmetic wrapping modulo 2^64 as the definition masks) and the same
Box-Muller with the platform libm's ``log``, ``sqrt`` and ``cos``: the deviates are the definition's bit for bit
(tested). Float only; numba nopython with an on-disk cache.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import kernel
from .noise import GOLDEN, MASK64, MIX1, MIX2

_STEP = np.uint64((2 * GOLDEN) & MASK64)
_GOLDEN = np.uint64(GOLDEN)
_MIX1 = np.uint64(MIX1)
_MIX2 = np.uint64(MIX2)
_UNIT = 2.0**-53
_TWO_PI = 2.0 * math.pi


@kernel()
def normals(bases, index, out):
    """The standard normal deviate of sample ``index`` (an int in [0, 2^47)) for each channel base of ``bases``
    (uint64, :func:`systems.noise.channel_base`) into ``out``; returns it."""
    step = np.uint64(index) * _STEP
    for i in range(bases.shape[0]):
        z = bases[i] + step
        y = z + _GOLDEN
        z = (z ^ (z >> np.uint64(30))) * _MIX1
        z = (z ^ (z >> np.uint64(27))) * _MIX2
        z = z ^ (z >> np.uint64(31))
        y = (y ^ (y >> np.uint64(30))) * _MIX1
        y = (y ^ (y >> np.uint64(27))) * _MIX2
        y = y ^ (y >> np.uint64(31))
        u1 = (float(z >> np.uint64(11)) + 0.5) * _UNIT
        u2 = (float(y >> np.uint64(11)) + 0.5) * _UNIT
        out[i] = math.sqrt(-2.0 * math.log(u1)) * math.cos(_TWO_PI * u2)
    return out
