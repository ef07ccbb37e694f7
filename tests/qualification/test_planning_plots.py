"""``flight-diagrams plots``: the eight gallery files, their contents, and a bad output folder."""

import csv
import subprocess
import sys

import numpy as np
import pytest

from planning import dubins
from qualification import planning_plots

FILES = [
    "dubins_families_res.csv", "dubins_aircraft_flightplan_res.csv", "dubins_polynomial_examples_res.csv",
    "dubins_families.png", "dubins_aircraft_flightplan.png", "dubins_polynomial_continuity.png",
    "dubins_bank_angle.png", "dubins_polynomial_paper_examples.png",
]


@pytest.fixture(scope="module")
def gallery(tmp_path_factory):
    out = tmp_path_factory.mktemp("planning")
    written = planning_plots.write_all(out)
    return out, written


def read_csv(path):
    rows = list(csv.reader(open(path)))
    return rows[0], np.array(rows[1:], dtype=float)


def test_writes_the_eight_files(gallery):
    out, written = gallery
    assert sorted(p.name for p in written) == sorted(FILES)
    assert sorted(p.name for p in out.iterdir()) == sorted(FILES)  # no temporary files left
    for name in FILES:
        assert (out / name).stat().st_size > 1000


def test_pngs_have_the_specified_size(gallery):
    import matplotlib.image as mpimg

    out, _ = gallery
    for name, shape in (("dubins_families.png", (1000, 1600)), ("dubins_polynomial_paper_examples.png", (1280, 1600))):
        image = mpimg.imread(out / name)
        assert image.shape[:2] == shape
        assert image[..., :3].std() > 0.05  # not blank


def test_family_csv_reaches_the_goal_with_every_word(gallery):
    columns, data = read_csv(gallery[0] / "dubins_families_res.csv")
    assert data.shape == (401, 1 + 6 * 3)
    np.testing.assert_allclose(data[:, 0], np.linspace(0, 1, 401))
    for family in dubins.Family:
        name = family.value.lower()
        end = data[-1, [columns.index(f"{name}.x"), columns.index(f"{name}.y")]]
        np.testing.assert_allclose(end, [2.0, 1.0], atol=2e-8)


def test_flight_plan_csv_is_closed_and_flat_at_waypoints(gallery):
    columns, data = read_csv(gallery[0] / "dubins_aircraft_flightplan_res.csv")
    assert data.shape[0] == 401
    col = lambda name: data[:, columns.index(name)]  # noqa: E731
    for i in range(1, 7):
        for name in ("curvature", "coordinatedBankAngle"):
            assert abs(col(f"leg[{i}].{name}")[0]) < 2e-8 and abs(col(f"leg[{i}].{name}")[-1]) < 2e-8
        if i < 6:  # each leg ends where the next starts
            a = (col(f"leg[{i}].smoothX")[-1], col(f"leg[{i}].smoothY")[-1])
            b = (col(f"leg[{i + 1}].smoothX")[0], col(f"leg[{i + 1}].smoothY")[0])
            np.testing.assert_allclose(a, b, atol=1e-8)
    np.testing.assert_allclose((col("leg[6].smoothX")[-1], col("leg[6].smoothY")[-1]), (0, 0), atol=1e-8)
    assert set(np.unique(col("leg[3].nominalSegmentIndex"))) <= {1.0, 2.0, 3.0}


def test_cli_plots_and_bad_output_folder(tmp_path):
    out = tmp_path / "gallery"
    ok = subprocess.run([sys.executable, "-m", "qualification.cli", "plots", "--out", str(out)],
                        capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0, ok.stderr
    assert len(ok.stdout.split()) == 8
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    bad = subprocess.run([sys.executable, "-m", "qualification.cli", "plots", "--out", str(blocker / "x")],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2
    assert "flight-diagrams plots:" in bad.stderr and "Traceback" not in bad.stderr
