"""Wind as data and pure functions: steady wind with a height profile, 1-cosine gusts, Dryden turbulence.

The configuration is plain validated frozen dataclasses (:class:`WindConfig` of
:class:`SteadyWind`, :class:`Gust` and :class:`Turbulence`), each constructible from a dict
(:meth:`WindConfig.from_dict`, the ``[wind]`` table of a mission file; unknown keys are errors
naming the valid ones and the closest) and back (:meth:`WindConfig.to_dict`). The functions are the
model; :class:`systems.wind.WindSystem` is the Drake system over them. Frames: world ENU, SI units.

Steady wind (:func:`steady_wind`)
    A constant vector ``w_ref`` (ENU, m/s) given at the reference height ``h_ref`` above ground
    (default 6.096 m = 20 ft, the height of MIL-F-8785C's ``W20``). Its horizontal components scale
    with the height ``h = z - ground_height_m`` by the profile (the vertical component does not):

    * ``uniform``: ``w(h) = w_ref``;
    * ``power_law``: ``w(h) = w_ref (h / h_ref)^a`` for ``h > 0`` (``a = exponent``, default 1/7,
      the neutral-atmosphere value over open terrain), 0 at or below the ground;
    * ``logarithmic``: ``w(h) = w_ref ln(h / z0) / ln(h_ref / z0)`` for ``h > z0`` (``z0 =
      roughness_length_m``, default 0.03 m: open flat terrain), 0 below ``z0``.

Gusts (:func:`gust_profile`)
    The standard 1-cosine discrete gust ``g(s) = A/2 (1 - cos(2 pi s / d))`` for ``0 <= s <= d``,
    0 outside, along a unit ``direction`` (ENU). In time (``duration_s = d``) ``s = t - start_s``;
    in space (``length_m = d``) ``s`` is the air-path distance flown since ``start_s`` (the integral
    of the airspeed), so a faster vehicle crosses the same gust sooner.

Dryden turbulence (:func:`dryden_intensities`, :func:`dryden_scale_lengths`, :class:`DrydenFilter`)
    After MIL-F-8785C (the form with ``L_u, L_v, L_w``; MIL-HDBK-1797 writes the same spectra with
    ``2 L_v = L_u``, ``2 L_w = h`` at low altitude). One-sided spatial spectra (Omega rad/m)::

        Phi_u(Omega) = sigma_u^2 (2 L_u / pi) / (1 + (L_u Omega)^2)
        Phi_v(Omega) = sigma_v^2 (L_v / pi) (1 + 3 (L_v Omega)^2) / (1 + (L_v Omega)^2)^2   (w alike)

    Frozen turbulence (Taylor's hypothesis): the field is fixed in the air mass and the vehicle
    flies through it at its airspeed ``V``, so the temporal frequency is ``omega = V Omega`` and
    ``Phi(omega) = Phi(Omega = omega / V) / V``; the break frequencies are ``V / L``. ``V`` is
    floored at ``minimum_airspeed_m_s`` (default 1 m/s: a hovering vehicle in still air sees a
    slowly varying field instead of a frozen one).

    Scale lengths and intensities from the height ``h`` (ft inside the standard's formulas, clamped
    to at least 10 ft): below 1000 ft ``L_w = h``, ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2``,
    ``sigma_w = 0.1 W20`` and ``sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4``, ``W20``
    the wind speed at 20 ft: 15, 30 or 45 knots for the ``light``, ``moderate`` and ``severe``
    levels (or given as ``wind_speed_20ft_m_s``); above 2000 ft ``L_u = L_v = L_w = 1750 ft`` and
    ``sigma_u = sigma_v = sigma_w`` from the standard's probability-of-exceedance table (light
    1e-2, moderate 1e-3, severe 1e-5) interpolated in altitude; in between, linear in ``h``
    between the values at 1000 and 2000 ft. Both may be given directly instead
    (``intensity_m_s``, ``scale_length_m``, three entries each).

    Axes: ``u`` along the horizontal direction of the steady wind (East when there is none),
    ``v`` horizontal 90 degrees to its left, ``w`` up (the standard's low-altitude, mean-wind
    axes; used at every altitude here).

    Generation: each component is its shaping filter driven by white noise, discretised exactly
    (the sampled Gauss-Markov process, not an Euler step) at ``sample_period_s`` and held between
    samples (:attr:`WindConfig.sample_period_s`): ``u`` is ``1 / (1 + T s)`` (``T = L / V``), ``v`` and ``w`` are ``(1 + sqrt(3) T s) /
    (1 + T s)^2``, each run at unit variance and scaled by its ``sigma``, so a change of ``V`` or
    ``h`` changes the spectrum but never the variance. The normal deviates are
    :class:`systems.noise.NormalSource` draws of (seed, channel, sample index), channels
    :data:`CHANNELS`: a seed reproduces the turbulence bit for bit. Sample 0 is drawn from the
    stationary distribution, so the process is stationary from t = 0.
"""

