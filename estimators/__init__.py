"""Strapdown inertial navigation: aided estimators behind one interface.

* :mod:`estimators.strapdown` — the common interface: configuration (prior,
  initial variances, process and measurement noise, terrain plane, gate,
  variance limits, recovery ladder), sensor records, status, publication, and
  the right-local SE_2(3) error primitives.
* :mod:`estimators.eskf` — the 15-state error-state Kalman filter (pure
  functions, then :class:`~estimators.eskf.EskfEstimator`).
* :mod:`estimators.ukf` — the 31-point manifold unscented Kalman filter over
  the same state (:class:`~estimators.ukf.UkfEstimator`).
* :mod:`estimators.fixed_lag` — fixed-lag latency compensation by snapshot and
  replay over any backend (:class:`~estimators.fixed_lag.FixedLagEstimator`).
* :mod:`estimators.system` — the Drake LeafSystem
  (:class:`~estimators.system.StrapdownEstimatorSystem`).
"""
