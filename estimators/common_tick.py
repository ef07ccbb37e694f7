"""The bookkeeping of a *common* estimator tick, packed and compiled: the book layout and :func:`book_tick`.

Most ticks of a flight are common: the filter initialised, a fresh valid finite IMU sample, the
recovery ladder at stage 0, no run of gate rejections, at most one correction, which the gate did not
refuse (:meth:`estimators.strapdown.StrapdownEstimator._admit_common`). On such a tick the filter
predicts and corrects with its compiled kernels, runs the landed mode (the general code), and
:func:`book_tick` does the rest in one call: the sample counts and per-source tallies, the stale timers,
anchor and rejection clock (ESKF) or the worst-source clock (UKF), the packed status and the published
estimate. It is the float form of that part of the filters' general steps
(:meth:`estimators.eskf.EskfEstimator._step`, :meth:`estimators.ukf.UkfEstimator._step`), which stay the
one definition and run every other tick; a test runs flights through both and compares every field.
The landed mode's statistics stay out of the kernel on purpose: linking
:func:`estimators.tick_kernel.landed_test` into it would cost about 2 s of compilation on a first run.

The *book* is the packed scalar part of :class:`estimators.strapdown.EstimatorState`: the counters,
timers, runs and flags named by :data:`BOOK_FIELDS` (one float entry per scalar, in order); the state
reads them back by name. Where each status entry comes from is data (:func:`status_layout`, from the
indices of :data:`estimators.status.ESTIMATOR_STATUS`), so a change of the status layout reaches the kernel
as data. Compiled under the project's policy (:func:`systems.jit.kernel`).
"""

from __future__ import annotations

import numpy as np
from numba import types

from systems.jit import BOOL, F8, I8, IN1, INT_IN1, OUT1, kernel

from .records import AIDING, SENSORS
from .tick_kernel import publish

INT_IN2 = types.Array(types.int64, 2, "C", readonly=True)
"""A C-contiguous int64 matrix the kernel only reads (the status layout)."""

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

FROM_BOOK, FROM_REPORT, FROM_SOURCE_REPORT, ZERO = range(4)
"""How :func:`book_tick` fills a status entry (a row ``(how, entry, status index)`` of :func:`status_layout`): a
copy of the new book's ``entry``, of the report's, of the report's into the corrected source's slot, or 0."""

R_OUTCOME, R_SOURCE, R_DIMENSION, R_NIS, R_RATIO, R_GATE_LIMIT, R_LARGEST, R_ROW = range(8)
"""Entries of ``report`` (a :class:`~estimators.status.CorrectionReport`'s fields)."""


def report_entries(report) -> np.ndarray:
    """The ``report`` argument of :func:`book_tick`: a :class:`~estimators.status.CorrectionReport`'s fields at
    :data:`R_OUTCOME` ... :data:`R_ROW`."""
    return np.array([report.outcome, report.source, report.dimension, report.nis, report.test_ratio,
                     report.gate_limit, report.largest_residual, report.largest_residual_row], dtype=float)


def status_layout(at: dict) -> np.ndarray:
    """The ``layout`` rows of :func:`book_tick` for a status whose fields start at ``at`` (``{field: index}``; the
    per-source consecutive rejections ``<source>_consecutive_rejections`` contiguous in table order)."""
    book = {"consecutive_rejected_corrections": (CONSECUTIVE, 1), "rejection_elapsed_s": (ELAPSED, 1),
            f"{AIDING[0]}_consecutive_rejections": (SOURCE_CONSECUTIVE, N_AIDING), "anchor_source": (ANCHOR, 1),
            "accepted_counts": (ACCEPTED, N_AIDING + 1), "rejected_counts": (REJECTED, N_AIDING + 1),
            "invalid_counts": (INVALID, N_AIDING + 1), "innovation_test_ratios": (TEST_RATIOS, N_AIDING),
            "stationary": (STATIONARY, 1), "ground_hold_ticks": (GROUND_HOLD, 1),
            "gate_rejection_runs": (GATE_RUNS, N_AIDING), "velocity_rejection_runs": (VELOCITY_RUNS, N_AIDING),
            "reset_counts": (RESET_COUNTS, N_AIDING)}
    rows = [(FROM_BOOK, first + i, at[name] + i) for name, (first, n) in book.items() for i in range(n)]
    rows += [(FROM_REPORT, entry, at[name]) for name, entry in (
        ("correction_outcome", R_OUTCOME), ("correction_source", R_SOURCE), ("correction_dimension", R_DIMENSION),
        ("normalized_innovation_squared", R_NIS))]
    rows += [(FROM_SOURCE_REPORT, entry, at[name]) for name, entry in (
        ("last_outcomes", R_OUTCOME), ("last_normalized_innovation_squared", R_NIS),
        ("last_gate_limits", R_GATE_LIMIT), ("largest_normalized_residuals", R_LARGEST),
        ("largest_residual_rows", R_ROW))]
    rows += [(ZERO, 0, at[name]) for name in ("recovery_stage", "imu_payload_held", "reset_source")]
    return np.array(rows, dtype=np.int64)

