"""Missions as data: scenario TOML files shipped in the package, validated when loaded.

A mission file names its vehicle, duration and output step, its route (local ENU
waypoints in m, or latitude/longitude/altitude rows projected through the
mission's WGS-84 origin), its navigation source and estimator, and its sensor
noise switch and seed. The vehicle (:mod:`vehicles.registry`) says which schema
its files follow (its ``mission_kind``: ``multirotor`` or ``fixed_wing``) and where
they live (its ``missions_dir``, ``vehicles/<vehicle>/missions/<name>.toml`` for the
shipped ones); :func:`load` reads one file, :func:`mission` one shipped mission by
name and :func:`missions` every shipped mission of a vehicle.

Every error names the file, the field and the value (``ValueError``)::

    rdd2/missions/gps.toml: route.origin.lat_deg must be within [-90, 90] degrees, got 91.0

Unknown tables and keys are errors naming the valid ones (with the closest as a hint).

Multirotor file layout (RDD2; all keys required unless a default is given; "vehicle"
defaults come from the vehicle's avionics record, :mod:`vehicles.templates.avionics`)::

    [mission]    name, vehicle, description, duration_s, output_step_s = 0.005
    [navigation] source = "truth" | "optical_flow" | "gps", estimator = "eskf" | "ukf",
                 initial_position_error_m = [0, 0, 0]
    [noise]      enabled, seed = vehicle
    [route]      frame = "local" | "global", waypoints = [[e, n, u] | [lat_deg, lon_deg, alt_m], ...],
                 origin = {lat_deg, lon_deg, alt_m} = vehicle, nominal_speed_m_s = 1.0,
                 minimum_segment_duration_s = 1.0, arm_time_s = 1.0, disarm_delay_s = 3.0
    [sensors.imu | .gps | .mocap | .optical_flow]   optional: any field of that sensor's
                 configuration (noise covariances and densities, periods), e.g.
                 ``[sensors.gps] position_covariance_m2 = 1.0``
    [estimator]  optional: period_s (also the IMU period), innovation_gate,
                 initial_variances = {position_m2, velocity_m2_s2, attitude_rad2, ...}
    [vehicle]    optional: the plant as built, any field of the vehicle's parameter record
                 (:class:`vehicles.templates.quadrotor.QuadrotorParameters`), e.g. ``mass_kg``,
                 ``inertia_kg_m2`` (3 principal moments or a 3x3 matrix), ``thrust_coefficient_n_s2_rad2``,
                 ``spin_up_time_constant_s``, ``spin_down_time_constant_s``; the controller keeps the gains
                 of the vehicle's own (nominal) parameters: the vehicle as built differs from the one designed
    [initial]    optional: position_m = [e, n, u] (default: on its gear at the origin), yaw_rad = 0
    [faults.<name>]  optional, any number: sensor = "imu" | "gps" | "mocap" | "optical_flow",
                 kind = "dropout" | "freeze" | "bias_step" | "nan", start_s, end_s (<= duration_s),
                 value (bias_step only: one entry per measurement component, or a scalar;
                 systems.sensor_faults)

Both layouts take an optional ``[wind]`` table (:class:`systems.wind_model.WindConfig`; no table:
still air)::

    [wind]             ground_height_m = 0, sample_period_s = 0.01 (gusts and turbulence, held)
    [wind.steady]      velocity_m_s = [e, n, u] (at the reference height), profile = "uniform" |
                       "power_law" | "logarithmic", reference_height_m = 6.096, exponent = 1/7,
                       roughness_length_m = 0.03
    [[wind.gusts]]     amplitude_m_s, direction = [e, n, u], start_s, duration_s | length_m
    [wind.turbulence]  model = "dryden", level = "light" | "moderate" | "severe" | wind_speed_20ft_m_s |
                       intensity_m_s = [u, v, w], scale_length_m = [u, v, w] (optional),
                       minimum_airspeed_m_s = 1, seed (default: the mission's noise seed, 0 without one)

Fixed-wing file layout (CUBS2)::

    [mission]    name, vehicle, description, duration_s, output_step_s = 0.02
    [route]      waypoints = [[e, n, u], ...], cruise_speed_m_s, switching_distance_m
    [initial]    position_m, velocity_body_m_s, attitude_wxyz
    [logic]      kind = "none" | "pattern" | "laps", target_altitude_m (optional)

Ranges. Every value has a stated physical range, checked at load (a value outside it is
an error naming the file, the field and the value); ``(a, b]`` excludes ``a``::

    mission.name                 identifier [a-z0-9_]+, 1 to 64 characters (it names the mission's
                                 artifact folder, so it can never be a path)
    mission.description          a string of at most 2000 characters
    mission.duration_s           (0, 3600] s
    mission.output_step_s        [1e-4, 10] s, <= duration_s, and at most 1,000,000 output samples
                                 (duration_s / output_step_s)
    route.origin                 lat_deg [-90, 90] deg, lon_deg [-180, 180] deg, alt_m [-500, 10000] m
    route.waypoints              global rows: lat [-90, 90] deg, lon [-180, 180] deg, alt [-500, 10000] m;
                                 every waypoint (local, or global once projected) within 10 km of the
                                 route origin (ENU distance: a point on the far side of the Earth is not)
    route.nominal_speed_m_s      (0, 50] m/s (multirotor)
    route.cruise_speed_m_s       (0, 100] m/s (fixed wing)
    route.switching_distance_m   (0, 10000] m
    route.minimum_segment_duration_s   (0, 3600] s
    route.arm_time_s, route.disarm_delay_s   [0, 3600] s
    navigation.initial_position_error_m   each component [-100, 100] m
    noise.seed                   an integer in [0, 2^64)
    initial.position_m           within 10 km of the origin
    initial.velocity_body_m_s    each component [-100, 100] m/s
    initial.attitude_wxyz        a unit quaternion (| |q|^2 - 1 | <= 1e-9)
    initial.yaw_rad              [-pi, pi] rad (multirotor); a multirotor's initial.position_m keeps every gear
                                 point at or above the ground (level attitude)
    vehicle                      every number finite and within [-1e6, 1e6]; the parameter record checks the
                                 rest (positive mass, positive-definite inertia, ...) and the principal moments
                                 of inertia satisfy the triangle inequality (each at most the sum of the others)
    logic.target_altitude_m      [-500, 10000] m
    faults.<name>                0 <= start_s < end_s <= mission.duration_s; value entries [-1e6, 1e6]
    wind.*                       wind components [-100, 100] m/s; heights (0, 10000] m; gust amplitude,
                                 intensities [0, 100] m/s; times [0, 3600] s; scale lengths, gust lengths
                                 (0, 1e5] m; sample_period_s [1e-4, 10] s (systems.wind_model)
    sensors.*, estimator         every number finite and within [-1e6, 1e6] in its field's unit; every
                                 ``period_s`` [1e-4, 10] s (the configurations check the rest: signs,
                                 positive definiteness)

Files: a mission file is UTF-8 TOML of at most 1 MiB; a missing file, a folder, an
unreadable or non-UTF-8 file is an error naming the file.
"""

