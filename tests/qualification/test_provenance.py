"""qualification.provenance: digests against published SHA-256 values, the git state of a real
temporary repository (clean, modified, untracked among the sources, untracked elsewhere, no
checkout), installed versions against the packages' own, and the record's artifact table."""

from __future__ import annotations

import hashlib
import subprocess

import numpy as np
import pytest

from qualification import provenance


def test_sha256_is_the_published_digest(tmp_path):
    (tmp_path / "abc").write_bytes(b"abc")  # FIPS 180-2 example
    assert provenance.sha256(tmp_path / "abc") == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    big = bytes(range(256)) * 9000  # several read blocks
    (tmp_path / "big").write_bytes(big)
    assert provenance.sha256(tmp_path / "big") == hashlib.sha256(big).hexdigest()


def _git(root, *args):
    return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, check=True).stdout


@pytest.fixture
def repo(tmp_path, monkeypatch):
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "config", "user.email", "t@example.com")
    _git(tmp_path, "config", "user.name", "t")
    (tmp_path / "vehicles").mkdir()
    (tmp_path / "vehicles" / "a.py").write_text("x = 1\n")
    (tmp_path / "notes.txt").write_text("n\n")
    _git(tmp_path, "add", "-A")
    _git(tmp_path, "commit", "-qm", "one")
    monkeypatch.setattr(provenance, "PROJECT_ROOT", tmp_path)
    return tmp_path


def test_git_state_of_a_clean_modified_and_untracked_tree(repo):
    state = provenance.git_state()
    assert state == {"revision": _git(repo, "rev-parse", "HEAD").strip(), "dirty": False, "dirty_files": []}
    (repo / "scratch.txt").write_text("outside the sources\n")
    assert provenance.git_state()["dirty"] is False  # untracked files outside the sources do not count
    (repo / "vehicles" / "new.toml").write_text("")
    assert provenance.git_state()["dirty_files"] == ["vehicles/new.toml"]
    (repo / "vehicles" / "new.toml").unlink()
    (repo / "vehicles" / "a.py").write_text("x = 2\n")
    state = provenance.git_state()
    assert state["dirty"] is True and state["dirty_files"] == ["vehicles/a.py"]


def test_outside_a_checkout_the_revision_is_unknown(tmp_path, monkeypatch):
    monkeypatch.setattr(provenance, "PROJECT_ROOT", tmp_path)
    assert provenance.git_state() == {"revision": None, "dirty": None, "dirty_files": []}


def test_versions_and_record(tmp_path):
    v = provenance.versions()
    assert v["numpy"] == np.__version__
    assert set(provenance.PACKAGES) <= set(v)
    (tmp_path / "trace.csv").write_bytes(b"time_s\n0\n")
    rec = provenance.record([tmp_path / "trace.csv"], {"mission": "m"})
    assert rec["artifacts"] == {"trace.csv": hashlib.sha256(b"time_s\n0\n").hexdigest()}
    assert rec["mission"] == "m" and set(rec) == {"git", "versions", "artifacts", "mission"}
