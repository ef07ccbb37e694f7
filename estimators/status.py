"""What a strapdown estimator reports: correction outcomes, the status record and layouts, the published estimate.

:class:`EstimatorStatus` (packed as :data:`ESTIMATOR_STATUS`) is the reference's
``EstimatorStatus`` plus cumulative per-sensor accepted / rejected / invalid
counts and the innovation test ratio ``NIS / (gate m)`` of each source's last
attempt; its per-sensor fields are generated from
:data:`estimators.records.AIDING_SENSORS`. :func:`navigation_estimate` is the
:data:`systems.avionics.NAVIGATION_ESTIMATE` of a nominal state (estimation.md
§5.15): algorithm-independent state only; :data:`NAVIGATION_COVARIANCE_LOCAL` and
:data:`IMU_BIAS_ESTIMATE` are the reference's extra outputs (for consistency tests).
"""

from __future__ import annotations

from dataclasses import dataclass, field, make_dataclass
from enum import IntEnum

import numpy as np

from geometry import quaternion
from systems import avionics, navigation_kernel
from systems.layouts import Field, VectorLayout

from .error_state import (
    ACCEL_BIAS,
    ATTITUDE,
    FINITE_LIMIT,
    GYRO_BIAS,
    POSITION,
    VELOCITY,
    finite,
    innovation_test_ratio,
    nominal_finite,
)
from .records import AIDING, AIDING_SENSORS, SENSORS, Source


class Outcome(IntEnum):
    """Correction outcome codes (estimation.md §3)."""

    NOT_ATTEMPTED = 0
    ACCEPTED = 1
    REJECTED_NON_FINITE = 2
    REJECTED_GATE = 3
    REJECTED_FACTORIZATION = 4
    REJECTED_COVARIANCE = 5


class Recovery(IntEnum):
    """Recovery-ladder stages."""

    NOMINAL = 0
    COVARIANCE_INFLATED = 1
    AIDING_DIVERGENT = 2
    MISCONFIGURED = 3


# --- the status record ---------------------------------------------------------------------------


def _sources_doc() -> str:
    return ", ".join(["0 none"] + [f"{int(s.source)} {s.title.replace('-', ' ')}" for s in AIDING_SENSORS])


