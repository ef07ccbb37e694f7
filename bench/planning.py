"""Planning micro-benchmarks: microseconds per Dubins plan, per smoothed-path evaluation and per
septic trajectory sample, with ratios to one Dubins ``evaluate`` measured in the same process.

Run: ``.venv/bin/python bench/planning.py``. Nothing here asserts a time.
"""

from __future__ import annotations

import _harness

_harness.drop_script_dir()

import numpy as np  # noqa: E402

from planning import dubins, dubins_polynomial as dp, waypoints  # noqa: E402

BOX = np.array([(0, 0, 0), (0, 0, 2), (4, 0, 2), (4, 4, 2), (0, 4, 2), (0, 0, 2), (0, 0, 0.3), (0, 0, 0.1)], float)


def main() -> None:
    problem = ((0.0, 0.0), -0.4, (10.0, 7.0), 1.3, 1.7)
    path = dubins.plan(*problem)
    smooth = dp.smooth(path)
    trajectory = waypoints.WaypointTrajectory(BOX, nominal_speed=1.0)
    times = np.linspace(0.0, trajectory.knot_times[-1], 10_000)
    fractions = np.linspace(0.0, 1.0, 10_000)
    sample = trajectory.sample(5.3)
    us = _harness.per_call_us
    base = us(lambda: dubins.evaluate(path, 0.37), 20_000)
    rows = [
        ("dubins.plan", us(lambda: dubins.plan(*problem), 5_000), base),
        ("dubins.evaluate", base, base),
        ("dubins.sample (per point, 1e4)", us(lambda: dubins.sample(path, fractions), 20) / fractions.size, base),
        ("dubins_polynomial.smooth", us(lambda: dp.smooth(path), 200), base),
        ("dubins_polynomial.evaluate", us(lambda: dp.evaluate(smooth, 0.37), 5_000), base),
        ("dubins_polynomial.sample (per point, 1e4)", us(lambda: dp.sample(smooth, fractions), 20) / fractions.size, base),
        ("WaypointTrajectory.sample", us(lambda: trajectory.sample(5.3), 20_000), base),
        ("WaypointTrajectory.sample_many (per point, 1e4)", us(lambda: trajectory.sample_many(times), 20) / times.size, base),
        ("waypoints.flat_reference", us(lambda: waypoints.flat_reference(sample, 2.0, (0.0217, 0.0217, 0.04)), 5_000), base),
    ]
    _harness.print_table(rows, "dubins.evaluate")


if __name__ == "__main__":
    main()
