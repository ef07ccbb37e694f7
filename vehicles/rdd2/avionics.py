"""RDD2's navigation data: sensor suite, estimator ticks and prior, noise seed, mission origin (rdd2.md §5.5, §7).

The one place these numbers live (:class:`vehicles.templates.avionics.MultirotorAvionics`);
the mission diagrams, the estimator and qualification read them from here (through the
:class:`diagrams.mission_diagram.MissionDiagram` a mission is built into), and a mission file
may override them (``[sensors.<name>]``, ``[estimator]``).

README-era task periods: IMU at the estimator tick, GPS 20 ms, optical flow 10 ms, the
estimator 10 ms (flow, and the unused one of the truth mission) or 20 ms (GPS). Noise: the
:mod:`systems.sensor_config` defaults, which are the reference's generic values
(GPS sigma 0.5 m and 0.1 m/s, flow sigma 0.1 m/s and 0.05 m, IMU densities 1e-5 rad^2/s and
1e-3 m^2/s^3).
"""

from __future__ import annotations

from estimators.config import InitialVariances
from geometry.geodesy import GeodeticOrigin
from systems.sensor_config import GpsConfig, OpticalFlowConfig
from systems.sensor_suite import SensorSuite
from vehicles.templates.avionics import MultirotorAvionics

SEED = 20260818
"""The shipped missions' noise seed."""
MISSION_ORIGIN = GeodeticOrigin(40.4237, -86.9212, 180.0)
"""The default WGS-84 origin of the local ENU frame: 40.4237 deg, -86.9212 deg, 180 m."""
GPS_PERIOD_S = 0.02
"""GPS sample period (s)."""
OPTICAL_FLOW_PERIOD_S = 0.01
"""Optical-flow sample period and integration time (s)."""
ESTIMATOR_PERIOD_S = {"optical_flow": 0.01, "gps": 0.02, "truth": 0.01}
"""Estimator (and IMU) tick by navigation source (s)."""
PRIOR = InitialVariances(
    position_m2=0.04, velocity_m2_s2=0.01, attitude_rad2=0.007615435494667714,
    gyroscope_bias_rad2_s2=1e-5, accelerometer_bias_m2_s4=1e-3,
)
"""The estimator's initial variances (rdd2.md §7.1: 20 cm, 0.1 m/s, 5 deg, ...)."""

AVIONICS = MultirotorAvionics(
    sensors=SensorSuite(gps=GpsConfig(period_s=GPS_PERIOD_S, origin=MISSION_ORIGIN),
                        optical_flow=OpticalFlowConfig(period_s=OPTICAL_FLOW_PERIOD_S), seed=SEED),
    estimator_period_s=ESTIMATOR_PERIOD_S,
    prior=PRIOR,
    mission_origin=MISSION_ORIGIN,
)
"""RDD2's avionics record."""
