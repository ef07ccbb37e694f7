"""Deterministic, counter-based sensor noise: a normal deviate is a pure function of (seed, channel, index).

Generator
---------
Nothing is carried from one sample to the next: the deviate of sample ``index``
on ``channel`` under ``seed`` is computed from those three integers alone, so a
run is reproducible in any process, on any platform, in any order of evaluation,
and a sensor can be restarted at any sample.

1. The seed picks a 64-bit key, ``key = mix64(seed XOR GOLDEN)``.
2. Each (channel, index, draw) names a distinct 64-bit counter
   ``counter = channel * 2^48 + 2 index + draw`` (draw 0 or 1; ``0 <= channel <
   2^16``, ``0 <= index < 2^47``).
3. The 64-bit word is SplitMix64 at that counter: ``mix64(key + counter *
   GOLDEN mod 2^64)``, with ``GOLDEN = 0x9E3779B97F4A7C15`` (odd) and ``mix64``
   Stafford's "variant 13" finaliser (the one in SplitMix64 and in Java's
   ``SplittableRandom``). Both steps are bijections of the 64-bit words, so two
   different (channel, index, draw) never give the same word under one seed:
   channels cannot collide, whatever the indices.
4. The top 53 bits give a uniform ``u = (w >> 11 + 1/2) 2^-53``, strictly inside
   (0, 1) (no ``log(0)``), exactly representable.
5. Box-Muller, cosine branch: ``z = sqrt(-2 ln u1) cos(2 pi u2)`` with ``u1``
   from draw 0 and ``u2`` from draw 1. ``|z| <= 8.7``.

For one channel the counters 2k, 2k+1, ... run through the SplitMix64 sequence
itself, whose output passes BigCrush; channels are disjoint 2^48-long stretches of
it. The integer part is exact everywhere; ``log``, ``sqrt`` and ``cos`` come from
the platform's libm (``math``) in :func:`standard_normal` and :class:`NormalSource`
and from numpy in :func:`standard_normals`: each path is bit-reproducible on one
platform, and the two paths agree to a few units in the last place.

This replaces the reference's ``standardNormalNoise`` (a ``sin``-hash of the
floating-point ``time/period``, rdd2.md §7.4), whose phase reaches 1e10 late in a
run and so agrees between implementations only to about 1e-6; the integer
counter has no such drift. The reference's channel numbers are kept as names
(:data:`systems.sensor_registry.CHANNELS`), without its one collision.

Scaling
-------
A sensor is told a covariance ``Sigma`` (discrete, per sample) or a continuous
spectral density ``Q``; :func:`covariance` validates either (symmetric, positive
semi-definite) and :func:`covariance_factor` returns ``L`` with ``L L^T =
Sigma`` (the exact square roots of a diagonal, else the symmetric eigen-factor),
so ``L z`` has exactly the declared covariance. White noise sampled every ``dt``
from a density ``Q`` has ``Sigma = Q / dt``; a random walk stepped every ``dt``
has increments of ``Sigma = Q dt`` (:func:`white_noise_covariance`,
:func:`random_walk_covariance`).
"""

from __future__ import annotations

import math
import operator

import numpy as np

from geometry import checks

MASK64 = (1 << 64) - 1
GOLDEN = 0x9E3779B97F4A7C15
"""The SplitMix64 increment (2^64 / golden ratio, odd)."""
MIX1 = 0xBF58476D1CE4E5B9
MIX2 = 0x94D049BB133111EB
CHANNEL_BITS = 16
"""Channels are integers in [0, 2^16)."""
INDEX_BITS = 47
"""Sample indices are integers in [0, 2^47) (4400 years at 1 kHz)."""
MAX_CHANNEL = (1 << CHANNEL_BITS) - 1
MAX_INDEX = (1 << INDEX_BITS) - 1
_CHANNEL_SHIFT = 64 - CHANNEL_BITS
_UNIT = 2.0**-53
_TWO_PI = 2.0 * math.pi


def mix64(z: int) -> int:
    """Stafford's variant-13 64-bit finaliser (SplitMix64's output function): a bijection of [0, 2^64)."""
    z = ((z ^ (z >> 30)) * MIX1) & MASK64
    z = ((z ^ (z >> 27)) * MIX2) & MASK64
    return z ^ (z >> 31)