def _status_fields() -> list:
    """``(name, kind, Field)`` of every status entry, in packed order (per-sensor entries from the aiding table)."""
    def entry(name, kind, doc, unit="1", size=1, labels=None):
        return name, kind, Field(name, size, unit, doc, labels=labels)

    n_sensors, n_aiding = len(SENSORS), len(AIDING)
    return [
        entry("initialized", bool, "1 once the filter has been initialised"),
        entry("prediction_accepted", bool, "1 when this tick propagated the state with the IMU"),
        *(entry(flag, bool, f"1 when this tick fused {what}") for s in AIDING_SENSORS for flag, what in s.flags),
        entry("consecutive_rejected_corrections", int, "rejections of the anchor source since its last acceptance"),
        entry("rejection_elapsed_s", float, "time the anchor source has gone without an accepted correction", "s"),
        *(entry(f"{s.name}_consecutive_rejections", int, f"consecutive rejected {s.title} corrections")
          for s in AIDING_SENSORS),
        entry("correction_outcome", int, "0 none, 1 accepted, 2 non-finite, 3 gate, 4 factorisation, 5 covariance"),
        entry("correction_source", int, _sources_doc()),
        entry("correction_dimension", int, "rows m of the attempted correction (0 if none)"),
        entry("normalized_innovation_squared", float, "NIS of the attempted correction (0 if none or not computed)"),
        entry("recovery_stage", int, "0 nominal, 1 covariance inflated, 2 aiding divergent, 3 misconfigured"),
        entry("imu_payload_held", bool, "1 when the published rates come from the last finite IMU sample"),
        entry("anchor_source", int, "latched aiding source that anchors the solution (0 none)"),
        entry("accepted_counts", int, "accepted predictions (imu) and corrections, cumulative", size=n_sensors,
              labels=SENSORS),
        entry("rejected_counts", int, "valid samples refused (non-finite IMU, rejected corrections), cumulative",
              size=n_sensors, labels=SENSORS),
        entry("invalid_counts", int, "fresh samples flagged invalid (never fused), cumulative", size=n_sensors,
              labels=SENSORS),
        entry("innovation_test_ratios", float, "last NIS / (gate m) per aiding source (NIS / m without a gate)",
              size=n_aiding, labels=AIDING),
        # recovery and innovation statistics (both filters)
        entry("imu_interval_s", float, "IMU time this tick integrated (s): the interval between sample timestamps",
              "s"),
        entry("reset_source", int, "aiding source the filter was reset to on this tick (0 none; " + _sources_doc() + ")"),
        entry("stationary", bool, "1 while the landed (stationary) mode holds the estimate on the ground"),
        entry("ground_hold_ticks", int, "ticks the landed mode held the estimate (position kept, velocity zero), "
              "cumulative"),
        entry("last_outcomes", int, "outcome code of each source's last attempted correction (see correction_outcome)",
              size=n_aiding, labels=AIDING),
        entry("last_normalized_innovation_squared", float, "NIS of each source's last attempted correction",
              size=n_aiding, labels=AIDING),
        entry("last_gate_limits", float, "gate x rows of each source's last attempt: the NIS it had to stay below "
              "(0 without a gate)", size=n_aiding, labels=AIDING),
        entry("largest_normalized_residuals", float, "max |r_i| / sqrt(S_ii) of each source's last attempt (sigmas)",
              size=n_aiding, labels=AIDING),
        entry("largest_residual_rows", int, "residual row of that maximum (GPS joint: 0-2 position, 3-5 velocity; "
              "flow: 0-1 velocity, 2 range)", size=n_aiding, labels=AIDING),
        entry("gate_rejection_runs", int, "consecutive gate rejections of the position each source measures "
              "(counted towards a reset)", size=n_aiding, labels=AIDING),
        entry("velocity_rejection_runs", int, "consecutive gate rejections of the velocity each source measures "
              "(counted towards a reset)", size=n_aiding, labels=AIDING),
        entry("reset_counts", int, "resets to each source (persistent rejection), cumulative", size=n_aiding,
              labels=AIDING),
    ]


_STATUS_FIELDS = _status_fields()
ESTIMATOR_STATUS = VectorLayout("estimator_status", [f for _, _, f in _STATUS_FIELDS])

STATUS_AT = {f.name: ESTIMATOR_STATUS.slice(f.name).start for _, _, f in _STATUS_FIELDS}
"""``{status field: index of its first entry}`` in the packed :data:`ESTIMATOR_STATUS`."""

NAVIGATION_COVARIANCE_LOCAL = VectorLayout("navigation_covariance_local", [
    Field("covariance", 36, "m^2, m^2/s, m^2/s^2",
          "P[0:6, 0:6]: position and velocity error covariance in the body-local tangent axes (row-major 6x6)"),
])

IMU_BIAS_ESTIMATE = VectorLayout("imu_bias_estimate", [
    Field("gyroscope_bias_body", 3, "rad/s", "estimated gyroscope bias, FLU body frame"),
    Field("accelerometer_bias_body", 3, "m/s^2", "estimated accelerometer bias, FLU body frame"),
])


def _default(kind, f: Field):
    if f.size == 1:
        return kind()
    return tuple([kind()] * f.size)


def _packer(parameters: str, prefix: str):
    """A function ``(parameters) -> np.ndarray``: one list display of every field read as ``<prefix><name>``
    (scalars as one entry, tuples unpacked), written out once from :data:`_STATUS_FIELDS` (the fastest packing
    Python has: no loop, no per-field dispatch)."""
    entries = ", ".join(f"{prefix}{name}" if f.size == 1 else f"*{prefix}{name}" for name, _, f in _STATUS_FIELDS)
    return eval(f"lambda {parameters}: array([{entries}], dtype=float)", {"array": np.array})  # noqa: S307 - generated from the field table


