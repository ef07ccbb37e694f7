"""Strapdown inertial navigation: aided estimators behind one interface.

* :mod:`estimators.config` — the configuration (prior, initial variances,
  process and measurement noise, terrain plane, gate, variance limits, recovery ladder,
  persistent-rejection reset, landed mode, initialisation from the first fix).
* :mod:`estimators.records` — the sensor records and the one table of aiding
  sensors (:data:`~estimators.records.AIDING_SENSORS`).
* :mod:`estimators.error_state` — the nominal state, the right-local SE_2(3)
  error (``inject``/``local_error`` on :func:`geometry.se23.over`) and correction admission.
* :mod:`estimators.status` — outcomes, the status record and layouts, the published estimate.
* :mod:`estimators.strapdown` — the persistent state and the common interface
  (:class:`~estimators.strapdown.StrapdownEstimator`).
* :mod:`estimators.eskf` — the 15-state error-state Kalman filter (pure
  functions, then :class:`~estimators.eskf.EskfEstimator`).
* :mod:`estimators.ukf` — the 31-point manifold unscented Kalman filter over
  the same state (:class:`~estimators.ukf.UkfEstimator`).
* :mod:`estimators.fixed_lag` — fixed-lag latency compensation by snapshot and
  replay over any backend (:class:`~estimators.fixed_lag.FixedLagEstimator`).
* :mod:`estimators.backends` — the backends by the name a mission selects.
* :mod:`estimators.system` — the Drake LeafSystem
  (:class:`~estimators.system.StrapdownEstimatorSystem`).
"""
