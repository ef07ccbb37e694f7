"""``flight-diagrams doctor``: is this installation usable, and which optional tools are present."""

from __future__ import annotations

import importlib
import importlib.metadata
import platform
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

INSTALL_HINT = "pip install -e '.[test]' (or run `make test`, which creates .venv and installs everything)"


@dataclass(frozen=True)
class Component:
    """One dependency: its import name, distribution name, and how to get it."""

    module: str
    distribution: str
    install: str
    required: bool


COMPONENTS = (
    Component("pydrake", "drake", "pip install 'drake>=1.51.1,<2'", True),
    Component("numpy", "numpy", "pip install numpy", True),
    Component("scipy", "scipy", "pip install scipy", True),
    Component("matplotlib", "matplotlib", "pip install matplotlib", True),
    Component("ray", "ray", "pip install ray (distributed campaigns)", False),
    Component("pythonfmu3", "pythonfmu3", "pip install pythonfmu3 (FMU export)", False),
    Component("fmpy", "fmpy", "pip install fmpy (FMU import and checks)", False),
)

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")


def probe(component: Component) -> str | None:
    """The installed version of ``component``, or None when it does not import."""
    try:
        importlib.import_module(component.module)
    except Exception:
        return None
    try:
        return importlib.metadata.version(component.distribution)
    except importlib.metadata.PackageNotFoundError:
        return "unknown version"


def chromium() -> str | None:
    """The path of a Chromium-family browser for the browser tests, or None."""
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def run(out=None) -> int:
    """Print the report; 0 when every required component imports, 1 otherwise."""
    out = out or sys.stdout
    import geometry

    print("flight-diagrams doctor", file=out)
    print(f"  python       {platform.python_version()} ({sys.executable})", file=out)
    print(f"  package      {Path(geometry.__file__).resolve().parent.parent}", file=out)
    missing = []
    for comp in COMPONENTS:
        version = probe(comp)
        kind = "required" if comp.required else "optional"
        shown = version if version else "not installed"
        print(f"  {comp.distribution:<12} {shown:<20} ({kind})", file=out)
        if version is None and comp.required:
            missing.append(comp)
    browser = chromium()
    print(f"  {'chromium':<12} {browser or 'not installed':<20} (optional; apt-get install chromium)", file=out)
    if missing:
        for comp in missing:
            print(f"missing required {comp.distribution}: install it with `{comp.install}`", file=out)
        print(f"or reinstall the project: {INSTALL_HINT}", file=out)
        return 1
    from vehicles import registry

    try:
        known = registry.vehicles()
    except ValueError as err:
        print(f"vehicles: {err}", file=out)
        return 1
    for vehicle in known.values():
        print(f"  vehicle      {vehicle.name:<20} {len(vehicle.mission_paths())} missions in {vehicle.missions_dir}",
              file=out)
    print("core usable: yes", file=out)
    return 0
