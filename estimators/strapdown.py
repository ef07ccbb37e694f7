"""The common interface of an aided strapdown inertial navigator (ESKF and UKF alike).

What both filters share (estimation.md §1-§4, §5.2, §5.15, §6.2) lives in one
module per job: :mod:`estimators.config` (the configuration),
:mod:`estimators.records` (the sensor records and the aiding-sensor table),
:mod:`estimators.error_state` (the nominal state, the right-local SE_2(3) error
and correction admission), :mod:`estimators.status` (status, reports, the
published estimate). This module holds the persistent state and the base class.

Interface
---------
:class:`StrapdownEstimator` is the abstract base of :class:`estimators.eskf.EskfEstimator`
and :class:`estimators.ukf.UkfEstimator`. One call of :meth:`StrapdownEstimator.tick`
is one estimator period: admission of the records, prediction, at most one
correction, the bookkeeping, and the publication of ``(estimate, status)``. The
aiding records are keywords named after :data:`estimators.records.AIDING_SENSORS`
(``tick(reset, imu, gps=..., optical_flow=...)``; a missing source is invalid).
:meth:`~StrapdownEstimator.predict` and :meth:`~StrapdownEstimator.correct` are
the bare filter operations (no ladder, no counters) for tests and verification.
:meth:`~StrapdownEstimator.snapshot` and :meth:`~StrapdownEstimator.restore`
save and reload the whole persistent state as an opaque immutable value (the
contract :mod:`estimators.fixed_lag` builds on). Bias states, the covariance and
the tangent ordering stay private: the published :data:`systems.avionics.NAVIGATION_ESTIMATE`
holds algorithm-independent state only; :meth:`~StrapdownEstimator.navigation_covariance_local`
and the bias accessors are the reference's extra outputs (for consistency tests).

Corrections dispatch through the aiding table: a record's
:meth:`~estimators.records.GpsRecord.correction_mode` names the correction, the
table entry's ``correct`` the filter method that performs it.

Resolved points (where estimation.md leaves a choice open)
----------------------------------------------------------
* Admission never evaluates arithmetic on a non-finite input: residuals and
  covariances are checked first (|x| < 1e30), so NaN/Inf samples end in a
  rejection code without floating-point warnings. When admission fails the
  reported NIS is 0 (it was not computed).
* A mocap quaternion that is non-finite or shorter than 1e-3 gives a non-finite
  residual (ESKF code 2, UKF code 5, the seed UKF having no code 2).
* The UKF predicts only on a *finite* valid fresh IMU sample (the seed step
  reads valid and fresh; a NaN would otherwise poison every sigma point) and
  publishes, like the ESKF, the last finite IMU payload; ``valid`` is
  ``initialized`` and a finite state for both.
* :meth:`StrapdownEstimator.correct` gates with the configured gate (6 per
  dof); the pure correction functions default to 0 (disabled), as the reference's.
* Status additions: cumulative per-sensor accepted / rejected / invalid counts
  and the innovation test ratio ``NIS / (gate m)`` of each source's last attempt.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, fields

import numpy as np

from geometry import checks

from .config import EstimatorConfig
from .error_state import ACCEL_BIAS, FINITE_LIMIT, GYRO_BIAS, TANGENT_LENGTH, nominal_finite, nominal_vector
from .records import (
    AIDING,
    AIDING_BY_RECORD,
    AIDING_SENSORS,
    GpsRecord,
    ImuRecord,
    MocapRecord,
    OpticalFlowRecord,
    aiding_records,
)
from .status import NOT_ATTEMPTED, CorrectionReport, EstimatorStatus, navigation_estimate

_readonly = checks.readonly

# --- persistent state ----------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class EstimatorState:
    """The whole persistent state of a strapdown estimator: an immutable value (treat as opaque).

    ``nominal`` (16) and ``covariance`` (15x15) are read-only arrays; a tick builds a
    new state instead of mutating this one, so a snapshot is the state itself and
    deep copies are free.
    """

    nominal: np.ndarray
    covariance: np.ndarray
    initialized: bool = False
    consecutive: int = 0
    elapsed_s: float = 0.0
    source_consecutive: tuple = (0,) * len(AIDING)
    anchor_source: int = 0
    stale_s: tuple = (FINITE_LIMIT,) * len(AIDING)
    held_angular_velocity: np.ndarray = None
    held_specific_force: np.ndarray = None
    held_timestamp_s: float = 0.0
    accepted_counts: tuple = (0,) * (1 + len(AIDING))
    rejected_counts: tuple = (0,) * (1 + len(AIDING))
    invalid_counts: tuple = (0,) * (1 + len(AIDING))
    test_ratios: tuple = (0.0,) * len(AIDING)
    tick_count: int = 0
    status: EstimatorStatus = EstimatorStatus()

    def __deepcopy__(self, memo):
        return self

    def __copy__(self):
        return self

# --- the estimator interface -------------------------------------------------------------------


class StrapdownEstimator(ABC):
    """An aided strapdown inertial navigator: the interface the ESKF and the UKF share.

    ``tick(reset, imu, **aiding) -> (estimate, status)`` runs one period
    ``config.sample_period_s`` (``step`` is the same without the publication);
    ``aiding`` names records after :data:`~estimators.records.AIDING_SENSORS`
    (``mocap``, ``gps``, ``optical_flow``). ``predict(imu)`` and
    ``correct(record)`` are the bare filter operations on the current state. The
    persistent state is one immutable :class:`EstimatorState` (``snapshot`` /
    ``restore``). Each filter implements ``_predict``, ``_step`` and one
    correction method per aiding sensor (the table's ``correct`` name).
    """

    name = "strapdown"
    step_modes: dict = {}
    """``{sensor: correction modes a tick may use}``; a sensor not listed may use every mode."""

    def __init__(self, config: EstimatorConfig | None = None):
        if config is None:
            config = EstimatorConfig()
        if not isinstance(config, EstimatorConfig):
            raise ValueError(f"config must be an EstimatorConfig, got {config!r}")
        self.config = config
        self.sample_period_s = config.sample_period_s
        self._gravity = config.gravity_world_m_s2
        self._gate = config.innovation_gate
        self._plane = config.terrain_plane
        self._noise = config.measurement_noise
        self._initial_covariance = _readonly(config.initial_variances.matrix())
        self._corrections = tuple(getattr(self, s.correct) for s in AIDING_SENSORS)
        self._state = EstimatorState(
            nominal=_readonly(config.initial_nominal()),
            covariance=_readonly(np.zeros((TANGENT_LENGTH, TANGENT_LENGTH))),
            held_angular_velocity=_readonly(np.zeros(3)),
            held_specific_force=_readonly(np.zeros(3)),
        )

    # -- backend contract (estimators.fixed_lag) --

    def snapshot(self) -> EstimatorState:
        """The whole persistent state (an immutable value)."""
        return self._state

    def restore(self, snapshot: EstimatorState) -> None:
        """Reload a state returned by :meth:`snapshot`."""
        if not isinstance(snapshot, EstimatorState):
            raise ValueError(f"snapshot must be an EstimatorState from snapshot(), got {type(snapshot).__name__}")
        self._state = snapshot

    def step(self, reset: bool, imu: ImuRecord, **aiding) -> EstimatorStatus:
        """One estimator period without publication; returns the :class:`EstimatorStatus`."""
        return self._step(bool(reset), imu, aiding_records(aiding))

    def tick(self, reset: bool, imu: ImuRecord, **aiding):
        """One estimator period; returns ``(estimate, status)``: the packed NAVIGATION_ESTIMATE and the status."""
        status = self.step(reset, imu, **aiding)
        return self.estimate(), status

    # -- the filter operations, implemented by each filter --

    @abstractmethod
    def _step(self, reset: bool, imu: ImuRecord, aiding: tuple) -> EstimatorStatus:
        """One period with the aiding records in table order."""

    @abstractmethod
    def _predict(self, nominal, covariance, angular_velocity, specific_force, dt):
        """``(nominal, covariance, ok)`` after one held-input prediction."""

    @abstractmethod
    def _correct_mocap(self, nominal, covariance, record, gate: float, mode: str):
        """``(nominal, covariance, CorrectionReport)``; ``mode`` ``pose``."""

    @abstractmethod
    def _correct_gps(self, nominal, covariance, record, gate: float, mode: str):
        """``mode`` in ``joint``, ``position``, ``velocity``."""

    @abstractmethod
    def _correct_flow(self, nominal, covariance, record, gate: float, mode: str):
        """The seed-era 3-row optical-flow correction (``mode`` ``flow``)."""

    def _correct_with(self, index: int, nominal, covariance, record, gate: float, mode: str):
        """The correction of aiding sensor ``index`` (table order): ``(nominal, covariance, CorrectionReport)``."""
        return self._corrections[index](nominal, covariance, record, gate, mode)

    def _step_mode(self, index: int, record):
        """The correction mode a tick uses for a new record of sensor ``index``, or None (no correction)."""
        mode = record.correction_mode()
        allowed = self.step_modes.get(AIDING_SENSORS[index].name)
        return mode if allowed is None or mode in allowed else None

    # -- bare operations on the current state --

    def initialize(self, position_world=None, attitude=None) -> None:
        """Initialise from the configuration (optionally seeding position and attitude): P = diag(initial variances)."""
        c = self.config
        x = nominal_vector(c.initial_position_world_m if position_world is None else position_world,
                           c.initial_velocity_world_m_s,
                           c.initial_attitude if attitude is None else attitude,
                           c.initial_gyroscope_bias_body_rad_s, c.initial_accelerometer_bias_body_m_s2)
        self._state = _replace(self._state, nominal=_readonly(x), covariance=self._initial_covariance,
                               initialized=True)

    def predict(self, imu: ImuRecord, dt: float | None = None) -> bool:
        """One held-input prediction over ``dt`` (default: the sample period) with this IMU sample; True on success.

        A non-finite sample is refused (False, state unchanged). No ladder, no counters.
        """
        dt = self.sample_period_s if dt is None else checks.positive("dt", dt, "s")
        if not imu.is_finite():
            return False
        s = self._state
        x, P, ok = self._predict(s.nominal, s.covariance, imu.angular_velocity_body, imu.specific_force_body, dt)
        if ok:
            self._state = _replace(s, nominal=_readonly(x), covariance=_readonly(P))
        return ok

    def correct(self, record, gate: float | None = None, mode: str | None = None) -> CorrectionReport:
        """One correction with an aiding record (mocap, GPS, optical flow; its ``valid``/``fresh`` flags are not read).

        ``gate`` defaults to the configured innovation gate; ``mode`` to the record's
        :meth:`~estimators.records.GpsRecord.correction_mode` (GPS: joint when both
        parts are valid, else the valid part; none valid: not attempted).
        """
        gate = self._gate if gate is None else checks.real("gate", gate)
        sensor = AIDING_BY_RECORD.get(type(record))
        if sensor is None:
            names = ", ".join(s.record.__name__ for s in AIDING_SENSORS)
            raise ValueError(f"record must be one of {names}, got {type(record).__name__}")
        if mode is None:
            mode = record.correction_mode()
            if mode is None:
                return NOT_ATTEMPTED
        if mode not in sensor.modes:
            raise ValueError(f"mode of a {sensor.name} correction must be one of {list(sensor.modes)}, got {mode!r}")
        s = self._state
        x, P, rep = self._correct_with(sensor.source - 1, s.nominal, s.covariance, record, gate, mode)
        if rep.accepted:
            self._state = _replace(s, nominal=_readonly(x), covariance=_readonly(P))
        return rep

    # -- outputs --

    @property
    def initialized(self) -> bool:
        return self._state.initialized

    @property
    def status(self) -> EstimatorStatus:
        """The status of the last tick."""
        return self._state.status

    def estimate(self) -> np.ndarray:
        """The packed NAVIGATION_ESTIMATE of the current state (with the held IMU payload)."""
        s = self._state
        return navigation_estimate(s.nominal, s.held_angular_velocity, s.held_specific_force, self._gravity,
                                   s.held_timestamp_s, s.initialized and nominal_finite(s.nominal), s.tick_count)

    def navigation_covariance_local(self) -> np.ndarray:
        """``P[0:6, 0:6]``: position and velocity error covariance in the body-local tangent axes."""
        return np.array(self._state.covariance[:6, :6])

    def gyroscope_bias(self) -> np.ndarray:
        return np.array(self._state.nominal[GYRO_BIAS])

    def accelerometer_bias(self) -> np.ndarray:
        return np.array(self._state.nominal[ACCEL_BIAS])

    @property
    def nominal_state(self) -> np.ndarray:
        """A copy of the 16-entry nominal state (for tests and verification)."""
        return np.array(self._state.nominal)

    @property
    def covariance(self) -> np.ndarray:
        """A copy of the 15x15 error covariance (for tests and verification)."""
        return np.array(self._state.covariance)

    # -- shared tick helpers --

    def _measurement_covariances_gps(self, record: GpsRecord):
        n = self._noise
        Sp = record.position_covariance_world if n.gps_position_m2 is None else n.gps_position_m2
        Sv = record.velocity_covariance_world if n.gps_velocity_m2_s2 is None else n.gps_velocity_m2_s2
        return Sp, Sv

    def _measurement_covariances_mocap(self, record: MocapRecord):
        n = self._noise
        Sp = record.position_covariance_world if n.mocap_position_m2 is None else n.mocap_position_m2
        Sa = record.attitude_covariance_body if n.mocap_attitude_rad2 is None else n.mocap_attitude_rad2
        return Sp, Sa

    def _measurement_covariances_flow(self, record: OpticalFlowRecord):
        n = self._noise
        Sv = record.velocity_covariance_body if n.optical_flow_velocity_m2_s2 is None else n.optical_flow_velocity_m2_s2
        sr = record.ground_distance_variance_m2 if n.optical_flow_range_m2 is None else n.optical_flow_range_m2
        return Sv, sr

    def _commit(self, state: EstimatorState) -> EstimatorStatus:
        self._state = state
        return state.status


def _replace(state: EstimatorState, **changes) -> EstimatorState:
    kw = {f.name: getattr(state, f.name) for f in fields(state)}
    kw.update(changes)
    return EstimatorState(**kw)


def admit_imu(state: EstimatorState, imu: ImuRecord):
    """Step 1 of a tick for the IMU: ``(imu_finite, imu_usable, held_w, held_f, held_t)``."""
    finite = imu.valid and imu.is_finite()
    if finite:
        return True, imu.fresh, imu.angular_velocity_body, imu.specific_force_body, imu.timestamp_s
    return False, False, state.held_angular_velocity, state.held_specific_force, state.held_timestamp_s


def count_samples(state: EstimatorState, imu: ImuRecord, aiding: tuple, imu_finite: bool):
    """Cumulative counts of fresh invalid samples, and of valid non-finite IMU samples (returned as (invalid, rejected))."""
    invalid = list(state.invalid_counts)
    rejected = list(state.rejected_counts)
    for i, rec in enumerate((imu, *aiding)):
        if rec.fresh and not rec.valid:
            invalid[i] += 1
    if imu.valid and imu.fresh and not imu_finite:
        rejected[0] += 1
    return invalid, rejected
