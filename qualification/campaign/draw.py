"""Per-run draws and per-run mission files: a run is fully described by the mission file written for it.

Run ``k`` of a campaign with seed ``s`` draws each dispersed parameter from its own stream,
``numpy.random.SeedSequence(s, spawn_key=(k, crc32(name)))`` through PCG64: a run's draws depend on the
campaign seed, the run index and the parameter only (not on the other parameters, the run order, the
executor or the worker), so adding a dispersion leaves the others' draws unchanged and any run can be drawn
alone. :func:`mission_table` applies the draws to the base mission's TOML table
(:func:`qualification.campaign.parameters.apply`), names the mission ``<campaign>_<run>``, cuts it to the
campaign's duration (base fault windows clipped to it, those after it dropped); :func:`write_mission` writes
it atomically where ``flight-diagrams qualify <vehicle> --mission <file>`` replays it alone.
"""

from __future__ import annotations

import copy
import zlib
from pathlib import Path

import numpy as np

from qualification import artifacts

from . import toml_text
from .parameters import PARAMETERS, apply
from .spec import Campaign


def stream(seed: int, run: int, name: str) -> np.random.Generator:
    """The generator of parameter ``name`` in run ``run`` of a campaign seeded ``seed``."""
    sequence = np.random.SeedSequence(seed, spawn_key=(run, zlib.crc32(name.encode("utf-8"))))
    return np.random.Generator(np.random.PCG64(sequence))


def draw(campaign: Campaign, run: int) -> dict:
    """``{parameter: value}`` of run ``run`` (a list of 3 for a vector parameter)."""
    out = {}
    for name, dist in campaign.dispersions.items():
        values = dist.draw(stream(campaign.seed, run, name), PARAMETERS[name].size)
        out[name] = values[0] if PARAMETERS[name].size == 1 else values
    return out


def columns(values: dict) -> dict:
    """The drawn values as flat row columns (``name`` or ``name[i]``)."""
    out = {}
    for name, value in values.items():
        if PARAMETERS[name].size == 1:
            out[name] = value
        else:
            out.update(zip(PARAMETERS[name].columns(), value))
    return out


def run_name(campaign: Campaign, run: int) -> str:
    """The mission name of run ``run``: ``<campaign>_<run, 5 digits>``."""
    return f"{campaign.name}_{run:05d}"


def mission_table(campaign: Campaign, run: int, values: dict) -> dict:
    """The TOML table of run ``run``'s mission file: the base mission with the drawn ``values``."""
    base = campaign.base
    data = copy.deepcopy(base.data)
    m = data["mission"]
    m["name"] = run_name(campaign, run)
    m["description"] = (f"campaign {campaign.name} run {run} (seed {campaign.seed}) of {base.mission.name}: "
                        f"{base.mission.description}")[:2000]
    m["duration_s"] = base.duration_s
    faults = data.get("faults", {})
    for name in list(faults):
        fault = faults[name]
        if fault["start_s"] >= base.duration_s:
            del faults[name]
        elif fault["end_s"] > base.duration_s:
            fault["end_s"] = base.duration_s
    apply(data, values, base)
    return data


def write_mission(path, data: dict) -> Path:
    """Write one run's mission file atomically."""
    return artifacts.write_text(path, toml_text.dumps(data))


def mission_path(out: Path, run: int) -> Path:
    """Where run ``run``'s mission file lives under the campaign folder ``out``."""
    return Path(out) / "missions" / f"run_{run:05d}.toml"
