"""Atomic artifact writing: every file appears whole or not at all, every folder is replaced whole.

Writers write into a temporary file in the destination folder and rename it over
the destination (``os.replace`` is atomic on POSIX), so a crash or an exception
never leaves a half-written artifact, and readers never see one.

Paths: :func:`under` builds an artifact path from plain names (never a separator, ``..``
or an absolute path) and checks that it stays inside its root (``--out``), symlinks
resolved.

Folders: a run writes into a staging folder beside its destination (:func:`staged`, a
hidden ``.staging-*`` folder inside it) and :func:`commit` renames each staged entry over
the entry of the same name: a folder is replaced whole (the old one renamed aside, the
new one renamed in, then the old one removed), a file by ``os.replace``. An interrupted
or failed run removes its staging folder and changes nothing. An old folder is removed
only when every file in it was written by a run of this tool: listed (by file name) in
its ``provenance.json``; a folder holding anything else is refused (:func:`check_replaceable`)
before the run starts, so a commit never deletes a file that no run wrote.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pyarrow as pa
from pyarrow import csv as pa_csv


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
    """A CSV with a header row ``columns`` and one row per row of ``data`` (2-D, len(columns) wide).

    Numbers are written in their shortest form that reads back to the same float (``nan``, ``inf``), by
    Arrow's C++ writer: a mission trace (9,000 rows of 245 columns) in a fraction of a second, where
    formatting each value in Python took 3 s."""
    rows = np.asarray(data, dtype=float)
    if rows.ndim != 2 or rows.shape[1] != len(columns):
        raise ValueError(f"{path}: {len(columns)} columns but data of shape {rows.shape}")
    n = rows.shape[1]
    table = pa.table([pa.array(rows[:, j]) for j in range(n)], names=[f"c{j}" for j in range(n)])
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as fh:
            csv.writer(fh, lineterminator="\n").writerow(columns)
        with open(tmp, "ab") as fh:
            pa_csv.write_csv(table, fh, pa_csv.WriteOptions(include_header=False))
    return Path(path)


def save_figure(fig, path, **kwargs) -> Path:
    """``fig.savefig`` through a temporary file (the format follows ``path``'s suffix)."""
    fmt = Path(path).suffix.lstrip(".") or "png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, **kwargs)
    return Path(path)


# --- paths and folders -------------------------------------------------------------------------

PROVENANCE_NAME = "provenance.json"
"""The record each mission folder ends with: the SHA-256 of every file the run wrote, by file name."""
STAGING_PREFIX = ".staging-"


def under(root, *parts) -> Path:
    """``root/parts...``: each part a plain name, and the path (symlinks resolved) inside ``root``."""
    root = Path(root)
    for part in parts:
        text = str(part)
        if not text or text in (".", "..") or "/" in text or "\\" in text or "\0" in text or Path(text).is_absolute():
            raise ValueError(f"{text!r} is not a plain file or folder name: artifact paths stay under {root}")
    path = root.joinpath(*map(str, parts))
    if not path.resolve().is_relative_to(root.resolve()):
        raise ValueError(f"{path} resolves to {path.resolve()}, outside {root}: artifact paths stay under {root}")
    return path


def foreign_files(folder) -> list[str]:
    """The files under ``folder`` that no run wrote: everything when it has no readable ``provenance.json``,
    else what that record does not list (by file name), as paths relative to ``folder``."""
    folder = Path(folder)
    try:
        listed = set(json.loads((folder / PROVENANCE_NAME).read_text())["artifacts"]) | {PROVENANCE_NAME}
    except (OSError, ValueError, KeyError, TypeError):
        listed = set()
    return [p.relative_to(folder).as_posix() for p in sorted(folder.rglob("*"))
            if not (p.is_dir() and not p.is_symlink()) and p.name not in listed]


def check_replaceable(target, names) -> None:
    """ValueError unless each ``target/name`` is absent, or a folder every file of which a run wrote."""
    for name in names:
        dest = under(target, name)
        if dest.is_symlink() or (dest.exists() and not dest.is_dir()):
            raise ValueError(f"{dest} exists and is not a folder; move it away or choose another --out")
        if dest.is_dir():
            foreign = foreign_files(dest)
            if foreign:
                more = f" and {len(foreign) - 5} more" if len(foreign) > 5 else ""
                raise ValueError(f"{dest} holds files that no flight-diagrams run wrote ({', '.join(foreign[:5])}"
                                 f"{more}); move them away or choose another --out")


@contextlib.contextmanager
def staged(target):
    """Yield a fresh staging folder inside ``target`` (created); it is removed on exit, whole runs or not."""
    target = Path(target)
    target.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=target))
    try:
        yield stage
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def entries(folder) -> list[str]:
    """The visible entry names of ``folder`` (hidden ``.*`` names, such as staging folders, left out)."""
    folder = Path(folder)
    return sorted(p.name for p in folder.iterdir() if not p.name.startswith(".")) if folder.is_dir() else []


def commit(stage, target) -> list[str]:
    """Move every entry of ``stage`` over the entry of the same name in ``target`` (see the module notes).

    Everything is checked before anything moves: a folder replaces only a folder that
    :func:`check_replaceable` accepts, a file only a file. Returns the names moved.
    """
    stage, target = Path(stage), Path(target)
    names = entries(stage)
    for name in names:
        new, old = stage / name, under(target, name)
        if new.is_dir():
            check_replaceable(target, [name])
        elif old.is_dir() or old.is_symlink():
            raise ValueError(f"{old} exists and is not a file; move it away or choose another --out")
    for name in names:
        new, old = stage / name, target / name
        if new.is_dir() and old.exists():
            aside = Path(tempfile.mkdtemp(prefix=f".replaced-{name}-", dir=target))
            os.replace(old, aside / name)
            os.replace(new, old)
            shutil.rmtree(aside, ignore_errors=True)
        else:
            os.replace(new, old)
    return names
