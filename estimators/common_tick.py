"""The bookkeeping of a *common* estimator tick, packed and compiled: the book layout and :func:`book_tick`.

Most ticks of a flight are common: the filter initialised, a fresh valid finite IMU sample, the
recovery ladder at stage 0, no run of gate rejections, at most one correction, which the gate did not
refuse (:meth:`estimators.strapdown.StrapdownEstimator._admit_common`). On such a tick the filter
predicts and corrects with its compiled kernels, and :func:`book_tick` does the rest in one call: the
sample counts and per-source tallies, the stale timers, anchor and rejection clock (ESKF) or the
worst-source clock (UKF), the landed mode (:func:`estimators.tick_kernel.landed_test`), the packed
status and the published estimate. It is the float form of that part of the filters' general steps
(:meth:`estimators.eskf.EskfEstimator._step`, :meth:`estimators.ukf.UkfEstimator._step`), which stay the
one definition and run every other tick; a test runs flights through both and compares every field.

The *book* is the packed scalar part of :class:`estimators.strapdown.EstimatorState`: the counters,
timers, runs and flags named by :data:`BOOK_FIELDS` (one float entry per scalar, in order); the state
reads them back by name. Status entries are addressed through the ``at`` array of their indices in
:data:`estimators.status.ESTIMATOR_STATUS` (:data:`STATUS_ENTRIES` order), so a change of the status
layout reaches the kernel as data. Compiled under the project's policy (:func:`systems.jit.kernel`).
"""

from __future__ import annotations

import math

import numpy as np

from systems.jit import BOOL, F8, I8, IN1, IN2, INT_IN1, OUT1, kernel

from .records import AIDING, SENSORS
from .tick_kernel import landed_test, publish, window_append

N_AIDING = 3
"""The aiding sources the layout below is written for (:data:`estimators.records.AIDING`)."""
if len(AIDING) != N_AIDING or len(SENSORS) != N_AIDING + 1:
    raise ValueError(f"estimators.common_tick is laid out for {N_AIDING} aiding sources, the table has {len(AIDING)}")

BOOK_FIELDS = (
    ("initialized", bool, 1), ("consecutive", int, 1), ("elapsed_s", float, 1), ("anchor_source", int, 1),
    ("held_timestamp_s", float, 1), ("tick_count", int, 1), ("time_s", float, 1), ("stationary", bool, 1),
    ("holding", bool, 1), ("last_aided_s", float, 1), ("ground_hold_ticks", int, 1),
    ("source_consecutive", int, 3), ("stale_s", float, 3), ("test_ratios", float, 3), ("gate_runs", int, 3),
    ("gate_run_start_s", float, 3), ("velocity_runs", int, 3), ("velocity_run_start_s", float, 3),
    ("reset_counts", int, 3), ("accepted_counts", int, 4), ("rejected_counts", int, 4), ("invalid_counts", int, 4),
    ("landed_reference", float, 4),
)
"""``(state field, kind, entries)`` of the book, in order; ``landed_reference`` is a flag (1: landed) and the
world specific force (3)."""

(INITIALIZED, CONSECUTIVE, ELAPSED, ANCHOR, HELD_T, TICK_COUNT, TIME, STATIONARY, HOLDING, LAST_AIDED,
 GROUND_HOLD) = range(11)
SOURCE_CONSECUTIVE, STALE, TEST_RATIOS, GATE_RUNS, GATE_RUN_START, VELOCITY_RUNS, VELOCITY_RUN_START, \
    RESET_COUNTS = range(11, 35, 3)
ACCEPTED, REJECTED, INVALID, REFERENCE = range(35, 51, 4)
BOOK_LENGTH = 51

STATUS_ENTRIES = (
    "initialized", "prediction_accepted", "consecutive_rejected_corrections", "rejection_elapsed_s",
    f"{AIDING[0]}_consecutive_rejections", "correction_outcome", "correction_source", "correction_dimension",
    "normalized_innovation_squared", "recovery_stage", "imu_payload_held", "anchor_source", "accepted_counts",
    "rejected_counts", "invalid_counts", "innovation_test_ratios", "imu_interval_s", "reset_source", "stationary",
    "ground_hold_ticks", "last_outcomes", "last_normalized_innovation_squared", "last_gate_limits",
    "largest_normalized_residuals", "largest_residual_rows", "gate_rejection_runs", "velocity_rejection_runs",
    "reset_counts",
)
"""The status fields :func:`book_tick` writes (``at`` holds the index of each one's first entry, in this order;
the per-source consecutive rejections are contiguous from the first source's)."""
(S_INITIALIZED, S_PREDICTED, S_CONSECUTIVE, S_ELAPSED, S_SOURCE_CONSECUTIVE, S_OUTCOME, S_SOURCE, S_DIMENSION,
 S_NIS, S_STAGE, S_HELD_PAYLOAD, S_ANCHOR, S_ACCEPTED, S_REJECTED, S_INVALID, S_RATIOS, S_INTERVAL, S_RESET_SOURCE,
 S_STATIONARY, S_GROUND_HOLD, S_LAST_OUTCOMES, S_LAST_NIS, S_LAST_GATE_LIMITS, S_LARGEST, S_ROWS, S_GATE_RUNS,
 S_VELOCITY_RUNS, S_RESET_COUNTS) = range(28)

