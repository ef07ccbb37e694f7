"""Flying a qualification run's missions in parallel: a local process pool whose tables reach the criteria.

The criteria of a vehicle fly their missions one after the other through :func:`diagrams.flight.fly`
and then write reports (plots, HTML), which the simulation does not need. :func:`flying` submits
every mission of the run to a pool of ``workers`` processes first (``forkserver`` workers, as the
campaign's local pool: a clean interpreter each, nothing Drake-typed pickled: a worker returns
:func:`diagrams.flight.fly_table`'s plain table) and serves the tables to the criteria's ``fly``
calls (:func:`diagrams.flight.served`): on two cores two missions fly while the reports of the
finished ones are written. The results are the same tables (each flight is deterministic and runs
alone in its process); a flight that raises in a worker raises the same error in the criteria.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager

from diagrams import flight

from .campaign.executors import ignore_interrupts


@contextmanager
def flying(jobs, workers: int):
    """Within the block, :func:`diagrams.flight.fly` of each ``(mission, noise, seed)`` of ``jobs`` (in the order
    the criteria will ask) is served from a pool of ``workers`` processes; ``workers`` <= 1: nothing changes."""
    jobs = list(jobs)
    if workers <= 1 or len(jobs) < 2:
        yield
        return
    method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    pool = ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=multiprocessing.get_context(method),
                               initializer=ignore_interrupts)
    try:
        tables = {(id(m), noise, seed): pool.submit(flight.fly_table, m, noise, seed).result
                  for m, noise, seed in jobs}
        with flight.served(tables):
            yield
    finally:
        processes = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            if process.is_alive():
                process.terminate()
