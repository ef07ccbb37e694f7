"""The parameters a campaign may disperse, and how a drawn value becomes part of a mission file.

Each :class:`Parameter` has a name (the key under ``[dispersions]``), a unit, a size (1, or 3 for a vector
drawn one value per axis), the physical range every value of its distribution must lie in (``None``: any
real), and the mission-file edit it makes (:func:`apply`). Scales multiply the base mission's value (its own
file's, else the vehicle's); noise scales multiply standard deviations (variances and densities by the
square). The plant parameters reach the ``[vehicle]`` table (the plant as built; the controller keeps the
gains of the design), the pose the ``[initial]`` table, sensor values the ``[sensors.<name>]`` tables (the
filter is told what the sensor does, :mod:`vehicles.templates.avionics`), faults ``[faults.<name>]`` tables.

=================================  =======  =====  ===============================================================
name                               unit     range  mission-file edit
=================================  =======  =====  ===============================================================
mass_kg                            kg       > 0    vehicle.mass_kg
inertia_xx/yy/zz_kg_m2             kg m^2   > 0    one principal moment of vehicle.inertia_kg_m2
inertia_scale                      1        > 0    all three moments times the value (after the per-axis ones)
thrust_coefficient_n_s2_rad2       N s^2    > 0    vehicle.thrust_coefficient_n_s2_rad2 (the motor constant)
thrust_coefficient_scale           1        > 0    the motor constant times the value
spin_up/spin_down_time_constant_s  s        > 0    vehicle.spin_up/spin_down_time_constant_s
motor_time_constant_scale          1        > 0    both motor time constants times the value
imu_gyro_bias_rad_s                rad/s    any    sensors.imu.initial_gyro_bias_rad_s (3 values, FLU)
imu_accel_bias_m_s2                m/s^2    any    sensors.imu.initial_accel_bias_m_s2 (3 values, FLU)
imu_noise_scale                    1        > 0    the IMU noise densities times the value squared
gps_noise_scale                    1        > 0    the GPS position and velocity covariances times the value squared
gps_position_sigma_m               m        > 0    sensors.gps.position_covariance_m2 = value^2
gps_velocity_sigma_m_s             m/s      > 0    sensors.gps.velocity_covariance_m2_s2 = value^2
flow_noise_scale                   1        > 0    the optical-flow covariances times the value squared
noise_seed                         1        int    noise.seed (an integer in [0, 2^64))
initial_east_m, initial_north_m    m        any    initial.position_m, offset from the base mission's start
initial_yaw_rad                    rad      +-pi   initial.yaw_rad
<fault>_start_s, <fault>_length_s  s        >= 0   faults.<fault>: the window [start, start + length)
gps_bias_step_m                    m        any    the gps_bias_step's position step (3 values, ENU)
imu_gyro_bias_step_rad_s           rad/s    any    the imu_bias_step's gyro step (3 values)
imu_accel_bias_step_m_s2           m/s^2    any    the imu_bias_step's accelerometer step (3 values)
wind_speed_m_s                     m/s      >= 0   wind.steady.velocity_m_s = speed (cos d, sin d, 0)
wind_direction_rad                 rad      any    d, the direction the air moves toward, counterclockwise from
                                                   east (the ENU yaw convention; 0 blows east, pi/2 north);
                                                   default the base wind's direction, else 0
turbulence_intensity_m_s           m/s      >= 0   wind.turbulence.intensity_m_s (sigma_u, sigma_v, sigma_w;
                                                   Dryden, scale lengths kept or from the height)
turbulence_seed                    1        int    wind.turbulence.seed (an integer in [0, 2^64))
=================================  =======  =====  ===============================================================

The wind parameters edit the base mission's ``[wind]`` table (:class:`systems.wind_model.WindConfig`), or
create one: a steady wind keeps the base's height profile, a drawn turbulence intensity replaces the base's
level or W20, and every other field of the base's wind stays as it was.

Faults (:data:`FAULTS`): ``gps_outage`` (a GPS dropout), ``flow_dropout`` (optical flow), ``imu_nan`` (an IMU
NaN burst), ``gps_bias_step``, ``imu_bias_step``. A fault needs both its ``_start_s`` and ``_length_s``; a run
whose drawn length is 0, or whose window starts after the flight, flies without it; a window running past
the flight ends with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geometry.checks import Bound

POSITIVE = Bound(0.0, None, lo_open=True)
NONNEGATIVE = Bound(0.0)


@dataclass(frozen=True)
class Parameter:
    name: str
    unit: str
    bound: Bound | None
    """The physical range of every value (``None``: any real)."""
    size: int = 1
    integer: bool = False

    def columns(self) -> list[str]:
        """The row columns of its drawn values: ``name`` or ``name[0]``, ``name[1]``, ``name[2]``."""
        return [self.name] if self.size == 1 else [f"{self.name}[{i}]" for i in range(self.size)]


@dataclass(frozen=True)
class FaultTemplate:
    sensor: str
    kind: str
    value: tuple = ()
    """``(parameter, first component)`` pairs that fill the bias step's value (its other components are 0)."""
    components: int = 0


