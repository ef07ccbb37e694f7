"""The common tick (the filters' fast path, bookkeeping compiled in estimators.common_tick) against the general step.

Two estimators run the same flights in lockstep, one as built and one whose common tick is switched off (every
tick through the general ``_step``, the one definition); after every tick their whole states and their published
outputs must be identical, bit for bit. The flights pass through what sends a tick to the general step and back:
initialisation, GPS outages (stale timers, anchor changes), fresh invalid and non-finite samples, a position jump
(gate rejections, the parts, the reset policy), a non-finite IMU sample (coasting), a reset, the recovery ladder
and a landing (the landed mode detecting, holding the estimate and the prediction keeping the position).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from estimator_flight import flow_records, mission_config, synthetic_flight

from estimators import common_tick, eskf, ukf
from estimators.records import NO_FLOW, NO_GPS, NO_MOCAP, GpsRecord, ImuRecord
from estimators.status import EstimatorStatus, pack_status
from estimators.strapdown import BOOK_DEFAULTS, EstimatorState

ARRAYS = ("nominal", "covariance", "book", "status_vector", "imu_window", "held_angular_velocity",
          "held_specific_force")


def _general_only(estimator):
    """``estimator`` with its common tick switched off (every tick through the general step)."""
    estimator._fast_step = lambda imu, aiding: False
    return estimator


def _flight_ticks(seed: int, ticks: int = 600):
    """``[(reset, imu, gps, flow)]``: a synthetic flight with the events of the module docstring."""
    rng = np.random.default_rng(seed)
    config = mission_config(0.02)
    flight = synthetic_flight(rng, config, 1, ticks, gps_every=1)
    flow = flow_records(rng, flight, 0, every=1)
    out = []
    last_gps = NO_GPS
    for k in range(ticks + 1):
        imu, gps = flight.imu[0][k], flight.gps[0][k]
        fl = flow[k] if k % 3 == 1 else NO_FLOW
        if k % 2 and gps.valid:  # GPS every other tick, held in between
            gps = dataclasses.replace(last_gps, fresh=False) if last_gps.valid else NO_GPS
        elif gps.valid:
            last_gps = gps
        if 80 <= k < 130:  # outage: the timers go stale, the anchor returns
            gps = NO_GPS
        if k in (140, 141):  # fresh but flagged invalid
            gps = dataclasses.replace(gps, valid=False, fresh=True)
        if k == 150:  # valid and fresh but not finite
            gps = dataclasses.replace(gps, fresh=True, position_world=np.array([np.nan, 0.0, 0.0]))
        if 200 <= k < 260 and gps.valid:  # a position jump: gate rejections of the joint fix and its position
            gps = dataclasses.replace(gps, position_world=gps.position_world + np.array([40.0, 0.0, 0.0]))
        if 300 <= k < 380:  # a long outage of every source: the ladder inflates, then aiding is divergent
            gps, fl = NO_GPS, NO_FLOW
        if k == 400:
            imu = dataclasses.replace(imu, angular_velocity_body=np.array([np.nan, 0.0, 0.0]))
        out.append((k == 450, imu, gps, fl))
    return config, out


def _landing_ticks(ticks: int = 240):
    """A vehicle resting on the terrain: quiet IMU, a GPS fix at rest, then a GPS outage (the mode holds)."""
    rng = np.random.default_rng(7)
    config = mission_config(0.02, initial_position_world_m=(0.0, 0.0, 0.1), initial_velocity_world_m_s=(0.0, 0.0, 0.0))
    g = -np.asarray(config.gravity_world_m_s2)
    out = []
    for k in range(ticks):
        t = 0.02 * k
        imu = ImuRecord(t, True, True, angular_velocity_body=1e-4 * rng.standard_normal(3),
                        specific_force_body=g + 1e-3 * rng.standard_normal(3))
        gps = NO_GPS
        if k % 5 == 0 and k < 120:
            gps = GpsRecord(t, True, True, True, True, position_world=[0.0, 0.0, 0.1] + 0.01 * rng.standard_normal(3),
                            velocity_world=0.01 * rng.standard_normal(3), position_covariance_world=1e-4 * np.eye(3),
                            velocity_covariance_world=1e-4 * np.eye(3))
        out.append((False, imu, gps, NO_FLOW))
    return config, out


def _lockstep(cls, config, ticks) -> int:
    """Run ``ticks`` through a built and a general-only ``cls``, checking that their states and outputs stay equal;
    returns the ticks the built one took through its common tick."""
    fast, general = cls(config), _general_only(cls(config))
    common = fast._fast_step
    taken = []

    def counted(imu, aiding):
        out = common(imu, aiding)
        taken.append(out is not False)
        return out

    fast._fast_step = counted
    for k, (reset, imu, gps, flow) in enumerate(ticks):
        e1, s1 = fast.tick_packed(reset, imu, (NO_MOCAP, gps, flow))
        e2, s2 = general.tick_packed(reset, imu, (NO_MOCAP, gps, flow))
        a, b = fast.snapshot(), general.snapshot()
        for name in ARRAYS:
            assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), (k, name)
        assert a.last_reports == b.last_reports, k
        assert np.array_equal(e1, e2) and np.array_equal(s1, s2), k
        assert fast.status == general.status, k
    return sum(taken)


@pytest.mark.parametrize("cls", [eskf.EskfEstimator, ukf.UkfEstimator])
def test_common_tick_matches_the_general_step_through_a_flight_with_faults(cls):
    config, ticks = _flight_ticks(3)
    taken = _lockstep(cls, config, ticks)
    assert 0.6 * len(ticks) < taken < len(ticks) - 30  # both paths ran, the common one on most ticks


@pytest.mark.parametrize("cls", [eskf.EskfEstimator, ukf.UkfEstimator])
def test_common_tick_matches_the_general_step_through_a_landing(cls):
    config, ticks = _landing_ticks()
    fast = cls(config)
    taken = _lockstep(cls, config, ticks)
    for reset, imu, gps, flow in ticks:
        fast.tick_packed(reset, imu, (NO_MOCAP, gps, flow))
    s = fast.snapshot()
    assert s.stationary and s.holding and s.ground_hold_ticks > 20  # the landed mode detected, then held
    assert taken > 0.9 * len(ticks)


def test_book_reads_back_every_field_by_name():
    rng = np.random.default_rng(1)
    values = {}
    for name, kind, size in common_tick.BOOK_FIELDS:
        draw = (lambda: bool(rng.integers(2))) if kind is bool else \
            (lambda: int(rng.integers(1000))) if kind is int else (lambda: float(rng.standard_normal()))
        values[name] = draw() if size == 1 else tuple(draw() for _ in range(size))
    values["landed_reference"] = (1.5, -2.0, 9.75)
    values["time_s"] = math.nan
    state = EstimatorState.make(np.zeros(16), np.eye(15), **values)
    for name, value in values.items():
        got = getattr(state, name)
        assert got == value or (name == "time_s" and math.isnan(got)), name
        assert type(got) is type(value), name
    changed = state.with_fields(landed_reference=(), gate_runs=(4, 0, 1), covariance=2.0 * np.eye(15))
    assert changed.landed_reference == () and changed.gate_runs == (4, 0, 1) and changed.covariance[0, 0] == 2.0
    assert changed.reset_counts == state.reset_counts and changed.nominal is state.nominal
    assert EstimatorState(np.zeros(16), np.eye(15)).stale_s == BOOK_DEFAULTS["stale_s"]


def test_unknown_state_fields_are_refused_by_name():
    state = EstimatorState.make(np.zeros(16), np.eye(15))
    with pytest.raises(ValueError, match="gate_run"):
        state.with_fields(gate_run=(1, 0, 0))
    with pytest.raises(ValueError, match="tick"):
        EstimatorState.make(np.zeros(16), np.eye(15), tick=3)


def test_pack_status_packs_what_the_status_record_packs():
    rng = np.random.default_rng(2)
    for _ in range(20):
        values = {}
        for f in dataclasses.fields(EstimatorStatus):
            default = f.default
            draw = (lambda: bool(rng.integers(2))) if isinstance(default, bool) else \
                (lambda: float(rng.standard_normal())) if isinstance(default, float) else \
                (lambda: int(rng.integers(100))) if isinstance(default, int) else None
            if draw is None:  # a tuple field: its entries' kind
                kind = type(default[0])
                draw = (lambda: float(rng.standard_normal())) if kind is float else (lambda: int(rng.integers(100)))
                values[f.name] = tuple(draw() for _ in default)
            else:
                values[f.name] = draw()
        status = EstimatorStatus(**values)
        packed = pack_status(**values)
        assert np.array_equal(packed, status.to_vector())
        assert EstimatorStatus.from_vector(packed) == status
