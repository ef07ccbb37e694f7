"""Path and trajectory planning: pure numpy functions and small immutable records.

``dubins``
    The six Dubins words and the globally shortest curvature-bounded path.
``polynomials``
    Power-basis polynomials: Hermite construction, derivatives, derivative-cost matrices.
``dubins_polynomial``
    The C3 smoothing of a Dubins path by a septic left-normal offset: evaluation,
    the seed, the joint optimisation with its repair pass, the continuity certificate,
    coordinated-flight roll angle and rate.
``envelope``
    The flight-envelope check of a smoothed plan, and the figure-eight flight plan.
``bezier``, ``waypoints``
    Bezier curves, and the piecewise-septic waypoint trajectory with its differentially
    flat multirotor reference.

Planar paths are in (east, north) metres with headings in radians counter-clockwise
from east; waypoint trajectories are in the ENU world frame (m, s).
"""