FAULTS = {
    "gps_outage": FaultTemplate("gps", "dropout"),
    "flow_dropout": FaultTemplate("optical_flow", "dropout"),
    "imu_nan": FaultTemplate("imu", "nan"),
    "gps_bias_step": FaultTemplate("gps", "bias_step", (("gps_bias_step_m", 0),), 6),
    "imu_bias_step": FaultTemplate("imu", "bias_step", (("imu_gyro_bias_step_rad_s", 0),
                                                        ("imu_accel_bias_step_m_s2", 3)), 6),
}
"""The faults a campaign may place, by the name of their ``[faults.<name>]`` table."""

_LIST = [
    Parameter("mass_kg", "kg", POSITIVE),
    Parameter("inertia_xx_kg_m2", "kg m^2", POSITIVE),
    Parameter("inertia_yy_kg_m2", "kg m^2", POSITIVE),
    Parameter("inertia_zz_kg_m2", "kg m^2", POSITIVE),
    Parameter("inertia_scale", "1", POSITIVE),
    Parameter("thrust_coefficient_n_s2_rad2", "N s^2/rad^2", POSITIVE),
    Parameter("thrust_coefficient_scale", "1", POSITIVE),
    Parameter("spin_up_time_constant_s", "s", POSITIVE),
    Parameter("spin_down_time_constant_s", "s", POSITIVE),
    Parameter("motor_time_constant_scale", "1", POSITIVE),
    Parameter("imu_gyro_bias_rad_s", "rad/s", None, 3),
    Parameter("imu_accel_bias_m_s2", "m/s^2", None, 3),
    Parameter("imu_noise_scale", "1", POSITIVE),
    Parameter("gps_noise_scale", "1", POSITIVE),
    Parameter("gps_position_sigma_m", "m", POSITIVE),
    Parameter("gps_velocity_sigma_m_s", "m/s", POSITIVE),
    Parameter("flow_noise_scale", "1", POSITIVE),
    Parameter("noise_seed", "1", Bound(0.0, 2.0 ** 64), integer=True),
    Parameter("initial_east_m", "m", Bound(-100.0, 100.0)),
    Parameter("initial_north_m", "m", Bound(-100.0, 100.0)),
    Parameter("initial_yaw_rad", "rad", Bound(-math.pi, math.pi)),
]
for _fault in FAULTS:
    _LIST += [Parameter(f"{_fault}_start_s", "s", NONNEGATIVE), Parameter(f"{_fault}_length_s", "s", NONNEGATIVE)]
_LIST += [Parameter("gps_bias_step_m", "m", None, 3), Parameter("imu_gyro_bias_step_rad_s", "rad/s", None, 3),
          Parameter("imu_accel_bias_step_m_s2", "m/s^2", None, 3)]
_LIST += [Parameter("wind_speed_m_s", "m/s", Bound(0.0, 100.0)), Parameter("wind_direction_rad", "rad", None),
          Parameter("turbulence_intensity_m_s", "m/s", Bound(0.0, 100.0), 3),
          Parameter("turbulence_seed", "1", Bound(0.0, 2.0 ** 64), integer=True)]
PARAMETERS = {p.name: p for p in _LIST}
"""Every parameter a campaign may disperse, in the order :func:`apply` applies them."""


def _table(data: dict, *path) -> dict:
    for key in path:
        data = data.setdefault(key, {})
    return data


def _scaled(matrix, factor: float) -> list:
    return (np.asarray(matrix, dtype=float) * factor).tolist()