from __future__ import annotations

import difflib
import functools
import math
from dataclasses import asdict, dataclass, field, fields

from geometry import checks

from . import noise

FOOT_M = 0.3048
KNOT_M_S = 1852.0 / 3600.0
REFERENCE_HEIGHT_M = 20.0 * FOOT_M
"""6.096 m: the height of MIL-F-8785C's W20, the default reference height of the steady wind."""
LEVEL_W20_M_S = {"light": 15.0 * KNOT_M_S, "moderate": 30.0 * KNOT_M_S, "severe": 45.0 * KNOT_M_S}
"""MIL-F-8785C low-altitude W20 of each turbulence level (m/s)."""
HIGH_ALTITUDE_FT = (500.0, 1750.0, 3750.0, 7500.0, 15000.0, 25000.0, 35000.0, 45000.0, 55000.0, 65000.0,
                    75000.0, 80000.0)
HIGH_ALTITUDE_SIGMA_FT_S = {
    "light": (6.6, 6.9, 7.4, 6.7, 4.6, 2.7, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0),
    "moderate": (8.6, 9.6, 10.6, 10.1, 8.0, 6.6, 5.0, 4.2, 2.7, 0.0, 0.0, 0.0),
    "severe": (15.6, 17.6, 23.0, 23.6, 22.1, 20.0, 16.0, 15.1, 12.1, 7.9, 6.2, 5.1),
}
"""MIL-F-8785C medium/high-altitude turbulence intensity (ft/s) against altitude (ft), probability of
exceedance 1e-2 (light), 1e-3 (moderate), 1e-5 (severe)."""
LOW_ALTITUDE_FT = 1000.0
HIGH_ALTITUDE_FT_MIN = 2000.0
MINIMUM_HEIGHT_FT = 10.0
HIGH_ALTITUDE_SCALE_FT = 1750.0
PROFILES = ("uniform", "power_law", "logarithmic")
TURBULENCE_MODELS = ("dryden",)
CHANNELS = (41, 42, 43, 44, 45)
"""Noise channels of the turbulence: u, v (two states), w (two states); clear of the sensors' 1-40."""
SQRT3 = math.sqrt(3.0)

SPEED_M_S = checks.Bound(-100.0, 100.0)
HEIGHT_M = checks.Bound(0.0, 10_000.0, lo_open=True)
TIME_S = checks.Bound(0.0, 3600.0)
GUST_SPAN_S = checks.Bound(0.0, 3600.0, lo_open=True)
GUST_LENGTH_M = checks.Bound(0.0, 100_000.0, lo_open=True)
INTENSITY_M_S = checks.Bound(0.0, 100.0)
SCALE_LENGTH_M = checks.Bound(0.0, 100_000.0, lo_open=True)
PERIOD_S = checks.Bound(1e-4, 10.0)
AIRSPEED_FLOOR_M_S = checks.Bound(0.0, 100.0, lo_open=True)
EXPONENT = checks.Bound(0.0, 1.0)
GROUND_M = checks.Bound(-500.0, 10_000.0)


