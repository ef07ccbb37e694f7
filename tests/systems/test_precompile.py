"""Compiling kernels ahead in a second process (:mod:`systems.precompile`): on a cold cache the helper fills numba's
cache so that the next process loads every stated kernel (none compiled, the same values), a filled cache or the
off switch starts nothing, an edit starts it again, and a second helper leaves the set to the one holding the lock."""

import fcntl
import os
import subprocess
import sys
from pathlib import Path

from systems import precompile

ROOT = str(Path(__file__).resolve().parents[2])
KERNELS = ("from systems.jit import F8, kernel\n\n\n@kernel((F8,))\ndef cube(x):\n    return {} * x * x * x\n\n\n"
           "@kernel((F8, F8))\ndef squares(a, b):\n    return a * a + b * b\n")
FIRST = ("from systems import precompile\nhelper = precompile.start(['tiny'])\n"
         "print(helper is not None, helper.wait() if helper else None, precompile.stamp_path(['tiny']).exists())\n")
NEXT = ("from systems import precompile\nimport tiny\n"
        "print(precompile.start(['tiny']) is None, tiny.cube(1.5), tiny.squares(3.0, 4.0),\n"
        "      sum(tiny.cube.stats.cache_hits.values()) + sum(tiny.squares.stats.cache_hits.values()))\n")


def _python(folder: Path, code: str, **environment) -> list[str]:
    env = {k: v for k, v in os.environ.items() if k != precompile.ENVIRONMENT}
    env.update(NUMBA_CACHE_DIR=str(folder / "cache"), PYTHONPATH=os.pathsep.join([str(folder), ROOT]), **environment)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True, cwd=folder)
    return out.stdout.split()


def test_the_helper_fills_the_cache_and_the_next_process_loads_every_stated_kernel(tmp_path):
    (tmp_path / "tiny.py").write_text(KERNELS.format("1.0"))
    assert _python(tmp_path, FIRST) == ["True", "0", "True"]  # started, compiled, stamped
    started_none, cube, squares, hits = _python(tmp_path, NEXT)
    assert started_none == "True"  # the stamp says the cache holds them
    assert (float(cube), float(squares)) == (1.5 ** 3, 25.0)
    assert int(hits) == 2  # both loaded from the helper's cache entries, neither compiled here


def test_an_edit_of_a_kernel_starts_the_helper_again(tmp_path):
    (tmp_path / "tiny.py").write_text(KERNELS.format("1.0"))
    assert _python(tmp_path, FIRST) == ["True", "0", "True"]
    (tmp_path / "tiny.py").write_text(KERNELS.format("2.0"))
    assert _python(tmp_path, FIRST) == ["True", "0", "True"]  # a new digest: not stamped yet
    started_none, cube, _, hits = _python(tmp_path, NEXT)
    assert (started_none, float(cube), int(hits)) == ("True", 2.0 * 1.5 ** 3, 2)


def test_the_off_switch_and_an_empty_set_start_nothing(tmp_path):
    (tmp_path / "tiny.py").write_text(KERNELS.format("1.0"))
    assert _python(tmp_path, FIRST, FLIGHT_DIAGRAMS_PRECOMPILE="0") == ["False", "None", "False"]
    assert precompile.start(()) is None


def test_a_second_helper_leaves_the_set_to_the_one_holding_the_lock(tmp_path):
    stamp = tmp_path / "set.stamp"
    with open(stamp.with_suffix(".lock"), "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        assert precompile.compile_all(stamp, ["systems.jit"]) is False
    assert not stamp.exists()


def test_a_mission_names_its_estimators_kernel_modules():
    from diagrams import flight
    from estimators.backends import BACKENDS
    from vehicles import missions

    for name in ("eskf_gps", "ukf_optical_flow"):
        built = flight.build(missions.mission("rdd2", name))
        backend = BACKENDS[built.mission.estimator]
        assert built.kernel_modules == backend.kernel_modules
        assert precompile.stated_kernels(built.kernel_modules)  # each names modules with stated kernels
