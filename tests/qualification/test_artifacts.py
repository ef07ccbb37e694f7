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
    np.testing.assert_array_equal(np.array(rows[1:], dtype=float), data)  # shortest round-trip digits: exact


def test_csv_numbers_read_back_exactly_in_their_shortest_form(tmp_path):
    # every float, the extremes and the specials included, reads back bit for bit; the header is quoted as the csv
    # module quotes it
    rng = np.random.default_rng(7)
    data = rng.normal(size=(200, 5)) * 10.0 ** rng.integers(-300, 300, size=(200, 5))
    data[0] = [np.nan, np.inf, -np.inf, -0.0, 5e-324]
    data[1] = [0.1, 1.0 / 3.0, 1e16, 2.0 ** 53 + 2.0, -1.7976931348623157e308]
    path = artifacts.write_csv(tmp_path / "c.csv", ["t", 'a,b', 'say "x"', "d", "e"], data)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t", "a,b", 'say "x"', "d", "e"]
    assert rows[2][:2] == ["0.1", "0.3333333333333333"]  # shortest round-trip digits, not 17
    back = np.array([[float(v) for v in r] for r in rows[1:]])
    assert np.array_equal(back, data, equal_nan=True) and np.signbit(back[0, 3])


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
