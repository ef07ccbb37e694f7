"""The RDD2 controller's law as generated C: compiled with the system compiler, against the Python law to 1e-12.

Truth: the generic Python law (``log_linear_law``, the rate loop's ``moment``, the allocation's
``commands``) ticked in the cascade's order on recorded inputs (a flown take-off) and on
random states that reach the branches a hover does not (large errors and the force limit,
quaternions with w < 0, every case of Shepperd's method).
"""

from __future__ import annotations

import ctypes
import dataclasses
import shutil
import subprocess

import numpy as np
import pytest

from controllers.multirotor.log_linear import LOG_LINEAR_STATUS, log_linear_law, status_list
from diagrams import flight
from qualification.export import c_law
from vehicles import missions

from export_io import record_io

COMPILER = shutil.which("cc") or shutil.which("gcc")


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    if COMPILER is None:
        pytest.skip("no C compiler (cc or gcc) on PATH: the generated C cannot be compiled here")
    out = tmp_path_factory.mktemp("c_law")
    header, source = c_law.write(out, {"package_version": "test", "git_revision": "0" * 40, "git_dirty": False})
    text = source.read_text()
    assert "malloc" not in text and "#include <math.h>" in text
    assert [line for line in text.splitlines() if line.startswith("#include")] == [
        '#include "rdd2_controller.h"', "#include <math.h>"]
    lib = out / "librdd2_controller.so"
    subprocess.run([COMPILER, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O2", "-fPIC", "-shared",
                    "-o", str(lib), str(source), "-lm"], check=True, capture_output=True, text=True)
    return ctypes.CDLL(str(lib))


def _python_tick(cascade, x, state, guidance, armed):
    dt = cascade.guidance_period_s if guidance else 0.0
    out = log_linear_law(x[0:3], x[3:6], x[6:10], x[13:26], state[LOG_LINEAR_STATUS.slice("position_integral")],
                         cascade.log_linear, integrate_dt_s=dt, reset_integral=guidance and not armed)
    moment = cascade.rate_loop.moment(out.body_rate, x[10:13])
    return np.array(status_list(out) + list(moment) + cascade.allocation.commands(out.thrust_n, moment))


def _c_tick(library, x, state, guidance, armed):
    array = ctypes.c_double * len(state)
    out = array()
    library.rdd2_controller_tick((ctypes.c_double * len(x))(*x), array(*state), int(guidance), int(armed), out)
    return np.array(out[:])


def _compare(library, cascade, inputs, armed):
    state = np.zeros(LOG_LINEAR_STATUS.size + 3 + 4)
    worst = 0.0
    for k, (x, a) in enumerate(zip(inputs, armed)):
        guidance = k % cascade.ratio == 0
        expected = _python_tick(cascade, x, state, guidance, a)
        got = _c_tick(library, x.tolist(), state.tolist(), guidance, a)
        worst = max(worst, float(np.max(np.abs(got - expected))))
        state = expected
    return worst


def test_generated_c_matches_the_python_law_on_a_recorded_take_off(library):
    cascade = c_law.rdd2_cascade()
    mission = dataclasses.replace(missions.mission("rdd2", "truth"), duration_s=3.0)
    built = flight.build(mission)
    times = np.arange(3001) * 0.001
    rec = record_io(built, "controller", times, flight.MISSION_ACCURACY)["inputs_pre"]
    nav = rec["navigation_estimate"]
    from systems.avionics import NAVIGATION_ESTIMATE as NAV

    inputs = np.hstack([nav[:, NAV.slice("position_world")], nav[:, NAV.slice("velocity_world")],
                        nav[:, NAV.slice("attitude")], nav[:, NAV.slice("angular_velocity_body")],
                        rec["flat_reference"]])
    armed = rec["armed"][:, 0] > 0.5
    assert armed.any() and not armed.all()
    assert _compare(library, cascade, inputs, armed) <= 1e-12


def test_generated_c_matches_the_python_law_on_its_branches(library):
    cascade = c_law.rdd2_cascade()
    rng = np.random.default_rng(20260818)
    rows = []
    for k in range(400):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)  # any sign of w: the shortest-path flips
        yaw = rng.uniform(-np.pi, np.pi)
        reference = np.concatenate([rng.normal(scale=[1, 1, 1, 0.5, 0.5, 0.5, 2, 2, 2]),
                                    [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]])
        scale = 0.05 if k % 4 == 0 else 5.0  # small errors (series branches) and large (force limit)
        rows.append(np.concatenate([rng.normal(scale=scale, size=6), q, rng.normal(scale=2.0, size=3), reference]))
    armed = rng.uniform(size=len(rows)) > 0.2
    assert _compare(library, cascade, np.array(rows), armed) <= 1e-12
