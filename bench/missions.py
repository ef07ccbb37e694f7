"""Mission benchmarks: CPU seconds, real-time factor and speed-up against an earlier commit, per mission.

Flies every shipped mission of every registered vehicle in a fresh process per run (so each
run pays its own imports and kernel loading, as a user's does), ``--rounds`` times (default 3)
interleaved with the same missions of the ``--baseline`` commit (default: the commit before the
mission speed-up), checked out into a temporary git worktree. Prints, per mission, the median
CPU seconds of the simulation (one core: ``time.process_time`` around the recording), the
real-time factor (simulated s per CPU s; ``best RTF`` from the fastest round: on a shared virtual machine
one process of the same deterministic flight can run 30% slower than the next) and the speed-up against the
baseline measured in the same run (numba's one-time runtime initialisation, about 0.3 s per process, is done before the
timer starts). When RotorPy is importable it also prints its 3 m box (SE(3) control, minimum snap,
5 ms step) for scale; it is not a dependency. Nothing here asserts a time.

    python bench/missions.py [--quick] [--only NAMES] [--rounds N] [--baseline-rounds N]
                             [--baseline REV | --no-baseline] [--cold]

``--cold`` measures the cold start instead: with an empty numba cache (``NUMBA_CACHE_DIR`` in a
temporary folder) it flies one mission per vehicle and estimator twice in fresh processes and prints
the wall seconds each first run (compiling the kernels it meets) adds over the second (loading them), the
same in CPU seconds of the whole processes (steadier than the wall on a shared machine), and the numba cache
files each run wrote (the second must write none).

Profile one mission with, e.g., ``pyinstrument bench/missions.py --worker . rdd2 eskf_gps 5``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_PROCESS_START = time.perf_counter()

import _harness  # noqa: E402

_harness.drop_script_dir()

ROOT = Path(__file__).resolve().parent.parent
BASELINE = "8b671e0"
"""The commit before the mission speed-up (issue: missions ten to twenty times faster than real time)."""


def worker(tree: str, vehicle: str, name: str, duration_s: float) -> dict:
    """Fly one mission of the code in ``tree`` (this process's imports) and return its timings."""
    sys.path.insert(0, str(Path(tree).resolve()))
    from diagrams import flight  # noqa: E402 - the tree's own code
    from vehicles import missions

    mission = missions.mission(vehicle, name)
    duration = min(duration_s, mission.duration_s)
    _warm_numba()
    start_cpu, start_wall = time.process_time(), time.perf_counter()
    flight.fly(mission, duration_s=duration)
    end_wall = time.perf_counter()
    _wait_for_precompile()
    return {"cpu_s": time.process_time() - start_cpu, "wall_s": end_wall - start_wall, "simulated_s": duration,
            "process_s": end_wall - _PROCESS_START}


def _wait_for_precompile() -> None:
    """A helper compiling kernels ahead (a first flight on a cold cache: ``systems.precompile``) is waited for, so
    that its time counts with this process's (``process_s`` and the CPU seconds of the cold-start table)."""
    try:
        from systems import precompile
    except ImportError:  # a tree without it
        return
    precompile.wait()


def _warm_numba() -> None:
    """Numba's one-time runtime initialisation (about 0.3 s per process, paid by the first compiled
    call of any kernel) happens before the timer: it is per process, not per simulated second."""
    try:
        from numba import njit
    except ImportError:  # a tree without numba
        return
    njit(lambda: 0)()


def run(tree: Path, vehicle: str, name: str, duration_s: float, **environment) -> dict:
    """The worker's timings, with ``process_cpu_s``: the CPU seconds of its whole process (user and system)."""
    env = dict(os.environ, PYTHONPATH=str(tree), **environment)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker", str(tree), vehicle, name,
                          str(duration_s)], capture_output=True, text=True, env=env, cwd=tree, check=False)
    if out.returncode != 0:
        raise SystemExit(f"{tree.name} {vehicle}/{name} failed:\n{out.stderr[-2000:]}")
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return dict(json.loads(out.stdout.strip().splitlines()[-1]), process_cpu_s=cpu)


def rotorpy_box() -> str:
    """RotorPy's 3 m box for scale, or why it was not flown."""
    try:
        import rotorpy  # noqa: F401
    except ImportError:
        return "RotorPy: not importable, skipped (it is not a dependency)"
    try:
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.environments import Environment
        from rotorpy.trajectories.minsnap import MinSnap
        from rotorpy.vehicles.crazyflie_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
        import numpy as np

        box = np.array([[0, 0, 0], [0, 0, 2], [3, 0, 2], [3, 3, 2], [0, 3, 2], [0, 0, 2], [0, 0, 0.1]], dtype=float)
        env = Environment(vehicle=Multirotor(quad_params), controller=SE3Control(quad_params),
                          trajectory=MinSnap(points=box, v_avg=1.0), sim_rate=200)
        start = time.process_time()
        result = env.run(t_final=20.0, use_mocap=False, terminate=False, plot=False, animate_bool=False,
                         verbose=False)
        cpu = time.process_time() - start
        simulated = float(result["time"][-1])
        return f"RotorPy box: {simulated:.1f} s simulated in {cpu:.2f} CPU s, RTF {simulated / cpu:.2f}"
    except Exception as err:  # noqa: BLE001 - a scale reference only
        return f"RotorPy: importable but its box could not run ({type(err).__name__}: {err})"


