"""The estimator LeafSystem: a thin periodic shell over a strapdown estimator (or its fixed-lag wrapper).

::

              imu_sample ──▶ ┌──────────────────────────┐ ──▶ navigation_estimate
            mocap_sample ──▶ │                          │ ──▶ estimator_status
              gps_sample ──▶ │ StrapdownEstimatorSystem │ ──▶ navigation_covariance_local
     optical_flow_sample ──▶ │                          │ ──▶ imu_bias_estimate
                   reset ──▶ └──────────────────────────┘ ──▶ fixed_lag_status (zeros unless fixed-lag)

Inputs are the :mod:`systems.avionics` sample layouts; ``reset`` (1 entry, > 0.5
re-initialises). Every input is optional: an unconnected sensor port reads as
a source that never delivers (the flow missions leave GPS unconnected).
A periodic unrestricted update at the backend's ``sample_period_s`` (from
``t = 0``) runs one backend tick. A sample is *fresh* on the first tick its
``sequence`` differs from the last one this system saw, so each sample is fused
once however long its sensor holds it. The abstract state holds the backend's
immutable snapshot, the last sequences and the published outputs (read-only
arrays the backend handed over: ``tick_packed`` publishes without building a
status record or copying); the outputs are read from that state (no algebraic loop; they change only at ticks, so a
consumer ticking at the same instant reads the previous tick's estimate —
the one-period skew of simultaneous discrete updates).

Float only: the state is abstract (the estimator is a sampled algorithm), so
Drake's ``Linearize`` does not apply; verification code calls the pure
functions of :mod:`estimators.eskf` and :mod:`estimators.ukf` directly.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem

from geometry import checks
from systems import avionics

from .fixed_lag import FIXED_LAG_STATUS, FixedLagEstimator
from .records import AIDING_SENSORS, NO_IMU, ImuRecord
from .status import ESTIMATOR_STATUS, IMU_BIAS_ESTIMATE, NAVIGATION_COVARIANCE_LOCAL, EstimatorStatus

FLOW_MISSION_PERIOD_S = 0.01
"""Estimator tick of the reference's optical-flow missions (the flow sensor's period)."""
GPS_MISSION_PERIOD_S = 0.02
"""Estimator tick of the reference's GPS missions (the GPS sensor's period)."""

_SEQUENCE = avionics.SEQUENCE_INDEX
_INPUTS = ((avionics.IMU_SAMPLE, ImuRecord, NO_IMU),) + tuple(
    (sensor.layout, sensor.record, sensor.invalid) for sensor in AIDING_SENSORS)
"""``(layout, record type, invalid record)`` of every sensor input, IMU first, then the aiding table's order."""


class _SystemState(NamedTuple):
    backend: object
    sequences: tuple  # last sequence seen per sensor input (_INPUTS order)
    estimate: np.ndarray
    status: np.ndarray
    covariance: np.ndarray
    biases: np.ndarray
    fixed_lag: np.ndarray

    def __deepcopy__(self, memo):
        return self

    def __copy__(self):
        return self


def _initial_estimate() -> np.ndarray:
    """The published value before the first tick: invalid, zeros, identity attitude."""
    return avionics.navigation_estimate(0.0, np.zeros(3), np.zeros(3), np.zeros(3), [1.0, 0.0, 0.0, 0.0],
                                        np.zeros(3), valid=False)