def check_integer(name: str, value, lo: int, hi: int) -> int:
    """``value`` as an int in [lo, hi]; integral floats accepted, bools refused; else ValueError naming ``name``."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    try:
        i = operator.index(value)
    except TypeError:
        if isinstance(value, (float, np.floating)) and math.isfinite(value) and float(value).is_integer():
            i = int(value)
        else:
            raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}") from None
    if not lo <= i <= hi:
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    return int(i)


def seed_key(seed) -> int:
    """The 64-bit key of ``seed`` (an integer in [0, 2^64); an integral float such as 20260818.0 is accepted)."""
    return mix64(check_integer("seed", seed, 0, MASK64) ^ GOLDEN)


def channel_base(key: int, channel) -> int:
    """``key + channel 2^48 GOLDEN mod 2^64``: the SplitMix64 state of (channel, index 0, draw 0)."""
    c = check_integer("channel", channel, 0, MAX_CHANNEL)
    return (key + ((c << _CHANNEL_SHIFT) * GOLDEN)) & MASK64


def word(seed, channel, index, draw: int = 0) -> int:
    """The 64-bit word of (``seed``, ``channel``, ``index``, ``draw`` in {0, 1})."""
    i = check_integer("index", index, 0, MAX_INDEX)
    d = check_integer("draw", draw, 0, 1)
    return mix64((channel_base(seed_key(seed), channel) + (2 * i + d) * GOLDEN) & MASK64)


def uniform(seed, channel, index, draw: int = 0) -> float:
    """The uniform deviate in (0, 1) of (``seed``, ``channel``, ``index``, ``draw``)."""
    return ((word(seed, channel, index, draw) >> 11) + 0.5) * _UNIT


def standard_normal(seed, channel, index) -> float:
    """The standard normal deviate of (``seed``, ``channel``, ``index``): Box-Muller of draws 0 and 1."""
    u1 = uniform(seed, channel, index, 0)
    u2 = uniform(seed, channel, index, 1)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(_TWO_PI * u2)


def standard_normals(seed, channel, indices) -> np.ndarray:
    """Vectorised :func:`standard_normal`: ``channel`` and ``indices`` broadcast (float64 array).

    The integers are exact (numpy uint64 arithmetic wraps modulo 2^64); the
    transcendental functions are numpy's, so entries agree with the scalar path
    to a few ulp.
    """
    key = seed_key(seed)
    c = np.asarray(channel)
    i = np.asarray(indices)
    for name, a, hi in (("channel", c, MAX_CHANNEL), ("indices", i, MAX_INDEX)):
        if a.dtype.kind not in "iu":
            raise ValueError(f"{name} must be integers, got dtype {a.dtype}")
        if a.size and (a.min() < 0 or a.max() > hi):
            raise ValueError(f"{name} must lie in [0, {hi}], got range [{a.min()}, {a.max()}]")
    shape = np.broadcast_shapes(c.shape, i.shape)
    # 1-D arrays throughout: numpy wraps uint64 arrays silently, but warns on scalar overflow.
    c = np.broadcast_to(c, shape).astype(np.uint64).reshape(-1)
    i = np.broadcast_to(i, shape).astype(np.uint64).reshape(-1)
    g = np.uint64(GOLDEN)
    base = np.uint64(key) + (c << np.uint64(_CHANNEL_SHIFT)) * g + (i << np.uint64(1)) * g
    words = [_mix64_array(base), _mix64_array(base + g)]
    u1, u2 = (((w >> np.uint64(11)).astype(np.float64) + 0.5) * _UNIT for w in words)
    return (np.sqrt(-2.0 * np.log(u1)) * np.cos(_TWO_PI * u2)).reshape(shape)


def _mix64_array(z: np.ndarray) -> np.ndarray:
    z = (z ^ (z >> np.uint64(30))) * np.uint64(MIX1)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(MIX2)
    return z ^ (z >> np.uint64(31))


class NormalSource:
    """Standard normal deviates for a fixed tuple of ``channels`` under ``seed``: the sensors' hot path.

    ``draw(index)`` returns one deviate per channel, in channel order, as a list
    of floats: ``[standard_normal(seed, c, index) for c in channels]``, bit for
    bit, with the channels' SplitMix64 states precomputed. ``enabled=False``
    gives zeros (the noiseless diagnostic run).
    """

    __slots__ = ("channels", "enabled", "_bases", "_zeros", "_normals")

    def __init__(self, seed, channels, enabled: bool = True):
        key = seed_key(seed)
        self.channels = tuple(check_integer("channel", c, 0, MAX_CHANNEL) for c in channels)
        if len(set(self.channels)) != len(self.channels):
            raise ValueError(f"channels must be distinct, got {list(self.channels)}")
        self.enabled = bool(enabled)
        self._bases = np.array([channel_base(key, c) for c in self.channels], dtype=np.uint64)
        self._zeros = [0.0] * len(self.channels)
        from .noise_kernel import normals  # the kernel module reads this module's constants

        self._normals = normals

    def draw(self, index: int) -> list:
        """The deviates of sample ``index`` (a non-negative int below 2^47; not checked here), through the
        compiled :func:`systems.noise_kernel.normals` (the same numbers bit for bit)."""
        if not self.enabled:
            return self._zeros[:]
        return self._normals(self._bases, index, np.empty(len(self._bases))).tolist()


# --- covariances ----------------------------------------------------------------------------

PSD_TOLERANCE = 1e-12
"""Relative tolerance of the symmetry and positive-semi-definiteness checks (times max(1, max |entry|))."""


def covariance(name: str, value, n: int, unit: str = "") -> np.ndarray:
    """``value`` as a read-only n x n symmetric positive semi-definite matrix (float64).

    Accepted forms: a scalar ``s`` (``s I``), ``n`` entries (the diagonal) or an
    n x n matrix. ValueError naming ``name`` and the value for a wrong shape,
    a non-finite entry, an asymmetric matrix or a negative eigenvalue.
    """
    a = checks.finite_array(name, value)
    if a.ndim == 0:
        m = float(a) * np.eye(n)
    elif a.shape == (n,):
        m = np.diag(a)
    elif a.shape == (n, n):
        m = a.copy()
    else:
        raise ValueError(f"{name} must be a scalar, {n} diagonal entries or a {n}x{n} matrix{_u(unit)}, "
                         f"got shape {a.shape}: {a.tolist()}")
    scale = max(1.0, float(np.max(np.abs(m))))
    if not np.all(np.abs(m - m.T) <= PSD_TOLERANCE * scale):
        raise ValueError(f"{name} must be symmetric{_u(unit)}, got {m.tolist()}")
    m = 0.5 * (m + m.T)
    low = float(np.min(np.linalg.eigvalsh(m)))
    if low < -PSD_TOLERANCE * scale:
        raise ValueError(f"{name} must be positive semi-definite{_u(unit)}, got {m.tolist()} "
                         f"(smallest eigenvalue {low:.6g})")
    return checks.readonly(m)


def _u(unit: str) -> str:
    return f" ({unit})" if unit else ""


def covariance_factor(sigma) -> np.ndarray:
    """``L`` with ``L L^T = sigma`` for a symmetric PSD matrix (read-only).

    Diagonal ``sigma``: ``diag(sqrt(sigma_ii))`` exactly, so channel ``i`` is scaled
    by its own standard deviation alone. Otherwise ``V diag(sqrt(max(lambda, 0)))``
    from the symmetric eigen-decomposition, which also covers singular matrices.
    """
    s = np.asarray(sigma, dtype=float)
    if not np.any(s - np.diag(np.diag(s))):
        return checks.readonly(np.diag(np.sqrt(np.maximum(np.diag(s), 0.0))))
    lam, v = np.linalg.eigh(s)
    return checks.readonly(v * np.sqrt(np.maximum(lam, 0.0)))


def white_noise_covariance(density, dt: float) -> np.ndarray:
    """``Q / dt``: the per-sample covariance of white noise of spectral density ``Q`` sampled every ``dt``."""
    return checks.readonly(np.asarray(density, dtype=float) / checks.positive("dt", dt, "s"))


def random_walk_covariance(density, dt: float) -> np.ndarray:
    """``Q dt``: the covariance of one step of a random walk of spectral density ``Q`` stepped every ``dt``."""
    return checks.readonly(np.asarray(density, dtype=float) * checks.positive("dt", dt, "s"))