def _fail(name: str, message: str):
    raise ValueError(f"{name} {message}")


def _number(name: str, value, bound: checks.Bound, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(name, f"must be a number ({unit}), got {value!r}")
    x = float(value)
    if not bound.contains(x):
        lo = "-inf" if bound.lo is None else f"{bound.lo:g}"
        hi = "inf" if bound.hi is None else f"{bound.hi:g}"
        _fail(name, f"must be finite and within {'(' if bound.lo_open else '['}{lo}, {hi}] {unit}, got {value!r}")
    return x


def _triple(name: str, value, bound: checks.Bound, unit: str) -> tuple[float, float, float]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 3:
        _fail(name, f"must be a list of 3 numbers ({unit}), got {value!r}")
    return tuple(_number(f"{name}[{i}]", v, bound, unit) for i, v in enumerate(value))


def _choice(name: str, value, choices) -> str:
    if value not in choices:
        close = difflib.get_close_matches(str(value), choices, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        _fail(name, f"must be one of {', '.join(choices)}, got {value!r}{hint}")
    return value


def _keys(name: str, table, cls) -> dict:
    """``table`` as a dict with only ``cls``'s init fields; unknown keys named with the valid ones and the closest."""
    if not isinstance(table, dict):
        _fail(name, f"must be a table, got {table!r}")
    valid = [f.name for f in fields(cls) if f.init]
    for key in table:
        if key not in valid:
            close = difflib.get_close_matches(key, valid, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            _fail(f"{name}.{key}", f"is not a known key (valid here: {', '.join(sorted(valid))}){hint}")
    return dict(table)


@dataclass(frozen=True)
class SteadyWind:
    """A constant wind vector with an optional height profile (module docstring)."""

    velocity_m_s: tuple[float, float, float]
    """The wind at the reference height, ENU (m/s; each component in [-100, 100]): where the air moves *to*."""
    profile: str = "uniform"
    """``uniform``, ``power_law`` or ``logarithmic`` (horizontal components only)."""
    reference_height_m: float = REFERENCE_HEIGHT_M
    """h_ref, the height above ground where the wind is ``velocity_m_s`` (m), (0, 10000]."""
    exponent: float = 1.0 / 7.0
    """The power law's exponent, [0, 1]."""
    roughness_length_m: float = 0.03
    """The logarithmic profile's z0 (m), (0, reference_height_m)."""
    name: str = field(default="wind.steady", repr=False, compare=False)

    def __post_init__(self):
        n = self.name
        checks.store(self, "velocity_m_s", _triple(f"{n}.velocity_m_s", self.velocity_m_s, SPEED_M_S, "m/s"))
        _choice(f"{n}.profile", self.profile, PROFILES)
        h = _number(f"{n}.reference_height_m", self.reference_height_m, HEIGHT_M, "m")
        checks.store(self, "reference_height_m", h)
        checks.store(self, "exponent", _number(f"{n}.exponent", self.exponent, EXPONENT, "1"))
        z0 = _number(f"{n}.roughness_length_m", self.roughness_length_m, checks.Bound(0.0, h, lo_open=True), "m")
        if not z0 < h:
            _fail(f"{n}.roughness_length_m", f"must be below reference_height_m = {h:g} m, got {z0!r}")
        checks.store(self, "roughness_length_m", z0)


@dataclass(frozen=True)
class Gust:
    """One 1-cosine discrete gust ``A/2 (1 - cos(2 pi s / d))`` along ``direction`` (module docstring)."""

    amplitude_m_s: float
    """A, the peak gust speed (m/s), [0, 100]."""
    direction: tuple[float, float, float]
    """The gust's direction, ENU (normalised here; must not be zero)."""
    start_s: float
    """When the gust begins (s), [0, 3600]."""
    duration_s: float | None = None
    """d in time (s), (0, 3600]; exactly one of ``duration_s`` and ``length_m``."""
    length_m: float | None = None
    """d in air-path distance (m), (0, 100000]."""
    name: str = field(default="wind.gusts[0]", repr=False, compare=False)

    def __post_init__(self):
        n = self.name
        checks.store(self, "amplitude_m_s", _number(f"{n}.amplitude_m_s", self.amplitude_m_s, INTENSITY_M_S, "m/s"))
        d = _triple(f"{n}.direction", self.direction, SPEED_M_S, "1")
        norm = math.sqrt(sum(c * c for c in d))
        if not norm > 1e-9:
            _fail(f"{n}.direction", f"must not be zero, got {list(self.direction)!r}")
        checks.store(self, "direction", tuple(c / norm for c in d))
        checks.store(self, "start_s", _number(f"{n}.start_s", self.start_s, TIME_S, "s"))
        if (self.duration_s is None) == (self.length_m is None):
            _fail(n, f"needs exactly one of duration_s and length_m, got duration_s = {self.duration_s!r}, "
                     f"length_m = {self.length_m!r}")
        if self.duration_s is not None:
            checks.store(self, "duration_s", _number(f"{n}.duration_s", self.duration_s, GUST_SPAN_S, "s"))
        else:
            checks.store(self, "length_m", _number(f"{n}.length_m", self.length_m, GUST_LENGTH_M, "m"))

    @property
    def in_space(self) -> bool:
        """Whether the gust is laid out in air-path distance (``length_m``) rather than time."""
        return self.length_m is not None


@dataclass(frozen=True)
class Turbulence:
    """Dryden turbulence after MIL-F-8785C (module docstring): intensities by level, W20 or given."""

    model: str = "dryden"
    """The spectrum: ``dryden``."""
    level: str | None = None
    """``light``, ``moderate`` or ``severe``; exactly one of ``level``, ``wind_speed_20ft_m_s``, ``intensity_m_s``."""
    wind_speed_20ft_m_s: float | None = None
    """W20 (m/s), [0, 100]: the low-altitude intensities from this wind speed (above 2000 ft needs ``level``)."""
    intensity_m_s: tuple[float, float, float] | None = None
    """(sigma_u, sigma_v, sigma_w) given directly (m/s), each [0, 100]."""
    scale_length_m: tuple[float, float, float] | None = None
    """(L_u, L_v, L_w) given directly (m), each (0, 100000]; default from the height."""
    minimum_airspeed_m_s: float = 1.0
    """The airspeed floor of the frozen-turbulence map (m/s), (0, 100]."""
    seed: int | None = None
    """The noise seed, [0, 2^64); None: the mission's seed (0 for a mission without one)."""
    name: str = field(default="wind.turbulence", repr=False, compare=False)

    def __post_init__(self):
        n = self.name
        _choice(f"{n}.model", self.model, TURBULENCE_MODELS)
        given = [k for k in ("level", "wind_speed_20ft_m_s", "intensity_m_s") if getattr(self, k) is not None]
        if len(given) != 1:
            _fail(n, f"needs exactly one of level, wind_speed_20ft_m_s and intensity_m_s, got "
                     f"{', '.join(given) if given else 'none'}")
        if self.level is not None:
            _choice(f"{n}.level", self.level, tuple(LEVEL_W20_M_S))
        if self.wind_speed_20ft_m_s is not None:
            checks.store(self, "wind_speed_20ft_m_s", _number(f"{n}.wind_speed_20ft_m_s", self.wind_speed_20ft_m_s,
                                                              INTENSITY_M_S, "m/s"))
        if self.intensity_m_s is not None:
            checks.store(self, "intensity_m_s", _triple(f"{n}.intensity_m_s", self.intensity_m_s, INTENSITY_M_S,
                                                        "m/s"))
        if self.scale_length_m is not None:
            checks.store(self, "scale_length_m", _triple(f"{n}.scale_length_m", self.scale_length_m,
                                                         SCALE_LENGTH_M, "m"))
        checks.store(self, "minimum_airspeed_m_s", _number(f"{n}.minimum_airspeed_m_s", self.minimum_airspeed_m_s,
                                                           AIRSPEED_FLOOR_M_S, "m/s"))
        if self.seed is not None:
            checks.store(self, "seed", noise.check_integer(f"{n}.seed", self.seed, 0, noise.MASK64))

    @property
    def is_zero(self) -> bool:
        """Whether the intensities are zero at every height (given as zeros, or a zero W20)."""
        return (self.intensity_m_s is not None and not any(self.intensity_m_s)) or self.wind_speed_20ft_m_s == 0.0

    def intensities(self, height_m: float) -> tuple[float, float, float]:
        """(sigma_u, sigma_v, sigma_w) at ``height_m`` above ground (m/s)."""
        if self.intensity_m_s is not None:
            return self.intensity_m_s
        return dryden_intensities(height_m, self.level, self.wind_speed_20ft_m_s)

    def scale_lengths(self, height_m: float) -> tuple[float, float, float]:
        """(L_u, L_v, L_w) at ``height_m`` above ground (m)."""
        return self.scale_length_m if self.scale_length_m is not None else dryden_scale_lengths(height_m)


@dataclass(frozen=True)
class WindConfig:
    """The wind of a mission: steady + gusts + turbulence, each optional, summed (module docstring).

    ``WindConfig.from_dict(table)`` reads a ``[wind]`` table (``steady``, ``gusts`` a list,
    ``turbulence``, ``ground_height_m``); every error is a ``ValueError`` naming the field
    (``wind.turbulence.level must be one of ...``) and the value.
    """

    steady: SteadyWind | None = None
    gusts: tuple[Gust, ...] = ()
    turbulence: Turbulence | None = None
    ground_height_m: float = 0.0
    """The ground's world height z (m) that heights above ground are measured from, [-500, 10000]."""
    sample_period_s: float = 0.01
    """Gusts and turbulence are sampled every this (s) and held, [1e-4, 10] (the steady wind is continuous)."""

    def __post_init__(self):
        checks.store(self, "ground_height_m", _number("wind.ground_height_m", self.ground_height_m, GROUND_M, "m"))
        checks.store(self, "sample_period_s", _number("wind.sample_period_s", self.sample_period_s, PERIOD_S, "s"))
        checks.store(self, "gusts", tuple(self.gusts))
        for i, g in enumerate(self.gusts):
            checks.instance_of(f"wind.gusts[{i}]", g, Gust)
        if self.steady is not None:
            checks.instance_of("wind.steady", self.steady, SteadyWind)
        if self.turbulence is not None:
            checks.instance_of("wind.turbulence", self.turbulence, Turbulence)

    @classmethod
    def from_dict(cls, table, name: str = "wind") -> "WindConfig":
        """A validated configuration from a plain dict (a ``[wind]`` table)."""
        t = _keys(name, table, cls)
        steady = t.get("steady")
        if steady is not None:
            entry = _keys(f"{name}.steady", steady, SteadyWind)
            if "velocity_m_s" not in entry:
                _fail(f"{name}.steady", "is missing velocity_m_s (the wind at the reference height, ENU m/s)")
            steady = SteadyWind(**entry, name=f"{name}.steady")
        gusts = t.get("gusts", [])
        if not isinstance(gusts, (list, tuple)):
            _fail(f"{name}.gusts", f"must be a list of gust tables, got {gusts!r}")
        gust_list = []
        for i, g in enumerate(gusts):
            entry = _keys(f"{name}.gusts[{i}]", g, Gust)
            try:
                gust_list.append(Gust(**entry, name=f"{name}.gusts[{i}]"))
            except TypeError:
                missing = [k for k in ("amplitude_m_s", "direction", "start_s") if k not in entry]
                _fail(f"{name}.gusts[{i}]", f"is missing {', '.join(missing)}")
        turbulence = t.get("turbulence")
        if turbulence is not None:
            turbulence = Turbulence(**_keys(f"{name}.turbulence", turbulence, Turbulence), name=f"{name}.turbulence")
        return cls(steady=steady, gusts=tuple(gust_list), turbulence=turbulence,
                   ground_height_m=t.get("ground_height_m", 0.0), sample_period_s=t.get("sample_period_s", 0.01))

    def to_dict(self) -> dict:
        """The plain-dict form :meth:`from_dict` reads back (None fields left out)."""
        def clean(record):
            return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(record).items()
                    if v is not None and k != "name"}
        out = {"ground_height_m": self.ground_height_m, "sample_period_s": self.sample_period_s}
        if self.steady is not None:
            out["steady"] = clean(self.steady)
        if self.gusts:
            out["gusts"] = [clean(g) for g in self.gusts]
        if self.turbulence is not None:
            out["turbulence"] = clean(self.turbulence)
        return out

    @property
    def turbulence_axes(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """(u axis, v axis) of the turbulence, ENU unit vectors: along the steady wind's horizontal
        direction (East without one) and 90 degrees to its left; w is up."""
        e, n = (self.steady.velocity_m_s[0], self.steady.velocity_m_s[1]) if self.steady is not None else (0.0, 0.0)
        norm = math.hypot(e, n)
        e, n = (e / norm, n / norm) if norm > 1e-9 else (1.0, 0.0)
        return (e, n, 0.0), (-n, e, 0.0)


# --- pure functions -------------------------------------------------------------------------------


def profile_factor(steady: SteadyWind, height_m: float) -> float:
    """The factor on the horizontal steady wind at ``height_m`` above ground (module docstring)."""
    if steady.profile == "uniform":
        return 1.0
    if steady.profile == "power_law":
        return (height_m / steady.reference_height_m) ** steady.exponent if height_m > 0.0 else 0.0
    z0 = steady.roughness_length_m
    return math.log(height_m / z0) / math.log(steady.reference_height_m / z0) if height_m > z0 else 0.0


def steady_wind(steady: SteadyWind | None, height_m: float) -> tuple[float, float, float]:
    """The steady wind (ENU, m/s) at ``height_m`` above ground; zero for None."""
    if steady is None:
        return (0.0, 0.0, 0.0)
    f = profile_factor(steady, height_m)
    e, n, u = steady.velocity_m_s
    return (f * e, f * n, u)


def gust_profile(amplitude_m_s: float, span: float, s: float) -> float:
    """``A/2 (1 - cos(2 pi s / span))`` for ``0 <= s <= span``, else 0 (``s`` and ``span`` in one unit)."""
    if not 0.0 <= s <= span:
        return 0.0
    return 0.5 * amplitude_m_s * (1.0 - math.cos(2.0 * math.pi * s / span))


def _interpolate(x: float, xs, ys) -> float:
    if x <= xs[0]:
        return ys[0]
    for i in range(1, len(xs)):
        if x <= xs[i]:
            a = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
            return ys[i - 1] + a * (ys[i] - ys[i - 1])
    return ys[-1]


def _low_altitude(h_ft: float, w20_m_s: float):
    """MIL-F-8785C below 1000 ft: ((sigma_u, sigma_v, sigma_w) m/s, (L_u, L_v, L_w) m) at ``h_ft``."""
    c = 0.177 + 0.000823 * h_ft
    sigma_w = 0.1 * w20_m_s
    sigma_uv = sigma_w / c ** 0.4
    l_uv = h_ft / c ** 1.2 * FOOT_M
    return (sigma_uv, sigma_uv, sigma_w), (l_uv, l_uv, h_ft * FOOT_M)


def _high_altitude_sigma(h_ft: float, level: str) -> float:
    return _interpolate(h_ft, HIGH_ALTITUDE_FT, HIGH_ALTITUDE_SIGMA_FT_S[level]) * FOOT_M


def _height_ft(height_m: float) -> float:
    return max(height_m / FOOT_M, MINIMUM_HEIGHT_FT)


def dryden_scale_lengths(height_m: float) -> tuple[float, float, float]:
    """MIL-F-8785C (L_u, L_v, L_w) (m) at ``height_m`` above ground (clamped to >= 10 ft)."""
    h = _height_ft(height_m)
    high = HIGH_ALTITUDE_SCALE_FT * FOOT_M
    if h <= LOW_ALTITUDE_FT:
        return _low_altitude(h, 0.0)[1]
    if h >= HIGH_ALTITUDE_FT_MIN:
        return (high, high, high)
    a = (h - LOW_ALTITUDE_FT) / (HIGH_ALTITUDE_FT_MIN - LOW_ALTITUDE_FT)
    low = _low_altitude(LOW_ALTITUDE_FT, 0.0)[1]
    return tuple(lo + a * (high - lo) for lo in low)


def dryden_intensities(height_m: float, level: str | None = None,
                       wind_speed_20ft_m_s: float | None = None) -> tuple[float, float, float]:
    """MIL-F-8785C (sigma_u, sigma_v, sigma_w) (m/s) at ``height_m`` for a ``level`` or a W20 (m/s)."""
    if (level is None) == (wind_speed_20ft_m_s is None):
        raise ValueError(f"give exactly one of level and wind_speed_20ft_m_s, got {level!r}, {wind_speed_20ft_m_s!r}")
    if level is not None:
        _choice("level", level, tuple(LEVEL_W20_M_S))
    h = _height_ft(height_m)
    w20 = LEVEL_W20_M_S[level] if level is not None else wind_speed_20ft_m_s
    if h <= LOW_ALTITUDE_FT:
        return _low_altitude(h, w20)[0]
    if level is None:
        raise ValueError(f"wind_speed_20ft_m_s defines the turbulence below {LOW_ALTITUDE_FT:g} ft only; at "
                         f"{height_m:g} m give a level")
    high = _high_altitude_sigma(max(h, HIGH_ALTITUDE_FT_MIN), level)
    if h >= HIGH_ALTITUDE_FT_MIN:
        return (high, high, high)
    a = (h - LOW_ALTITUDE_FT) / (HIGH_ALTITUDE_FT_MIN - LOW_ALTITUDE_FT)
    return tuple(lo + a * (high - lo) for lo in _low_altitude(LOW_ALTITUDE_FT, w20)[0])


def dryden_psd(component: str, omega_rad_s, sigma_m_s: float, scale_length_m: float, airspeed_m_s: float):
    """The one-sided temporal Dryden PSD ((m/s)^2 per rad/s) of ``component`` ``u``, ``v`` or ``w`` at
    ``omega_rad_s`` (float or array), frozen turbulence at ``airspeed_m_s``; integrates to sigma^2 over [0, inf)."""
    T = scale_length_m / airspeed_m_s
    x2 = (T * omega_rad_s) ** 2
    if component == "u":
        return sigma_m_s ** 2 * 2.0 * T / math.pi / (1.0 + x2)
    return sigma_m_s ** 2 * T / math.pi * (1.0 + 3.0 * x2) / (1.0 + x2) ** 2


@functools.lru_cache(maxsize=16)
def _integrals(H: float) -> tuple[float, float, float]:
    """``int_0^H u^m exp(-2u) du`` for m = 0, 1, 2 (series below H = 0.5, closed form above: no cancellation)."""
    if H < 0.5:
        i0 = i1 = i2 = 0.0
        term = H  # (-2)^n H^(n+1) / n!
        n = 0
        while True:
            i0 += term / (n + 1)
            i1 += term * H / (n + 2)
            c = term * H * H / (n + 3)
            i2 += c
            if abs(c) < 1e-17 * i2:
                return i0, i1, i2
            n += 1
            term *= -2.0 * H / n
    E = math.exp(-2.0 * H)
    return (0.5 * (1.0 - E), 0.25 * (1.0 - E * (2.0 * H + 1.0)), 0.25 * (1.0 - E * (2.0 * H * H + 2.0 * H + 1.0)))


class DrydenFilter:
    """The unit-variance Dryden shaping filters of u (1 state), v and w (2 states each), sampled exactly.

    State ``x = [x_u, x_v1, x_v2, x_w1, x_w2]``. ``u``: ``x' = (n - x) / T`` with ``T = L_u / V`` gives
    ``x_{k+1} = a x_k + sqrt(1 - a^2) n_k``, ``a = exp(-h / T)``. ``v`` (``w`` alike):
    ``x1' = (n - x1) / T``, ``x2' = (x1 - x2) / T`` (the cascade of two first-order lags,
    ``(1 + sqrt(3) T s) / (1 + T s)^2 = sqrt(3) / (1 + T s) + (1 - sqrt(3)) / (1 + T s)^2``), output
    ``y = sqrt(3) x1 + (1 - sqrt(3)) x2``; with white-noise intensity ``T`` the stationary
    covariance is ``[[1/2, 1/4], [1/4, 1/4]]`` (any ``T``) and ``var y = 1``. Its exact sampling:
    ``Phi = exp(-H) [[1, 0], [H, 1]]`` (``H = h / T``) and the noise covariance
    ``int_0^H exp(-2u) [[1, u], [u, u^2]] du``, factored by Cholesky.
    """

    STATIONARY_FACTOR = (math.sqrt(0.5), math.sqrt(0.5) / 2.0, math.sqrt(0.125))
    """Cholesky factor (l11, l21, l22) of the two-state stationary covariance [[1/2, 1/4], [1/4, 1/4]]."""

    @staticmethod
    def stationary(z) -> list:
        """The state drawn from the stationary distribution by the five standard normals ``z``."""
        l11, l21, l22 = DrydenFilter.STATIONARY_FACTOR
        return [z[0], l11 * z[1], l21 * z[1] + l22 * z[2], l11 * z[3], l21 * z[3] + l22 * z[4]]

    @staticmethod
    def _pair(x1: float, x2: float, H: float, z1: float, z2: float) -> tuple[float, float]:
        i0, i1, i2 = _integrals(H)
        l11 = math.sqrt(i0)
        l21 = i1 / l11
        l22 = math.sqrt(max(i2 - l21 * l21, 0.0))
        e = math.exp(-H)
        return e * x1 + l11 * z1, e * (H * x1 + x2) + l21 * z1 + l22 * z2

    @staticmethod
    def step(x, z, period_s: float, airspeed_m_s: float, scale_lengths_m) -> list:
        """The state one sample later, from state ``x`` and the five standard normals ``z``."""
        lu, lv, lw = scale_lengths_m
        a = math.exp(-period_s * airspeed_m_s / lu)
        xu = a * x[0] + math.sqrt(1.0 - a * a) * z[0]
        v1, v2 = DrydenFilter._pair(x[1], x[2], period_s * airspeed_m_s / lv, z[1], z[2])
        w1, w2 = DrydenFilter._pair(x[3], x[4], period_s * airspeed_m_s / lw, z[3], z[4])
        return [xu, v1, v2, w1, w2]

    @staticmethod
    def output(x) -> tuple[float, float, float]:
        """The unit-variance (u, v, w) outputs of state ``x``."""
        return x[0], SQRT3 * x[1] + (1.0 - SQRT3) * x[2], SQRT3 * x[3] + (1.0 - SQRT3) * x[4]
