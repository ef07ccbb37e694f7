"""Replay throughput: seconds of flight log per wall-clock second for the ESKF and the UKF, bare and inside the
fixed-lag window (the PX4 sample hop, 250 Hz IMU, 19 Hz GPS), with ratios against the bare ESKF measured in the
same process.

Run: ``make bench`` or ``.venv/bin/python bench/replay.py``. Nothing here asserts a time.
"""

from __future__ import annotations

import _harness

_harness.drop_script_dir()

from pathlib import Path  # noqa: E402

from qualification.replay import feed, ulog_reader  # noqa: E402

LOG = Path(__file__).resolve().parent.parent / "tests" / "data" / "px4" / "sample_px4_events.ulg"


def main() -> None:
    log = ulog_reader.read(LOG)
    rows = []
    for backend, delay in (("eskf", 0.0), ("eskf", 0.11), ("ukf", 0.0), ("ukf", 0.11)):
        run = feed.replay(log, backend, delay, progress=False)
        span = float(log.duration_s - run.start_s)
        rows.append((f"{backend} {'fixed-lag 0.11 s' if delay else 'bare'}", span / run.wall_s))
    base = rows[0][1]
    print(f"{'replay':<28} {'log s / wall s':>15}  {'ratio':>7}  (ratio to the bare ESKF)")
    for name, speed in rows:
        print(f"{name:<28} {speed:15.2f}  {speed / base:7.2f}")


if __name__ == "__main__":
    main()
