"""Strapdown inertial navigation estimators (to come).

The 15-state error-state Kalman filter, the 31-point manifold unscented Kalman
filter behind one interface, and the fixed-lag latency-compensation wrapper.
"""
