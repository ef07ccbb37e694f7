"""Campaign throughput: runs per minute with 1 and 2 workers under the local pool and under Ray, and the
scaling ratio (runs per minute on 2 workers over 1 worker; the target is at least 1.8 on an idle 2-CPU box).

Builds a small campaign of the shipped RDD2 eskf_gps mission cut to ``--duration`` seconds (mass and
noise-seed dispersions), and for each executor and worker count: starts the executor (Ray: one local
instance with 2 CPUs for the whole benchmark), warms every worker up with one run each (imports, numba
kernels: a one-time cost per worker, not per run), then times ``--runs`` runs through ``executor.rows``.
Nothing here asserts a time; on a shared machine the ratio says how much CPU the others left.

    python bench/campaigns.py [--runs N] [--duration S] [--executors local,ray]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

if __name__ == "__main__":  # not in the pool's workers, which re-run this file as __mp_main__ on a clean path
    import _harness

    _harness.drop_script_dir()

CAMPAIGN = """[campaign]
name = "bench"
mission = "rdd2/eskf_gps"
runs = 1
seed = 3
duration_s = {duration}

[dispersions]
mass_kg = {{ distribution = "uniform", low = 1.9, high = 2.1 }}
noise_seed = {{ distribution = "integer", low = 0, high = 4294967295 }}
"""


def runs_per_minute(pool, tasks, warm) -> float:
    for _ in pool.rows(warm):
        pass
    start = time.perf_counter()
    rows = list(pool.rows(tasks))
    elapsed = time.perf_counter() - start
    failed = [r for r in rows if r["status"] == "error"]
    if failed:
        raise SystemExit(f"a benchmark run raised: {failed[0]['error']}")
    return len(rows) / elapsed * 60.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=4, help="timed runs per configuration (default 4)")
    parser.add_argument("--duration", type=float, default=4.0, help="flown seconds per run (default 4)")
    parser.add_argument("--executors", default="local,ray", help="comma-separated (default local,ray)")
    args = parser.parse_args()
    from qualification.campaign import engine, executors, spec

    kinds = [k for k in args.executors.split(",") if k]
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        (folder / "bench.toml").write_text(CAMPAIGN.format(duration=args.duration))
        campaign = spec.load(folder / "bench.toml")
        tasks = engine.tasks(campaign, folder, args.runs + 2, set())
        warm, timed = tasks[args.runs:], tasks[:args.runs]
        print(f"{args.runs} runs of rdd2/eskf_gps cut to {args.duration:g} s per configuration, "
              f"{executors.available_cpus()} CPUs available")
        print(f"{'executor':<10} {'runs/min, 1 worker':>20} {'runs/min, 2 workers':>20} {'scaling':>8}")
        for kind in kinds:
            if kind == "ray":
                import ray

                ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
            rates = []
            for workers in (1, 2):
                pool = executors.executor(kind, workers)
                try:
                    rates.append(runs_per_minute(pool, timed, warm[:workers]))
                finally:
                    pool.close()
            if kind == "ray":
                ray.shutdown()
            print(f"{kind:<10} {rates[0]:20.2f} {rates[1]:20.2f} {rates[1] / rates[0]:8.2f}")


if __name__ == "__main__":
    main()
