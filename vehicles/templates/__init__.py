"""Parameterised plant templates: quadrotor and fixed-wing.

:mod:`vehicles.templates.quadrotor` holds :class:`~vehicles.templates.quadrotor.QuadrotorParameters`
(any rotor count >= 4, rotor positions and yaw ratios in command order, landing-gear
points), the scalar-templated Drake plant ``QuadrotorPlant`` (rigid body, first-order
asymmetric motors, drag, rate damping, event-driven gear contact), the pure functions
it calls (``loads``, ``motor_speed_rates``, ``time_derivative``)
and ``linearize_hover``. A named vehicle is an instance of the template's parameters,
never a copy of its code.

:mod:`vehicles.templates.fixed_wing` holds :class:`~vehicles.templates.fixed_wing.FixedWingParameters`
(mass, aerodynamics, surfaces, propulsion, wheeled gear), the scalar-templated plant ``FixedWingPlant``
(rigid body, stall-blended aerodynamics, thrust, event-driven gear contact) and the pure functions it
calls (``aerodynamic_wrench``, ``ground_wrench``, ``total_wrench``, ``state_derivative``);
:mod:`vehicles.templates.trim` trims it in level flight and linearises it there.
"""
