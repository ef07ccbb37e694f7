"""Compiling kernels ahead, in a second process, while the first flight on a cold cache compiles the rest.

A first flight after an install (an empty numba cache) compiles every kernel it meets, one after the
other, in its own process: about 22 s for an ESKF mission, of which the estimator's kernels are about
half. :func:`start` hands a set of kernel modules (a mission's estimator kernels, say) to a second
Python process that compiles their stated kernels (:func:`systems.jit.kernel` with argument types) into
the same on-disk cache, while the flight goes on compiling its plant and controller; a kernel the
flight reaches first it compiles itself (numba's cache takes either copy), one the helper has already
written it loads. On two idle cores the first eskf_gps flight adds 14 s over a warm one instead of 21 s
(``python bench/missions.py --cold``); the tables are the same (a cached kernel is the same machine code).

Nothing is started when the cache already holds the modules' kernels: the helper writes a stamp beside
the cache files when it has compiled them all, named by a digest of the source files of every call tree,
numba's version and the host CPU, so an edit or another machine starts it again. One helper at a time
compiles a given set (a lock file beside the stamp: a pool of workers flying their first missions
together starts one). ``FLIGHT_DIAGRAMS_PRECOMPILE=0`` turns it off.
"""

from __future__ import annotations

import fcntl
import hashlib
import importlib
import os
import subprocess
import sys
from pathlib import Path

import llvmlite.binding as llvm
import numba

from .jit import _Stated, _digest

ENVIRONMENT = "FLIGHT_DIAGRAMS_PRECOMPILE"
"""Set to ``0`` to never start a helper process."""

_ROOT = Path(__file__).resolve().parent.parent
_STARTED: list = []  # the helpers this process started (for wait)


def stated_kernels(module_names) -> list:
    """The stated kernels (:func:`systems.jit.kernel` with argument types) of the modules, in the order the helper
    compiles them: module by module, in definition order (measured on eskf_gps, the order the flight meets them:
    the first flight adds 14 s instead of 21 s; the last-defined first, 17 s)."""
    kernels = []
    for name in module_names:
        module = importlib.import_module(name)
        kernels.extend(v for v in vars(module).values() if isinstance(v, _Stated) and v.py_func.__module__ == name)
    return kernels


def stamp_path(module_names) -> Path | None:
    """Where the helper marks the modules' kernels compiled (None: the modules state no kernel)."""
    kernels = stated_kernels(module_names)
    if not kernels:
        return None
    digest = hashlib.sha256()
    for part in (numba.__version__, llvm.get_host_cpu_name(), llvm.get_host_cpu_features().flatten(),
                 *sorted(f"{k.py_func.__module__}.{k.py_func.__qualname__}:{_digest(k.py_func)}" for k in kernels)):
        digest.update(part.encode())
    return Path(kernels[0]._cache._cache_path) / f"precompiled-{digest.hexdigest()[:24]}.stamp"


def start(module_names) -> subprocess.Popen | None:
    """Start a helper process compiling the stated kernels of ``module_names`` (names, importable), unless
    their stamp says the cache holds them or ``FLIGHT_DIAGRAMS_PRECOMPILE=0``; returns the process or None.
    The caller does not wait for it."""
    names = tuple(module_names)
    if os.environ.get(ENVIRONMENT, "1").strip() == "0" or not names:
        return None
    stamp = stamp_path(names)
    if stamp is None or stamp.exists():
        return None
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (str(_ROOT), os.environ.get("PYTHONPATH")) if p))
    helper = subprocess.Popen([sys.executable, "-m", "systems.precompile", str(stamp), *names], env=env,
                              stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _STARTED.append(helper)
    return helper


def wait() -> None:
    """Wait for the helpers this process started (a benchmark counts their time with the first flight's)."""
    while _STARTED:
        _STARTED.pop().wait()


def compile_all(stamp: Path, module_names) -> bool:
    """The helper's work: under the lock beside ``stamp``, compile (or load) every stated kernel of the modules,
    then write the stamp (temp file and rename). False when another helper holds the lock."""
    stamp.parent.mkdir(parents=True, exist_ok=True)
    with open(stamp.with_suffix(".lock"), "w") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        for dispatcher in stated_kernels(module_names):
            if dispatcher._can_compile:
                dispatcher._compile_stated()
        partial = stamp.with_suffix(f".{os.getpid()}.tmp")
        partial.write_text("\n".join(module_names) + "\n")
        os.replace(partial, stamp)
    return True


def main(argv=None) -> int:
    stamp, *names = sys.argv[1:] if argv is None else argv
    compile_all(Path(stamp), names)
    return 0


if __name__ == "__main__":
    sys.exit(main())