def apply(data: dict, values: dict, base) -> None:
    """Write the drawn ``values`` (``{name: value or [values]}``) into the mission-file table ``data``.

    ``base`` is :class:`qualification.campaign.spec.BaseMission`: the nominal plant and sensors the scales
    multiply, the base start position the offsets move, the flight duration that clips fault windows.
    """
    v = values
    vehicle = _table(data, "vehicle")
    plant = base.plant
    inertia = [float(x) for x in np.diag(np.asarray(plant.inertia_kg_m2, dtype=float))]
    if any(k in v for k in ("inertia_xx_kg_m2", "inertia_yy_kg_m2", "inertia_zz_kg_m2", "inertia_scale")):
        for i, axis in enumerate(("xx", "yy", "zz")):
            inertia[i] = float(v.get(f"inertia_{axis}_kg_m2", inertia[i]))
        vehicle["inertia_kg_m2"] = [x * float(v.get("inertia_scale", 1.0)) for x in inertia]
    if "mass_kg" in v:
        vehicle["mass_kg"] = float(v["mass_kg"])
    if "thrust_coefficient_n_s2_rad2" in v or "thrust_coefficient_scale" in v:
        ct = float(v.get("thrust_coefficient_n_s2_rad2", plant.thrust_coefficient_n_s2_rad2))
        vehicle["thrust_coefficient_n_s2_rad2"] = ct * float(v.get("thrust_coefficient_scale", 1.0))
    for which in ("spin_up", "spin_down"):
        key = f"{which}_time_constant_s"
        if key in v or "motor_time_constant_scale" in v:
            tau = float(v.get(key, getattr(plant, key)))
            vehicle[key] = tau * float(v.get("motor_time_constant_scale", 1.0))
    if not vehicle:
        del data["vehicle"]

    suite = base.suite
    if "imu_gyro_bias_rad_s" in v:
        _table(data, "sensors", "imu")["initial_gyro_bias_rad_s"] = [float(x) for x in v["imu_gyro_bias_rad_s"]]
    if "imu_accel_bias_m_s2" in v:
        _table(data, "sensors", "imu")["initial_accel_bias_m_s2"] = [float(x) for x in v["imu_accel_bias_m_s2"]]
    if "imu_noise_scale" in v:
        s2 = float(v["imu_noise_scale"]) ** 2
        imu = _table(data, "sensors", "imu")
        imu["gyro_noise_density_rad2_s"] = _scaled(suite.imu.gyro_noise_density_rad2_s, s2)
        imu["accel_noise_density_m2_s3"] = _scaled(suite.imu.accel_noise_density_m2_s3, s2)
    if {"gps_noise_scale", "gps_position_sigma_m", "gps_velocity_sigma_m_s"} & set(v):
        gps = _table(data, "sensors", "gps")
        s2 = float(v.get("gps_noise_scale", 1.0)) ** 2
        position = (np.eye(3) * float(v["gps_position_sigma_m"]) ** 2 if "gps_position_sigma_m" in v
                    else suite.gps.position_covariance_m2)
        velocity = (np.eye(3) * float(v["gps_velocity_sigma_m_s"]) ** 2 if "gps_velocity_sigma_m_s" in v
                    else suite.gps.velocity_covariance_m2_s2)
        gps["position_covariance_m2"] = _scaled(position, s2)
        gps["velocity_covariance_m2_s2"] = _scaled(velocity, s2)
    if "flow_noise_scale" in v:
        s2 = float(v["flow_noise_scale"]) ** 2
        flow = _table(data, "sensors", "optical_flow")
        flow["velocity_covariance_m2_s2"] = _scaled(suite.optical_flow.velocity_covariance_m2_s2, s2)
        flow["ground_distance_variance_m2"] = float(suite.optical_flow.ground_distance_variance_m2) * s2
    if "noise_seed" in v:
        _table(data, "noise")["seed"] = int(v["noise_seed"])

    if "initial_east_m" in v or "initial_north_m" in v:
        e, n, u = base.start_m
        _table(data, "initial")["position_m"] = [e + float(v.get("initial_east_m", 0.0)),
                                                 n + float(v.get("initial_north_m", 0.0)), u]
    if "initial_yaw_rad" in v:
        _table(data, "initial")["yaw_rad"] = float(v["initial_yaw_rad"])

    for name, template in FAULTS.items():
        if f"{name}_start_s" not in v:
            continue
        start, length = float(v[f"{name}_start_s"]), float(v[f"{name}_length_s"])
        end = min(start + length, base.duration_s)
        if not (length > 0 and start < base.duration_s and end > start):
            continue
        fault = {"sensor": template.sensor, "kind": template.kind, "start_s": start, "end_s": end}
        if template.kind == "bias_step":
            step = [0.0] * template.components
            for parameter, first in template.value:
                for i, x in enumerate(v.get(parameter, [0.0] * 3)):
                    step[first + i] = float(x)
            fault["value"] = step
        _table(data, "faults")[name] = fault
    _apply_wind(data, v)


def _apply_wind(data: dict, v: dict) -> None:
    """The wind parameters' edit of the ``[wind]`` table (module docstring)."""
    if "wind_speed_m_s" in v or "wind_direction_rad" in v:
        steady = _table(data, "wind", "steady")
        east, north = (list(steady.get("velocity_m_s", [0.0, 0.0, 0.0])) + [0.0, 0.0])[:2]
        speed = float(v.get("wind_speed_m_s", math.hypot(east, north)))
        direction = float(v.get("wind_direction_rad", math.atan2(north, east)))
        steady["velocity_m_s"] = [speed * math.cos(direction), speed * math.sin(direction), 0.0]
    if "turbulence_intensity_m_s" in v or "turbulence_seed" in v:
        turbulence = _table(data, "wind", "turbulence")
        turbulence.setdefault("model", "dryden")
        if "turbulence_intensity_m_s" in v:
            for key in ("level", "wind_speed_20ft_m_s"):
                turbulence.pop(key, None)
            turbulence["intensity_m_s"] = [float(x) for x in v["turbulence_intensity_m_s"]]
        elif not {"level", "wind_speed_20ft_m_s", "intensity_m_s"} & set(turbulence):
            turbulence["intensity_m_s"] = [0.0, 0.0, 0.0]
        if "turbulence_seed" in v:
            turbulence["seed"] = int(v["turbulence_seed"])