_FLAGS = {flag for s in AIDING_SENSORS for flag, _ in s.flags}
_pack = _packer("s", "s.")
pack_status = _packer("*, " + ", ".join(f"{name}=0.0" if name in _FLAGS else name for name, _, _ in _STATUS_FIELDS),
                      "")
"""The packed :data:`ESTIMATOR_STATUS` of the fields given by keyword (every field but the per-sensor
``*_correction_accepted`` flags, which default to 0): what :meth:`EstimatorStatus.to_vector` gives for the
status of the same fields, without building an :class:`EstimatorStatus`."""


def _to_vector(self) -> np.ndarray:
    """The packed :data:`ESTIMATOR_STATUS` (scalar fields as one entry, tuples entry by entry)."""
    return _pack(self)


def _unpacker():
    """``(cls, entries) -> status``: the constructor call with every field converted from its entries of the list
    ``entries`` (bools ``> 0.5``, ints truncated, floats as they are), written out once from :data:`_STATUS_FIELDS`."""
    def entry(kind, i):
        return f"(v[{i}] > 0.5)" if kind is bool else f"int(v[{i}])" if kind is int else f"v[{i}]"

    args = []
    for name, kind, f in _STATUS_FIELDS:
        start = ESTIMATOR_STATUS.slice(name).start
        args.append(entry(kind, start) if f.size == 1 else
                    "(" + ", ".join(entry(kind, start + k) for k in range(f.size)) + ",)")
    return eval(f"lambda cls, v: cls({', '.join(args)})")  # noqa: S307 - generated from the field table


_unpack = _unpacker()


def _from_vector(cls, vector):
    """The status of a packed :data:`ESTIMATOR_STATUS`."""
    v = np.asarray(vector, dtype=float)
    if v.shape != (ESTIMATOR_STATUS.size,):
        raise ValueError(f"layout {ESTIMATOR_STATUS.name}: expected a vector of {ESTIMATOR_STATUS.size}, got shape "
                         f"{v.shape}")
    return _unpack(cls, v.tolist())


def _accepted_flags(self) -> dict:
    """``{flag: bool}`` of the per-sensor ``*_correction_accepted`` entries."""
    return {flag: getattr(self, flag) for s in AIDING_SENSORS for flag, _ in s.flags}


EstimatorStatus = make_dataclass(
    "EstimatorStatus",
    [(name, kind if f.size == 1 else tuple, field(default=_default(kind, f))) for name, kind, f in _STATUS_FIELDS],
    namespace={"to_vector": _to_vector, "from_vector": classmethod(_from_vector), "accepted_flags": _accepted_flags,
               "__module__": __name__},
    frozen=True, slots=True,
)
EstimatorStatus.__doc__ = """What one tick reports (the reference's ``EstimatorStatus`` plus per-sensor counts).

One attribute per :data:`ESTIMATOR_STATUS` field (vectors as tuples); the
per-sensor fields come from :data:`estimators.records.AIDING_SENSORS`."""


_CONSECUTIVE = tuple(f"{s.name}_consecutive_rejections" for s in AIDING_SENSORS)


def consecutive_rejections(source_consecutive) -> dict:
    """``{<sensor>_consecutive_rejections: count}`` from the per-source counts (table order)."""
    return dict(zip(_CONSECUTIVE, map(int, source_consecutive)))


def correction_flags(report, mode) -> dict:
    """``{flag: True}`` for the status flags an accepted correction in ``mode`` sets (empty when not accepted)."""
    if not report.accepted:
        return {}
    return dict.fromkeys(AIDING_SENSORS[report.source - 1].modes[mode], True)