P_PERIOD, P_STALE_TIMEOUT, P_LIMIT = range(3)
PARAMETER_LENGTH = 3
"""Entries of ``params``: the period (s), the aiding stale timeout (s), the finite limit."""

ESKF, UKF = 0, 1
"""``kind``: the rejection clock of :meth:`estimators.eskf.EskfEstimator._step` or of the UKF's."""
HAS_MODE, DELIVERED, FRESH_INVALID = 1, 2, 4
"""Bits of ``aid`` per source ``i`` (shifted by ``3 i``): a new record to fuse, a finite one (resets the stale
timer), a fresh invalid one (counted)."""
STATIONARY_BIT, HELD_BIT = 1, 2
"""Bits of ``landed``: the landed mode's verdict, and whether it held the estimate on this tick."""


@kernel((I8, IN1, IN1, IN1, IN1, IN1, IN1, F8, F8, F8, BOOL, I8, I8, IN1, INT_IN1, INT_IN1, IN1, F8, I8, IN1, INT_IN2,
         I8, I8, I8, OUT1, OUT1, OUT1))
def book_tick(kind, book, status, x, w, f, gravity, t_imu, dt, time_s, predicted, aid, index, report, flags,
              all_flags, params, last_aided, landed, reference, layout, at_initialized, at_predicted, at_interval,
              book_out, status_out, estimate_out):
    """The bookkeeping of a common tick into ``book_out`` and ``status_out`` (from ``book`` and ``status``), and the
    NAVIGATION_ESTIMATE of the new nominal ``x`` into ``estimate_out``; False when it is not publishable (the
    caller publishes the invalid record).

    ``w``, ``f``, ``t_imu``: the IMU sample (``gravity``: the configured one); ``dt``, ``time_s``: its interval and
    the state time after it; ``predicted``: the prediction succeeded; ``aid``: the per-source bits; ``index``: the
    corrected source (table order, -1 none) with its ``report`` and the status ``flags`` (indices) an acceptance
    sets, ``all_flags`` every per-sensor flag (cleared first); ``last_aided``: the state time of the last fused
    aiding sample after this tick; ``landed``: the landed mode's verdict (:data:`STATIONARY_BIT`, :data:`HELD_BIT`)
    with its ``reference`` (3); ``layout`` (:func:`status_layout`) and the indices of the status entries
    ``initialized``, ``prediction_accepted``, ``imu_interval_s``: where the status entries come from.
    """
    T = params[P_PERIOD]
    for k in range(book.shape[0]):
        book_out[k] = book[k]
    for k in range(status.shape[0]):
        status_out[k] = status[k]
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
    if kind == ESKF:
        timeout = params[P_STALE_TIMEOUT]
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
    book_out[LAST_AIDED] = last_aided
    # the landed mode
    stationary = (landed & STATIONARY_BIT) != 0
    book_out[STATIONARY] = 1.0 if stationary else 0.0
    book_out[HOLDING] = 1.0 if landed & HELD_BIT else 0.0
    if landed & HELD_BIT:
        book_out[GROUND_HOLD] += 1.0
    book_out[REFERENCE] = 1.0 if stationary else 0.0
    for i in range(3):
        book_out[REFERENCE + 1 + i] = reference[i] if stationary else 0.0
    # the status: the previous one (its per-source report entries describe the other sources' last reports)
    # with every entry this tick sets written
    for k in range(all_flags.shape[0]):
        status_out[all_flags[k]] = 0.0
    if fused:
        for k in range(flags.shape[0]):
            status_out[flags[k]] = 1.0
    for k in range(layout.shape[0]):
        kind_k, entry, target = layout[k, 0], layout[k, 1], layout[k, 2]
        if kind_k == FROM_BOOK:
            status_out[target] = book_out[entry]
        elif kind_k == FROM_REPORT:
            status_out[target] = report[entry]
        elif kind_k == FROM_SOURCE_REPORT:
            if attempted:
                status_out[target + index] = report[entry]
        else:
            status_out[target] = 0.0
    status_out[at_initialized] = 1.0
    status_out[at_predicted] = 1.0 if predicted else 0.0
    status_out[at_interval] = dt if predicted else 0.0
    # the estimate (StrapdownEstimator.estimate: the state is initialised)
    return publish(x, w, f, gravity, t_imu, True, book_out[TICK_COUNT], params[P_LIMIT], estimate_out)
