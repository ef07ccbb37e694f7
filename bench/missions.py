"""Mission benchmarks: wall seconds and simulated seconds per wall second for each mission.

Flies every shipped mission of every registered vehicle (``--quick``: the first 5 s of each) and
prints the real-time factor with its ratio to the RDD2 truth mission measured in the
same process. Nothing here asserts a time. Profile one mission with, e.g.,
``pyinstrument bench/missions.py --quick --only truth``.
"""

from __future__ import annotations

import argparse
import time

import _harness

_harness.drop_script_dir()

from diagrams import flight  # noqa: E402
from vehicles import missions, registry  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fly only the first 5 s of each mission")
    parser.add_argument("--only", help="fly only the missions of this name")
    args = parser.parse_args()
    rows = []
    for vehicle in registry.vehicles():
        for name, mission in missions.missions(vehicle).items():
            if args.only and name != args.only:
                continue
            duration = min(5.0, mission.duration_s) if args.quick else mission.duration_s
            start = time.perf_counter()
            flight.fly(mission, duration_s=duration)
            wall = time.perf_counter() - start
            rows.append((f"{vehicle}/{name}", duration, wall))
    if not rows:
        raise SystemExit("no mission matched")
    base = rows[0][1] / rows[0][2]
    print(f"{'mission':<28} {'sim s':>7} {'wall s':>8} {'RTF':>7} {'ratio':>7}")
    for name, sim, wall in rows:
        print(f"{name:<28} {sim:7.1f} {wall:8.2f} {sim / wall:7.2f} {sim / wall / base:7.2f}")


if __name__ == "__main__":
    main()
