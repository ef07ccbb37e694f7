"""Atomic writes: whole files or nothing, no temporary files left behind."""

import csv

import numpy as np
import pytest

from qualification import artifacts


def test_csv_round_trip(tmp_path):
    data = np.array([[0.0, 1.0 / 3.0], [1e-300, -2.5e17]])
    path = artifacts.write_csv(tmp_path / "sub" / "a.csv", ["t", "x"], data)
    assert path.stat().st_mode & 0o777 == 0o644
    rows = list(csv.reader(open(path)))
    assert rows[0] == ["t", "x"]
    np.testing.assert_array_equal(np.array(rows[1:], dtype=float), data)  # 17 significant digits: exact


def test_failed_write_leaves_nothing_and_keeps_the_old_file(tmp_path):
    target = tmp_path / "report.txt"
    artifacts.write_text(target, "old")
    with pytest.raises(RuntimeError):
        with artifacts.atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("writer died")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.txt"]


def test_csv_shape_mismatch_is_refused(tmp_path):
    with pytest.raises(ValueError, match="2 columns but data of shape \\(3, 3\\)"):
        artifacts.write_csv(tmp_path / "b.csv", ["a", "b"], np.zeros((3, 3)))
    assert list(tmp_path.iterdir()) == []