from __future__ import annotations

import copyreg
import dataclasses
import difflib
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from estimators.backends import BACKENDS
from geometry.checks import Bound
from geometry.geodesy import GeodeticOrigin
from systems.sensor_faults import FAULT_KINDS
from systems.sensor_registry import SENSOR_NAMES
from systems.sensor_suite import Fault
from systems.wind_model import WindConfig

from . import registry

PACKAGE_ROOT = Path(__file__).resolve().parent
NAVIGATION_SOURCES = ("truth", "optical_flow", "gps")
ESTIMATORS = tuple(BACKENDS)
FIXED_WING_LOGIC = ("none", "pattern", "laps")
NAME_PATTERN = re.compile(r"[a-z0-9_]+")
MAX_NAME_LENGTH = 64
MAX_DESCRIPTION_LENGTH = 2000
MAX_FILE_BYTES = 1 << 20
DURATION_S = Bound(0.0, 3600.0, lo_open=True)
OUTPUT_STEP_S = Bound(1e-4, 10.0)
MAX_OUTPUT_SAMPLES = 1_000_000
LATITUDE_DEG = Bound(-90.0, 90.0)
LONGITUDE_DEG = Bound(-180.0, 180.0)
ALTITUDE_M = Bound(-500.0, 10_000.0)
ROUTE_RADIUS_M = 10_000.0
"""Every waypoint (and a fixed wing's initial position) lies within this distance of the route origin."""
MULTIROTOR_SPEED_M_S = Bound(0.0, 50.0, lo_open=True)
FIXED_WING_SPEED_M_S = Bound(0.0, 100.0, lo_open=True)
SWITCHING_DISTANCE_M = Bound(0.0, ROUTE_RADIUS_M, lo_open=True)
SEGMENT_DURATION_S = Bound(0.0, 3600.0, lo_open=True)
DELAY_S = Bound(0.0, 3600.0)
POSITION_ERROR_M = Bound(-100.0, 100.0)
BODY_VELOCITY_M_S = Bound(-100.0, 100.0)
SEED_LIMIT = 2 ** 64
"""Seeds are integers in [0, 2^64)."""
SETTING_MAGNITUDE = Bound(-1e6, 1e6)
"""Every number of the ``[sensors.*]``, ``[estimator]`` tables and of a fault ``value``."""
PERIOD_S = Bound(1e-4, 10.0)
"""Every ``period_s`` of the ``[sensors.*]`` and ``[estimator]`` tables."""