R_OUTCOME, R_SOURCE, R_DIMENSION, R_NIS, R_RATIO, R_GATE_LIMIT, R_LARGEST, R_ROW = range(8)
"""Entries of ``report`` (a :class:`~estimators.status.CorrectionReport`'s fields)."""

(P_PERIOD, P_STALE_TIMEOUT, P_ENABLED, P_WINDOW, P_MAXIMUM_HEIGHT, P_GYROSCOPE_LIMIT, P_STD_FACTOR, P_MAXIMUM_SPEED,
 P_PLANE_OFFSET, P_RECENT, P_LIMIT) = range(11)
PARAMETER_LENGTH = 11
"""Entries of ``params``: the period (s), the aiding stale timeout (s), the stationary detection (enabled, window
length in samples, height, gyroscope limit, accelerometer std factor, speed), the terrain plane's offset, the
samples the landed mode's exit tests, the finite limit."""

ESKF, UKF = 0, 1
"""``kind``: the rejection clock of :meth:`estimators.eskf.EskfEstimator._step` or of the UKF's."""
HAS_MODE, DELIVERED, FRESH_INVALID = 1, 2, 4
"""Bits of ``aid`` per source ``i`` (shifted by ``3 i``): a new record to fuse, a finite one (resets the stale
timer), a fresh invalid one (counted)."""


@kernel((I8, IN1, IN1, IN2, IN1, IN1, IN1, F8, F8, F8, BOOL, I8, I8, IN1, INT_IN1, INT_IN1, IN1, IN1, IN1, IN1, F8,
         IN1, INT_IN1, OUT1, OUT1, OUT1, OUT1))
