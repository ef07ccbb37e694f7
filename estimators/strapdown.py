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

The common tick
---------------
Most ticks are *common* (initialised, a fresh valid finite IMU sample, no run of gate
rejections, the ESKF's recovery ladder at stage 0, no correction the gate refused): each
filter's ``_fast_step`` predicts and corrects as its general ``_step`` does and hands the
bookkeeping to the compiled :func:`estimators.common_tick.book_tick` over the state's packed
``book``; every other tick, and a common one that turns out not to be (a gate rejection),
runs the general step from the unchanged state. ``tests/estimators/test_common_tick.py``
runs both through the same flights and compares every field bit for bit.
:meth:`~StrapdownEstimator.tick_packed` is the LeafSystem's tick (packed estimate and status).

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

Time, recovery and the landed mode (shared by both filters)
-----------------------------------------------------------
* **IMU time.** The state is valid at the timestamp of the last IMU sample it
  integrated (the published estimate carries it). A fresh valid sample stamped
  ``t`` is integrated over ``t - t_state`` (within 1 ppm of the configured
  period: the period, so a regular stream gives the same numbers as a fixed
  period; longer intervals in equal steps of at most the period); the first
  sample after an initialisation, and a sample whose stamp does not advance or
  jumps by more than :data:`MAXIMUM_IMU_GAP_S`, use the configured period
  (``imu_interval_s`` in the status says what was integrated). A fresh sample
  that is invalid or not finite is rejected and counted, and the filter *coasts*
  over its interval on the last finite sample (the held payload) instead of
  freezing the state; a sample that is not fresh integrates nothing.
* **GPS parts.** When the gate refuses a joint GPS fix, its velocity and then
  its position are tried alone (each against the gate), so a position jump does
  not also throw away the velocity.
* **Persistent rejection** (:class:`~estimators.config.ResetPolicy`): after a run
  of gate rejections of one source the filter resets the components that source
  measures to it, with the sample's covariance; counted (``reset_counts``) and
  reported (``reset_source``).
* **Landed mode** (:class:`~estimators.config.StationaryDetection`): while the
  IMU shows no motion and the estimate is within a few decimetres of the terrain
  (or below it), and the aiding is refused or absent or the accelerometer shows
  a resting vehicle falling, a prediction keeps the position and the velocity is
  set to zero: the estimate is held on the ground (the covariance is not shrunk:
  a held value is no measurement). With the aiding accepted it is left alone.
* **Innovation statistics.** Per aiding source the status keeps the last
  attempt's outcome, NIS, gate limit and largest normalised residual with its
  row, and the current run of gate rejections: why a sample was rejected.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections import namedtuple
from typing import NamedTuple

import numpy as np

from geometry import checks, quaternion
from systems.avionics import NAVIGATION_ESTIMATE

from . import common_tick, tick_kernel
from .config import EstimatorConfig
from .error_state import (
    ACCEL_BIAS,
    ATTITUDE,
    BIASES,
    ERR_POSITION,
    ERR_VELOCITY,
    FINITE_LIMIT,
    GYRO_BIAS,
    POSITION,
    TANGENT_LENGTH,
    VELOCITY,
    nominal_vector,
)
from .records import (
    AIDING,
    AIDING_BY_RECORD,
    AIDING_SENSORS,
    SENSORS,
    GpsRecord,
    ImuRecord,
    MocapRecord,
    OpticalFlowRecord,
    aiding_records,
)
from .status import (
    ESTIMATOR_STATUS,
    NOT_ATTEMPTED,
    STATUS_AT,
    CorrectionReport,
    EstimatorStatus,
    Outcome,
    correction_flags,
    navigation_estimate,
    report_fields,
)

_readonly = checks.readonly

NO_WINDOW = _readonly(np.empty((0, 9)))
"""The empty IMU window of the landed mode (rows ``w, f, v``)."""
INITIAL_STATUS = _readonly(EstimatorStatus().to_vector())
"""The packed status before the first tick."""

_STATUS_LAYOUT = _readonly(common_tick.status_layout(STATUS_AT))
_AT_INITIALIZED, _AT_PREDICTED, _AT_INTERVAL = (STATUS_AT[name] for name in (
    "initialized", "prediction_accepted", "imu_interval_s"))
_ALL_FLAGS = np.array([STATUS_AT[flag] for sensor in AIDING_SENSORS for flag, _ in sensor.flags], dtype=np.int64)
_NO_FLAGS = np.empty(0, dtype=np.int64)
_NO_REFERENCE = _readonly(np.zeros(3))
_NO_REPORT = _readonly(common_tick.report_entries(NOT_ATTEMPTED))
if [STATUS_AT[f"{sensor.name}_consecutive_rejections"] for sensor in AIDING_SENSORS] != \
        [STATUS_AT[f"{AIDING[0]}_consecutive_rejections"] + i for i in range(len(AIDING))]:
    raise ValueError("the per-sensor consecutive rejections of ESTIMATOR_STATUS must be contiguous, in table order")

# --- persistent state ----------------------------------------------------------------------


BOOK_DEFAULTS = {
    "initialized": False, "consecutive": 0, "elapsed_s": 0.0, "anchor_source": 0, "held_timestamp_s": 0.0,
    "tick_count": 0, "time_s": math.nan, "stationary": False, "holding": False, "last_aided_s": math.nan,
    "ground_hold_ticks": 0, "source_consecutive": (0,) * len(AIDING), "stale_s": (FINITE_LIMIT,) * len(AIDING),
    "test_ratios": (0.0,) * len(AIDING), "gate_runs": (0,) * len(AIDING), "gate_run_start_s": (math.nan,) * len(AIDING),
    "velocity_runs": (0,) * len(AIDING), "velocity_run_start_s": (math.nan,) * len(AIDING),
    "reset_counts": (0,) * len(AIDING), "accepted_counts": (0,) * len(SENSORS), "rejected_counts": (0,) * len(SENSORS),
    "invalid_counts": (0,) * len(SENSORS), "landed_reference": (),
}
"""The book fields of a new :class:`EstimatorState` (:data:`estimators.common_tick.BOOK_FIELDS`):

``initialized``, ``consecutive`` (rejections of the anchor source), ``elapsed_s`` (its rejection clock),
``anchor_source``, ``held_timestamp_s`` (of the held IMU payload), ``tick_count``; ``time_s``: the validity time
of the state, the timestamp of the last IMU sample integrated (NaN: none yet); ``stationary`` (the landed mode's
verdict), ``holding`` (the landed mode held the estimate on the last tick, so the next prediction keeps the
position), ``last_aided_s`` (state time of the last tick that fused an aiding sample; NaN: none yet),
``ground_hold_ticks``; per aiding source (table order) ``source_consecutive``, ``stale_s``, ``test_ratios``,
``gate_runs`` (consecutive gate rejections of what it measures of the position since its last acceptance or
reset) with ``gate_run_start_s`` (state time of the run's first rejection; NaN: no run), the same for the
velocity (``velocity_runs``, ``velocity_run_start_s``), ``reset_counts``; per sensor ``accepted_counts``,
``rejected_counts``, ``invalid_counts``; ``landed_reference``: the world specific force the landed mode started
with (empty when not landed)."""


def _pack_book(values: dict) -> np.ndarray:
    entries = []
    for name, _, size in common_tick.BOOK_FIELDS:
        v = values[name]
        if name == "landed_reference":
            entries += [1.0, *v] if len(v) else [0.0] * size
        elif size == 1:
            entries.append(v)
        else:
            entries += v
    book = np.array(entries, dtype=float)
    book.setflags(write=False)
    return book


def _book_reader(offset: int, kind, size: int, name: str):
    if name == "landed_reference":
        return lambda self: tuple(self.book[offset + 1 : offset + size].tolist()) if self.book[offset] else ()
    if size == 1:
        return lambda self: kind(self.book[offset])
    return lambda self: tuple(map(kind, self.book[offset : offset + size].tolist()))


INITIAL_BOOK = _pack_book(BOOK_DEFAULTS)


class EstimatorState(NamedTuple):
    """The whole persistent state of a strapdown estimator: an immutable value (treat as opaque).

    ``nominal`` (16) and ``covariance`` (15x15) are read-only arrays; a tick builds a
    new state instead of mutating this one, so a snapshot is the state itself and
    deep copies are free. The counters, timers and flags live packed in ``book``
    (:data:`estimators.common_tick.BOOK_FIELDS`, what the compiled common tick reads and
    writes) and read back by name as attributes (:data:`BOOK_DEFAULTS` says what each is);
    :meth:`make` and :meth:`with_fields` take them by name.
    """

    nominal: np.ndarray
    covariance: np.ndarray
    book: np.ndarray = INITIAL_BOOK
    """The packed counters, timers and flags (read-only)."""
    held_angular_velocity: np.ndarray = None
    held_specific_force: np.ndarray = None
    status_vector: np.ndarray = INITIAL_STATUS
    """The status of the last tick, packed (:data:`~estimators.status.ESTIMATOR_STATUS`; read-only)."""
    imu_window: np.ndarray = NO_WINDOW
    """The last finite IMU samples ``(w_x, w_y, w_z, f_x, f_y, f_z)`` with the estimated velocity after each
    (``v_x, v_y, v_z``), for the stationary detection: a read-only (n, 9) array."""
    last_reports: tuple = (NOT_ATTEMPTED,) * len(AIDING)
    """The last attempted correction of each aiding source."""

    @classmethod
    def make(cls, nominal, covariance, held_angular_velocity=None, held_specific_force=None,
             status_vector=INITIAL_STATUS, imu_window=NO_WINDOW, last_reports=(NOT_ATTEMPTED,) * len(AIDING),
             **book_fields) -> EstimatorState:
        """A state from its fields by name (the book fields of :data:`BOOK_DEFAULTS` defaulted)."""
        unknown = set(book_fields) - set(BOOK_DEFAULTS)
        if unknown:
            raise ValueError(f"EstimatorState has no fields {sorted(unknown)}")
        return cls(nominal, covariance, _pack_book({**BOOK_DEFAULTS, **book_fields}), held_angular_velocity,
                   held_specific_force, status_vector, imu_window, last_reports)

    def with_fields(self, **changes) -> EstimatorState:
        """A copy with the fields named in ``changes`` (book fields too) replaced."""
        own = {name: changes.pop(name) for name in list(changes) if name in self._fields}
        state = self._replace(**own) if own else self
        if not changes:
            return state
        unknown = set(changes) - set(BOOK_DEFAULTS)
        if unknown:
            raise ValueError(f"EstimatorState has no fields {sorted(unknown)}")
        book = {name: getattr(self, name) for name in BOOK_DEFAULTS}
        return state._replace(book=_pack_book({**book, **changes}))

    @property
    def status(self) -> EstimatorStatus:
        """The status of the last tick (unpacked from :attr:`status_vector`)."""
        return EstimatorStatus.from_vector(self.status_vector)

    def __deepcopy__(self, memo):
        return self

    def __copy__(self):
        return self


_offset = 0
for _name, _kind, _size in common_tick.BOOK_FIELDS:
    setattr(EstimatorState, _name, property(_book_reader(_offset, _kind, _size, _name)))
    _offset += _size
if _offset != common_tick.BOOK_LENGTH or set(BOOK_DEFAULTS) != {n for n, _, _ in common_tick.BOOK_FIELDS}:
    raise ValueError("estimators.common_tick.BOOK_FIELDS and BOOK_DEFAULTS must name the same fields")


class RejectionRuns:
    """The runs of gate rejections of one tick, per aiding source, of the position and of the velocity a
    source measures, and the reset counts (a mutable working copy of the state's, for one tick)."""

    def __init__(self, state: EstimatorState):
        self.position = list(state.gate_runs)
        self.position_start = list(state.gate_run_start_s)
        self.velocity = list(state.velocity_runs)
        self.velocity_start = list(state.velocity_run_start_s)
        self.resets = list(state.reset_counts)

    def clear(self) -> None:
        n = len(AIDING)
        self.position, self.position_start = [0] * n, [math.nan] * n
        self.velocity, self.velocity_start = [0] * n, [math.nan] * n

    @staticmethod
    def _book(runs, starts, i, evidence, time_s):
        if evidence < 0:
            runs[i], starts[i] = 0, math.nan
        elif evidence > 0:
            runs[i] += 1
            if runs[i] == 1 or not math.isfinite(starts[i]):
                starts[i] = time_s

    def book(self, i: int, evidence, time_s: float) -> None:
        """Book ``(position, velocity)`` evidence of source ``i`` (+1 gate rejection, -1 acceptance, 0 neither)."""
        self._book(self.position, self.position_start, i, evidence[0], time_s)
        self._book(self.velocity, self.velocity_start, i, evidence[1], time_s)

    def long(self, i: int, policy, time_s: float) -> bool:
        """Whether a run of source ``i`` calls for a reset (:class:`~estimators.config.ResetPolicy`)."""
        def lasted(runs, starts, limit_s):
            if runs[i] == 0:
                return False
            if policy.rejections > 0 and runs[i] >= policy.rejections:
                return True
            return math.isfinite(time_s) and time_s - starts[i] >= limit_s - 1e-9
        return (lasted(self.position, self.position_start, policy.rejection_time_s)
                or lasted(self.velocity, self.velocity_start, policy.velocity_rejection_time_s))

    def reset(self, i: int) -> None:
        self.position[i], self.position_start[i] = 0, math.nan
        self.velocity[i], self.velocity_start[i] = 0, math.nan
        self.resets[i] += 1

    @property
    def rejecting(self) -> bool:
        """A run is going on for some source."""
        return any(self.position) or any(self.velocity)

    def state_fields(self) -> dict:
        return dict(gate_runs=tuple(self.position), gate_run_start_s=tuple(self.position_start),
                    velocity_runs=tuple(self.velocity), velocity_run_start_s=tuple(self.velocity_start),
                    reset_counts=tuple(self.resets))

    def status_fields(self) -> dict:
        return dict(gate_rejection_runs=tuple(self.position), velocity_rejection_runs=tuple(self.velocity),
                    reset_counts=tuple(self.resets))


# --- the estimator interface -------------------------------------------------------------------


class StrapdownEstimator(ABC):
    """An aided strapdown inertial navigator: the interface the ESKF and the UKF share.

    ``tick(reset, imu, **aiding) -> (estimate, status)`` runs one period
    ``config.sample_period_s`` (``step`` is the same without the publication);
    ``aiding`` names records after :data:`~estimators.records.AIDING_SENSORS`
    (``mocap``, ``gps``, ``optical_flow``). ``predict(imu)`` and
    ``correct(record)`` are the bare filter operations on the current state. The
    persistent state is one immutable :class:`EstimatorState` (``snapshot`` /
    ``restore``). Each filter implements ``_predict``, ``_step`` (the general step),
    ``_common_prediction`` (the common tick's prediction), one correction method per
    aiding sensor (the table's ``correct`` name; GPS through ``_gps_correction``,
    which the landed mode and the reset share), and may override ``_hold``; the IMU
    intervals, coasting, GPS parts, the reset policy, the landed mode and the common
    tick are shared here (module docstring).
    """

    name = "strapdown"
    kernel_modules: tuple = ()
    """The modules of the compiled kernels a tick runs (:mod:`systems.precompile` compiles them ahead)."""
    step_modes: dict = {}
    """``{sensor: correction modes a tick may use}``; a sensor not listed may use every mode."""

    partial_modes: dict = {"gps": {"joint": ("velocity", "position")}}
    """``{sensor: {mode: parts}}``: the parts a tick tries alone, in order, when the gate refuses ``mode``."""

    def __init__(self, config: EstimatorConfig | None = None):
        if config is None:
            config = EstimatorConfig()
        if not isinstance(config, EstimatorConfig):
            raise ValueError(f"config must be an EstimatorConfig, got {config!r}")
        self.config = config
        self.sample_period_s = config.sample_period_s
        st = config.stationary
        self._window_length = max(3, int(round(st.window_s / config.sample_period_s)))
        self._stationary_enabled = st.enabled
        self._landed_limits = (st.gyroscope_limit_rad_s, st.accelerometer_std_factor, st.maximum_height_m,
                               st.maximum_speed_m_s)
        """The limits of :func:`tick_kernel.landed_test` (gyroscope, std factor, height, speed)."""
        self._accel_sigma = np.sqrt(np.diagonal(config.process_noise.accelerometer_m2_s3) / config.sample_period_s)
        self._gyro_sigma = np.sqrt(np.diagonal(config.process_noise.gyroscope_rad2_s) / config.sample_period_s)
        self._gravity = config.gravity_world_m_s2
        self._gravity_vector = _readonly(np.array(config.gravity_world_m_s2, dtype=float))
        self._gate = config.innovation_gate
        self._plane = config.terrain_plane
        self._noise = config.measurement_noise
        self._initial_covariance = _readonly(config.initial_variances.matrix())
        self._corrections = tuple(getattr(self, s.correct) for s in AIDING_SENSORS)
        self._flags_at = tuple({mode: np.array([STATUS_AT[flag] for flag in set_flags], dtype=np.int64)
                                for mode, set_flags in sensor.modes.items()} for sensor in AIDING_SENSORS)
        p = np.empty(common_tick.PARAMETER_LENGTH)
        p[common_tick.P_PERIOD] = config.sample_period_s
        p[common_tick.P_STALE_TIMEOUT] = config.recovery.aiding_stale_timeout_s
        p[common_tick.P_LIMIT] = FINITE_LIMIT
        self._common_parameters = _readonly(p)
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
        self._period(bool(reset), imu, aiding_records(aiding))
        return self.status

    def tick(self, reset: bool, imu: ImuRecord, **aiding):
        """One estimator period; returns ``(estimate, status)``: the packed NAVIGATION_ESTIMATE and the status."""
        status = self.step(reset, imu, **aiding)
        return self.estimate(), status

    def tick_packed(self, reset: bool, imu: ImuRecord, aiding: tuple):
        """:meth:`tick` with the aiding records in table order (``aiding``, as :data:`~estimators.records.NO_AIDING`);
        returns ``(estimate, status)`` both packed (the status as :data:`~estimators.status.ESTIMATOR_STATUS`,
        read-only): what the estimator LeafSystem publishes, without building an :class:`EstimatorStatus`."""
        estimate = self._period(bool(reset), imu, aiding)
        return self.estimate() if estimate is None else estimate, self._state.status_vector

    def _period(self, reset: bool, imu: ImuRecord, aiding: tuple):
        """One period with the aiding records in table order: the common tick (:meth:`_fast_step`) when it applies,
        else the filter's general :meth:`_step`; returns the packed estimate when the common tick computed it, else
        None."""
        if not reset:
            estimate = self._fast_step(imu, aiding)
            if estimate is not False:
                return estimate
        self._step(reset, imu, aiding)
        return None

    # -- the filter operations, implemented by each filter --

    @abstractmethod
    def _step(self, reset: bool, imu: ImuRecord, aiding: tuple) -> None:
        """The general step: one period with the aiding records in table order; sets the new state."""

    @abstractmethod
    def _common_prediction(self, state: EstimatorState, dt: float, imu: ImuRecord):
        """``(nominal, covariance, predicted)``: the prediction of a common tick over ``dt`` from ``state``, as the
        filter's :meth:`_step` predicts (the held ground position and, for the ESKF, the covariance limits)."""

    @abstractmethod
    def _predict(self, nominal, covariance, angular_velocity, specific_force, dt):
        """``(nominal, covariance, ok)`` after one held-input prediction."""

    @abstractmethod
    def _correct_mocap(self, nominal, covariance, record, gate: float, mode: str):
        """``(nominal, covariance, CorrectionReport)``; ``mode`` ``pose``."""

    @abstractmethod
    def _correct_flow(self, nominal, covariance, record, gate: float, mode: str):
        """The seed-era 3-row optical-flow correction (``mode`` ``flow``)."""

    @abstractmethod
    def _gps_correction(self, nominal, covariance, record, position_covariance, velocity_covariance, gate: float,
                        mode: str):
        """The GPS correction with these world covariances (``_correct_gps`` with the configured overrides)."""

    def _correct_gps(self, nominal, covariance, record, gate: float, mode: str):
        """``mode`` in ``joint``, ``position``, ``velocity``."""
        Sp, Sv = self._measurement_covariances_gps(record)
        return self._gps_correction(nominal, covariance, record, Sp, Sv, gate, mode)

    def _correct_with(self, index: int, nominal, covariance, record, gate: float, mode: str):
        """The correction of aiding sensor ``index`` (table order): ``(nominal, covariance, CorrectionReport)``."""
        return self._corrections[index](nominal, covariance, record, gate, mode)

    def _step_mode(self, index: int, record):
        """The correction mode a tick uses for a new record of sensor ``index``, or None (no correction)."""
        mode = record.correction_mode()
        allowed = self.step_modes.get(AIDING_SENSORS[index].name)
        return mode if allowed is None or mode in allowed else None

    # -- shared tick pieces: time, coasting, GPS parts, persistent-rejection reset, landed mode --

    def _hold(self, covariance, dt: float):
        """The covariance after ``dt`` without any IMU payload (the ESKF's ``holdCovariance``)."""
        return covariance

    def _propagate(self, nominal, covariance, interval_s: float, angular_velocity, specific_force):
        """``(nominal, covariance, ok)`` after ``interval_s`` of held input, in equal steps of at most the period."""
        x, P = nominal, covariance
        n, h = _steps(interval_s, self.sample_period_s)
        for _ in range(n):
            x1, P1, ok = self._predict(x, P, angular_velocity, specific_force, h)
            if not ok:
                return nominal, covariance, False
            x, P = x1, P1
        return x, P, True

    def _coast(self, state: EstimatorState, nominal, covariance, adm: ImuAdmission):
        """A fresh sample that cannot be used: coast over its interval on the held payload (hold without one)."""
        if math.isfinite(state.time_s):
            x, P, ok = self._propagate(nominal, covariance, adm.interval_s, adm.held_w, adm.held_f)
            if ok:
                return x, P
        return nominal, self._hold(covariance, adm.interval_s)

    def _initial_state(self, aiding, first_fix: bool):
        """``(nominal, seeded)`` of an initialisation, or None while waiting for the first fix.

        ``first_fix`` (or :attr:`~estimators.config.EstimatorConfig.initialize_on_first_fix`): position from
        the first usable aiding sample (mocap attitude, GPS velocity too), else the configuration.
        """
        c = self.config
        seed = next(((rec, found) for rec in aiding for found in (rec.seed(),) if found is not None), None)
        if seed is None and c.initialize_on_first_fix:
            return None
        p, q, v = c.initial_position_world_m, c.initial_attitude, c.initial_velocity_world_m_s
        if seed is not None and (first_fix or c.initialize_on_first_fix):
            rec, (p, q_seed) = seed
            q = q if q_seed is None else q_seed
            if (c.initialize_on_first_fix and isinstance(rec, GpsRecord) and rec.velocity_valid
                    and bool(np.all(np.abs(rec.velocity_world) < FINITE_LIMIT))):
                v = rec.velocity_world
        x = nominal_vector(p, v, q, c.initial_gyroscope_bias_body_rad_s, c.initial_accelerometer_bias_body_m_s2)
        return checks.readonly(x), seed is not None and (first_fix or c.initialize_on_first_fix)

    def _fuse(self, index: int, nominal, covariance, record, mode: str):
        """One aiding correction, then its parts alone when the gate refused it.

        Returns ``(nominal, covariance, report, flags, evidence)``: the primary attempt's report, the status
        flags of what was fused, and the ``(position, velocity)`` evidence for the reset policy (+1 a gate
        rejection of that part of what the source measures, -1 its acceptance, 0 neither: bad data, or a
        part the source does not measure).
        """
        x, P, rep = self._correct_with(index, nominal, covariance, record, self._gate, mode)
        flags = correction_flags(rep, mode)
        verdict = -1 if rep.accepted else (1 if _gate_rejected(rep) else 0)
        measures = _MEASURES.get(mode, ("position",))
        evidence = {part: verdict for part in measures}
        if _gate_rejected(rep):
            for part in self.partial_modes.get(AIDING_SENSORS[index].name, {}).get(mode, ()):
                x2, P2, part_rep = self._correct_with(index, x, P, record, self._gate, part)
                if part_rep.accepted:
                    x, P = x2, P2
                    flags.update(correction_flags(part_rep, part))
                    evidence[part] = -1
        return x, P, rep, flags, (evidence.get("position", 0), evidence.get("velocity", 0))

    def _reset_to(self, nominal, covariance, record, mode: str):
        """``(nominal, covariance)`` set to what ``record`` measures, or None when it cannot be used.

        GPS: position and/or velocity (by ``mode``); mocap: position; optical flow: the planar body velocity
        (the body-vertical velocity kept). The set components take the sample's covariance in the filter's
        body-local tangent axes times ``reset.variance_scale`` and lose every correlation; the rest is kept.
        """
        x = np.array(nominal, dtype=float)
        P = np.array(covariance, dtype=float)
        R = quaternion.to_matrix(x[ATTITUDE])
        scale = self.config.reset.variance_scale
        blocks = []
        if isinstance(record, GpsRecord):
            Sp, Sv = self._measurement_covariances_gps(record)
            if mode in ("joint", "position"):
                blocks.append((ERR_POSITION, POSITION, record.position_world, R.T @ Sp @ R))
            if mode in ("joint", "velocity"):
                blocks.append((ERR_VELOCITY, VELOCITY, record.velocity_world, R.T @ Sv @ R))
        elif isinstance(record, MocapRecord):
            Sp, _ = self._measurement_covariances_mocap(record)
            blocks.append((ERR_POSITION, POSITION, record.position_world, R.T @ Sp @ R))
        else:
            Sv, _ = self._measurement_covariances_flow(record)
            v_body = R.T @ x[VELOCITY]
            v_body[0:2] = record.velocity_body
            cov = np.array(P[ERR_VELOCITY, ERR_VELOCITY])
            cov[0:2, :] = 0.0
            cov[:, 0:2] = 0.0
            cov[0:2, 0:2] = Sv
            blocks.append((ERR_VELOCITY, VELOCITY, R @ v_body, cov))
        for err, nom, value, cov in blocks:
            value = np.asarray(value, dtype=float)
            cov = np.asarray(cov, dtype=float)
            if not (np.all(np.abs(value) < FINITE_LIMIT) and np.all(np.abs(cov) < FINITE_LIMIT)):
                return None
            x[nom] = value
            P[err, :] = 0.0
            P[:, err] = 0.0
            P[err, err] = scale * 0.5 * (cov + cov.T)
        return checks.readonly(x), checks.readonly(P)

    def _reset_policy(self, index: int, nominal, covariance, record, mode: str, evidence, runs: RejectionRuns,
                      time_s: float):
        """Book one attempt into the source's gate-rejection runs and reset to the sample when a run is long
        enough (:class:`~estimators.config.ResetPolicy`). Returns ``(nominal, covariance, reset)``."""
        runs.book(index, evidence, time_s)
        if not runs.long(index, self.config.reset, time_s):
            return nominal, covariance, False
        reset = self._reset_to(nominal, covariance, record, mode)
        if reset is None:
            return nominal, covariance, False
        runs.reset(index)
        return reset[0], reset[1], True

    def _landed_mode(self, state: EstimatorState, nominal, covariance, imu: ImuRecord, usable: bool,
                     rejecting: bool, aided: bool):
        """The stationary (landed) mode (:class:`~estimators.config.StationaryDetection`) after an IMU sample
        (``usable``: :attr:`ImuAdmission.usable`): a :class:`Landed` (the state, with the velocity held at zero
        when the mode holds it, and the detector's memory).

        The detector runs always; the mode *holds* the estimate only when the vehicle is landed and something
        is wrong: an aiding source is in a run of gate rejections (``rejecting``), no aiding sample was fused
        for the stale timeout (``aided`` False), or the specific force dropped below its landed value by 4
        sigma (an accelerometer fault: a resting vehicle cannot accelerate into the ground). While the aiding
        is accepted the filter is left alone, so a healthy run is unchanged.
        """
        if not self._stationary_enabled:
            return Landed(nominal, covariance, NO_WINDOW, False, (), False)
        if not usable:
            return Landed(nominal, covariance, state.imu_window, state.stationary, state.landed_reference, False)
        w, f = imu.angular_velocity_body, imu.specific_force_body
        x = nominal
        window = _readonly(tick_kernel.window_append(state.imu_window, self._window_length, w, f, x[VELOCITY]))
        up = self._plane.normal_world
        height = float(up @ x[POSITION]) - self._plane.offset_m
        stationary = state.stationary
        if not stationary and (height > self._landed_limits[2] or len(window) < self._window_length):
            return Landed(nominal, covariance, window, False, (), False)  # flying: the cheap tests first
        # the compiled landed_test (estimators.tick_kernel, tested against it)
        reference = np.array(state.landed_reference) if stationary else np.zeros(3)
        landed, drop = tick_kernel.landed_test(window, stationary, reference, f, w, x, up, height, self._accel_sigma,
                                               self._gyro_sigma, *self._landed_limits, _RECENT, reference)
        if not landed:
            return Landed(nominal, covariance, window, False, (), False)
        reference = tuple(reference.tolist())
        if not (rejecting or not aided or drop):
            return Landed(nominal, covariance, window, True, reference, False)
        x1 = np.array(nominal)
        x1[VELOCITY] = 0.0  # the vehicle rests: what the IMU made of the velocity is its error
        return Landed(checks.readonly(x1), covariance, window, True, reference, True)

    @staticmethod
    def _held_on_ground(state: EstimatorState, nominal):
        """While the landed mode holds, a prediction does not move the position (the vehicle rests)."""
        if not state.holding:
            return nominal
        x = np.array(nominal, dtype=float)
        x[POSITION] = state.nominal[POSITION]
        return checks.readonly(x)

    def _aided(self, state: EstimatorState, fused: bool, time_s: float):
        """``(last_aided_s, aided)``: when an aiding sample was last fused, and whether within the stale timeout."""
        last = time_s if fused else state.last_aided_s
        return last, math.isfinite(last) and math.isfinite(time_s) and \
            time_s - last <= self.config.recovery.aiding_stale_timeout_s + 1e-9

    def _recovery_status(self, adm: ImuAdmission, integrated: bool, reset_source: int, stationary: bool,
                         held: bool, ground_hold_ticks: int, reports, runs: RejectionRuns) -> dict:
        """The status fields of the shared recovery (module docstring)."""
        return dict(imu_interval_s=adm.interval_s if integrated else 0.0, reset_source=int(reset_source),
                    stationary=stationary, ground_hold_ticks=ground_hold_ticks, **report_fields(reports),
                    **runs.status_fields())

    # -- the common tick (both filters' fast path) --

    _common_kind = common_tick.ESKF
    """The rejection clock of the compiled common tick (:func:`~estimators.common_tick.book_tick`)."""
    _common_elapsed_s = math.inf
    """A tick is common while the anchor's rejection clock is below this (the ESKF: its recovery ladder at stage 0)."""

    def _fast_step(self, imu: ImuRecord, aiding: tuple):
        """The common tick (:meth:`_admit_common`): the filter's prediction (:meth:`_common_prediction`) and
        correction as in its :meth:`_step`, the landed mode, the bookkeeping compiled
        (:func:`~estimators.common_tick.book_tick`). Returns the packed estimate (None: publish it as invalid), or
        False (nothing done) when the tick needs :meth:`_step`; a test checks that both give the same state."""
        admitted = self._admit_common(imu, aiding, self._common_elapsed_s)
        if admitted is None:
            return False
        dt, time_s, modes, aid = admitted
        x, P, predicted = self._common_prediction(self._state, dt, imu)
        corrected = self._correct_common(x, P, aiding, modes)
        if corrected is None:
            return False
        x, P, index, mode, report = corrected
        return self._commit_common(x, P, imu, predicted, dt, time_s, aid, index, mode, report)

    def _admit_common(self, imu: ImuRecord, aiding: tuple, elapsed_limit_s: float = math.inf):
        """The admission of a *common* tick, or None when the tick needs the filter's general step.

        Common: initialised (the caller has checked that there is no reset), the anchor's rejection clock below
        ``elapsed_limit_s``, a fresh valid finite IMU sample, and no run of gate rejections going on for any
        source (so the reset policy cannot fire and the landed mode sees no rejection). Returns ``(dt, time_s,
        modes, aid)``: the IMU interval and the state time after it (:func:`admit_imu`), the correction mode of
        each new aiding record (None: nothing to fuse) and the per-source bits of
        :func:`~estimators.common_tick.book_tick` (a new record, a finite one: with the ESKF's stale timers only,
        a fresh invalid one).
        """
        b = self._state.book.tolist()
        if not (b[common_tick.INITIALIZED] and b[common_tick.ELAPSED] < elapsed_limit_s and imu.fresh and imu.valid
                and imu.is_finite()) or any(b[common_tick.GATE_RUNS : common_tick.GATE_RUN_START]) \
                or any(b[common_tick.VELOCITY_RUNS : common_tick.VELOCITY_RUN_START]):
            return None
        t, state_t = imu.timestamp_s, b[common_tick.TIME]
        dt = imu_interval(state_t, t, self.sample_period_s)
        time_s = t if not math.isfinite(state_t) or t > state_t else state_t + dt
        aid = 0
        modes = []
        stale_timers = self._common_kind == common_tick.ESKF
        for i, rec in enumerate(aiding):
            mode = None
            if rec.fresh:
                if rec.valid:
                    mode = self._step_mode(i, rec)
                    if mode is not None:
                        aid |= common_tick.HAS_MODE << (3 * i)
                        if stale_timers and not rec.non_finite_fields():
                            aid |= common_tick.DELIVERED << (3 * i)
                else:
                    aid |= common_tick.FRESH_INVALID << (3 * i)
            modes.append(mode)
        return dt, time_s, modes, aid

    def _correct_common(self, nominal, covariance, aiding: tuple, modes):
        """The one correction of a common tick: the first new record in priority order. Returns
        ``(nominal, covariance, index, mode, report)`` (index -1 when there was nothing to fuse), or None when the
        gate refused it (its parts and the reset policy belong to the general step)."""
        for i, mode in enumerate(modes):
            if mode is not None:
                x, P, report = self._correct_with(i, nominal, covariance, aiding[i], self._gate, mode)
                if report.outcome == Outcome.REJECTED_GATE:
                    return None
                return x, P, i, mode, report
        return nominal, covariance, -1, None, NOT_ATTEMPTED

    def _commit_common(self, nominal, covariance, imu: ImuRecord, predicted: bool, dt: float, time_s: float,
                       aid: int, index: int, mode, report):
        """Book a common tick after the filter's prediction (``predicted``: it succeeded) and correction (source
        ``index``, -1 none, with its ``mode`` and ``report``): the landed mode, then the compiled
        :func:`~estimators.common_tick.book_tick`; sets the new state and returns the packed estimate (None when
        it must be published as invalid)."""
        s = self._state
        if index >= 0:
            rep = common_tick.report_entries(report)
            flags = self._flags_at[index][mode]
            reports = s.last_reports[:index] + (report,) + s.last_reports[index + 1 :]
        else:
            rep, flags, reports = _NO_REPORT, _NO_FLAGS, s.last_reports
        last_aided, aided = self._aided(s, report.accepted, time_s)
        landed = self._landed_mode(s, nominal, covariance, imu, True, False, aided)
        bits = (common_tick.STATIONARY_BIT if landed.stationary else 0) | (common_tick.HELD_BIT if landed.held else 0)
        reference = np.array(landed.reference, dtype=float) if landed.reference else _NO_REFERENCE
        x, P = landed.nominal, covariance
        book, status, estimate = (np.empty(common_tick.BOOK_LENGTH), np.empty(ESTIMATOR_STATUS.size),
                                  np.empty(NAVIGATION_ESTIMATE.size))
        published = common_tick.book_tick(
            self._common_kind, s.book, s.status_vector, x, imu.angular_velocity_body, imu.specific_force_body,
            self._gravity_vector, imu.timestamp_s, dt, time_s, predicted, aid, index, rep, flags, _ALL_FLAGS,
            self._common_parameters, last_aided, bits, reference, _STATUS_LAYOUT, _AT_INITIALIZED, _AT_PREDICTED,
            _AT_INTERVAL, book, status, estimate)
        book.setflags(write=False)
        status.setflags(write=False)
        self._state = EstimatorState(_readonly(x) if x.flags.writeable else x,
                                     _readonly(P) if P.flags.writeable else P, book, imu.angular_velocity_body,
                                     imu.specific_force_body, status, landed.window, reports)
        return estimate if published else None

    # -- bare operations on the current state --

    def initialize(self, position_world=None, attitude=None) -> None:
        """Initialise from the configuration (optionally seeding position and attitude): P = diag(initial variances)."""
        c = self.config
        x = nominal_vector(c.initial_position_world_m if position_world is None else position_world,
                           c.initial_velocity_world_m_s,
                           c.initial_attitude if attitude is None else attitude,
                           c.initial_gyroscope_bias_body_rad_s, c.initial_accelerometer_bias_body_m_s2)
        self._state = self._state.with_fields(nominal=_readonly(x), covariance=self._initial_covariance,
                                              initialized=True, time_s=math.nan, imu_window=NO_WINDOW,
                                              stationary=False, landed_reference=())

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
            self._state = s.with_fields(nominal=_readonly(x), covariance=_readonly(P))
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
            self._state = s.with_fields(nominal=_readonly(x), covariance=_readonly(P))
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
        valid = s.initialized and tick_kernel.below(s.nominal[:10], FINITE_LIMIT)  # nominal_finite, compiled
        out = np.empty(NAVIGATION_ESTIMATE.size)  # the compiled navigation_estimate (estimators.tick_kernel)
        if tick_kernel.publish(s.nominal, s.held_angular_velocity, s.held_specific_force, self._gravity_vector,
                               float(s.held_timestamp_s), valid, float(s.tick_count), FINITE_LIMIT, out):
            return out
        return navigation_estimate(s.nominal, s.held_angular_velocity, s.held_specific_force, self._gravity,
                                   s.held_timestamp_s, valid, s.tick_count)

    def navigation_covariance_local(self) -> np.ndarray:
        """``P[0:6, 0:6]``: position and velocity error covariance in the body-local tangent axes."""
        return np.array(self._state.covariance[:6, :6])

    def gyroscope_bias(self) -> np.ndarray:
        return np.array(self._state.nominal[GYRO_BIAS])

    def imu_bias_estimate(self) -> np.ndarray:
        """The packed :data:`~estimators.status.IMU_BIAS_ESTIMATE` (gyroscope, accelerometer): a read-only view of
        the immutable state."""
        return self._state.nominal[BIASES]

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


MAXIMUM_IMU_GAP_S = 10.0
"""An IMU interval longer than this is a clock jump, not a gap: the configured period is integrated instead."""
PERIOD_TOLERANCE = 1e-6
"""An IMU interval within this fraction of the configured period is the period."""

_RECENT = 5
"""The newest IMU samples whose mean the landed mode's exit tests."""


def landed_test(window, stationary: bool, reference, f, w, x, up, height: float, sigma, gyro_sigma,
                gyroscope_limit: float, std_factor: float, maximum_height: float, maximum_speed: float,
                recent: int = _RECENT):
    """The statistics of the landed mode (:class:`~estimators.config.StationaryDetection`) over the IMU window:
    ``(landed, drop, reference)``.

    ``window`` rows are ``(w (3), f (3), v (3))`` of the newest IMU samples with the estimated velocity,
    ``stationary`` the previous verdict with its world specific force ``reference``, ``f``, ``w`` the newest
    sample, ``x`` the nominal state, ``up``/``height`` the terrain normal and the height above it, ``sigma``
    and ``gyro_sigma`` the accelerometer and gyroscope white-noise sigmas per axis. Landed, only a push off
    the ground, a horizontal shove or a rotation ends it, seen in the newest sample (4 sigma) or in the mean
    of the last ``recent`` (3 sigma of that mean); a drop of the specific force below its landed value
    cannot be a motion into the ground (an accelerometer fault: ``drop``). Not landed, it starts when the
    window shows no motion beyond the noise near the terrain; ``reference`` is then the window's mean world
    specific force (empty when not landed).
    """
    sigma_w = float(np.max(sigma))
    R = quaternion.to_matrix(x[ATTITUDE])
    a = np.asarray(window)
    drop = False
    if stationary:
        recent_rows = a[-recent:]
        ref = np.asarray(reference)
        landed = True
        for fb, k in ((f, 4.0), (recent_rows[:, 3:6].mean(axis=0), 3.0 / math.sqrt(len(recent_rows)))):
            change = R @ fb - ref
            vertical = float(up @ change)
            horizontal = float(np.linalg.norm(change - vertical * up))
            landed = landed and vertical <= k * sigma_w and horizontal <= k * math.sqrt(2.0) * sigma_w
            drop = drop or vertical < -k * sigma_w
        rate = np.abs(recent_rows[:, 0:3].mean(axis=0) - x[GYRO_BIAS])
        landed = (landed and bool(np.all(rate <= gyroscope_limit))
                  and bool(np.all(np.abs(w - x[GYRO_BIAS]) <= gyroscope_limit + 4.0 * gyro_sigma)))
        return landed, drop, tuple(reference)
    rate = np.abs(a[:, 0:3].mean(axis=0) - x[GYRO_BIAS])
    spread = a[:, 3:6].std(axis=0, ddof=1)
    jump = np.abs(a[-1, 3:6] - a[:-1, 3:6].mean(axis=0))
    landed = (bool(np.all(rate <= gyroscope_limit))
              and bool(np.all(spread <= std_factor * sigma))
              and bool(np.all(jump <= 4.0 * sigma * math.sqrt(1.0 + 1.0 / (len(a) - 1))))
              and height <= maximum_height
              and float(np.linalg.norm(a[:, 6:9].mean(axis=0))) <= maximum_speed)
    return landed, drop, tuple((R @ a[:, 3:6].mean(axis=0)).tolist()) if landed else ()

Landed = namedtuple("Landed", "nominal covariance window stationary reference held")
"""The landed mode after one tick: the state, the detector's IMU window, whether the vehicle is landed, the
world specific force it landed with, and whether this tick held the estimate (velocity set to zero)."""

ImuAdmission = namedtuple("ImuAdmission", "finite usable coast interval_s held_w held_f held_t time_s")
"""Step 1 of a tick for the IMU: ``finite`` (valid with finite values), ``usable`` (and fresh: predict with
it), ``coast`` (fresh but unusable: predict on the held payload), the interval to integrate, the held payload
after this tick and the state time after it."""


def imu_interval(state_time_s: float, timestamp_s: float, period_s: float) -> float:
    """The IMU interval a sample stamped ``timestamp_s`` closes (module docstring): its stamp minus the state's,
    or ``period_s`` for the first sample, a stamp that does not advance or one more than 10 s on."""
    if not (math.isfinite(state_time_s) and abs(timestamp_s) < FINITE_LIMIT):
        return period_s
    dt = timestamp_s - state_time_s
    if not 0.0 < dt <= MAXIMUM_IMU_GAP_S:
        return period_s
    return period_s if abs(dt - period_s) <= PERIOD_TOLERANCE * period_s else dt


def admit_imu(state: EstimatorState, imu: ImuRecord, period_s: float) -> ImuAdmission:
    """Step 1 of a tick for the IMU (:class:`ImuAdmission`)."""
    finite = imu.valid and imu.is_finite()
    if not imu.fresh:
        if finite:
            return ImuAdmission(True, False, False, 0.0, imu.angular_velocity_body, imu.specific_force_body,
                                imu.timestamp_s, state.time_s)
        return ImuAdmission(False, False, False, 0.0, state.held_angular_velocity, state.held_specific_force,
                            state.held_timestamp_s, state.time_s)
    dt = imu_interval(state.time_s, imu.timestamp_s, period_s)
    stamped = abs(imu.timestamp_s) < FINITE_LIMIT
    if stamped and (not math.isfinite(state.time_s) or imu.timestamp_s > state.time_s):
        t = imu.timestamp_s
    else:
        t = (state.time_s if math.isfinite(state.time_s) else 0.0) + dt
    if finite:
        return ImuAdmission(True, True, False, dt, imu.angular_velocity_body, imu.specific_force_body,
                            imu.timestamp_s, t)
    return ImuAdmission(False, False, True, dt, state.held_angular_velocity, state.held_specific_force,
                        state.held_timestamp_s, t)


def _steps(dt: float, period_s: float):
    """``(n, h)``: ``dt`` as ``n`` equal steps ``h`` of at most the period."""
    n = max(1, math.ceil(dt / period_s - PERIOD_TOLERANCE))
    return n, (period_s if n == 1 and dt == period_s else dt / n)


_MEASURES = {"joint": ("position", "velocity"), "position": ("position",), "velocity": ("velocity",),
             "pose": ("position",), "flow": ("velocity",)}
"""What a correction mode measures, for the reset policy's runs."""


def _gate_rejected(report) -> bool:
    return report.outcome == Outcome.REJECTED_GATE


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
