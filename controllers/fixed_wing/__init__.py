"""Fixed-wing control laws of a sampled outer loop: pure ticks over records that carry no vehicle data.

After the CUBS2 outer loop of CogniPilot/modelica_models (cubs2.md §4); a vehicle supplies every
number (the CUBS2 set is :mod:`vehicles.cubs2.gains`, the composition with the takeoff phase and
the Drake system is :mod:`vehicles.cubs2.outer_loop`).

``mocap_smoother``
    The pose smoother with prediction and freshness test: :class:`~.mocap_smoother.Measurement`
    in, :class:`~.mocap_smoother.FlightState` (position, attitude, velocity, speed, flight-path
    angle, acceleration, rate) out (§4.3).
``guidance``
    The route record and the cross-track guidance law: segment switching, course, flight-path
    angle, speed and acceleration setpoints (§4.4); straight-route waypoints.
``tecs``
    Total-energy control: the airframe model, the gains, and the thrust and pitch commands with
    anti-windup through :mod:`controllers.pid` (§4.5).
``attitude``
    Course error, the heading PID to a rate-limited bank command, and the mapping to pilot-style
    normalised sticks ``(roll, pitch, yaw, throttle)`` (§4.6).

Angles are in rad, pitch angles B321 in ENU/FLU (positive nose-down); everything is float only.
"""