def book_tick(kind, book, status, window, x, w, f, t_imu, dt, time_s, predicted, aid, index, report, flags, all_flags,
              params, accel_sigma, gyro_sigma, normal, offset, gravity, at, book_out, status_out, x_out, estimate_out):
    """The bookkeeping of a common tick into ``book_out``, ``status_out`` (from ``book``, ``status``), ``x_out`` (the
    nominal ``x`` after the filter's prediction and correction, its velocity zeroed when the landed mode holds)
    and ``estimate_out`` (the NAVIGATION_ESTIMATE). ``w``, ``f``, ``t_imu``: the IMU sample; ``dt``, ``time_s``: its
    interval and the state time after it; ``predicted``: the prediction succeeded; ``aid``: the per-source bits;
    ``index``: the corrected source (table order, -1 none) with its ``report`` and the status ``flags`` (indices)
    an acceptance sets, ``all_flags`` every per-sensor flag (cleared first). Returns ``(window, published)``: the landed mode's new IMU window and False when the
    estimate is not publishable (the caller publishes the invalid record)."""
    T = params[P_PERIOD]
    for k in range(book.shape[0]):
        book_out[k] = book[k]
    for k in range(status.shape[0]):
        status_out[k] = status[k]
    for k in range(16):
        x_out[k] = x[k]
    # counts: the prediction, fresh invalid samples, the correction's tally
    if predicted:
        book_out[ACCEPTED] += 1.0
    else:
        book_out[REJECTED] += 1.0
    for i in range(N_AIDING):
        if (aid >> (3 * i)) & FRESH_INVALID:
            book_out[INVALID + 1 + i] += 1.0
    attempted = index >= 0
    fused = attempted and report[R_OUTCOME] == 1.0
    if attempted:
        book_out[SOURCE_CONSECUTIVE + index] = 0.0 if fused else book[SOURCE_CONSECUTIVE + index] + 1.0
        book_out[TEST_RATIOS + index] = report[R_RATIO]
        if fused:
            book_out[ACCEPTED + 1 + index] += 1.0
        else:
            book_out[REJECTED + 1 + index] += 1.0
    # the rejection clock
    timeout = params[P_STALE_TIMEOUT]
    if kind == ESKF:
        present = 0
        for i in range(N_AIDING):
            stale = 0.0 if (aid >> (3 * i)) & DELIVERED else book[STALE + i] + T
            book_out[STALE + i] = stale
            if present == 0 and stale <= timeout:
                present = i + 1
        anchor = float(present) if present != 0 else book[ANCHOR]
        returned = present != 0 and book[STALE + present - 1] > timeout
        consecutive, elapsed = book[CONSECUTIVE], book[ELAPSED]
        if present == 0:
            pass
        elif anchor != book[ANCHOR] or returned:
            consecutive, elapsed = 0.0, 0.0
        elif attempted and index + 1 == present:
            if fused:
                consecutive, elapsed = 0.0, 0.0
            else:
                consecutive, elapsed = consecutive + 1.0, elapsed + T
        else:
            elapsed = elapsed + T
    else:
        worst = book_out[SOURCE_CONSECUTIVE]
        for i in range(1, N_AIDING):
            worst = max(worst, book_out[SOURCE_CONSECUTIVE + i])
        consecutive, elapsed = worst, T * worst
        anchor = float(index + 1) if attempted else 0.0
    book_out[CONSECUTIVE], book_out[ELAPSED], book_out[ANCHOR] = consecutive, elapsed, anchor
    book_out[HELD_T], book_out[TIME], book_out[TICK_COUNT] = t_imu, time_s, book[TICK_COUNT] + 1.0
    last = time_s if fused else book[LAST_AIDED]
    aided = math.isfinite(last) and math.isfinite(time_s) and time_s - last <= timeout + 1e-9
    book_out[LAST_AIDED] = last
    # the landed mode (StrapdownEstimator._landed_mode after a usable sample; no rejection run)
    landed = False
    held = False
    reference = np.zeros(3)
    if params[P_ENABLED] > 0.5:
        length = int(params[P_WINDOW])
        window = window_append(window, length, w, f, x[3:6])
        height = (normal[0] * x[0] + normal[1] * x[1] + normal[2] * x[2]) - offset
        stationary = book[STATIONARY] > 0.5
        if stationary or not (height > params[P_MAXIMUM_HEIGHT] or window.shape[0] < length):
            previous = np.zeros(3)
            if stationary:
                for i in range(3):
                    previous[i] = book[REFERENCE + 1 + i]
            landed, drop = landed_test(window, stationary, previous, f, w, x, normal, height, accel_sigma,
                                       gyro_sigma, params[P_GYROSCOPE_LIMIT], params[P_STD_FACTOR],
                                       params[P_MAXIMUM_HEIGHT], params[P_MAXIMUM_SPEED], int(params[P_RECENT]),
                                       reference)
            held = landed and (not aided or drop)
    else:
        window = np.empty((0, 9))
    if held:
        for i in range(3, 6):
            x_out[i] = 0.0  # the vehicle rests: what the IMU made of the velocity is its error
    book_out[STATIONARY] = 1.0 if landed else 0.0
    book_out[HOLDING] = 1.0 if held else 0.0
    book_out[REFERENCE] = 1.0 if landed else 0.0
    for i in range(3):
        book_out[REFERENCE + 1 + i] = reference[i] if landed else 0.0
    if held:
        book_out[GROUND_HOLD] += 1.0
    # the status: the previous one (its per-source report entries describe the other sources' last reports)
    # with every entry this tick sets written
    for k in range(all_flags.shape[0]):
        status_out[all_flags[k]] = 0.0
    if attempted:
        if fused:
            for k in range(flags.shape[0]):
                status_out[flags[k]] = 1.0
        status_out[at[S_LAST_OUTCOMES] + index] = report[R_OUTCOME]
        status_out[at[S_LAST_NIS] + index] = report[R_NIS]
        status_out[at[S_LAST_GATE_LIMITS] + index] = report[R_GATE_LIMIT]
        status_out[at[S_LARGEST] + index] = report[R_LARGEST]
        status_out[at[S_ROWS] + index] = report[R_ROW]
    status_out[at[S_INITIALIZED]] = 1.0
    status_out[at[S_PREDICTED]] = 1.0 if predicted else 0.0
    status_out[at[S_CONSECUTIVE]] = consecutive
    status_out[at[S_ELAPSED]] = elapsed
    status_out[at[S_OUTCOME]] = report[R_OUTCOME]
    status_out[at[S_SOURCE]] = report[R_SOURCE]
    status_out[at[S_DIMENSION]] = report[R_DIMENSION]
    status_out[at[S_NIS]] = report[R_NIS]
    status_out[at[S_STAGE]] = 0.0
    status_out[at[S_HELD_PAYLOAD]] = 0.0
    status_out[at[S_ANCHOR]] = anchor
    for i in range(N_AIDING):
        status_out[at[S_SOURCE_CONSECUTIVE] + i] = book_out[SOURCE_CONSECUTIVE + i]
        status_out[at[S_RATIOS] + i] = book_out[TEST_RATIOS + i]
        status_out[at[S_GATE_RUNS] + i] = book_out[GATE_RUNS + i]
        status_out[at[S_VELOCITY_RUNS] + i] = book_out[VELOCITY_RUNS + i]
        status_out[at[S_RESET_COUNTS] + i] = book_out[RESET_COUNTS + i]
    for i in range(N_AIDING + 1):
        status_out[at[S_ACCEPTED] + i] = book_out[ACCEPTED + i]
        status_out[at[S_REJECTED] + i] = book_out[REJECTED + i]
        status_out[at[S_INVALID] + i] = book_out[INVALID + i]
    status_out[at[S_INTERVAL]] = dt if predicted else 0.0
    status_out[at[S_RESET_SOURCE]] = 0.0
    status_out[at[S_STATIONARY]] = book_out[STATIONARY]
    status_out[at[S_GROUND_HOLD]] = book_out[GROUND_HOLD]
    # the estimate (StrapdownEstimator.estimate: the state is initialised)
    published = publish(x_out, w, f, gravity, t_imu, True, book_out[TICK_COUNT], params[P_LIMIT], estimate_out)
    return window, published
