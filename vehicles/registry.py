"""The vehicle registry: every vehicle registers itself once, in its own package.

A vehicle is one :class:`Vehicle` record made by its package (``vehicles/<name>/__init__.py``
calls :func:`register`): its name, its plant parameters, its avionics data (sensor suite,
estimator settings, seed, mission origin; None for a vehicle flown on truth), its missions
folder and mission kind, its controller factory, its playback geometry, and *by name* the
diagram builder and the qualification criteria that fly and judge it::

    register(Vehicle(
        name="rdd2", description="...", mission_kind="multirotor",
        parameters=params.RDD2, avionics=avionics.AVIONICS, controller=controller.rdd2_controller,
        missions_dir=Path(__file__).parent / "missions",
        builder="diagrams.rdd2:build", criteria="qualification.rdd2:qualify",
        playback_geometry=playback.parts, trace_marker="controller.rotor_command"))

The builder and the criteria live in the layers above ``vehicles`` (``diagrams``,
``qualification``), so a vehicle names them as ``"module:attribute"`` entry points, the
convention of Python packaging's entry points, and :func:`resolve` imports them when
they are used: a vehicle package never imports upwards.

Everything that lists vehicles (missions, qualify, playback, analyze, doctor) asks
:func:`vehicles` / :func:`vehicle`. The registry finds

* the vehicle packages under ``vehicles/`` (every sub-package but ``templates``),
* the modules named in the environment variable ``FLIGHT_DIAGRAMS_VEHICLES``
  (comma-separated, e.g. ``tests.vehicles.heavy_rdd2``), and
* the installed entry points of the group ``flight_diagrams.vehicles``,

importing each once; importing a vehicle package registers it. Adding a vehicle is one
new package and nothing else.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import os
import pkgutil
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

ENVIRONMENT_VARIABLE = "FLIGHT_DIAGRAMS_VEHICLES"
"""Comma-separated module names imported (and so registered) beside the packages under ``vehicles/``."""
ENTRY_POINT_GROUP = "flight_diagrams.vehicles"
"""Installed packages may register vehicles through entry points of this group."""
MISSION_KINDS = ("multirotor", "fixed_wing")
"""The mission file schemas of :mod:`vehicles.missions`."""
NAME_PATTERN = re.compile(r"[a-z][a-z0-9_]*")
_NOT_VEHICLE_PACKAGES = ("templates",)


@dataclass(frozen=True, eq=False)
class Vehicle:
    """One registered vehicle (see the module docstring)."""

    name: str
    """Identifier (``[a-z][a-z0-9_]*``): the ``vehicle`` key of its mission files and the CLI name."""
    description: str
    mission_kind: str
    """Which mission schema its files follow: one of :data:`MISSION_KINDS`."""
    parameters: object
    """The plant parameter set (e.g. :class:`vehicles.templates.quadrotor.QuadrotorParameters`)."""
    missions_dir: Path
    """The folder of its shipped ``*.toml`` mission files."""
    builder: str
    """``"module:function"`` of the diagram builder ``build(mission, vehicle, noise=True, seed=None)``."""
    criteria: str
    """``"module:function"`` of ``qualify(vehicle, missions, out_dir, options, progress) -> list[Check]``."""
    playback_geometry: Callable[[], tuple]
    """``() -> (parts, size_m)``: the visual parts ``(name, shape, pose, rgba)`` in body FLU and a size."""
    trace_marker: str
    """A trace column prefix that only this kind of vehicle writes (tells traces apart)."""
    avionics: object | None = None
    """Sensor suite, estimator settings, seed and mission origin
    (:class:`vehicles.templates.avionics.MultirotorAvionics`); None when flown on truth only."""
    controller: Callable | None = None
    """``controller(parameters, **options)``: the vehicle's controller LeafSystem, gains from its parameters."""
    analyses: dict = field(default_factory=dict)
    """``{case: "module:function"}`` of the ``flight-diagrams analyze`` cases (``<name>-<case>``)."""
    planned_path: Callable | None = None
    """``planned_path(mission) -> (K, 3)`` ENU points (m): the path its outer loop plans for a mission
    (drawn by the playback page); None when it flies a reference trajectory instead."""

    def __post_init__(self):
        if not isinstance(self.name, str) or not NAME_PATTERN.fullmatch(self.name):
            raise ValueError(f"Vehicle.name must match {NAME_PATTERN.pattern}, got {self.name!r}")
        if self.mission_kind not in MISSION_KINDS:
            raise ValueError(f"Vehicle {self.name}: mission_kind must be one of {list(MISSION_KINDS)}, "
                             f"got {self.mission_kind!r}")
        entries = {"builder": self.builder, "criteria": self.criteria,
                   **{f"analyses[{case!r}]": target for case, target in self.analyses.items()}}
        for key, value in entries.items():
            if not isinstance(value, str) or not re.fullmatch(r"[\w.]+:\w+", value):
                raise ValueError(f"Vehicle {self.name}: {key} must be a 'module:function' entry point, got {value!r}")
        object.__setattr__(self, "missions_dir", Path(self.missions_dir))

    def mission_paths(self) -> list[Path]:
        """The shipped mission files, sorted by file name."""
        return sorted(self.missions_dir.glob("*.toml"))


_REGISTRY: dict[str, Vehicle] = {}
_DISCOVERED = False


def register(vehicle: Vehicle) -> Vehicle:
    """Add ``vehicle``; registering the same name twice from another record is an error."""
    if not isinstance(vehicle, Vehicle):
        raise ValueError(f"register takes a Vehicle, got {type(vehicle).__name__}")
    known = _REGISTRY.get(vehicle.name)
    if known is not None and known is not vehicle:
        raise ValueError(f"vehicle {vehicle.name!r} is already registered (missions in {known.missions_dir})")
    _REGISTRY[vehicle.name] = vehicle
    return vehicle


def unregister(name: str) -> Vehicle:
    """Remove the vehicle ``name`` (and return it): for tests that register a vehicle of their own."""
    try:
        return _REGISTRY.pop(name)
    except KeyError:
        raise ValueError(f"unknown vehicle {name!r}; vehicles: {', '.join(_REGISTRY)}") from None


def _discover() -> None:
    global _DISCOVERED
    if _DISCOVERED:
        return
    _DISCOVERED = True
    names = [f"vehicles.{m.name}" for m in pkgutil.iter_modules([str(Path(__file__).parent)])
             if m.ispkg and m.name not in _NOT_VEHICLE_PACKAGES]
    names += [n.strip() for n in os.environ.get(ENVIRONMENT_VARIABLE, "").split(",") if n.strip()]
    for name in names:
        try:
            importlib.import_module(name)
        except ImportError as err:
            raise ValueError(f"vehicle package {name!r} does not import: {err}") from None
    for entry in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        entry.load()


def vehicles() -> dict[str, Vehicle]:
    """Every registered vehicle by name, in name order."""
    _discover()
    return dict(sorted(_REGISTRY.items()))


def vehicle(name: str) -> Vehicle:
    """The vehicle ``name``; ``ValueError`` listing the registered names otherwise."""
    known = vehicles()
    if name not in known:
        raise ValueError(f"unknown vehicle {name!r}; vehicles: {', '.join(known)}")
    return known[name]


def resolve(entry_point: str):
    """The object named by ``"module:attribute"`` (imported now)."""
    module, _, attribute = entry_point.partition(":")
    return getattr(importlib.import_module(module), attribute)
