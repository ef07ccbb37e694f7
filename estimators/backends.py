"""The estimator backends by the name a mission's ``navigation.estimator`` selects.

Adding an estimator: implement :class:`estimators.strapdown.StrapdownEstimator` and add it here;
mission files, their validation and the mission diagrams read this one table.
"""

from __future__ import annotations

from types import MappingProxyType

from .eskf import EskfEstimator
from .ukf import UkfEstimator

BACKENDS = MappingProxyType({"eskf": EskfEstimator, "ukf": UkfEstimator})
"""``{name: StrapdownEstimator subclass}``, each constructed from one :class:`~estimators.config.EstimatorConfig`."""
