"""CUBS2 fixed-wing (to come): parameters, outer loop, stabilizer surrogate, missions.

:mod:`vehicles.cubs2.params` holds the plant's parameter set (cubs2.md §2.1) as one
:class:`vehicles.templates.fixed_wing.FixedWingParameters` instance, ``CUBS2``, and the
reference's initial state (level at ``p_z = 0.1`` m: the mains on the ground, the tail 0.1 m
up). The plant is :class:`vehicles.templates.fixed_wing.FixedWingPlant`; level-flight trim and
linearisation are in :mod:`vehicles.templates.trim`. Signs: positive elevator pitches the nose
up (the B321 pitch decreases; B321 pitch is positive nose-down), positive aileron rolls right,
positive rudder yaws the nose left (aerodynamically and on the tail wheel).
"""
