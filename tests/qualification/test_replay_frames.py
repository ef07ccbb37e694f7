"""The frame conversions and batch attitude helpers of the replay against the per-sample geometry layer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from geometry import euler, quaternion, so3
from qualification.replay import frames

NED_TO_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
FLU_TO_FRD = np.diag([1.0, -1.0, -1.0])


def _random_quaternions(n, seed=1):
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_attitude_conversion_equals_the_matrix_change_of_axes():
    q_ned = _random_quaternions(50)
    q_enu = frames.ned_frd_to_enu_flu(q_ned)
    for a, b in zip(q_ned, q_enu):
        expected = NED_TO_ENU @ quaternion.to_matrix(a) @ FLU_TO_FRD
        assert np.allclose(quaternion.to_matrix(b), expected, atol=1e-12)
        assert b[0] >= 0.0


def test_vectors_change_axes_as_the_matrices_say():
    v = np.random.default_rng(2).normal(size=(20, 3))
    assert np.allclose(frames.ned_to_enu(v), v @ NED_TO_ENU.T)
    assert np.allclose(frames.frd_to_flu(v), v @ FLU_TO_FRD.T)


def test_level_px4_vehicle_heading_east_at_rest():
    # PX4 at rest, level, nose East: yaw_ned = +90 deg, accelerometer (0, 0, -g) FRD
    q_ned = np.array([[math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]])
    rpy = frames.euler_b321(frames.ned_frd_to_enu_flu(q_ned))[0]
    assert np.allclose(rpy, [0.0, 0.0, 0.0], atol=1e-12)  # ENU yaw is measured from East
    assert np.allclose(frames.frd_to_flu([0.0, 0.0, -9.8]), [0.0, 0.0, 9.8])
    assert np.allclose(frames.ned_to_enu([1.0, 2.0, -3.0]), [2.0, 1.0, 3.0])  # north 1, east 2, up 3


def test_euler_b321_matches_geometry_euler():
    q = _random_quaternions(40, seed=3)
    batch = frames.euler_b321(q)
    for a, rpy in zip(q, batch):
        yaw, pitch, roll = euler.from_matrix(quaternion.to_matrix(a), "B321")
        assert np.allclose(rpy, [roll, pitch, yaw], atol=1e-10)


def test_angle_between_is_the_norm_of_the_relative_rotation_vector():
    a, b = _random_quaternions(30, seed=4), _random_quaternions(30, seed=5)
    angles = frames.angle_between(a, b)
    for qa, qb, ang in zip(a, b, angles):
        R = quaternion.to_matrix(qa).T @ quaternion.to_matrix(qb)
        assert ang == pytest.approx(np.linalg.norm(so3.log(R)), abs=1e-10)
    assert frames.angle_between(a, -a) == pytest.approx(np.zeros(30), abs=1e-7)  # q and -q: one attitude


def test_interpolation_halves_a_rotation_and_refuses_to_extrapolate():
    theta = 0.8
    q = np.array([[1.0, 0.0, 0.0, 0.0], [-math.cos(theta / 2), 0.0, 0.0, -math.sin(theta / 2)]])  # sign flipped
    out = frames.interpolate_attitude([0.0, 1.0], q, [0.5, 1.0, 1.5])
    assert frames.angle_between(out[:1], frames.yaw_quaternion(theta / 2)[None])[0] == pytest.approx(0.0, abs=1e-12)
    assert frames.angle_between(out[1:2], q[1:2])[0] == pytest.approx(0.0, abs=1e-7)
    assert np.all(np.isnan(out[2]))


def test_the_progress_bar_reaches_100_percent_and_ends_its_line():
    import io

    from qualification.replay.progress import Progress

    stream = io.StringIO()
    bar = Progress("eskf", 200, stream=stream)
    for k in range(1, 201):
        bar.update(k, k * 0.004)
    bar.close()
    text = stream.getvalue()
    assert text.startswith("\reskf [") and text.endswith("\n")
    assert " 100%" in text.split("\r")[-1] and "0.8 s of log" in text.split("\r")[-1]
    silent = io.StringIO()
    quiet = Progress("eskf", 200, enabled=False, stream=silent)
    quiet.update(200, 0.8)
    quiet.close()
    assert silent.getvalue() == ""
