"""RDD2 quadrotor: parameters, gains, the cascaded controller and the mission files.

:mod:`vehicles.rdd2.params` holds the plant parameter set ``RDD2`` (an instance of
:class:`vehicles.templates.quadrotor.QuadrotorParameters`), its ``RotorGeometry``
record and the derived quantities (hover speed 757.353 rad/s, command 0.688503,
static gear compression 1.6344 mm). Rotor command order: 1 front-right, 2 rear-right,
3 rear-left, 4 front-left, yaw signs (-k, +k, -k, +k).
:mod:`vehicles.rdd2.gains` holds the controller parameters (values only) and
:mod:`vehicles.rdd2.controller` the cascaded sampled controller (guidance, rate loop and
allocation on one 1 ms scheduler tick). ``missions/*.toml`` are the five waypoint missions.
"""
