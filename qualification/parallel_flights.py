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

from contextlib import contextmanager

from diagrams import flight

from .campaign.executors import process_pool, stop_pool


@contextmanager
def flying(jobs, workers: int):
    """Within the block, :func:`diagrams.flight.fly` of each ``(mission, noise, seed)`` of ``jobs`` (in the order
    the criteria will ask) is served from a pool of ``workers`` processes; ``workers`` <= 1: nothing changes."""
    jobs = list(jobs)
    if workers <= 1 or len(jobs) < 2:
        yield
        return
    pool = process_pool(min(workers, len(jobs)))
    try:
        tables = {(id(m), noise, seed): pool.submit(flight.fly_table, m, noise, seed).result
                  for m, noise, seed in jobs}
        with flight.served(tables):
            yield
    finally:
        stop_pool(pool)
