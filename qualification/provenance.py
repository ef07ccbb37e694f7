"""Provenance: which code, interpreter and packages produced an artifact, and the digests of what it wrote.

``git_state`` refuses to call a tree clean when tracked files are modified or
untracked files sit among the package sources and scenario files.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import platform
import subprocess
import sys
from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parent.parent
SOURCE_FOLDERS = ("geometry", "systems", "estimators", "controllers", "planning", "vehicles", "diagrams", "qualification")
PACKAGES = ("flight-diagrams", "drake", "numpy", "scipy", "matplotlib")


def sha256(path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _git(*args) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(PROJECT_ROOT), *args], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout if out.returncode == 0 else None


def git_state() -> dict:
    """``{"revision", "dirty", "dirty_files"}``; revision None outside a git checkout."""
    revision = _git("rev-parse", "HEAD")
    if revision is None:
        return {"revision": None, "dirty": None, "dirty_files": []}
    status = _git("status", "--porcelain", "--untracked-files=all", "--", *SOURCE_FOLDERS, "pyproject.toml") or ""
    dirty = [line[3:] for line in status.splitlines() if line.strip()]
    return {"revision": revision.strip(), "dirty": bool(dirty), "dirty_files": dirty}


def versions() -> dict:
    out = {"python": platform.python_version(), "executable": sys.executable}
    for name in PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def record(artifact_paths, extra: dict | None = None) -> dict:
    """The provenance record: git state, versions, and the SHA-256 of every artifact (by file name)."""
    return {
        "git": git_state(),
        "versions": versions(),
        "artifacts": {Path(p).name: sha256(p) for p in artifact_paths},
        **(extra or {}),
    }
