"""The one registry of sensors: each sensor's name, configuration, model, sample layout and noise channels.

:data:`SENSORS` drives every per-sensor table: :data:`SENSOR_NAMES`,
:data:`MODELS`, :data:`MEASUREMENT_NAMES`, the fields of :class:`ChannelMap` and
of :class:`~systems.sensor_suite.SensorSuite`, the faults a sensor accepts, and
the Drake systems :func:`~systems.sensor_systems.add_sensors` builds (a
:class:`~systems.sensor_systems.SampledSensor` over the model). Adding a sensor:
a config class (:mod:`systems.sensor_config`), a model class
(:mod:`systems.sensor_models`, with its layout, measurement names and optional
extra input) and one :class:`SensorKind` entry here.

Channel map (:class:`ChannelMap`, :data:`CHANNELS`): the README-era reference map
(rdd2.md §7.4) with its collision removed. GPS position 1-3, GPS velocity 4-6,
flow velocity 7-8, gyro 9-11, accelerometer 12-14, gyro-bias walk 15-17,
accelerometer-bias walk 18-20, **flow ground distance 21** (the reference used 20,
the accelerometer-bias z channel, so in its flow mission both sequences were
identical), motion-capture position 35-37 and attitude 38-40 (the latest
reference reused the flow-gyro channels 22-24 for motion capture; the attitude
noise is new). 22-34 stay free for the latest era's flow gyro (22-24),
magnetometer (25-27), barometer (28) and 800 Hz bias driving (29-34). The map
refuses any shared channel.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, field, fields, make_dataclass
from types import MappingProxyType

from geometry import checks

from . import noise
from .layouts import VectorLayout
from .sensor_config import GpsConfig, ImuConfig, MocapConfig, OpticalFlowConfig
from .sensor_models import GpsModel, ImuModel, MocapModel, OpticalFlowModel, SensorModel


@dataclass(frozen=True)
class SensorKind:
    """One registered sensor."""

    name: str
    """The sensor's name: its :class:`~systems.sensor_suite.SensorSuite` field, fault target and system name."""
    config: type
    """Its parameter record (period, noise)."""
    model: type
    """Its :class:`~systems.sensor_models.SensorModel` subclass, built from a suite."""
    channels: MappingProxyType
    """``{ChannelMap field: default noise channels}`` of the sensor's noise streams."""

    def __post_init__(self):
        checks.store(self, "channels", MappingProxyType({k: tuple(v) for k, v in dict(self.channels).items()}))
        if not (isinstance(self.model, type) and issubclass(self.model, SensorModel)) or self.model.sensor != self.name:
            raise ValueError(f"SensorKind {self.name}: model must be a SensorModel for {self.name!r}, got {self.model!r}")

    @property
    def layout(self) -> VectorLayout:
        """The packed sample (the sensor system's output port is named after it)."""
        return self.model.layout

    @property
    def measurement_names(self) -> tuple:
        return self.model.measurement_names

    @property
    def extra_input(self) -> VectorLayout | None:
        return self.model.extra_input

    def default_config(self):
        """The config with every default, or None when it has a required field (GPS: the origin)."""
        if any(f.init and f.default is MISSING and f.default_factory is MISSING for f in fields(self.config)):
            return None
        return self.config()


SENSORS = (
    SensorKind("imu", ImuConfig, ImuModel, {"imu_gyro": (9, 10, 11), "imu_accel": (12, 13, 14),
                                           "gyro_bias_walk": (15, 16, 17), "accel_bias_walk": (18, 19, 20)}),
    SensorKind("gps", GpsConfig, GpsModel, {"gps_position": (1, 2, 3), "gps_velocity": (4, 5, 6)}),
    SensorKind("mocap", MocapConfig, MocapModel, {"mocap_position": (35, 36, 37), "mocap_attitude": (38, 39, 40)}),
    SensorKind("optical_flow", OpticalFlowConfig, OpticalFlowModel,
               {"flow_velocity": (7, 8), "flow_ground_distance": (21,)}),
)
"""Every sensor, in the order :func:`~systems.sensor_systems.add_sensors` adds them by default."""

SENSOR_NAMES = tuple(k.name for k in SENSORS)
SENSORS_BY_NAME = MappingProxyType({k.name: k for k in SENSORS})
MODELS = MappingProxyType({k.name: k.model for k in SENSORS})
MEASUREMENT_NAMES = MappingProxyType({k.name: k.measurement_names for k in SENSORS})
"""The measurement components of each sensor, in the order a ``bias_step`` fault's ``value`` lists them."""


def sensor_kind(name: str) -> SensorKind:
    """The registered sensor ``name`` (ValueError naming the registered ones otherwise)."""
    try:
        return SENSORS_BY_NAME[name]
    except (KeyError, TypeError):
        raise ValueError(f"sensors must be names from {list(SENSOR_NAMES)}, got {name!r}") from None


# --- the channel map -----------------------------------------------------------------------------

_CHANNEL_DEFAULTS = dict(sorted(((group, chans) for k in SENSORS for group, chans in k.channels.items()),
                                key=lambda item: item[1][0]))
"""Every channel group with its default channels, in channel order."""


def _channel_map_post_init(self):
    owner = {}
    for f in fields(self):
        value = getattr(self, f.name)
        name = f"ChannelMap.{f.name}"
        try:
            channels = tuple(noise.check_integer(name, c, 0, noise.MAX_CHANNEL) for c in value)
        except TypeError:
            raise ValueError(f"{name} must be a tuple of {self.SIZES[f.name]} channels, got {value!r}") from None
        if len(channels) != self.SIZES[f.name]:
            raise ValueError(f"{name} must list {self.SIZES[f.name]} channels, got {value!r}")
        for c in channels:
            if c in owner:
                raise ValueError(f"{name} reuses channel {c} of ChannelMap.{owner[c]}: channels must not collide")
            owner[c] = f.name
        checks.store(self, f.name, channels)


def _as_dict(self) -> dict:
    """``{field: channels}`` in declaration order."""
    return {f.name: getattr(self, f.name) for f in fields(self)}


ChannelMap = make_dataclass(
    "ChannelMap", [(group, tuple, field(default=chans)) for group, chans in _CHANNEL_DEFAULTS.items()],
    namespace={"__post_init__": _channel_map_post_init, "as_dict": _as_dict, "__module__": __name__,
               "SIZES": MappingProxyType({group: len(chans) for group, chans in _CHANNEL_DEFAULTS.items()}),
               "__doc__": "Noise channel of every measurement component (one field per channel group of "
                          ":data:`SENSORS`, in channel order; see the module docstring); no channel may repeat."},
    frozen=True,
)

CHANNELS = ChannelMap()
"""The default (collision-free README-era) channel map."""
