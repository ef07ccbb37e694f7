"""A multirotor's navigation data: its sensor suite, estimator settings, noise seed and mission origin.

One :class:`MultirotorAvionics` record per vehicle (``vehicles/rdd2/avionics.py`` holds RDD2's)
is the single source of these numbers; a mission file may override the sensor noise and rates
(``[sensors.<name>]``) and the estimator settings (``[estimator]``), and what it sets reaches
both the sensor and the filter:

* :meth:`MultirotorAvionics.sensor_suite` is the suite a mission flies: the vehicle's sensors
  with the mission's overrides, the IMU at the estimator tick, the GPS about the mission's
  origin, the mission's seed and noise switch;
* :meth:`MultirotorAvionics.estimator_config` tells the ESKF or UKF exactly that suite's
  noise: the IMU densities become its process noise, the flow plane its terrain, and the GPS,
  flow and motion-capture covariances arrive with every sample.

Overrides are validated when a mission loads (:meth:`MultirotorAvionics.check_overrides`),
so a bad value is an error naming the file and the key before anything flies.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from types import MappingProxyType

from estimators.config import EstimatorConfig, InitialVariances, ProcessNoise, TerrainPlane
from geometry.geodesy import GeodeticOrigin
from systems.sensor_registry import SENSOR_NAMES
from systems.sensor_suite import SensorSuite

SENSOR_TABLES = SENSOR_NAMES
"""The ``[sensors.<name>]`` tables a mission may set: every registered sensor (:mod:`systems.sensor_registry`)."""
ESTIMATOR_KEYS = ("period_s", "innovation_gate", "initial_variances")
"""The ``[estimator]`` keys a mission may set."""
_DERIVED = {"imu": {"period_s": "the IMU samples at the estimator tick: set estimator.period_s"},
            "gps": {"origin": "the GPS origin is the route's: set route.origin"}}
"""Sensor fields that follow from other settings: the IMU samples at the estimator tick (set
``estimator.period_s``), the GPS origin is the route's origin."""


