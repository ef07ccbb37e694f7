"""Port layouts: named vector records that declare Drake ports, pack and unpack values, and name logged columns.

A :class:`VectorLayout` is a record of fields, each a name, a size, a unit and a
short description. The same layout serves every place a signal appears, so it
has one name everywhere: the Drake vector port (:meth:`VectorLayout.declare_input`,
:meth:`VectorLayout.declare_output`), packing and unpacking in calc methods, the
column names of loggers, CSV headers and reports (:meth:`VectorLayout.columns`).

Example::

    WRENCH = VectorLayout("wrench", [
        Field("force_body", 3, "N", "non-gravity force on the body, FLU body frame"),
        Field("moment_body", 3, "N m", "moment about the centre of mass, FLU body frame"),
    ])
    WRENCH.pack(force_body=[0, 0, 19.6], moment_body=[0, 0, 0])   # -> (6,) array
    WRENCH.unpack(v).force_body                                    # -> (3,) view
    WRENCH.columns()  # ['force_body.x', 'force_body.y', 'force_body.z', 'moment_body.x', ...]

Packing works for float and object (AutoDiffXd, Expression) arrays alike. A port declared
through a layout remembers it: :func:`port_layout` gives the layout of a port (how the FMU
export names one variable per port element, with its unit).
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass

import numpy as np

AXIS_LABELS = {3: ("x", "y", "z"), 4: ("w", "x", "y", "z")}
"""Default component labels: vectors of 3 by axis, of 4 as quaternions [w, x, y, z]."""


@dataclass(frozen=True)
class Field:
    """One field of a layout: ``name``, ``size`` entries in ``unit``, described by ``doc``."""

    name: str
    size: int
    unit: str
    doc: str = ""
    labels: tuple[str, ...] | None = None
    """Component labels for column names; default by size (see ``AXIS_LABELS``), else indices."""

    def __post_init__(self):
        if not self.name.isidentifier():
            raise ValueError(f"field name must be a Python identifier, got {self.name!r}")
        if not (isinstance(self.size, int) and self.size >= 1):
            raise ValueError(f"field {self.name}: size must be a positive int, got {self.size!r}")
        if self.labels is not None and len(self.labels) != self.size:
            raise ValueError(f"field {self.name}: {len(self.labels)} labels for size {self.size}")

    def component_labels(self) -> tuple[str, ...]:
        if self.labels is not None:
            return self.labels
        if self.size == 1:
            return ("",)
        return AXIS_LABELS.get(self.size, tuple(str(i) for i in range(self.size)))


class VectorLayout:
    """A named vector record: an ordered tuple of :class:`Field` (treat as immutable)."""

    def __init__(self, name: str, fields):
        self.name = name
        self.fields: tuple[Field, ...] = tuple(fields)
        names = [f.name for f in self.fields]
        if len(set(names)) != len(names):
            raise ValueError(f"layout {name}: duplicate field names in {names}")
        self._slices: dict[str, slice] = {}
        start = 0
        for f in self.fields:
            self._slices[f.name] = slice(start, start + f.size)
            start += f.size
        self.size = start
        """Total number of entries."""
        self._record = namedtuple(f"{name.title().replace('_', '')}Record", names)

    def __repr__(self) -> str:
        return f"VectorLayout({self.name!r}, {[f.name for f in self.fields]})"

    def slice(self, name: str) -> slice:
        """The slice of field ``name`` in the packed vector."""
        try:
            return self._slices[name]
        except KeyError:
            raise ValueError(f"layout {self.name} has no field {name!r}; fields: {list(self._slices)}") from None

    def field(self, name: str) -> Field:
        """The :class:`Field` called ``name``."""
        self.slice(name)
        return next(f for f in self.fields if f.name == name)

    def columns(self, prefix: str = "") -> list[str]:
        """Flat column names, ``field.label`` (``field`` for scalars), optionally prefixed ``prefix.``."""
        head = f"{prefix}." if prefix else ""
        out = []
        for f in self.fields:
            for label in f.component_labels():
                out.append(f"{head}{f.name}.{label}" if label else f"{head}{f.name}")
        return out

    def units(self) -> list[str]:
        """The unit of every column, in :meth:`columns` order."""
        return [f.unit for f in self.fields for _ in range(f.size)]

    def pack(self, **values) -> np.ndarray:
        """The packed vector from one keyword per field (scalars for size-1 fields)."""
        missing = [f.name for f in self.fields if f.name not in values]
        extra = sorted(set(values) - set(self._slices))
        if missing or extra:
            raise ValueError(f"layout {self.name}: missing fields {missing}, unknown fields {extra}")
        parts = []
        for f in self.fields:
            a = np.asarray(values[f.name]).reshape(-1)
            if a.size != f.size:
                raise ValueError(f"layout {self.name}: field {f.name} needs {f.size} values, got {a.size}")
            parts.append(a)
        return np.concatenate(parts)

    def unpack(self, vector):
        """A named tuple of views into ``vector``, one per field (size-1 fields as scalars)."""
        v = np.asarray(vector)
        if v.shape != (self.size,):
            raise ValueError(f"layout {self.name}: expected a vector of {self.size}, got shape {v.shape}")
        return self._record(
            *(v[s.start] if f.size == 1 else v[s] for f, s in zip(self.fields, self._slices.values()))
        )

    def declare_input(self, system, port_name: str | None = None):
        """Declare a vector input port of this size on ``system`` (named after the layout by default)."""
        return _remember(system, system.DeclareVectorInputPort(port_name or self.name, self.size), self)

    def declare_output(self, system, calc, port_name: str | None = None, prerequisites=None):
        """Declare a vector output port of this size whose ``calc(context, output)`` fills it."""
        args = (port_name or self.name, self.size, calc)
        if prerequisites is None:
            return _remember(system, system.DeclareVectorOutputPort(*args), self)
        return _remember(system, system.DeclareVectorOutputPort(*args, prerequisites_of_calc=prerequisites), self)

    def declare_state_output(self, system, state_index, port_name: str | None = None):
        """Declare an output port of the state group ``state_index`` (discrete or continuous) laid out as this."""
        return _remember(system, system.DeclareStateOutputPort(port_name or self.name, state_index), self)


_PORT_LAYOUTS = "_port_layouts"


def _remember(system, port, layout: VectorLayout):
    if port.size() != layout.size:
        raise ValueError(f"port {port.get_name()} has {port.size()} entries, layout {layout.name} {layout.size}")
    system.__dict__.setdefault(_PORT_LAYOUTS, {})[(port.get_name(), type(port).__name__)] = layout
    return port


def port_layout(port) -> VectorLayout | None:
    """The layout a port was declared with (:meth:`VectorLayout.declare_input` and friends), None otherwise."""
    table = getattr(port.get_system(), _PORT_LAYOUTS, {})
    return table.get((port.get_name(), type(port).__name__))