def interval(bound: Bound, unit: str = "") -> str:
    """``bound`` written as an interval, e.g. ``(0, 3600] s``."""
    lo = "-inf" if bound.lo is None else f"{bound.lo:g}"
    hi = "inf" if bound.hi is None else f"{bound.hi:g}"
    text = f"{'(' if bound.lo_open or bound.lo is None else '['}{lo}, {hi}{']' if bound.hi is not None else ')'}"
    return f"{text} {unit}" if unit else text


def _real(value) -> float | None:
    """``value`` as a finite float, or None: not a number, a bool, NaN, infinite, or an integer too large for a
    float (TOML integers are unbounded here)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        x = float(value)
    except OverflowError:
        return None
    return x if math.isfinite(x) else None


def valid_seed(seed) -> bool:
    """Whether ``seed`` is an integer (not a bool) in [0, 2^64)."""
    return not isinstance(seed, bool) and isinstance(seed, int) and 0 <= seed < SEED_LIMIT


def check_seed(name: str, seed) -> int:
    """``seed`` when it is an integer in [0, 2^64); ValueError naming ``name`` and the value otherwise."""
    if not valid_seed(seed):
        raise ValueError(f"{name} must be an integer in [0, 2^64), got {seed!r}")
    return seed


class MissionError(ValueError):
    """A mission file that cannot be used; the message names the file, the field and the value."""


@dataclass(frozen=True)
class MultirotorMission:
    """A multirotor waypoint mission (validated)."""

    vehicle: str
    """The registered vehicle that flies it."""
    name: str
    description: str
    duration_s: float
    output_step_s: float
    navigation_source: str
    estimator: str
    initial_position_error_m: tuple[float, float, float]
    noise_enabled: bool
    seed: int
    frame: str
    origin: GeodeticOrigin
    waypoints_authored: tuple[tuple[float, float, float], ...]
    """Rows as written in the file: ENU (m) for a local route, (lat_deg, lon_deg, alt_m) for a global one."""
    waypoints_enu_m: np.ndarray = field(repr=False)
    """The route in local ENU (m) about ``origin`` (a global route projected through WGS-84)."""
    nominal_speed_m_s: float
    minimum_segment_duration_s: float
    arm_time_s: float
    disarm_delay_s: float
    sensor_settings: MappingProxyType = field(default_factory=lambda: MappingProxyType({}), repr=False)
    """``{sensor: {field: value}}`` of the ``[sensors.*]`` tables (validated against the vehicle's suite)."""
    estimator_settings: MappingProxyType = field(default_factory=lambda: MappingProxyType({}), repr=False)
    """The ``[estimator]`` table (validated)."""
    faults: MappingProxyType = field(default_factory=lambda: MappingProxyType({}), repr=False)
    """``{name: systems.sensor_suite.Fault}`` of the ``[faults.<name>]`` tables, in file order."""
    vehicle_settings: MappingProxyType = field(default_factory=lambda: MappingProxyType({}), repr=False)
    """The ``[vehicle]`` table: plant parameters as built (validated; :func:`plant_parameters`)."""
    initial_position_m: tuple[float, float, float] | None = None
    """``[initial] position_m`` (m, ENU); None: the vehicle's default, on its gear at the origin."""
    initial_yaw_rad: float = 0.0
    """``[initial] yaw_rad`` (rad, about world z)."""
    source: str = ""
    """The file the mission came from."""
    wind: WindConfig | None = None
    """The ``[wind]`` table (:class:`systems.wind_model.WindConfig`); None: still air, no wind system."""


@dataclass(frozen=True)
class FixedWingMission:
    """A fixed-wing closed-loop scenario (validated)."""

    vehicle: str
    name: str
    description: str
    duration_s: float
    output_step_s: float
    waypoints_enu_m: np.ndarray = field(repr=False)
    cruise_speed_m_s: float
    switching_distance_m: float
    initial_position_m: tuple[float, float, float]
    initial_velocity_body_m_s: tuple[float, float, float]
    initial_attitude_wxyz: tuple[float, float, float, float]
    logic: str
    target_altitude_m: float | None
    source: str = ""
    wind: WindConfig | None = None
    """The ``[wind]`` table (:class:`systems.wind_model.WindConfig`); None: still air, no wind system."""


def _read_only(mapping: dict) -> MappingProxyType:
    return MappingProxyType(mapping)


# Missions travel to other processes (parallel qualification flights): their read-only tables pickle as plain
# dicts and come back read-only.
copyreg.pickle(MappingProxyType, lambda proxy: (_read_only, (dict(proxy),)))


def _frozen(value):
    """TOML values made immutable: tables as read-only mappings, arrays as tuples."""
    if isinstance(value, dict):
        return MappingProxyType({k: _frozen(v) for k, v in value.items()})
    if isinstance(value, list):
        return tuple(_frozen(v) for v in value)
    return value


class _Reader:
    """Typed access to one TOML table with errors that name file and field; unknown keys are errors."""

    def __init__(self, source: str, data: dict, prefix: str = ""):
        self.source, self.data, self.prefix = source, data, prefix
        self.read: set[str] = set()
        self.children: list[_Reader] = []

    def fail(self, key: str, message: str):
        raise MissionError(f"{self.source}: {self.prefix}{key} {message}")

    def table(self, key: str, optional: bool = False) -> "_Reader":
        self.read.add(key)
        value = self.data.get(key, {} if optional else None)
        if not isinstance(value, dict):
            self.fail(key, f"must be a table, got {value!r}" if key in self.data else "is missing")
        child = _Reader(self.source, value, f"{self.prefix}{key}.")
        self.children.append(child)
        return child

    def raw(self, key: str) -> dict:
        """A whole sub-table, read as data (its keys are checked by whoever uses it)."""
        self.read.add(key)
        value = self.data.get(key, {})
        if not isinstance(value, dict):
            self.fail(key, f"must be a table, got {value!r}")
        return value

    def get(self, key: str, default=...):
        self.read.add(key)
        if key not in self.data:
            if default is ...:
                self.fail(key, "is missing")
            return default
        return self.data[key]

    def check_unknown(self) -> None:
        """Every key that no reader asked for is an error naming the valid keys (and the closest)."""
        for key in self.data:
            if key not in self.read:
                valid = sorted(self.read)
                close = difflib.get_close_matches(key, valid, n=1)
                hint = f"; did you mean {close[0]!r}?" if close else ""
                self.fail(key, f"is not a known key (valid here: {', '.join(valid) or 'none'}){hint}")
        for child in self.children:
            child.check_unknown()
    def text(self, key: str, choices=None, default=...) -> str:
        value = self.get(key, default)
        if not isinstance(value, str):
            self.fail(key, f"must be a string, got {value!r}")
        if choices is not None and value not in choices:
            self.fail(key, f"must be one of {', '.join(choices)}, got {value!r}")
        return value

    def number(self, key: str, bound: Bound, unit: str, default=...) -> float:
        """A finite number within ``bound`` (its unit named in the error)."""
        value = self.get(key, default)
        x = _real(value)
        if x is None:
            self.fail(key, f"must be a finite number, got {value!r}")
        if not bound.contains(x):
            self.fail(key, f"must be within {interval(bound, unit)}, got {value!r}")
        return x

    def flag(self, key: str, default=...) -> bool:
        value = self.get(key, default)
        if not isinstance(value, bool):
            self.fail(key, f"must be true or false, got {value!r}")
        return value

    def vector(self, key: str, size: int, default=..., bound: Bound | None = None, unit: str = "") -> tuple[float, ...]:
        value = self.get(key, default)
        if not (isinstance(value, list) and len(value) == size):
            self.fail(key, f"must be a list of {size} numbers, got {value!r}")
        for i, v in enumerate(value):
            if _real(v) is None:
                self.fail(f"{key}[{i}]", f"must be a finite number, got {v!r}")
            if bound is not None and not bound.contains(float(v)):
                self.fail(f"{key}[{i}]", f"must be within {interval(bound, unit)}, got {v!r}")
        return tuple(float(v) for v in value)

    def rows(self, key: str, minimum: int = 2) -> tuple[tuple[float, float, float], ...]:
        value = self.get(key)
        if not isinstance(value, list) or len(value) < minimum:
            self.fail(key, f"must be a list of at least {minimum} [x, y, z] rows, got {value!r}")
        return tuple(_Reader(self.source, {f"{key}[{i}]": row}, self.prefix).vector(f"{key}[{i}]", 3)
                     for i, row in enumerate(value))


def _common(r: _Reader, vehicle: registry.Vehicle, default_step: float):
    m = r.table("mission")
    m.get("vehicle")
    name = m.text("name")
    if not (NAME_PATTERN.fullmatch(name) and len(name) <= MAX_NAME_LENGTH):
        m.fail("name", f"must be an identifier ([a-z0-9_]+, 1 to {MAX_NAME_LENGTH} characters; it names the "
                       f"mission's artifact folder), got {name!r}")
    description = m.text("description", default="")
    if len(description) > MAX_DESCRIPTION_LENGTH:
        m.fail("description", f"must be at most {MAX_DESCRIPTION_LENGTH} characters, got {len(description)}")
    duration = m.number("duration_s", DURATION_S, "s")
    step = m.number("output_step_s", OUTPUT_STEP_S, "s", default_step)
    if step > duration:
        m.fail("output_step_s", f"must not exceed duration_s = {duration}, got {step}")
    samples = math.floor(duration / step + 1e-9) + 1
    if samples > MAX_OUTPUT_SAMPLES:
        m.fail("output_step_s", f"gives {samples} output samples over duration_s = {duration:g} s (at most "
                                f"{MAX_OUTPUT_SAMPLES}), got {step!r}")
    return name, description, duration, step


def _origin(route: _Reader, default: GeodeticOrigin) -> GeodeticOrigin:
    if "origin" not in route.data:
        route.get("origin", None)
        return default
    o = route.table("origin")
    return GeodeticOrigin(o.number("lat_deg", LATITUDE_DEG, "degrees"), o.number("lon_deg", LONGITUDE_DEG, "degrees"),
                          o.number("alt_m", ALTITUDE_M, "m"))


def _near_origin(r: _Reader, key: str, enu: np.ndarray, authored) -> None:
    """Every row of ``enu`` within :data:`ROUTE_RADIUS_M` of the origin; ``authored`` are the rows as written."""
    with np.errstate(over="ignore"):
        distance = np.linalg.norm(np.atleast_2d(enu), axis=1)
    for i in np.flatnonzero(~(distance <= ROUTE_RADIUS_M)):
        field_name = key if np.ndim(enu) == 1 else f"{key}[{i}]"
        row = authored if np.ndim(enu) == 1 else authored[i]
        r.fail(field_name, f"must be within {ROUTE_RADIUS_M:g} m of the route origin, got {list(row)} "
                           f"({float(distance[i]):.6g} m away)")


def _settings(r: _Reader, key: str, value) -> None:
    """Every number of a ``[sensors.*]`` / ``[estimator]`` table within its range (:data:`SETTING_MAGNITUDE`,
    :data:`PERIOD_S`); types and the rest are the configurations' checks."""
    if isinstance(value, dict):
        for k, v in value.items():
            _settings(r, f"{key}.{k}", v)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _settings(r, f"{key}[{i}]", v)
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        bound, unit = (PERIOD_S, "s") if key.rsplit(".", 1)[-1] == "period_s" else (SETTING_MAGNITUDE, "")
        x = _real(value)
        if x is None or not bound.contains(x):
            r.fail(key, f"must be within {interval(bound, unit)}, got {value!r}")


def _faults(r: _Reader, duration_s: float) -> MappingProxyType:
    """The ``[faults.<name>]`` tables: ``sensor``, ``kind``, ``start_s``, ``end_s`` and (bias steps) ``value``."""
    faults = {}
    table = r.table("faults", optional=True)
    for name in list(table.data):
        if not NAME_PATTERN.fullmatch(name):
            table.fail(name, f"must be an identifier ([a-z0-9_]+) naming the fault, got {name!r}")
        f = table.table(name)
        sensor, kind = f.text("sensor", SENSOR_NAMES), f.text("kind", FAULT_KINDS)
        start = f.number("start_s", Bound(0.0, duration_s), "s")
        end = f.number("end_s", Bound(), "s")
        if not start < end <= duration_s:
            f.fail("end_s", f"must be > start_s = {start} s and <= mission.duration_s = {duration_s} s, got {end}")
        value = f.get("value", None)
        _settings(f, "value", value)
        try:
            faults[name] = Fault(kind=kind, sensor=sensor, start_s=start, end_s=end,
                                 value=list(value) if isinstance(value, list) else value)
        except ValueError as err:
            f.fail("value", f"is not valid: {err}")
    return MappingProxyType(faults)


def _wind(r: _Reader) -> WindConfig | None:
    """The optional ``[wind]`` table as a :class:`~systems.wind_model.WindConfig` (its own checks, named by field)."""
    if "wind" not in r.data:
        r.read.add("wind")
        return None
    try:
        return WindConfig.from_dict(r.raw("wind"))
    except ValueError as err:
        raise MissionError(f"{r.source}: {err}") from None


YAW_RAD = Bound(-math.pi, math.pi)
INERTIA_TRIANGLE_TOLERANCE = 1e-12
"""Relative tolerance of the triangle inequality of the principal moments of inertia."""


def _parameter_values(settings) -> dict:
    """The ``[vehicle]`` table as keyword arguments of the parameter record (3 principal moments -> diagonal)."""
    values = dict(settings)
    inertia = values.get("inertia_kg_m2")
    if isinstance(inertia, (list, tuple)) and len(inertia) == 3 and not isinstance(inertia[0], (list, tuple)):
        values["inertia_kg_m2"] = np.diag(np.asarray(inertia, dtype=float))
    return values


def plant_parameters(mission, vehicle: registry.Vehicle):
    """The parameters of the plant ``mission`` flies: the vehicle's with the mission's ``[vehicle]`` table."""
    settings = getattr(mission, "vehicle_settings", None)
    if not settings:
        return vehicle.parameters
    return dataclasses.replace(vehicle.parameters, **_parameter_values(settings))


def _vehicle_table(r: _Reader, vehicle: registry.Vehicle) -> MappingProxyType:
    """The ``[vehicle]`` table, validated against the vehicle's parameter record (module docstring)."""
    table = r.raw("vehicle")
    if not table:
        return MappingProxyType({})
    known = [f.name for f in dataclasses.fields(vehicle.parameters) if f.init]
    for key in table:
        if key not in known:
            close = difflib.get_close_matches(key, known, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            r.fail(f"vehicle.{key}", f"is not a parameter of {type(vehicle.parameters).__name__} "
                                     f"(valid keys: {', '.join(known)}){hint}")
    _settings(r, "vehicle", table)
    try:
        params = dataclasses.replace(vehicle.parameters, **_parameter_values(table))
    except (ValueError, TypeError) as err:
        r.fail("vehicle", f"is not valid: {err}")
    moments = np.linalg.eigvalsh(np.asarray(params.inertia_kg_m2, dtype=float))
    for i, moment in enumerate(moments):
        others = float(np.sum(moments) - moment)
        if moment > others * (1.0 + INERTIA_TRIANGLE_TOLERANCE):
            r.fail("vehicle.inertia_kg_m2", f"has principal moments {moments.tolist()} kg m^2: {moment:.6g} exceeds "
                                            f"the sum of the other two ({others:.6g}), which no rigid body has")
    return _frozen(table)


def _initial_pose(r: _Reader, vehicle: registry.Vehicle, settings) -> tuple:
    """``(position_m or None, yaw_rad)`` of the ``[initial]`` table; every gear point at or above the ground."""
    initial = r.table("initial", optional=True)
    position = initial.get("position_m", None)
    if position is not None:
        position = initial.vector("position_m", 3)
        _near_origin(initial, "position_m", np.array(position), position)
        params = dataclasses.replace(vehicle.parameters, **_parameter_values(settings)) if settings \
            else vehicle.parameters
        lowest = position[2] + float(np.min(np.asarray(params.gear_points_m)[:, 2]))
        if lowest < params.ground_z_m - 1e-12:
            initial.fail("position_m", f"puts the lowest gear point {params.ground_z_m - lowest:.6g} m below the "
                                       f"ground (z = {params.ground_z_m:g} m), got {list(position)}")
    return position, initial.number("yaw_rad", YAW_RAD, "rad", 0.0)


def _multirotor(r: _Reader, vehicle: registry.Vehicle) -> MultirotorMission:
    avionics = vehicle.avionics
    name, description, duration, step = _common(r, vehicle, 0.005)
    nav = r.table("navigation")
    noise = r.table("noise")
    route = r.table("route")
    origin = _origin(route, avionics.mission_origin)
    frame = route.text("frame", ("local", "global"))
    rows = route.rows("waypoints")
    if frame == "global":
        for i, row in enumerate(rows):
            for j, (what, bound, unit) in enumerate((("latitude", LATITUDE_DEG, "degrees"),
                                                    ("longitude", LONGITUDE_DEG, "degrees"),
                                                    ("altitude", ALTITUDE_M, "m"))):
                if not bound.contains(row[j]):
                    route.fail(f"waypoints[{i}][{j}]", f"({what}) must be within {interval(bound, unit)}, got {row[j]}")
        enu = origin.route_to_enu(np.array(rows))
    else:
        enu = np.array(rows, dtype=float)
    _near_origin(route, "waypoints", enu, rows)
    seed = noise.get("seed", avionics.seed)
    if not valid_seed(seed):
        noise.fail("seed", f"must be an integer in [0, 2^64), got {seed!r}")
    enu.setflags(write=False)
    sensors = r.raw("sensors")
    for sensor, table in sensors.items():
        if not isinstance(table, dict):
            r.fail(f"sensors.{sensor}", f"must be a table, got {table!r}")
    estimator = r.raw("estimator")
    _settings(r, "sensors", sensors)
    _settings(r, "estimator", estimator)
    avionics.check_overrides(sensors, estimator, r.fail)
    faults = _faults(r, duration)
    vehicle_settings = _vehicle_table(r, vehicle)
    initial_position, initial_yaw = _initial_pose(r, vehicle, vehicle_settings)
    return MultirotorMission(
        vehicle=vehicle.name, name=name, description=description, duration_s=duration, output_step_s=step,
        navigation_source=nav.text("source", NAVIGATION_SOURCES), estimator=nav.text("estimator", ESTIMATORS),
        initial_position_error_m=nav.vector("initial_position_error_m", 3, [0.0, 0.0, 0.0], POSITION_ERROR_M, "m"),
        noise_enabled=noise.flag("enabled"), seed=seed, frame=frame, origin=origin,
        waypoints_authored=rows, waypoints_enu_m=enu,
        nominal_speed_m_s=route.number("nominal_speed_m_s", MULTIROTOR_SPEED_M_S, "m/s", 1.0),
        minimum_segment_duration_s=route.number("minimum_segment_duration_s", SEGMENT_DURATION_S, "s", 1.0),
        arm_time_s=route.number("arm_time_s", DELAY_S, "s", 1.0),
        disarm_delay_s=route.number("disarm_delay_s", DELAY_S, "s", 3.0),
        sensor_settings=_frozen(sensors), estimator_settings=_frozen(estimator), faults=faults,
        vehicle_settings=vehicle_settings, initial_position_m=initial_position, initial_yaw_rad=initial_yaw,
        source=r.source, wind=_wind(r),
    )


def _fixed_wing(r: _Reader, vehicle: registry.Vehicle) -> FixedWingMission:
    name, description, duration, step = _common(r, vehicle, 0.02)
    route = r.table("route")
    initial = r.table("initial")
    logic = r.table("logic")
    q = initial.vector("attitude_wxyz", 4)
    if abs(math.fsum(c * c for c in q) - 1.0) > 1e-9:
        initial.fail("attitude_wxyz", f"must be a unit quaternion [w, x, y, z], got {list(q)}")
    rows = route.rows("waypoints")
    wp = np.array(rows, dtype=float)
    _near_origin(route, "waypoints", wp, rows)
    wp.setflags(write=False)
    position = initial.vector("position_m", 3)
    _near_origin(initial, "position_m", np.array(position), position)
    target = logic.get("target_altitude_m", None)
    return FixedWingMission(
        vehicle=vehicle.name, name=name, description=description, duration_s=duration, output_step_s=step,
        waypoints_enu_m=wp,
        cruise_speed_m_s=route.number("cruise_speed_m_s", FIXED_WING_SPEED_M_S, "m/s"),
        switching_distance_m=route.number("switching_distance_m", SWITCHING_DISTANCE_M, "m"),
        initial_position_m=position,
        initial_velocity_body_m_s=initial.vector("velocity_body_m_s", 3, bound=BODY_VELOCITY_M_S, unit="m/s"),
        initial_attitude_wxyz=q, logic=logic.text("kind", FIXED_WING_LOGIC),
        target_altitude_m=None if target is None else logic.number("target_altitude_m", ALTITUDE_M, "m"),
        source=r.source, wind=_wind(r),
    )


SCHEMAS = {"multirotor": _multirotor, "fixed_wing": _fixed_wing}
"""The mission file schema of each :data:`vehicles.registry.MISSION_KINDS` entry."""


def read_toml(path: Path, shown: str, what: str = "mission file", error=MissionError) -> dict:
    """The TOML table of the file at ``path``; every failure is one ``error`` naming ``shown`` (a ``what``)."""
    try:
        if path.is_dir():
            raise error(f"{shown}: is a folder, not a {what}")
        with open(path, "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise error(f"{shown}: no such {what}") from None
    except OSError as err:
        raise error(f"{shown}: cannot read the {what}: {err.strerror or err}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise error(f"{shown}: larger than {MAX_FILE_BYTES} bytes; a {what} is a short TOML text")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise error(f"{shown}: not UTF-8 text (byte {err.start} is {raw[err.start:err.start + 1]!r}); "
                    f"a {what} is UTF-8 TOML") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise error(f"{shown}: not valid TOML: {err}") from None


def load(path) -> MultirotorMission | FixedWingMission:
    """Read and validate one mission file (its vehicle, ``mission.vehicle``, says which schema)."""
    path = Path(path)
    try:
        shown = str(path.relative_to(PACKAGE_ROOT))
    except ValueError:
        shown = str(path)
    data = read_toml(path, shown)
    r = _Reader(shown, data)
    known = registry.vehicles()
    name = r.table("mission").text("vehicle", tuple(known))
    vehicle = known[name]
    r.children.clear()
    mission = SCHEMAS[vehicle.mission_kind](r, vehicle)
    r.check_unknown()
    return mission


def mission_paths(vehicle: str) -> list[Path]:
    """The shipped mission files of the registered ``vehicle``."""
    try:
        return registry.vehicle(vehicle).mission_paths()
    except ValueError as err:
        raise MissionError(str(err)) from None


def missions(vehicle: str) -> dict[str, MultirotorMission | FixedWingMission]:
    """Every shipped mission of ``vehicle`` by name, in file order."""
    out = {}
    for path in mission_paths(vehicle):
        m = load(path)
        if m.vehicle != vehicle:
            raise MissionError(f"{m.source}: mission.vehicle must be {vehicle!r} in {vehicle}'s missions folder, "
                               f"got {m.vehicle!r}")
        if m.name in out:
            raise MissionError(f"{m.source}: mission.name {m.name!r} is already the name of {out[m.name].source}")
        out[m.name] = m
    return out


def mission(vehicle: str, name: str) -> MultirotorMission | FixedWingMission:
    """The shipped mission ``name`` of ``vehicle``."""
    available = missions(vehicle)
    if name not in available:
        raise MissionError(f"{vehicle} has no mission {name!r}; available: {', '.join(available)}")
    return available[name]
