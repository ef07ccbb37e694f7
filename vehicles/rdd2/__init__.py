"""RDD2 quadrotor: parameters (cascaded controller, missions and criteria to come).

:mod:`vehicles.rdd2.params` holds the plant parameter set ``RDD2`` (an instance of
:class:`vehicles.templates.quadrotor.QuadrotorParameters`), its ``RotorGeometry``
record and the derived quantities (hover speed 757.353 rad/s, command 0.688503,
static gear compression 1.6344 mm). Rotor command order: 1 front-right, 2 rear-right,
3 rear-left, 4 front-left, yaw signs (-k, +k, -k, +k).
"""