COLD_MISSIONS = (("rdd2", "eskf_gps"), ("rdd2", "ukf_optical_flow"), ("rdd2", "truth"), ("cubs2", "pattern"))
"""One mission per vehicle and estimator: together they meet every compiled kernel."""


def cold_start(duration_s: float) -> None:
    """Print what the first flights after an install (an empty numba cache) add over the next ones, and how many
    cache files each run wrote (the next run must write none: nothing compiled again)."""
    total = total_cpu = 0.0
    with tempfile.TemporaryDirectory(prefix="fd-numba-") as cache:
        print(f"{'mission':<26} {'first s':>8} {'next s':>7} {'added s':>8} {'added CPU s':>12} {'files first':>12} "
              f"{'files next':>11}")
        for vehicle, name in COLD_MISSIONS:
            before = _cache_files(cache)
            first = run(ROOT, vehicle, name, duration_s, NUMBA_CACHE_DIR=cache)
            middle = _cache_files(cache)
            again = run(ROOT, vehicle, name, duration_s, NUMBA_CACHE_DIR=cache)
            written = len(_cache_files(cache) - middle)
            added = first["process_s"] - again["process_s"]
            added_cpu = first["process_cpu_s"] - again["process_cpu_s"]
            total += added
            total_cpu += added_cpu
            print(f"{vehicle + '/' + name:<26} {first['process_s']:8.2f} {again['process_s']:7.2f} {added:8.2f} "
                  f"{added_cpu:12.2f} {len(middle - before):12d} {written:11d}")
    print(f"cold start: {total:.1f} s added in all (wall, whole processes, each mission after the ones above it; "
          f"{total_cpu:.1f} CPU s, the figure a loaded machine does not inflate as much)")


def _cache_files(folder: str) -> set:
    """The numba cache files (index and data) under ``folder`` with their modification times."""
    return {(str(p), p.stat().st_mtime_ns) for p in Path(folder).rglob("*") if p.suffix in (".nbi", ".nbc")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fly only the first 5 s of each mission")
    parser.add_argument("--only", help="fly only these missions: names or vehicle/name, comma-separated")
    parser.add_argument("--rounds", type=int, default=3, help="runs per mission and tree (median; default 3)")
    parser.add_argument("--baseline", default=BASELINE, help="the commit to compare with (default %(default)s)")
    parser.add_argument("--no-baseline", action="store_true", help="measure this tree only")
    parser.add_argument("--baseline-rounds", type=int, help="runs per mission of the baseline (default: --rounds)")
    parser.add_argument("--cold", action="store_true", help="measure the cold start (see the module docstring)")
    parser.add_argument("--worker", nargs=4, metavar=("TREE", "VEHICLE", "MISSION", "DURATION"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        tree, vehicle, name, duration = args.worker
        print(json.dumps(worker(tree, vehicle, name, float(duration))))
        return
    sys.path.insert(0, str(ROOT))
    from vehicles import missions, registry

    duration = 5.0 if args.quick else float("inf")
    if args.cold:
        cold_start(duration)
        return
    wanted = set(args.only.split(",")) if args.only else None
    selected = [(v, n) for v in registry.vehicles() for n in missions.missions(v)
                if wanted is None or n in wanted or f"{v}/{n}" in wanted]
    if not selected:
        raise SystemExit("no mission matched")
    trees = {"now": ROOT}
    with tempfile.TemporaryDirectory(prefix="fd-bench-") as tmp:
        if not args.no_baseline:
            old = Path(tmp) / "baseline"
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(old), args.baseline],
                           check=True, capture_output=True)
            trees["baseline"] = old
        try:
            times = {(label, v, n): [] for label in trees for v, n in selected}
            missing = set()
            base_rounds = args.rounds if args.baseline_rounds is None else args.baseline_rounds
            for r in range(max(args.rounds, base_rounds)):  # interleaved: load drifts hit both trees alike
                for v, n in selected:
                    for label, tree in trees.items():
                        if r < (args.rounds if label == "now" else base_rounds) and (label, v, n) not in missing:
                            try:
                                times[(label, v, n)].append(run(tree, v, n, duration))
                            except SystemExit:
                                if label == "now":
                                    raise
                                missing.add((label, v, n))  # a mission the baseline does not have
        finally:
            if "baseline" in trees:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(trees["baseline"])],
                               check=False, capture_output=True)
    print(f"{'mission':<26} {'sim s':>6} {'CPU s':>7} {'wall s':>7} {'RTF':>6} {'best RTF':>9}"
          + ("" if args.no_baseline else f" {'base RTF':>9} {'speed-up':>9}"))
    for v, n in selected:
        now = times[("now", v, n)]
        cpu = statistics.median(r["cpu_s"] for r in now)
        wall = statistics.median(r["wall_s"] for r in now)
        sim = now[0]["simulated_s"]
        best = min(r["cpu_s"] for r in now)
        line = f"{v + '/' + n:<26} {sim:6.1f} {cpu:7.2f} {wall:7.2f} {sim / cpu:6.2f} {sim / best:9.2f}"
        if not args.no_baseline and times[("baseline", v, n)]:
            base = statistics.median(r["cpu_s"] for r in times[("baseline", v, n)])
            line += f" {sim / base:9.2f} {base / cpu:9.2f}"
        elif not args.no_baseline:
            line += f" {'-':>9} {'-':>9}"
        print(line)
    print(rotorpy_box())


if __name__ == "__main__":
    main()
