"""Fixed-lag latency compensation (estimation.md §11.1): the acceptance tests (a)-(e), the 100 ms delayed-GPS
comparison (replay vs undelayed vs fused late), and the same wrapper over the UKF."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from estimator_flight import delayed, flow_records, held, mission_config, synthetic_flight

from estimators import eskf, ukf
from estimators.fixed_lag import FIXED_LAG_STATUS, FixedLagEstimator
from estimators.records import NO_FLOW, NO_GPS, NO_MOCAP, Source
from systems import avionics

T = 0.02
TICKS = 500  # 10 s


@pytest.fixture(scope="module")
def flight():
    cfg = mission_config(T, initial_velocity_world_m_s=(2.0, 0.0, 0.0), initial_position_world_m=(0.0, 0.0, 2.0))
    return synthetic_flight(np.random.default_rng(5), cfg, 1, TICKS, gps_every=5, gps_position_m2=0.01,
                            gps_velocity_m2_s2=0.0025, acceleration_scale=3.0)


@pytest.fixture(scope="module")
def flows(flight):
    return flow_records(np.random.default_rng(6), flight, 0, every=1)


def run(backend, flight, gps, flow=None, ticks=TICKS, reset_at=None):
    flow = [NO_FLOW] * (ticks + 1) if flow is None else flow
    out = []
    for k in range(ticks + 1):
        est, status = backend.tick(k == reset_at, flight.imu[0][k], gps=gps[k], optical_flow=flow[k])
        out.append((est, status))
    return out


def position_errors(outputs, flight):
    return np.array([np.linalg.norm(avionics.NAVIGATION_ESTIMATE.unpack(e).position_world - flight.truth[0, k, 0:3])
                     for k, (e, _) in enumerate(outputs)])


def test_horizon_must_cover_the_delay():
    with pytest.raises(ValueError, match="fusion_horizon_s"):
        FixedLagEstimator(eskf.EskfEstimator(mission_config(0.02)), fusion_horizon_s=0.15)
    with pytest.raises(ValueError, match="backend"):
        FixedLagEstimator(object())
    w = FixedLagEstimator(eskf.EskfEstimator(mission_config(0.01)))
    assert w.window_ticks == 20


def test_a_zero_latency_equals_the_bare_backend(flight, flows):
    gps = held(flight.gps[0], NO_GPS)
    bare = run(eskf.EskfEstimator(flight.config), flight, gps, flows)
    wrapped = FixedLagEstimator(eskf.EskfEstimator(flight.config))
    out = run(wrapped, flight, gps, flows)
    for (e1, s1), (e2, s2) in zip(bare, out):
        assert np.max(np.abs(e1 - e2)) <= 1e-12
        assert s1 == s2
    assert wrapped.fixed_lag_status.replayed_ticks == 0
    assert wrapped.fixed_lag_status.buffered_tick_count == wrapped.window_ticks + 1


@pytest.mark.parametrize("backend", [eskf.EskfEstimator, ukf.UkfEstimator])
def test_b_constant_latency_final_entries_equal_fusion_at_capture(flight, flows, backend):
    ticks = TICKS if backend is eskf.EskfEstimator else 120
    gps_live, flow_live = held(flight.gps[0], NO_GPS), held(flows, NO_FLOW)
    bare = run(backend(flight.config), flight, gps_live, flow_live, ticks)
    finals = {}
    w = FixedLagEstimator(backend(flight.config), on_final=lambda k, e, s: finals.__setitem__(k, (e, s)))
    out = run(w, flight, delayed(flight.gps[0], 5, NO_GPS), delayed(flows, 2, NO_FLOW), ticks)
    assert len(finals) == ticks + 1 - (w.window_ticks + 1)
    for k, (e, s) in finals.items():
        assert np.max(np.abs(e - bare[k][0])) <= 1e-9
        assert s.correction_source == bare[k][1].correction_source
        assert s.normalized_innovation_squared == pytest.approx(bare[k][1].normalized_innovation_squared, abs=1e-9)
    st = w.fixed_lag_status
    assert st.replayed_ticks == 5 and st.aiding_refused_late_count == 0 and st.worst_aiding_residual_age_s < T
    assert FIXED_LAG_STATUS.unpack(st.to_vector()).replayed_ticks == 5
    # the published estimate is the backend's own state at now: finite, valid, and lagging only by the last 100 ms
    assert avionics.NAVIGATION_ESTIMATE.unpack(out[-1][0]).valid == 1.0


def test_delayed_gps_with_replay_is_close_to_undelayed_and_far_better_than_late(flight):
    undelayed = run(eskf.EskfEstimator(flight.config), flight, held(flight.gps[0], NO_GPS))
    late_gps = delayed(flight.gps[0], 5, NO_GPS)  # 100 ms
    replayed = run(FixedLagEstimator(eskf.EskfEstimator(flight.config)), flight, late_gps)
    late = run(eskf.EskfEstimator(flight.config), flight, late_gps)
    rms = {}
    for name, out in (("undelayed", undelayed), ("replayed", replayed), ("late", late)):
        e = position_errors(out, flight)[100:]
        rms[name] = float(np.sqrt(np.mean(e**2)))
    assert rms["replayed"] < 1.15 * rms["undelayed"]
    assert rms["late"] > 5.0 * rms["replayed"]
    d = [np.linalg.norm(avionics.NAVIGATION_ESTIMATE.unpack(a[0]).position_world
                        - avionics.NAVIGATION_ESTIMATE.unpack(b[0]).position_world)
         for a, b in zip(undelayed[100:], replayed[100:])]
    assert max(d) < 0.05


def test_c_a_record_older_than_the_window_is_refused_and_changes_nothing(flight):
    gps = held(flight.gps[0], NO_GPS)
    ticks = 60
    ref = FixedLagEstimator(eskf.EskfEstimator(flight.config))
    out_ref = run(ref, flight, gps, ticks=ticks)
    w = FixedLagEstimator(eskf.EskfEstimator(flight.config))
    stale = dataclasses.replace(flight.gps[0][5], position_world=flight.gps[0][5].position_world + 3.0)
    assert stale.timestamp_s == pytest.approx(5 * T)
    out = []
    for k in range(ticks + 1):
        mocap = NO_MOCAP
        g = gps[k]
        if k == 41:  # captured at tick 5, delivered 36 ticks later (window 10), between two fixes
            assert not gps[k].fresh
            g = stale
        est, s = w.tick(False, flight.imu[0][k], mocap=mocap, gps=g)
        out.append((est, s))
        if k == 41:
            assert w.fixed_lag_status.aiding_refused == 1 and w.fixed_lag_status.aiding_refused_late_count == 1
    for (e1, s1), (e2, s2) in zip(out_ref, out):
        assert np.array_equal(e1, e2) and s1 == s2
    assert w.fixed_lag_status.aiding_refused_late_count == 1


def test_d_out_of_order_delivery_gives_the_same_final_entries(flight):
    ticks = 80
    recs = flight.gps[0]
    a, b = recs[20], recs[25]  # captured at ticks 20 and 25

    def stream(first, second):
        s = [NO_GPS] * (ticks + 1)
        s[27], s[28] = first, second
        return s

    results = []
    for order in ((a, b), (b, a)):
        finals = {}
        w = FixedLagEstimator(eskf.EskfEstimator(flight.config), on_final=lambda k, e, s: finals.__setitem__(k, e))
        run(w, flight, stream(*order), ticks=ticks)
        results.append(finals)
    assert results[0].keys() == results[1].keys() and len(results[0]) > 50
    for k in results[0]:
        assert np.max(np.abs(results[0][k] - results[1][k])) <= 1e-12


def test_two_records_for_one_slot_keep_the_later_capture(flight):
    w = FixedLagEstimator(eskf.EskfEstimator(flight.config))
    run(w, flight, [NO_GPS] * 11, ticks=10)
    early = dataclasses.replace(flight.gps[0][10], timestamp_s=8 * T - 0.005)
    later = dataclasses.replace(flight.gps[0][10], timestamp_s=8 * T - 0.001)
    w.tick(False, flight.imu[0][11], gps=later)
    w.tick(False, flight.imu[0][12], gps=early)
    st = w.fixed_lag_status
    assert st.aiding_refused == 1 and st.aiding_refused_late_count == 0 and st.replayed_ticks == 0


def test_future_records_wait_for_their_tick(flight):
    w = FixedLagEstimator(eskf.EskfEstimator(flight.config))
    run(w, flight, [NO_GPS] * 6, ticks=5)
    future = dataclasses.replace(flight.gps[0][10], timestamp_s=8 * T)
    _, s = w.tick(False, flight.imu[0][6], gps=future)
    assert w.fixed_lag_status.pending_count == 1 and s.correction_source == 0
    _, s = w.tick(False, flight.imu[0][7], gps=dataclasses.replace(future, fresh=False))
    assert s.correction_source == 0
    _, s = w.tick(False, flight.imu[0][8], gps=dataclasses.replace(future, fresh=False))
    assert s.correction_source == Source.GPS and w.fixed_lag_status.pending_count == 0
    assert w.fixed_lag_status.worst_aiding_residual_age_s == pytest.approx(0.0, abs=1e-12)


def test_e_reset_empties_the_ring_and_no_replay_crosses_it(flight):
    gps = held(flight.gps[0], NO_GPS)
    w = FixedLagEstimator(eskf.EskfEstimator(flight.config))
    run(w, flight, gps, ticks=30)
    est, s = w.tick(True, flight.imu[0][31], gps=gps[31])
    assert w.fixed_lag_status.buffered_tick_count == 1 and not s.prediction_accepted
    snap = w.snapshot()
    # a record captured before the reset (tick 30) arrives afterwards: refused, never replayed across the reset
    pre = dataclasses.replace(flight.gps[0][30], position_world=flight.gps[0][30].position_world + 1.0)
    _, s = w.tick(False, flight.imu[0][32], gps=pre)
    assert w.fixed_lag_status.aiding_refused_late_count == 1 and w.fixed_lag_status.replayed_ticks == 0
    w.restore(snap)
    _, s2 = w.tick(False, flight.imu[0][32], gps=dataclasses.replace(gps[32], fresh=False))
    assert s == s2


def test_wrapper_snapshot_restore_and_outputs(flight):
    gps = held(flight.gps[0], NO_GPS)
    w = FixedLagEstimator(eskf.EskfEstimator(flight.config))
    run(w, flight, gps, ticks=20)
    snap = w.snapshot()
    e1, s1 = w.tick(False, flight.imu[0][21], gps=gps[21])
    w.restore(snap)
    e2, s2 = w.tick(False, flight.imu[0][21], gps=gps[21])
    assert np.array_equal(e1, e2) and s1 == s2 and w.status == s2
    assert w.navigation_covariance_local().shape == (6, 6) and w.initialized
    assert w.gyroscope_bias().shape == (3,) and w.accelerometer_bias().shape == (3,)
    with pytest.raises(ValueError, match="snapshot"):
        w.restore(object())
