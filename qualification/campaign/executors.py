"""Two executors behind one interface: a local process pool (the default) and Ray (a cluster, or a local instance).

``executor.rows(tasks)`` runs :func:`qualification.campaign.runner.run` on every task and yields the rows as
they complete (any order: the campaign keys them by run). Tasks and rows are plain data; a worker rebuilds
the diagram from the run's mission file, so nothing Drake-typed is pickled, and both executors give the same
rows for the same tasks. A task whose worker dies (or whose result cannot come back) is still a row:
:func:`lost`, an ``error`` row with the reason.

* :class:`LocalPool`: ``concurrent.futures.ProcessPoolExecutor`` with ``forkserver`` workers (``spawn`` where
  there is no forkserver): each worker starts from a clean interpreter, never a fork of a process holding
  Drake objects.
* :class:`RayPool`: ``ray.init(address=...)`` (``None``: a local Ray instance with ``workers`` CPUs; an
  instance the caller already started is used as it is and left running), one CPU per run, at most
  ``workers`` runs in flight. The workers find this package through the task's ``runtime_env``
  (``PYTHONPATH`` of the driver's package root); on a cluster every node needs flight-diagrams installed
  (``pip install flight-diagrams[cluster]``).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from . import runner

EXECUTORS = ("local", "ray")
PACKAGE_ROOT = Path(__file__).resolve().parents[2]
"""The folder holding the ``qualification`` package (put on the Ray workers' path)."""
ATTEMPTS = 3
"""How many times the local pool flies a run whose worker died before it is a lost row."""


def available_cpus() -> int:
    """The CPUs this process may run on (``os.sched_getaffinity``; ``os.cpu_count`` where it does not exist)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def lost(task: dict, err: BaseException) -> dict:
    """The row of a task that never returned one (its worker died, or its result could not travel)."""
    row = {"run": int(task["run"]), "mission_file": task["mission_label"], "status": "error",
           "error": " ".join(f"{type(err).__name__}: {err}".split()) or type(err).__name__, "failed_criteria": "",
           "wall_time_s": None}
    row.update({f"param.{k}": v for k, v in task["parameters"].items()})
    return row


def _ignore_interrupts() -> None:
    """Workers leave Ctrl-C to the driver: a SIGINT inside a Drake callback would otherwise end a run as an
    error row, which --resume would then keep as finished."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` ``forkserver`` processes (``spawn`` where there is none) that ignore Ctrl-C."""
    method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context(method),
                               initializer=_ignore_interrupts)


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """Stop ``pool`` at once: queued tasks are cancelled and workers still running are terminated."""
    processes = list(pool._processes.values()) if getattr(pool, "_processes", None) else []
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()


class LocalPool:
    """A local process pool of ``workers`` processes (module docstring)."""

    name = "local"

    def __init__(self, workers: int):
        self.workers = workers
        self._pool = self._start()

    def _start(self) -> ProcessPoolExecutor:
        return process_pool(self.workers)

    def rows(self, tasks):
        """The rows of ``tasks`` as they complete. A worker that dies breaks the whole pool: the runs it took
        down are flown again on a new pool, up to :data:`ATTEMPTS` times each (as Ray retries a task), then
        they are :func:`lost` rows."""
        attempts = {task["run"]: 0 for task in tasks}
        pending = list(tasks)
        while pending:
            futures = {self._pool.submit(runner.run, task): task for task in pending}
            pending = []
            for future in as_completed(futures):
                task = futures[future]
                try:
                    yield future.result()
                except BrokenProcessPool as err:
                    attempts[task["run"]] += 1
                    if attempts[task["run"]] < ATTEMPTS:
                        pending.append(task)
                    else:
                        yield lost(task, err)
                except Exception as err:
                    yield lost(task, err)
            if pending:
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = self._start()

    def close(self) -> None:
        """Stop the pool; workers still flying (an interrupted campaign) are terminated, their runs not counted."""
        stop_pool(self._pool)


class RayPool:
    """Ray tasks, ``workers`` in flight (module docstring)."""

    name = "ray"

    def __init__(self, workers: int | None, address: str | None = None):
        import ray

        self._ray = ray
        self._started = not ray.is_initialized()
        if self._started:
            local = {} if address else {"num_cpus": workers or available_cpus(), "include_dashboard": False}
            ray.init(address=address, log_to_driver=False, **local)
        self.workers = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        path = os.pathsep.join(p for p in (str(PACKAGE_ROOT), os.environ.get("PYTHONPATH", "")) if p)
        self._remote = ray.remote(num_cpus=1, runtime_env={"env_vars": {"PYTHONPATH": path}})(runner.run)
        self._pending = {}

    def rows(self, tasks):
        queue = list(tasks)[::-1]
        while queue or self._pending:
            while queue and len(self._pending) < self.workers:
                task = queue.pop()
                self._pending[self._remote.remote(task)] = task
            (ref,), _ = self._ray.wait(list(self._pending), num_returns=1)
            task = self._pending.pop(ref)
            try:
                yield self._ray.get(ref)
            except Exception as err:
                yield lost(task, err)

    def close(self) -> None:
        for ref in self._pending:
            self._ray.cancel(ref, force=True)
        self._pending.clear()
        if self._started:
            self._ray.shutdown()


def check(kind: str, workers: int | None = None, address: str | None = None) -> None:
    """ValueError naming the option when ``kind``, ``workers`` or ``address`` cannot make an executor."""
    if kind not in EXECUTORS:
        raise ValueError(f"--executor must be one of {', '.join(EXECUTORS)}, got {kind!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"--workers must be a positive integer, got {workers!r}")
    if kind == "local" and address is not None:
        raise ValueError(f"--address is for --executor ray, got {address!r} with the local pool")


def executor(kind: str, workers: int | None = None, address: str | None = None):
    """The executor ``kind`` (``local`` or ``ray``) with ``workers`` workers (default: the CPUs available;
    with Ray at an ``address``: the cluster's CPUs)."""
    check(kind, workers, address)
    if kind == "local":
        return LocalPool(workers or available_cpus())
    return RayPool(workers if workers or address else available_cpus(), address)
