"""A sensor suite: every sensor's parameters, the channel map, the noise seed and switch, and the faults.

:class:`SensorSuite` has one field per sensor of :data:`systems.sensor_registry.SENSORS`
(its config record; a config without defaults for every field, such as
:class:`~systems.sensor_config.GpsConfig` with its required origin, defaults to
None: the suite has no such sensor until it is given one), then ``channels``,
``seed`` (required: vehicle and mission data, e.g. ``vehicles.rdd2.params.SEED``),
``enable_sensor_noise`` and ``faults``. All arguments are keywords.
:class:`Fault` declares one fault (kinds and timing: :mod:`systems.sensor_faults`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, make_dataclass

import numpy as np

from geometry import checks

from . import noise
from .sensor_faults import FAULT_KINDS
from .sensor_registry import CHANNELS, MEASUREMENT_NAMES, SENSOR_NAMES, SENSORS, ChannelMap, sensor_kind


@dataclass(frozen=True)
class Fault:
    """A fault on one sensor during ``start_s <= t < end_s`` (capture time, s); see the module docstring.

    ``kind`` in :data:`FAULT_KINDS`, ``sensor`` in :data:`SENSOR_NAMES`; ``value``
    only for ``bias_step``: one entry per :data:`MEASUREMENT_NAMES` component of the
    sensor, or a scalar for all.
    """

    kind: str
    sensor: str
    start_s: float
    end_s: float = math.inf
    value: tuple | float | None = None

    def __post_init__(self):
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"Fault.kind must be one of {list(FAULT_KINDS)}, got {self.kind!r}")
        if self.sensor not in SENSOR_NAMES:
            raise ValueError(f"Fault.sensor must be one of {list(SENSOR_NAMES)}, got {self.sensor!r}")
        start = checks.real("Fault.start_s", self.start_s, "s")
        try:
            end = float(self.end_s)
        except (TypeError, ValueError):
            raise ValueError(f"Fault.end_s must be a real number s, got {self.end_s!r}") from None
        if math.isnan(end) or not end > start:
            raise ValueError(f"Fault.end_s must be > start_s = {start} s (inf for no end), got {self.end_s!r}")
        checks.store(self, "start_s", start)
        checks.store(self, "end_s", end)
        n = len(MEASUREMENT_NAMES[self.sensor])
        if self.kind == "bias_step":
            if self.value is None:
                raise ValueError(f"Fault.value must give the bias step of a bias_step fault ({n} entries: "
                                 f"{list(MEASUREMENT_NAMES[self.sensor])}), got None")
            a = checks.finite_array("Fault.value", self.value)
            if a.ndim == 0:
                a = np.full(n, float(a))
            if a.shape != (n,):
                raise ValueError(f"Fault.value of a {self.sensor} bias_step must have {n} entries "
                                 f"{list(MEASUREMENT_NAMES[self.sensor])} or be a scalar, got {self.value!r}")
            checks.store(self, "value", tuple(a.tolist()))
        elif self.value is not None:
            raise ValueError(f"Fault.value is only for bias_step faults, got {self.value!r} for a {self.kind} fault")


def _suite_post_init(self):
    for kind in SENSORS:
        value = getattr(self, kind.name)
        if value is not None and not isinstance(value, kind.config):
            raise ValueError(f"SensorSuite.{kind.name} must be a {kind.config.__name__}, got {value!r}")
    if not isinstance(self.channels, ChannelMap):
        raise ValueError(f"SensorSuite.channels must be a ChannelMap, got {self.channels!r}")
    checks.store(self, "seed", noise.check_integer("SensorSuite.seed", self.seed, 0, noise.MASK64))
    if not isinstance(self.enable_sensor_noise, (bool, np.bool_)):
        raise ValueError(f"SensorSuite.enable_sensor_noise must be a bool, got {self.enable_sensor_noise!r}")
    checks.store(self, "enable_sensor_noise", bool(self.enable_sensor_noise))
    faults = tuple(self.faults)
    for f in faults:
        if not isinstance(f, Fault):
            raise ValueError(f"SensorSuite.faults must hold Fault records, got {f!r}")
    checks.store(self, "faults", faults)


def _faults_of(self, sensor: str) -> tuple:
    """The faults on ``sensor``."""
    return tuple(f for f in self.faults if f.sensor == sensor)


def _config_of(self, sensor: str):
    """The config of ``sensor`` (ValueError when the suite has none, e.g. a GPS without its origin)."""
    kind = sensor_kind(sensor)
    config = getattr(self, kind.name)
    if config is None:
        raise ValueError(f"SensorSuite.{kind.name} is not set: give it a {kind.config.__name__} to sample {kind.name}")
    return config


SensorSuite = make_dataclass(
    "SensorSuite",
    [(kind.name, object, field(default=kind.default_config())) for kind in SENSORS] + [
        ("channels", ChannelMap, field(default=CHANNELS)),
        ("seed", int),
        ("enable_sensor_noise", bool, field(default=True)),
        ("faults", tuple, field(default=())),
    ],
    namespace={"__post_init__": _suite_post_init, "faults_of": _faults_of, "config_of": _config_of,
               "__module__": __name__,
               "__doc__": "Every sensor's parameters, the channel map, the noise seed (an integer in [0, 2^64), "
                          "integral floats accepted; required), the noise switch (False: every noise term is zero "
                          "and the biases stay at their initial values) and the :class:`Fault` records (any order)."},
    frozen=True, kw_only=True,
)
