"""Fixed-lag latency compensation: correct a delayed measurement at its capture time, replay to the present.

The wrapper of estimation.md §11.1 (snapshot and replay). It serves any backend
that keeps the :class:`FixedLagBackend` contract, the ESKF and the UKF alike,
and never reads the backend's state, covariance, biases or tangent ordering:

* ``sample_period_s`` ``T``;
* ``snapshot()`` -> an opaque value holding *all* persistent backend state, and
  ``restore(snapshot)``;
* ``step(reset, imu, **aiding)`` -> status: exactly one backend tick
  (one prediction, at most one correction; the aiding records are keywords named
  after :data:`estimators.records.AIDING_SENSORS`); ``estimate()`` publishes the
  current state. (``tick`` = ``step`` then ``estimate``.)

The IMU is undelayed; aiding records arrive late and carry their capture time
``timestamp_s``. A ring holds the last ``N = round(D / T)`` ticks (window
``D = fusion_horizon_s``, 0.2 s by default): the backend snapshot before each
tick, its IMU record, one slot per aiding source, the status it produced. A new
record goes to tick ``k = ceil(t_m / T - 1e-9)``, the first tick at or after its
capture (a future one waits; one older than the window is refused and
counted; of two records for one slot the later capture wins). When a past
tick received a record, the backend is restored to that tick's snapshot and
ticks ``k0 .. n`` are replayed with their stored IMU and slots. Presentation to
the backend: an attached record is ``fresh``; an empty slot presents the
source's most recent earlier record as held (``fresh = False``), or an invalid
record if the source never delivered. A ``reset`` clears the ring: no replay
crosses it. An entry leaving the ring is *final* (a record can be re-fused by
later replays until then): ``on_final(k, estimate, status)`` receives it.

The clock
---------
Capture times are read on the **IMU's clock**: wrapper tick ``n`` is at the
timestamp of the IMU sample it presents (its predecessor's plus ``T`` when that
sample is invalid or unstamped), which is the validity time of the backend's
state after the tick. A record goes to the first tick at or after its capture
(``t_n >= t_m - 1e-9``); with IMU stamps ``k T`` that is ``k = ceil(t_m / T)``.
A record stamped later than the present tick by more than
``horizon_jitter_margin_s`` is on another clock (or broken): it is refused and
counted (``aiding_refused_clock_count``), never queued. An aiding source on a
clock offset by a known constant is re-based with ``clock_offset_s``
(``t_imu = t_aiding + clock_offset_s``) before anything else.
Cost: at most ``N + 1`` backend ticks per wrapper tick.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable, Protocol, runtime_checkable

import numpy as np

from geometry import checks
from systems.layouts import Field, VectorLayout

from .error_state import FINITE_LIMIT
from .records import AIDING, NO_AIDING, ImuRecord, aiding_records, with_fresh

SOURCES = AIDING
_NONE = (None,) * len(AIDING)
TIMESTAMP_NOVELTY_S = 1e-9
"""A record is new when it is valid and fresh, or its timestamp exceeds the last one seen by this much."""


@runtime_checkable
class FixedLagBackend(Protocol):
    """What the wrapper may use of a backend (estimators.strapdown.StrapdownEstimator satisfies it)."""

    sample_period_s: float

    def snapshot(self): ...

    def restore(self, snapshot) -> None: ...

    def step(self, reset, imu, **aiding): ...

    def estimate(self) -> np.ndarray: ...


FIXED_LAG_STATUS = VectorLayout("fixed_lag_status", [
    Field("replayed_ticks", 1, "1", "backend ticks replayed this tick before the present one (n - k0)"),
    Field("aiding_refused", 1, "1", "aiding records refused this tick (too old, non-finite time, or superseded)"),
    Field("aiding_refused_late_count", 1, "1", "records refused as older than the window, cumulative"),
    Field("worst_aiding_residual_age_s", 1, "s", "max(t_k - t_m) over the records attached this tick, in [0, T)"),
    Field("buffered_tick_count", 1, "1", "ticks held in the ring"),
    Field("pending_count", 1, "1", "records stamped in the future, waiting for their tick"),
    Field("aiding_refused_clock_count", 1, "1",
          "records refused as stamped beyond the jitter margin ahead of the IMU clock, cumulative"),
])


@dataclass(frozen=True, slots=True)
class FixedLagStatus:
    replayed_ticks: int = 0
    aiding_refused: int = 0
    aiding_refused_late_count: int = 0
    worst_aiding_residual_age_s: float = 0.0
    buffered_tick_count: int = 0
    pending_count: int = 0
    aiding_refused_clock_count: int = 0

    def to_vector(self) -> np.ndarray:
        return np.array([float(getattr(self, f.name)) for f in dataclasses.fields(self)])


@dataclass(frozen=True, slots=True)
class _Slot:
    """An attached record, ready in both presentations."""

    fresh: object
    held: object

    @property
    def timestamp_s(self) -> float:
        return self.fresh.timestamp_s


def _slot(record) -> _Slot:
    return _Slot(with_fresh(record, True), with_fresh(record, False))


@dataclass(frozen=True, slots=True)
class _Entry:
    k: int
    before: object  # backend snapshot before tick k
    imu: ImuRecord
    slots: tuple  # one per aiding source (table order): _Slot or None
    status: object = None
    after: object = None  # backend snapshot after tick k
    reset: bool = False
    time_s: float = 0.0  # the tick's time on the IMU clock


@dataclass(frozen=True, slots=True)
class _WrapperState:
    n: int = 0
    ring: tuple = ()
    pending: tuple = ()  # (k, source index, _Slot)
    last_seen: tuple = (-math.inf,) * len(AIDING)
    held_evicted: tuple = _NONE
    floor: int = 0
    refused_late: int = 0
    refused_clock: int = 0
    time_s: float = math.nan  # the last tick's time on the IMU clock
    status: FixedLagStatus = FixedLagStatus()
    backend: object = None

    def __deepcopy__(self, memo):
        return self

    def __copy__(self):
        return self


class FixedLagEstimator:
    """A backend wrapped in a fixed-lag replay window (itself a :class:`FixedLagBackend`).

    Capture times are on the IMU's clock (module docstring; ``clock_offset_s`` re-bases an aiding clock
    with a known offset). ``fusion_horizon_s`` ``D`` must cover the largest aiding delay plus a jitter
    margin plus one tick: ``D >= maximum_source_delay_s + horizon_jitter_margin_s + T``
    (defaults 0.2 >= 0.11 + 0.05 + T).
    """

    def __init__(self, backend: FixedLagBackend, fusion_horizon_s: float = 0.2, maximum_source_delay_s: float = 0.11,
                 horizon_jitter_margin_s: float = 0.05,
                 on_final: Callable[[int, np.ndarray, object], None] | None = None, clock_offset_s: float = 0.0):
        if not isinstance(backend, FixedLagBackend):
            raise ValueError(f"backend must provide sample_period_s, snapshot, restore, step and estimate, got {backend!r}")
        T = checks.positive("backend.sample_period_s", backend.sample_period_s, "s")
        D = checks.positive("fusion_horizon_s", fusion_horizon_s, "s")
        delay = checks.nonnegative("maximum_source_delay_s", maximum_source_delay_s, "s")
        margin = checks.nonnegative("horizon_jitter_margin_s", horizon_jitter_margin_s, "s")
        if D < delay + margin + T - 1e-12:
            raise ValueError(
                f"fusion_horizon_s must be >= maximum_source_delay_s + horizon_jitter_margin_s + sample period "
                f"= {delay} + {margin} + {T} s, got {D}"
            )
        self.backend = backend
        self.sample_period_s = T
        self.fusion_horizon_s = D
        self.maximum_source_delay_s = delay
        self.horizon_jitter_margin_s = margin
        self.window_ticks = int(round(D / T))
        self.on_final = on_final
        self.clock_offset_s = checks.real("clock_offset_s", clock_offset_s, "s")
        self._state = _WrapperState(backend=backend.snapshot())

    # -- backend contract --

    def snapshot(self) -> _WrapperState:
        return self._state

    def restore(self, snapshot: _WrapperState) -> None:
        if not isinstance(snapshot, _WrapperState):
            raise ValueError(f"snapshot must come from FixedLagEstimator.snapshot(), got {type(snapshot).__name__}")
        self._state = snapshot
        self.backend.restore(snapshot.backend)

    def estimate(self) -> np.ndarray:
        """The backend's estimate at the present tick (its covariance describes it)."""
        self.backend.restore(self._state.backend)
        return self.backend.estimate()

    def tick(self, reset, imu, **aiding):
        status = self.step(reset, imu, **aiding)
        return self.estimate(), status

    def tick_packed(self, reset, imu, aiding: tuple):
        """:meth:`tick` with the aiding records in table order; ``(estimate, status)`` both packed (the backend's
        :meth:`~estimators.strapdown.StrapdownEstimator.tick_packed`)."""
        status = self.step(reset, imu, **dict(zip(AIDING, aiding)))
        return self.estimate(), status.to_vector()

    @property
    def status(self):
        """The backend status of the present tick."""
        ring = self._state.ring
        return ring[-1].status if ring else None

    @property
    def fixed_lag_status(self) -> FixedLagStatus:
        return self._state.status

    def _present(self):
        self.backend.restore(self._state.backend)
        return self.backend

    @property
    def config(self):
        return self.backend.config

    @property
    def initialized(self) -> bool:
        return self._present().initialized

    def navigation_covariance_local(self) -> np.ndarray:
        """The backend's position/velocity covariance at the present tick."""
        return self._present().navigation_covariance_local()

    def gyroscope_bias(self) -> np.ndarray:
        return self._present().gyroscope_bias()

    def accelerometer_bias(self) -> np.ndarray:
        return self._present().accelerometer_bias()

    def imu_bias_estimate(self) -> np.ndarray:
        return self._present().imu_bias_estimate()

    # -- the wrapper tick --

    def _is_new(self, record, last_seen: float) -> bool:
        if not record.valid:
            return False
        return record.fresh or record.timestamp_s > last_seen + TIMESTAMP_NOVELTY_S

    def _emit(self, entry: _Entry, current) -> None:
        if self.on_final is None or entry.after is None:
            return
        self.backend.restore(entry.after)
        self.on_final(entry.k, self.backend.estimate(), entry.status)
        self.backend.restore(current)

    def _tick_time(self, imu, previous: float) -> float:
        """The tick's time on the IMU clock: the sample's stamp, or the previous tick's plus ``T``."""
        t = imu.timestamp_s
        if imu.valid and abs(t) < FINITE_LIMIT and (not math.isfinite(previous) or t > previous):
            return t
        return (previous if math.isfinite(previous) else 0.0) + self.sample_period_s

    def _tick_of(self, ring, t_m: float) -> int:
        """The first tick at or after capture time ``t_m`` (ticks before the ring spaced by ``T``)."""
        first = ring[0]
        d = (first.time_s - t_m) / self.sample_period_s
        if d > 1e-9:
            return first.k - math.floor(d + 1e-9)
        return next(e.k for e in ring if e.time_s >= t_m - 1e-9)

    def _rebased(self, record):
        if self.clock_offset_s == 0.0:
            return record
        return dataclasses.replace(record, timestamp_s=record.timestamp_s + self.clock_offset_s)

    def _backend_step(self, reset: bool, imu, records) -> object:
        return self.backend.step(reset, imu, **dict(zip(AIDING, records)))

    def step(self, reset, imu, **aiding):
        st = self._state
        b = self.backend
        T = self.sample_period_s
        N = self.window_ticks
        n = st.n
        live = tuple(self._rebased(r) for r in aiding_records(aiding))
        last_seen = list(st.last_seen)
        b.restore(st.backend)
        now = self._tick_time(imu, st.time_s)

        if reset:
            for e in st.ring:
                self._emit(e, st.backend)
            before = b.snapshot()
            status = self._backend_step(True, imu, live)
            slots = []
            for i, rec in enumerate(live):
                new = self._is_new(rec, last_seen[i])
                if new and abs(rec.timestamp_s) < FINITE_LIMIT:
                    last_seen[i] = max(last_seen[i], rec.timestamp_s)
                slots.append(_slot(rec) if new else None)
            entry = _Entry(n, before, imu, tuple(slots), status, b.snapshot(), reset=True, time_s=now)
            pending = tuple(p for p in st.pending if p[0] > n)
            self._state = _WrapperState(
                n=n + 1, ring=(entry,), pending=pending, last_seen=tuple(last_seen), held_evicted=_NONE,
                floor=n + 1, refused_late=st.refused_late, refused_clock=st.refused_clock, time_s=now,
                status=FixedLagStatus(0, 0, st.refused_late, 0.0, 1, len(pending), st.refused_clock),
                backend=b.snapshot(),
            )
            return status

        # 2. append entry n, evict entries older than the window, attach records due now
        ring = list(st.ring)
        ring.append(_Entry(n, st.backend, imu, _NONE, time_s=now))
        held_evicted = list(st.held_evicted)
        while ring[0].k < n - N:
            e = ring.pop(0)
            self._emit(e, st.backend)
            for i, s in enumerate(e.slots):
                if s is not None:
                    held_evicted[i] = s
        base = ring[0].k
        lowest = max(n - N, st.floor)
        refused = 0
        refused_late = st.refused_late
        refused_clock = st.refused_clock
        worst_age = 0.0
        k_min = None
        pending = []

        def attach(k: int, i: int, slot: _Slot) -> bool:
            nonlocal refused, worst_age
            e = ring[k - base]
            old = e.slots[i]
            if old is not None:
                refused += 1  # one of the two is dropped
                if not slot.timestamp_s > old.timestamp_s:
                    return False
            slots = list(e.slots)
            slots[i] = slot
            ring[k - base] = dataclasses.replace(e, slots=tuple(slots))
            worst_age = max(worst_age, ring[k - base].time_s - slot.timestamp_s)
            return True

        for k, i, slot in st.pending:
            if k == n:
                attach(k, i, slot)
            else:
                pending.append((k, i, slot))
        # 3. new live records
        for i, rec in enumerate(live):
            if not self._is_new(rec, last_seen[i]):
                continue
            t_m = rec.timestamp_s
            if not abs(t_m) < FINITE_LIMIT:
                refused += 1
                continue
            if t_m > now + self.horizon_jitter_margin_s + 1e-9:
                refused += 1  # another clock: never queued
                refused_clock += 1
                continue
            last_seen[i] = max(last_seen[i], t_m)
            if t_m > now + 1e-9:
                pending.append((n + math.ceil((t_m - now) / T - 1e-9), i, _slot(rec)))
                continue
            k = self._tick_of(ring, t_m)
            if k < lowest:
                refused += 1
                refused_late += 1
                continue
            if attach(k, i, _slot(rec)) and k < n:
                k_min = k if k_min is None else min(k_min, k)
        # 4. replay from k0
        k0 = n if k_min is None else k_min
        held = []
        for i in range(len(AIDING)):
            h = held_evicted[i]
            for e in ring[: k0 - base]:
                if e.slots[i] is not None:
                    h = e.slots[i]
            held.append(h)
        b.restore(ring[k0 - base].before)
        status = None
        for k in range(k0, n + 1):
            j = k - base
            e = ring[j]
            before = e.before if k == k0 else b.snapshot()
            presented = []
            for i in range(len(AIDING)):
                s = e.slots[i]
                if s is not None:
                    presented.append(s.fresh)
                    held[i] = s
                else:
                    presented.append(held[i].held if held[i] is not None else NO_AIDING[i])
            status = self._backend_step(False, e.imu, presented)
            ring[j] = _Entry(k, before, e.imu, e.slots, status, b.snapshot(), e.reset, e.time_s)
        self._state = _WrapperState(
            n=n + 1, ring=tuple(ring), pending=tuple(pending), last_seen=tuple(last_seen),
            held_evicted=tuple(held_evicted), floor=st.floor, refused_late=refused_late,
            refused_clock=refused_clock, time_s=now,
            status=FixedLagStatus(n - k0, refused, refused_late, worst_age, len(ring), len(pending), refused_clock),
            backend=b.snapshot(),
        )
        return status
