"""FMU variables from Drake ports and parameter records: names, units, flattening and rebuilding.

* :func:`port_variables`: one :class:`Variable` per element of a vector port, named
  ``<port>.<field>.<label>`` after the port's layout (:func:`systems.layouts.port_layout`;
  ``<port>.<field>`` for a scalar field, ``<port>.<field>[k]`` (1-based) where a label is not an
  identifier, e.g. ``rotor_command.rotor_command[1]``), with the field's unit. A port declared
  without a layout is named ``<port>`` (one entry) or ``<port>[k]``, unitless.
* :func:`record_variables` / :func:`rebuild`: the tunable numbers of a parameter record (a frozen
  dataclass, nested records included): every float and every short float vector among its
  constructor fields, named ``<record>.<field>`` or ``<record>.<field>[k]``; the unit follows from
  the unit suffix of the field name (:data:`SUFFIX_UNITS`, the project's naming rule), and
  :func:`rebuild` makes the record again with changed numbers through ``dataclasses.replace``, so
  the record's own validation runs.
* :func:`unit_definitions`: the FMI ``UnitDefinitions`` of the units used, with SI base-unit
  exponents where the unit string parses (``N m``, ``m/s^2``, ``N/(m s)``, ``rad/s``, ...).
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass

import numpy as np

from systems.layouts import port_layout

MAX_VECTOR_PARAMETER = 12
"""Longest vector field exported as parameters (longer ones, and matrices, stay fixed)."""

SUFFIX_UNITS = (
    ("_n_s2_rad2", "N s^2/rad^2"), ("_rad2_s3", "rad^2/s^3"), ("_m2_s5", "m^2/s^5"), ("_m2_s3", "m^2/s^3"),
    ("_rad2_s", "rad^2/s"), ("_n_s_m", "N s/m"), ("_n_m_s", "N/(m s)"), ("_kg_m2", "kg m^2"),
    ("_kg_m3", "kg/m^3"), ("_m_s2", "m/s^2"), ("_rad_s", "rad/s"), ("_n_m", "N m"), ("_m_s", "m/s"),
    ("_1_s", "1/s"), ("_m2", "m^2"), ("_rad2", "rad^2"), ("_kg", "kg"), ("_rad", "rad"), ("_deg", "deg"),
    ("_us", "us"), ("_hz", "Hz"), ("_n", "N"), ("_m", "m"), ("_s", "s"),
)
"""Field-name suffix -> unit, longest first (names carry their unit: ``mass_kg``, ``rate_gain_1_s``)."""

_BASE = {"kg": {"kg": 1}, "m": {"m": 1}, "s": {"s": 1}, "rad": {"rad": 1}, "K": {"K": 1}, "A": {"A": 1},
         "N": {"kg": 1, "m": 1, "s": -2}, "Hz": {"s": -1}, "Pa": {"kg": 1, "m": -1, "s": -2},
         "W": {"kg": 1, "m": 2, "s": -3}, "J": {"kg": 1, "m": 2, "s": -2}}
_FACTORS = {"deg": (math.pi / 180.0, {"rad": 1}), "us": (1e-6, {"s": 1}), "ms": (1e-3, {"s": 1})}


@dataclass(frozen=True)
class Variable:
    """One scalar FMU variable: its name, unit (None: unitless), description and where it lives."""

    name: str
    unit: str | None
    description: str
    index: int
    """Its entry in the port vector or the record's flat parameter vector."""
    start: float = 0.0


def _element_names(prefix: str, field_name: str, labels, size: int) -> list[str]:
    if size == 1:
        return [f"{prefix}.{field_name}"]
    return [f"{prefix}.{field_name}.{label}" if label.isidentifier() else f"{prefix}.{field_name}[{k + 1}]"
            for k, label in enumerate(labels)]


