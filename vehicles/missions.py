"""Missions as data: scenario TOML files shipped in the package, validated when loaded.

A mission file names its vehicle, duration and output step, its route (local ENU
waypoints in m, or latitude/longitude/altitude rows projected through the
mission's WGS-84 origin), its navigation source and estimator, and its sensor
noise switch and seed. Files live in ``vehicles/<vehicle>/missions/<name>.toml``;
:func:`load` reads one file, :func:`mission` one shipped mission by name and
:func:`missions` every shipped mission of a vehicle.

Every error names the file, the field and the value (``ValueError``)::

    rdd2/missions/gps.toml: route.origin.lat_deg must be within [-90, 90] degrees, got 91.0

RDD2 file layout (all keys required unless a default is given)::

    [mission]    name, vehicle = "rdd2", description, duration_s, output_step_s = 0.005
    [navigation] source = "truth" | "optical_flow" | "gps", estimator = "eskf" | "ukf",
                 initial_position_error_m = [0, 0, 0]
    [noise]      enabled, seed
    [route]      frame = "local" | "global", waypoints = [[e, n, u] | [lat_deg, lon_deg, alt_m], ...],
                 origin = {lat_deg, lon_deg, alt_m}, nominal_speed_m_s = 1.0,
                 minimum_segment_duration_s = 1.0, arm_time_s = 1.0, disarm_delay_s = 3.0

CUBS2 file layout::

    [mission]    name, vehicle = "cubs2", description, duration_s, output_step_s = 0.02
    [route]      waypoints = [[e, n, u], ...], cruise_speed_m_s, switching_distance_m
    [initial]    position_m, velocity_body_m_s, attitude_wxyz
    [logic]      kind = "none" | "pattern" | "laps", target_altitude_m (optional)
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from geometry.geodesy import GeodeticOrigin

PACKAGE_ROOT = Path(__file__).resolve().parent
VEHICLES = ("rdd2", "cubs2")
NAVIGATION_SOURCES = ("truth", "optical_flow", "gps")
ESTIMATORS = ("eskf", "ukf")
CUBS2_LOGIC = ("none", "pattern", "laps")


class MissionError(ValueError):
    """A mission file that cannot be used; the message names the file, the field and the value."""


@dataclass(frozen=True)
class Rdd2Mission:
    """An RDD2 waypoint mission (validated)."""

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
    source: str = ""
    """The file the mission came from."""

    vehicle = "rdd2"


@dataclass(frozen=True)
class Cubs2Mission:
    """A CUBS2 closed-loop scenario (validated)."""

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

    vehicle = "cubs2"


class _Reader:
    """Typed access to one TOML table with errors that name file and field."""

    def __init__(self, source: str, data: dict, prefix: str = ""):
        self.source, self.data, self.prefix = source, data, prefix

    def fail(self, key: str, message: str):
        raise MissionError(f"{self.source}: {self.prefix}{key} {message}")

    def table(self, key: str) -> "_Reader":
        value = self.data.get(key)
        if not isinstance(value, dict):
            self.fail(key, f"must be a table, got {value!r}" if key in self.data else "is missing")
        return _Reader(self.source, value, f"{self.prefix}{key}.")

    def get(self, key: str, default=...):
        if key not in self.data:
            if default is ...:
                self.fail(key, "is missing")
            return default
        return self.data[key]

    def text(self, key: str, choices=None, default=...) -> str:
        value = self.get(key, default)
        if not isinstance(value, str):
            self.fail(key, f"must be a string, got {value!r}")
        if choices is not None and value not in choices:
            self.fail(key, f"must be one of {', '.join(choices)}, got {value!r}")
        return value

    def number(self, key: str, default=..., positive: bool = False, minimum=None) -> float:
        value = self.get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.fail(key, f"must be a finite number, got {value!r}")
        if positive and not value > 0:
            self.fail(key, f"must be > 0, got {value!r}")
        if minimum is not None and value < minimum:
            self.fail(key, f"must be >= {minimum}, got {value!r}")
        return float(value)

    def flag(self, key: str, default=...) -> bool:
        value = self.get(key, default)
        if not isinstance(value, bool):
            self.fail(key, f"must be true or false, got {value!r}")
        return value

    def vector(self, key: str, size: int, default=...) -> tuple[float, ...]:
        value = self.get(key, default)
        if not (isinstance(value, list) and len(value) == size):
            self.fail(key, f"must be a list of {size} numbers, got {value!r}")
        for i, v in enumerate(value):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                self.fail(f"{key}[{i}]", f"must be a finite number, got {v!r}")
        return tuple(float(v) for v in value)

    def rows(self, key: str, minimum: int = 2) -> tuple[tuple[float, float, float], ...]:
        value = self.get(key)
        if not isinstance(value, list) or len(value) < minimum:
            self.fail(key, f"must be a list of at least {minimum} [x, y, z] rows, got {value!r}")
        return tuple(_Reader(self.source, {f"{key}[{i}]": row}, self.prefix).vector(f"{key}[{i}]", 3)
                     for i, row in enumerate(value))


def _common(r: _Reader, vehicle: str, default_step: float):
    m = r.table("mission")
    if m.text("vehicle", VEHICLES) != vehicle:
        m.fail("vehicle", f"must be {vehicle!r} for this loader, got {m.data['vehicle']!r}")
    duration = m.number("duration_s", positive=True)
    step = m.number("output_step_s", default_step, positive=True)
    if step > duration:
        m.fail("output_step_s", f"must not exceed duration_s = {duration}, got {step}")
    return m.text("name"), m.text("description", default=""), duration, step


def _rdd2(r: _Reader) -> Rdd2Mission:
    name, description, duration, step = _common(r, "rdd2", 0.005)
    nav = r.table("navigation")
    noise = r.table("noise")
    route = r.table("route")
    o = route.table("origin")
    lat = o.number("lat_deg")
    if not -90.0 <= lat <= 90.0:
        o.fail("lat_deg", f"must be within [-90, 90] degrees, got {lat}")
    origin = GeodeticOrigin(lat, o.number("lon_deg"), o.number("alt_m"))
    frame = route.text("frame", ("local", "global"))
    rows = route.rows("waypoints")
    if frame == "global":
        for i, (la, _, _) in enumerate(rows):
            if not -90.0 <= la <= 90.0:
                route.fail(f"waypoints[{i}][0]", f"(latitude) must be within [-90, 90] degrees, got {la}")
        enu = origin.route_to_enu(np.array(rows))
    else:
        enu = np.array(rows, dtype=float)
    seed = noise.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        noise.fail("seed", f"must be a non-negative integer, got {seed!r}")
    enu.setflags(write=False)
    return Rdd2Mission(
        name=name, description=description, duration_s=duration, output_step_s=step,
        navigation_source=nav.text("source", NAVIGATION_SOURCES), estimator=nav.text("estimator", ESTIMATORS),
        initial_position_error_m=nav.vector("initial_position_error_m", 3, [0.0, 0.0, 0.0]),
        noise_enabled=noise.flag("enabled"), seed=seed, frame=frame, origin=origin,
        waypoints_authored=rows, waypoints_enu_m=enu,
        nominal_speed_m_s=route.number("nominal_speed_m_s", 1.0, positive=True),
        minimum_segment_duration_s=route.number("minimum_segment_duration_s", 1.0, positive=True),
        arm_time_s=route.number("arm_time_s", 1.0, minimum=0.0),
        disarm_delay_s=route.number("disarm_delay_s", 3.0, minimum=0.0),
        source=r.source,
    )


def _cubs2(r: _Reader) -> Cubs2Mission:
    name, description, duration, step = _common(r, "cubs2", 0.02)
    route = r.table("route")
    initial = r.table("initial")
    logic = r.table("logic")
    q = initial.vector("attitude_wxyz", 4)
    if abs(math.fsum(c * c for c in q) - 1.0) > 1e-9:
        initial.fail("attitude_wxyz", f"must be a unit quaternion [w, x, y, z], got {list(q)}")
    wp = np.array(route.rows("waypoints"), dtype=float)
    wp.setflags(write=False)
    target = logic.get("target_altitude_m", None)
    return Cubs2Mission(
        name=name, description=description, duration_s=duration, output_step_s=step, waypoints_enu_m=wp,
        cruise_speed_m_s=route.number("cruise_speed_m_s", positive=True),
        switching_distance_m=route.number("switching_distance_m", positive=True),
        initial_position_m=initial.vector("position_m", 3),
        initial_velocity_body_m_s=initial.vector("velocity_body_m_s", 3),
        initial_attitude_wxyz=q, logic=logic.text("kind", CUBS2_LOGIC),
        target_altitude_m=None if target is None else logic.number("target_altitude_m"),
        source=r.source,
    )


def load(path) -> Rdd2Mission | Cubs2Mission:
    """Read and validate one mission file (the vehicle is taken from ``mission.vehicle``)."""
    path = Path(path)
    try:
        shown = str(path.relative_to(PACKAGE_ROOT))
    except ValueError:
        shown = str(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise MissionError(f"{shown}: no such mission file") from None
    except tomllib.TOMLDecodeError as err:
        raise MissionError(f"{shown}: not valid TOML: {err}") from None
    r = _Reader(shown, data)
    vehicle = r.table("mission").text("vehicle", VEHICLES)
    return _rdd2(r) if vehicle == "rdd2" else _cubs2(r)


def mission_paths(vehicle: str) -> list[Path]:
    if vehicle not in VEHICLES:
        raise MissionError(f"vehicle must be one of {', '.join(VEHICLES)}, got {vehicle!r}")
    return sorted((PACKAGE_ROOT / vehicle / "missions").glob("*.toml"))


def missions(vehicle: str) -> dict[str, Rdd2Mission | Cubs2Mission]:
    """Every shipped mission of ``vehicle`` by name, in file order."""
    out = {}
    for path in mission_paths(vehicle):
        m = load(path)
        out[m.name] = m
    return out


def mission(vehicle: str, name: str) -> Rdd2Mission | Cubs2Mission:
    """The shipped mission ``name`` of ``vehicle``."""
    available = missions(vehicle)
    if name not in available:
        raise MissionError(f"{vehicle} has no mission {name!r}; available: {', '.join(available)}")
    return available[name]
