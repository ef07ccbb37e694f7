"""Campaign files: which mission, how many runs, the campaign seed, and the dispersions (validated).

A campaign file is UTF-8 TOML::

    [campaign]
    name = "rdd2_eskf_gps_dispersed"   # identifier [a-z0-9_]+, at most 48 characters
    description = "..."                # optional
    mission = "rdd2/eskf_gps"          # a shipped VEHICLE/NAME, or a mission file (relative to this file)
    runs = 100                         # 1 to 100000 (--runs overrides)
    seed = 20261221                    # the campaign seed, an integer in [0, 2^64)
    duration_s = 45.0                  # optional: fly only the first duration_s seconds of the mission
    min_pass_rate = 0.0                # optional: the exit code is 1 when fewer runs pass

    [dispersions]                      # any of qualification.campaign.parameters.PARAMETERS
    mass_kg = { distribution = "normal", mean = 2.0, std = 0.1, low = 1.7, high = 2.3 }
    noise_seed = { distribution = "integer", low = 0, high = 4294967295 }
    gps_outage_start_s = { distribution = "uniform", low = 8.0, high = 30.0 }
    gps_outage_length_s = 10.0         # a plain number is a constant

Distributions: :mod:`qualification.campaign.distributions`. Every error is one ``ValueError`` naming the
file, the key and the value: an unknown table, key or parameter (with the closest valid one), a bad
distribution, a distribution whose support leaves the parameter's physical range (a normal mass needs
``low`` > 0: "truncation where physics needs it"), a fault with a start and no length, a non-integer seed.
Only multirotor missions are campaign missions (their files carry the dispersed tables).
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from vehicles import missions as mission_files
from vehicles import registry

from . import distributions
from .parameters import FAULTS, PARAMETERS

NAME = re.compile(r"[a-z0-9_]+")
MAX_NAME = 48
"""A campaign name is at most this long (run missions are named ``<name>_<run>``)."""
MAX_RUNS = 100_000
CAMPAIGN_KEYS = ("name", "description", "mission", "runs", "seed", "duration_s", "min_pass_rate")


class CampaignError(ValueError):
    """A campaign file that cannot be used (the message names the file, the key and the value)."""


@dataclass(frozen=True, eq=False)
class BaseMission:
    """The mission a campaign disperses: its file, its validated record, its TOML table and nominal values."""

    path: Path
    mission: object
    vehicle: object
    data: dict = field(repr=False)
    plant: object = field(repr=False)
    """The plant parameters the mission flies (the scales multiply them)."""
    suite: object = field(repr=False)
    """The sensor suite it flies (the noise scales multiply it)."""
    start_m: tuple
    """The plant's initial position (m, ENU) that the initial offsets move."""
    duration_s: float
    """The flown duration: the campaign's ``duration_s`` or the mission's."""


@dataclass(frozen=True, eq=False)
class Campaign:
    source: str
    name: str
    description: str
    runs: int
    seed: int
    duration_s: float | None
    min_pass_rate: float
    base: BaseMission
    dispersions: dict
    """``{parameter: distribution}`` in :data:`PARAMETERS` order."""
    fingerprint: str
    """SHA-256 of everything that decides a run's draws and mission (all but ``runs``)."""


def _fail(source: str, key: str, message: str, value=...) -> CampaignError:
    got = "" if value is ... else f", got {value!r}"
    return CampaignError(f"{source}: {key} {message}{got}")