class StrapdownEstimatorSystem(LeafSystem):
    """A strapdown estimator as a Drake LeafSystem (see the module docstring for ports and timing).

    ::

                  imu_sample ──▶ ┌──────────────────────────┐ ──▶ navigation_estimate
                mocap_sample ──▶ │                          │ ──▶ estimator_status
                  gps_sample ──▶ │ StrapdownEstimatorSystem │ ──▶ navigation_covariance_local
         optical_flow_sample ──▶ │                          │ ──▶ imu_bias_estimate
                       reset ──▶ └──────────────────────────┘ ──▶ fixed_lag_status (zeros unless fixed-lag)

    .. pydrake_system::

        name: StrapdownEstimatorSystem
        input_ports:
        - imu_sample
        - mocap_sample
        - gps_sample
        - optical_flow_sample
        - reset
        output_ports:
        - navigation_estimate
        - estimator_status
        - navigation_covariance_local
        - imu_bias_estimate
        - fixed_lag_status

    ``backend`` is a :class:`~estimators.strapdown.StrapdownEstimator` (ESKF, UKF)
    or a :class:`~estimators.fixed_lag.FixedLagEstimator` over one; the system
    owns its state through ``snapshot``/``restore``, so one backend object can
    serve several contexts. The aiding inputs are those of
    :data:`estimators.records.AIDING_SENSORS`, each port named after its sample
    layout; every port attribute is named after its port (``gps_sample_port``),
    and :attr:`sensor_ports` lists the sensor inputs by port name.
    """

    def __init__(self, backend):
        super().__init__()
        if not all(hasattr(backend, a) for a in ("sample_period_s", "snapshot", "restore", "tick_packed")):
            raise ValueError(f"backend must be a StrapdownEstimator or FixedLagEstimator, got {backend!r}")
        self.backend = backend
        self.period_s = float(backend.sample_period_s)
        self._wrapped = isinstance(backend, FixedLagEstimator)
        self.sensor_ports = {}
        for layout, _, _ in _INPUTS:
            port = layout.declare_input(self)
            self.sensor_ports[layout.name] = port
            setattr(self, f"{layout.name}_port", port)
        self._readers = tuple((port, record, invalid)
                              for port, (_, record, invalid) in zip(self.sensor_ports.values(), _INPUTS))
        self.reset_port = self.DeclareVectorInputPort("reset", 1)
        initial = _SystemState(
            backend=backend.snapshot(), sequences=(-math.inf,) * len(_INPUTS),
            estimate=checks.readonly(_initial_estimate()), status=checks.readonly(EstimatorStatus().to_vector()),
            covariance=checks.readonly(np.zeros(36)), biases=checks.readonly(np.zeros(6)),
            fixed_lag=checks.readonly(np.zeros(FIXED_LAG_STATUS.size)),
        )
        self._state_index = self.DeclareAbstractState(AbstractValue.Make(initial))
        state_only = {self.abstract_state_ticket(self._state_index)}

        def output(layout, name):
            return layout.declare_output(self, self._output(name), layout.name, state_only)

        self.navigation_estimate_port = output(avionics.NAVIGATION_ESTIMATE, "estimate")
        self.estimator_status_port = output(ESTIMATOR_STATUS, "status")
        self.navigation_covariance_local_port = output(NAVIGATION_COVARIANCE_LOCAL, "covariance")
        self.imu_bias_estimate_port = output(IMU_BIAS_ESTIMATE, "biases")
        self.fixed_lag_status_port = output(FIXED_LAG_STATUS, "fixed_lag")
        self.DeclarePeriodicUnrestrictedUpdateEvent(self.period_s, 0.0, self._update)

    def _output(self, name: str):
        def calc(context, output):
            output.SetFromVector(getattr(context.get_abstract_state(self._state_index).get_value(), name))
        return calc

    def _update(self, context, state):
        s: _SystemState = context.get_abstract_state(self._state_index).get_value()
        records = []
        sequences = list(s.sequences)
        for i, (port, record_type, invalid) in enumerate(self._readers):
            if not port.HasValue(context):
                records.append(invalid)
                continue
            v = port.Eval(context)  # a fresh copy: the record takes it
            seq = float(v[_SEQUENCE])
            fresh = False
            if math.isfinite(seq):  # a NaN counter never reads as advanced
                fresh = seq != sequences[i]
                sequences[i] = seq
            records.append(record_type.from_sample(v, fresh))
        reset = bool(self.reset_port.HasValue(context) and self.reset_port.Eval(context)[0] > 0.5)
        b = self.backend
        b.restore(s.backend)
        estimate, status = b.tick_packed(reset, records[0], tuple(records[1:]))
        new = _SystemState(
            backend=b.snapshot(), sequences=tuple(sequences), estimate=checks.readonly(estimate),
            status=checks.readonly(status),
            covariance=checks.readonly(b.navigation_covariance_local().reshape(36)), biases=b.imu_bias_estimate(),
            fixed_lag=checks.readonly(b.fixed_lag_status.to_vector()) if self._wrapped else s.fixed_lag,
        )
        state.get_mutable_abstract_state(self._state_index).set_value(new)
        return EventStatus.Succeeded()

    def backend_snapshot(self, context):
        """The backend state held by ``context`` (restore it into ``backend`` to inspect it)."""
        return context.get_abstract_state(self._state_index).get_value().backend
