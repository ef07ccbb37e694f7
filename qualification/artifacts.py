"""Atomic artifact writing: every file appears whole or not at all.

Writers write into a temporary file in the destination folder and rename it over
the destination (``os.replace`` is atomic on POSIX), so a crash or an exception
never leaves a half-written artifact, and readers never see one.
"""

from __future__ import annotations

import contextlib
import csv
import os
import tempfile
from pathlib import Path

import numpy as np


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; on success it is renamed to ``path``, on error removed."""
    dest = Path(path)
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; artifacts are meant to be read by others (CI, reports)
        os.replace(tmp, dest)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text(path, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_csv(path, columns, data) -> Path:
    """A CSV with a header row ``columns`` and one row per row of ``data`` (2-D, len(columns) wide)."""
    rows = np.asarray(data, dtype=float)
    if rows.ndim != 2 or rows.shape[1] != len(columns):
        raise ValueError(f"{path}: {len(columns)} columns but data of shape {rows.shape}")
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(columns)
        writer.writerows([f"{v:.17g}" for v in row] for row in rows)
    return Path(path)


def save_figure(fig, path, **kwargs) -> Path:
    """``fig.savefig`` through a temporary file (the format follows ``path``'s suffix)."""
    fmt = Path(path).suffix.lstrip(".") or "png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, **kwargs)
    return Path(path)
