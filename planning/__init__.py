"""Path and trajectory planning (to come).

Dubins paths, Dubins-polynomial smoothing, Hermite polynomials and septic
waypoint trajectories with their differentially flat references.
"""