def _unknown(source: str, prefix: str, key: str, valid) -> CampaignError:
    close = difflib.get_close_matches(key, list(valid), n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return _fail(source, f"{prefix}{key}", f"is not a known key (valid here: {', '.join(valid)}){hint}")


def _read(path: Path, what: str = "campaign file") -> dict:
    return mission_files.read_toml(path, str(path), what, CampaignError)


def _mission_path(source: str, folder: Path, reference) -> Path:
    """The mission file that ``campaign.mission`` names: a path ending in .toml, or a shipped VEHICLE/NAME."""
    if not isinstance(reference, str) or not reference:
        raise _fail(source, "campaign.mission", "must be a shipped VEHICLE/NAME or a mission file path", reference)
    if reference.endswith(".toml"):
        path = Path(reference)
        return path if path.is_absolute() else folder / path
    vehicle, _, name = reference.partition("/")
    if not name:
        raise _fail(source, "campaign.mission", "must be VEHICLE/NAME (e.g. rdd2/eskf_gps) or a .toml file", reference)
    try:
        paths = registry.vehicle(vehicle).mission_paths()
    except ValueError as err:
        raise _fail(source, "campaign.mission", f"names no vehicle ({err})", reference) from None
    by_file = [p for p in paths if p.stem == name]  # the usual layout: <name>.toml
    for path in by_file + [p for p in paths if p not in by_file]:
        if mission_files.load(path).name == name:
            return path
    raise _fail(source, "campaign.mission", f"names no shipped mission of {vehicle} (available: "
                f"{', '.join(mission_files.load(p).name for p in paths)})", reference)


def _base(source: str, path: Path, duration_s: float | None) -> BaseMission:
    try:
        mission = mission_files.load(path)
    except ValueError as err:
        raise CampaignError(f"{source}: campaign.mission: {err}") from None
    vehicle = registry.vehicle(mission.vehicle)
    if vehicle.mission_kind != "multirotor":
        raise _fail(source, "campaign.mission", f"is a {vehicle.mission_kind} mission of {vehicle.name}; campaigns fly "
                    "multirotor missions", str(path))
    plant = mission_files.plant_parameters(mission, vehicle)
    x0 = mission.initial_position_m or (0.0, 0.0, plant.initial_cg_z_m)
    return BaseMission(path=path, mission=mission, vehicle=vehicle, data=_read(path, "mission file"), plant=plant,
                       suite=vehicle.avionics.sensor_suite(mission), start_m=tuple(float(x) for x in x0),
                       duration_s=mission.duration_s if duration_s is None else duration_s)


def _integer(source: str, key: str, value, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise _fail(source, key, f"must be an integer in [{lo}, {hi}]", value)
    return value


def _dispersion(source: str, name: str, value):
    key = f"dispersions.{name}"
    parameter = PARAMETERS[name]
    try:
        dist = distributions.parse_vector(value, parameter.size) if parameter.size > 1 else distributions.parse(value)
    except distributions.DistributionError as err:
        where = key if err.key is None else f"{key}{'' if err.key.startswith('[') else '.'}{err.key}"
        raise _fail(source, where, err.message, err.value) from None
    if parameter.integer:
        ok = (isinstance(dist, distributions.Integer)
              or (isinstance(dist, distributions.Constant) and isinstance(dist.value, int) and dist.value >= 0)
              or (isinstance(dist, distributions.Choice) and all(isinstance(v, int) and not isinstance(v, bool)
                                                                 for v in dist.values)))
        if not ok or not 0 <= dist.support()[0] <= dist.support()[1] < 2 ** 64:
            raise _fail(source, key, "is a seed: an integer in [0, 2^64), an integer distribution or a choice of "
                        "such integers", value)
        return dist
    bound = parameter.bound
    if bound is not None:
        lo, hi = dist.support()
        for end, x in (("low", lo), ("high", hi)):
            if not bound.contains(float(x)):
                what = "reaches" if math.isinf(x) else "has"
                raise _fail(source, key, f"{what} {end} end {x:g} {parameter.unit} outside the physical range of "
                            f"{name} ({bound.describe()}): truncate it (low/high) or change it", value)
    return dist


def load(path) -> Campaign:
    """Read and validate the campaign file at ``path`` (module docstring)."""
    path = Path(path)
    source = str(path)
    data = _read(path)
    for key in data:
        if key not in ("campaign", "dispersions"):
            raise _unknown(source, "", key, ("campaign", "dispersions"))
    table = data.get("campaign")
    if not isinstance(table, dict):
        raise _fail(source, "campaign", "must be a table" if "campaign" in data else "is missing")
    for key in table:
        if key not in CAMPAIGN_KEYS:
            raise _unknown(source, "campaign.", key, CAMPAIGN_KEYS)
    name = table.get("name")
    if not (isinstance(name, str) and NAME.fullmatch(name) and len(name) <= MAX_NAME):
        raise _fail(source, "campaign.name", f"must be an identifier ([a-z0-9_]+, at most {MAX_NAME} characters)", name)
    description = table.get("description", "")
    if not isinstance(description, str) or len(description) > 2000:
        raise _fail(source, "campaign.description", "must be a string of at most 2000 characters", description)
    if "runs" not in table:
        raise _fail(source, "campaign.runs", "is missing")
    runs = _integer(source, "campaign.runs", table["runs"], 1, MAX_RUNS)
    if "seed" not in table:
        raise _fail(source, "campaign.seed", "is missing")
    seed = _integer(source, "campaign.seed", table["seed"], 0, 2 ** 64 - 1)
    duration = table.get("duration_s")
    if duration is not None and (isinstance(duration, bool) or not isinstance(duration, (int, float))
                                 or not mission_files.DURATION_S.contains(float(duration))):
        raise _fail(source, "campaign.duration_s", "must be a duration in (0, 3600] s", duration)
    rate = table.get("min_pass_rate", 0.0)
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not 0.0 <= rate <= 1.0:
        raise _fail(source, "campaign.min_pass_rate", "must be a fraction in [0, 1]", rate)
    if "mission" not in table:
        raise _fail(source, "campaign.mission", "is missing")
    base = _base(source, _mission_path(source, path.parent, table["mission"]),
                 None if duration is None else float(duration))
    if base.mission.output_step_s > base.duration_s:
        raise _fail(source, "campaign.duration_s", f"is shorter than the mission's output step "
                    f"({base.mission.output_step_s:g} s)", duration)
    raw = data.get("dispersions", {})
    if not isinstance(raw, dict):
        raise _fail(source, "dispersions", "must be a table", raw)
    for key in raw:
        if key not in PARAMETERS:
            raise _unknown(source, "dispersions.", key, PARAMETERS)
    dispersions = {name_: _dispersion(source, name_, raw[name_]) for name_ in PARAMETERS if name_ in raw}
    for fault in FAULTS:
        start, length = f"{fault}_start_s", f"{fault}_length_s"
        if (start in dispersions) != (length in dispersions):
            given, missing = (start, length) if start in dispersions else (length, start)
            raise _fail(source, f"dispersions.{given}", f"needs dispersions.{missing} too (a fault window is a start "
                        "and a length)")
        for parameter, _first in FAULTS[fault].value:
            if parameter in dispersions and start not in dispersions:
                raise _fail(source, f"dispersions.{parameter}", f"needs the window of {fault}: dispersions.{start} "
                            f"and dispersions.{length}")
    fingerprint = hashlib.sha256(json.dumps(
        {"name": name, "seed": seed, "duration_s": base.duration_s, "dispersions": raw,
         "mission": base.path.read_text(encoding="utf-8")}, sort_keys=True, default=str).encode()).hexdigest()
    return Campaign(source=source, name=name, description=description, runs=runs, seed=seed,
                    duration_s=None if duration is None else float(duration), min_pass_rate=float(rate), base=base,
                    dispersions=dispersions, fingerprint=fingerprint)