# --- correction reports --------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class CorrectionReport:
    """The result of one correction attempt: source, outcome code, rows, NIS, test ratio, and why.

    ``gate_limit`` is the NIS the gate allowed (``gate m``; 0 without a gate), ``largest_residual`` the
    largest ``|r_i| / sqrt(S_ii)`` of the innovation (in sigmas) and ``largest_residual_row`` its row: with
    the outcome they say why a sample was rejected (a gate rejection of a GPS fix with 40 sigma in row 0
    is a position jump east in the filter's residual axes).
    """

    source: int
    outcome: int
    dimension: int = 0
    nis: float = 0.0
    test_ratio: float = 0.0
    gate_limit: float = 0.0
    largest_residual: float = 0.0
    largest_residual_row: int = 0

    @property
    def accepted(self) -> bool:
        return self.outcome == Outcome.ACCEPTED

    @property
    def attempted(self) -> bool:
        return self.outcome != Outcome.NOT_ATTEMPTED


NOT_ATTEMPTED = CorrectionReport(Source.NONE, Outcome.NOT_ATTEMPTED)


def correction_report(source, outcome, dimension: int, nis: float, gate: float, largest_residual: float = 0.0,
                      largest_residual_row: int = 0) -> CorrectionReport:
    """The :class:`CorrectionReport` of one attempt of ``dimension`` rows at ``gate`` per dof."""
    return CorrectionReport(int(source), int(outcome), dimension, nis, innovation_test_ratio(nis, dimension, gate),
                            gate * dimension if gate > 0.0 else 0.0, float(largest_residual), int(largest_residual_row))


def report_fields(reports) -> dict:
    """The per-source innovation statistics of the status from the last report of each source (table order)."""
    return dict(last_outcomes=tuple([int(r.outcome) for r in reports]),
                last_normalized_innovation_squared=tuple([float(r.nis) for r in reports]),
                last_gate_limits=tuple([float(r.gate_limit) for r in reports]),
                largest_normalized_residuals=tuple([float(r.largest_residual) for r in reports]),
                largest_residual_rows=tuple([int(r.largest_residual_row) for r in reports]))


def tally_correction(report, consecutive: list, ratios: list, accepted: list, rejected: list) -> None:
    """Book one attempted correction into the per-source counters (lists, updated in place).

    ``consecutive`` and ``ratios`` are indexed by aiding source - 1 (table order);
    ``accepted`` and ``rejected`` by sensor (imu, then the aiding sources).
    """
    i = report.source - 1
    consecutive[i] = 0 if report.accepted else consecutive[i] + 1
    ratios[i] = report.test_ratio
    if report.accepted:
        accepted[report.source] += 1
    else:
        rejected[report.source] += 1


# --- the published estimate -----------------------------------------------------------------------


def navigation_estimate(nominal, angular_velocity_measured, specific_force_measured, gravity_world,
                        timestamp_s: float, valid: bool, sequence: int = 0) -> np.ndarray:
    """The packed :data:`systems.avionics.NAVIGATION_ESTIMATE` of a nominal state (estimation.md §5.15).

    ``omega_b = omega_m - b_g``, ``a_w = R (f_m - b_a) + g_w``, position, velocity and
    attitude from the state, ``timestamp`` the IMU sample's. A non-finite state is
    published as the identity at the origin with ``valid = 0`` (never NaN).
    """
    x = np.asarray(nominal, dtype=float)
    w = np.asarray(angular_velocity_measured, dtype=float) - x[GYRO_BIAS]
    f = np.asarray(specific_force_measured, dtype=float) - x[ACCEL_BIAS]
    if not (nominal_finite(x) and finite(w, f) and float(x[ATTITUDE] @ x[ATTITUDE]) > 1e-12):
        return avionics.navigation_estimate(timestamp_s if abs(timestamp_s) < FINITE_LIMIT else 0.0,
                                            np.zeros(3), np.zeros(3), np.zeros(3), [1.0, 0.0, 0.0, 0.0],
                                            np.zeros(3), valid=False, sequence=sequence)
    R = quaternion.to_matrix(x[ATTITUDE])
    a = R @ f + np.asarray(gravity_world, dtype=float)
    out = np.empty(avionics.NAVIGATION_ESTIMATE.size)  # avionics.navigation_estimate, compiled
    navigation_kernel.record(float(timestamp_s), 1.0 if valid else 0.0, float(sequence), x[POSITION], x[VELOCITY], a,
                             x[ATTITUDE], w, out)
    return out