def _field_units(unit: str, size: int) -> list[str | None]:
    parts = [p.strip() for p in unit.split(",")]
    if len(parts) > 1 and size % len(parts) == 0:
        block = size // len(parts)
        return [_unit_or_none(parts[k // block]) for k in range(size)]
    return [_unit_or_none(unit)] * size


def _unit_or_none(unit: str) -> str | None:
    unit = unit.strip()
    return unit if unit and unit != "1" else None


def layout_variables(prefix: str, layout) -> list[Variable]:
    """The scalar variables of ``layout`` named under ``prefix`` (module docstring), in vector order."""
    out = []
    for field in layout.fields:
        names = _element_names(prefix, field.name, field.component_labels(), field.size)
        for n, unit in zip(names, _field_units(field.unit, field.size)):
            out.append(Variable(n, unit, field.doc or field.name, len(out)))
    return out


def port_variables(port) -> list[Variable]:
    """The scalar variables of a vector port (module docstring), in port order."""
    name = port.get_name()
    layout = port_layout(port)
    if layout is None:
        n = port.size()
        names = [name] if n == 1 else [f"{name}[{k + 1}]" for k in range(n)]
        return [Variable(v, None, f"{name} entry {k + 1}", k) for k, v in enumerate(names)]
    return layout_variables(name, layout)


def suffix_unit(field_name: str) -> str | None:
    """The unit a field name's suffix names (:data:`SUFFIX_UNITS`), None when it names none."""
    for suffix, unit in SUFFIX_UNITS:
        if field_name.endswith(suffix):
            return unit
    return None


def _numbers(value):
    """A flat float list when ``value`` is a tunable number or short vector, else None."""
    if isinstance(value, bool) or value is None:
        return None
    if isinstance(value, (int, float, np.floating)) and not isinstance(value, (np.bool_,)):
        return [float(value)] if isinstance(value, (float, np.floating)) else None
    if isinstance(value, (tuple, list, np.ndarray)):
        a = np.asarray(value)
        if a.ndim == 1 and 1 <= a.size <= MAX_VECTOR_PARAMETER and a.dtype.kind == "f":
            return a.astype(float).tolist()
    return None


def record_variables(prefix: str, record) -> list[Variable]:
    """The tunable numbers of ``record`` (module docstring), named under ``prefix``."""
    out: list[Variable] = []
    _collect(prefix, record, out)
    return out


def _collect(prefix, record, out):
    for f in dataclasses.fields(record):
        if not f.init or f.name.startswith("_"):
            continue
        value = getattr(record, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            _collect(f"{prefix}.{f.name}", value, out)
            continue
        numbers = _numbers(value)
        if numbers is None:
            continue
        unit = suffix_unit(f.name)
        names = [f"{prefix}.{f.name}"] if not isinstance(value, (tuple, list, np.ndarray)) else [
            f"{prefix}.{f.name}[{k + 1}]" for k in range(len(numbers))]
        for n, x in zip(names, numbers):
            out.append(Variable(n, unit, f"{type(record).__name__}.{f.name}", len(out), x))


def rebuild(prefix: str, record, values: dict):
    """``record`` with the numbers of :func:`record_variables` replaced by ``values[name]`` where given."""
    changes = {}
    for f in dataclasses.fields(record):
        if not f.init or f.name.startswith("_"):
            continue
        value = getattr(record, f.name)
        name = f"{prefix}.{f.name}"
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            new = rebuild(name, value, values)
            if new is not value:
                changes[f.name] = new
            continue
        numbers = _numbers(value)
        if numbers is None:
            continue
        if not isinstance(value, (tuple, list, np.ndarray)):
            if name in values and values[name] != numbers[0]:
                changes[f.name] = float(values[name])
            continue
        new = [float(values.get(f"{name}[{k + 1}]", x)) for k, x in enumerate(numbers)]
        if new != numbers:
            changes[f.name] = np.array(new) if isinstance(value, np.ndarray) else type(value)(new)
    return dataclasses.replace(record, **changes) if changes else record


_TOKEN = re.compile(r"^([A-Za-z]+)(?:\^(-?\d+))?$")


def base_units(unit: str):
    """``(factor, {base: exponent})`` of a unit string, or None when a part is not known."""
    text = unit.replace("(", " ").replace(")", " ")
    numerator, _, denominator = text.partition("/")
    exponents: dict[str, int] = {}
    factor = 1.0
    for part, sign in ((numerator, 1), (denominator, -1)):
        for token in part.split():
            if token == "1":
                continue
            match = _TOKEN.match(token)
            if match is None:
                return None
            symbol, power = match.group(1), int(match.group(2) or 1)
            if symbol in _BASE:
                base = _BASE[symbol]
            elif symbol in _FACTORS:
                f, base = _FACTORS[symbol]
                factor *= f ** (sign * power)
            else:
                return None
            for b, e in base.items():
                exponents[b] = exponents.get(b, 0) + sign * power * e
    return factor, {b: e for b, e in exponents.items() if e}


def unit_definitions(units) -> list:
    """pythonfmu3 ``Unit`` records for ``units`` (each once), with base units where they parse."""
    from pythonfmu3.unit import Unit

    out = []
    for unit in sorted({u for u in units if u}):
        parsed = base_units(unit)
        if parsed is None:
            out.append(Unit(unit))
        else:
            factor, exponents = parsed
            out.append(Unit(unit, factor=factor, **exponents))
    return out
