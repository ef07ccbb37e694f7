"""Path and trajectory planning: pure numpy functions and small immutable records.

Nothing here is a Drake system and nothing imports ``systems``; the LeafSystem that samples a
waypoint trajectory for a diagram is :mod:`diagrams.reference_source`.

``dubins``
    The six Dubins words and the globally shortest curvature-bounded path.
``polynomials``
    Power-basis polynomials: Hermite construction, derivatives, derivative-cost matrices.
``dubins_polynomial``
    The C3 smoothing of a Dubins path by a septic left-normal offset, a package with one
    module a job, its public names re-exported: the records (``records``), one evaluator for
    a point and for many (``evaluation``), the seed (``seed``), the joint optimisation with
    its repair pass and :func:`~planning.dubins_polynomial.smooth` (``optimizer``), the
    continuity certificate and the costs (``certificates``), coordinated-flight roll angle and
    rate (``coordinated``).
``envelope``
    The flight-envelope check of a smoothed plan, and the figure-eight flight plan.
``bezier``, ``waypoints``
    Bezier curves, and the piecewise-septic waypoint trajectory with its differentially
    flat multirotor reference.

Planar paths are in (east, north) metres with headings in radians counter-clockwise
from east; waypoint trajectories are in the ENU world frame (m, s).
"""
