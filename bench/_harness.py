"""Shared benchmark helpers: timing, the results table, and sys.path hygiene.

Benchmarks print numbers; none asserts a time.
"""

from __future__ import annotations

import sys
import timeit
from pathlib import Path


def drop_script_dir() -> None:
    """Remove bench/ from sys.path: run as scripts, bench/geometry.py would shadow the `geometry` package."""
    here = Path(__file__).resolve().parent
    sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != here]


def per_call_us(stmt, number: int, repeat: int = 5) -> float:
    """Best-of-``repeat`` microseconds per call of the zero-argument callable ``stmt``."""
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number * 1e6


def print_table(rows, baseline_name: str) -> None:
    """``rows`` of ``(operation, us, baseline_us)``: prints each with its ratio to the baseline."""
    print(f"{'operation':<48} {'us/call':>10}  {'ratio':>7}  (ratio to {baseline_name})")
    for name, t, base in rows:
        print(f"{name:<48} {t:10.3f}  {t / base:7.2f}")