@dataclass(frozen=True, eq=False)
class MultirotorAvionics:
    """A multirotor's sensors, estimator tick and prior, noise seed and default mission origin."""

    sensors: SensorSuite
    """The vehicle's sensor suite (its seed is the vehicle's default noise seed)."""
    estimator_period_s: dict
    """Estimator (and IMU) tick by navigation source (s): ``{"truth": ..., "gps": ..., "optical_flow": ...}``."""
    prior: InitialVariances
    """The estimator's initial variances."""
    mission_origin: GeodeticOrigin
    """The WGS-84 origin of a mission file that does not give one."""

    def __post_init__(self):
        if not isinstance(self.sensors, SensorSuite):
            raise ValueError(f"MultirotorAvionics.sensors must be a SensorSuite, got {self.sensors!r}")
        if not isinstance(self.prior, InitialVariances):
            raise ValueError(f"MultirotorAvionics.prior must be InitialVariances, got {self.prior!r}")
        if not isinstance(self.mission_origin, GeodeticOrigin):
            raise ValueError(f"MultirotorAvionics.mission_origin must be a GeodeticOrigin, got {self.mission_origin!r}")
        periods = dict(self.estimator_period_s)
        for source, period in periods.items():
            if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
                raise ValueError(f"MultirotorAvionics.estimator_period_s[{source!r}] must be > 0 s, got {period!r}")
        object.__setattr__(self, "estimator_period_s", MappingProxyType(periods))

    @property
    def seed(self) -> int:
        """The vehicle's default noise seed."""
        return self.sensors.seed

    def estimator_period(self, mission) -> float:
        """The mission's estimator (and IMU) tick (s): its ``estimator.period_s`` or the vehicle's for its source."""
        return float(mission.estimator_settings.get("period_s", self.estimator_period_s[mission.navigation_source]))

    def sensor_suite(self, mission, noise: bool = True, seed: int | None = None) -> SensorSuite:
        """The suite ``mission`` flies (module docstring) with the mission's faults; ``noise=False`` or
        ``seed`` override the mission's."""
        return self._suite(mission.sensor_settings, self.estimator_period(mission), mission.origin,
                           mission.seed if seed is None else seed, mission.noise_enabled and noise,
                           tuple(mission.faults.values()))

    def _suite(self, settings, imu_period_s, origin, seed, noise, faults) -> SensorSuite:
        s = self.sensors
        parts = {name: dataclasses.replace(getattr(s, name), **dict(settings.get(name, {})))
                 for name in SENSOR_TABLES if getattr(s, name) is not None}
        parts["imu"] = dataclasses.replace(parts["imu"], period_s=imu_period_s)
        parts["gps"] = dataclasses.replace(parts["gps"], origin=origin)
        return dataclasses.replace(s, **parts, seed=seed, enable_sensor_noise=noise, faults=s.faults + faults)

    def estimator_config(self, mission, suite: SensorSuite, gravity_m_s2: float,
                         initial_position_world_m, initial_attitude=(1.0, 0.0, 0.0, 0.0)) -> EstimatorConfig:
        """What the filter of ``mission`` is told: the tick, gravity, prior (about the initial position and
        attitude ``[w, x, y, z]``), and ``suite``'s noise and plane."""
        imu = suite.imu
        plane = suite.optical_flow.plane
        settings = mission.estimator_settings
        prior = self.prior
        if "initial_variances" in settings:
            prior = dataclasses.replace(prior, **dict(settings["initial_variances"]))
        extra = {"innovation_gate": settings["innovation_gate"]} if "innovation_gate" in settings else {}
        return EstimatorConfig(
            sample_period_s=self.estimator_period(mission),
            gravity_world_m_s2=(0.0, 0.0, -gravity_m_s2),
            initial_position_world_m=tuple(float(p) for p in initial_position_world_m),
            initial_attitude=tuple(float(q) for q in initial_attitude),
            initial_variances=prior,
            process_noise=ProcessNoise(
                gyroscope_rad2_s=imu.gyro_noise_density_rad2_s, accelerometer_m2_s3=imu.accel_noise_density_m2_s3,
                gyroscope_bias_rad2_s3=imu.gyro_bias_density_rad2_s3,
                accelerometer_bias_m2_s5=imu.accel_bias_density_m2_s5),
            terrain_plane=TerrainPlane(normal_world=plane.normal, offset_m=plane.offset_m),
            **extra,
        )

    def check_overrides(self, sensor_settings: dict, estimator_settings: dict, fail) -> None:
        """Validate a mission's ``[sensors.*]`` and ``[estimator]`` tables; ``fail(key, message)`` raises."""
        for name, values in sensor_settings.items():
            if name not in SENSOR_TABLES:
                fail(f"sensors.{name}", f"is not a sensor; sensors: {', '.join(SENSOR_TABLES)}")
            config = getattr(self.sensors, name)
            if config is None:
                fail(f"sensors.{name}", "is not a sensor this vehicle carries")
            derived = _DERIVED.get(name, {})
            known = [f.name for f in dataclasses.fields(config) if f.init and f.name not in derived]
            for key in values:
                if key not in known:
                    hint = derived.get(key, f"valid keys: {', '.join(known)}")
                    fail(f"sensors.{name}.{key}", f"is not a setting of {type(config).__name__} ({hint})")
            try:
                dataclasses.replace(config, **dict(values))
            except (ValueError, TypeError) as err:
                fail(f"sensors.{name}", f"is not valid: {err}")
        for key in estimator_settings:
            if key not in ESTIMATOR_KEYS:
                fail(f"estimator.{key}", f"is not an estimator setting; valid keys: {', '.join(ESTIMATOR_KEYS)}")
        period = estimator_settings.get("period_s")
        if period is not None and not (isinstance(period, (int, float)) and not isinstance(period, bool)
                                       and math.isfinite(period) and period > 0):
            fail("estimator.period_s", f"must be a number > 0 s, got {period!r}")
        if "initial_variances" in estimator_settings:
            values = estimator_settings["initial_variances"]
            known = [f.name for f in dataclasses.fields(InitialVariances)]
            for key in values:
                if key not in known:
                    fail(f"estimator.initial_variances.{key}", f"is not a variance; valid keys: {', '.join(known)}")
            try:
                dataclasses.replace(self.prior, **dict(values))
            except (ValueError, TypeError) as err:
                fail("estimator.initial_variances", f"is not valid: {err}")
        gate = estimator_settings.get("innovation_gate")
        if gate is not None and (isinstance(gate, bool) or not isinstance(gate, (int, float)) or not math.isfinite(gate)):
            fail("estimator.innovation_gate", f"must be a finite number, got {gate!r}")
