"""``flight-diagrams analyze rdd2-hover|cubs2-trim``: the vehicle cases (qualification.analysis_cases), the report
and the command line (qualification.analyze, qualification.analysis_report).

Independent truths: the hover plant's eigenvalues written out from the model (motor poles
-1/tau(0) = -60, rate damping D/J, linear drag -c/m, six integrators; as in
tests/vehicles/test_quadrotor_plant.py, without the quaternion-norm mode that the tangent
reduction removes); the controllability ranks against numpy's rank of [B AB ... A^(n-1) B]
assembled here (time scaled, which leaves the rank unchanged) and against the count of zero
modes the inputs cannot reach; the CUBS2 short-period pair; the command line end to end and
its usage errors (exit 2, one line, no traceback, nothing written). The LTI tools themselves
are tested in tests/controllers/test_lti.py.
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from controllers import lti
from controllers.analysis import tangent_reduction
from qualification import analysis_cases as cases
from qualification import analysis_report as report
from qualification import analyze as an
from vehicles.rdd2.params import RDD2
from vehicles.templates import quadrotor as qt

EXE = [sys.executable, "-m", "qualification.cli", "analyze"]
M = 2.0
J = np.diag(RDD2.inertia_kg_m2)


def run(*args):
    return subprocess.run(EXE + list(args), capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def rdd2():
    summary, series = cases.rdd2_hover(roa_samples=4, roa_sos=None)
    return summary, series


@pytest.fixture(scope="module")
def cubs2():
    return cases.cubs2_trim()


@pytest.fixture(scope="module")
def hover_ab():
    lin = qt.linearize_hover(RDD2, (0.0, 0.0, 10.0))
    Tm = tangent_reduction(qt.hover_state(RDD2, (0.0, 0.0, 10.0))[6:10], 4, extra=0)
    Tp = np.linalg.pinv(Tm)
    return Tp @ lin.A() @ Tm, Tp @ lin.B()


def _values(ms):
    return np.array([complex(m["real"], m["imag"]) for m in ms])


def test_hover_plant_eigenvalues_are_the_analytic_ones(rdd2):
    summary, _ = rdd2
    eig = _values(summary["plant"]["eigenvalues"])
    assert len(eig) == 16 and np.max(np.abs(eig.imag)) <= 1e-9
    # four motors at -1/tau(0) = -60, rate damping D/J (-0.02/Ixx twice, -0.01/Izz), drag -(c + rho CdA eps / 2)/m
    # (c = 0.12, 0.12, 0.18 N s/m; the quadratic drag's speed sqrt(|v|^2 + eps^2), eps = 1e-6 m/s, leaves a
    # 1e-6 slope at rest), six integrators (position and attitude); no quaternion-norm mode
    drag = [-(c + 0.5 * 1.225 * cda * 1e-6) / M for c, cda in ((0.12, 0.06), (0.12, 0.08), (0.18, 0.12))]
    expected = [-60.0] * 4 + [-0.02 / J[0], -0.02 / J[1], -0.01 / J[2]] + drag + [0.0] * 6
    np.testing.assert_allclose(np.sort(eig.real), np.sort(expected), rtol=0, atol=1e-9)
    assert summary["plant"]["tangent_invariance_residual"] < 1e-12
    motor = [m for m in summary["plant"]["eigenvalues"] if m["real"] == pytest.approx(-60.0)]
    assert [m["dominant_states"][0][0] for m in motor] == ["rotor1", "rotor2", "rotor3", "rotor4"]


def test_controllability_ranks_against_numpy(rdd2, hover_ab):
    summary, _ = rdd2
    A, B = hover_ab
    n = A.shape[0]
    a = np.max(np.abs(np.linalg.eigvals(A)))

    def numpy_rank(Bs):
        As, Bs = A / a, Bs / np.max(np.abs(Bs))  # the rank of [B AB ...] is unchanged by these scalings
        return np.linalg.matrix_rank(np.hstack([np.linalg.matrix_power(As, k) @ Bs for k in range(n)]))

    records = {r["inputs"]: r for r in summary["plant"]["controllability"]}
    sets = {"rotor_command (all 4)": B, "rotors 2-4 (rotor 1 out)": B[:, 1:],
            "collective only (every rotor the same command)": B @ np.ones((4, 1))}
    for name, Bs in sets.items():
        assert records[name]["rank"] == numpy_rank(Bs) == lti.kalman_rank(A, B=Bs)["rank"], name
    # by hand: the zero eigenvalue has 4 independent eigenvectors (p.x, p.y, p.z, theta.z), so 4 inputs are
    # needed; 3 rotors leave one zero mode and the dead motor (-60) unreachable; a collective command reaches
    # only the vertical chain (p.z, v_b.z, the collective motor mode)
    assert [records[k]["rank"] for k in sets] == [16, 14, 3]
    lost = sorted((tuple(e[0]), e[1]) for e in records["rotors 2-4 (rotor 1 out)"]["uncontrollable_modes"])
    assert [count for _, count in lost] == [1, 1]
    np.testing.assert_allclose([mode for mode, _ in lost], [(-60.0, 0.0), (0.0, 0.0)], rtol=1e-12, atol=1e-12)
    assert all(r["drake_is_controllable"] == (r["rank"] == 16) for r in records.values())
    # observability: the state port sees everything; position alone misses yaw, yaw rate and one motor mode
    obs = {r["outputs"]: r for r in summary["plant"]["observability"]}
    assert obs["state port (p, v_b, q, omega; 13)"]["rank"] == 16
    assert obs["position (3)"]["rank"] == 13 and obs["position + yaw (4)"]["rank"] == 16


def test_rdd2_closed_loop_and_lqr(rdd2, hover_ab):
    summary, series = rdd2
    cl = summary["closed_loop"]
    assert cl["stable"] and summary["stable"] and cl["sampled_data_check"]["stable"]
    assert cl["slowest"]["real"] == pytest.approx(-0.0163, abs=5e-4)  # rdd2.md §4.1: "the slowest at -0.016 1/s"
    assert len(series["shipped closed loop"]) == 19
    lqr = summary["lqr"]
    assert lqr["stable_lqr"] and lqr["shipped_gain_extraction_residual"] < 1e-9
    K = np.array(lqr["shipped_gain"])
    assert K.shape == (4, 19) and np.all(K[:, 12:16] == 0.0)  # the shipped law does not measure rotor speeds
    # the extracted gain closes the loop on the plant to the shipped eigenvalues
    A, B = hover_ab
    A_aug = np.zeros((19, 19))
    A_aug[:16, :16] = A
    A_aug[16:19, 0:3] = np.diag([-1.0, -1.0, -1.0])  # I' = zeta_p = R^T (p_ref - p): -p at hover, yaw 0
    B_aug = np.vstack([B, np.zeros((3, 4))])
    eig = np.sort_complex(np.linalg.eigvals(A_aug + B_aug @ K))
    np.testing.assert_allclose(eig, np.sort_complex(series["shipped closed loop"]), rtol=1e-6, atol=1e-9)
    assert len(lqr["Q"]["diagonal"]) == 19 and lqr["R"]["diagonal"] == pytest.approx([100.0] * 4)
    cmp_ = lqr["comparison"]
    assert cmp_["norm_difference"] == pytest.approx(np.linalg.norm(np.array(lqr["gain"]) - K))
    assert set(cmp_["by_state_group"]) == {"position", "velocity", "attitude", "body_rate", "rotor_speed", "integral"}


def test_cubs2_short_period_pair_is_stable(cubs2):
    summary, series = cubs2
    sp = summary["plant"]["longitudinal"]["short_period"]
    assert len(sp) == 2 and sp[0]["imag"] == pytest.approx(-sp[1]["imag"]) and sp[0]["imag"] != 0.0
    assert all(m["real"] < 0 for m in sp) and 0.0 < sp[0]["damping_ratio"] < 1.0
    # the pair is among the regulated plant's eigenvalues
    reg = _values(summary["plant"]["regulated_eigenvalues"])
    for m in sp:
        assert np.min(np.abs(reg - complex(m["real"], m["imag"]))) < 1e-9
    assert summary["plant"]["neutral_coupling_into_regulated"] < 1e-12
    assert summary["plant"]["neutral_states"] == ["p.x", "p.y", "p.z", "theta_w.z"]
    cl = summary["closed_loop"]
    assert cl["stable"] and cl["surrogate_jacobian_checks"]["no_clip_active"]
    assert cl["surrogate_jacobian_checks"]["controls_mismatch"] < 1e-9
    np.testing.assert_allclose([m["real"] for m in cl["neutral_eigenvalues"]], 0.0, atol=1e-12)
    ranks = {r["inputs"]: r["rank"] for r in summary["plant"]["controllability"]}
    assert ranks["all four controls"] == 12
    assert summary["lqr"]["stable_lqr"] and len(series["LQR closed loop"]) == 8


def test_report_values_are_json_safe_and_eigenvalues_read_as_written():
    raw = {"nan": np.float64(float("nan")), "inf": float("inf"), "array": np.array([[1.5, 2.0]]), "pair": 1 - 2j,
           3: np.bool_(True), "count": np.int64(4), "nested": ({"x": np.float32(0.5)},)}
    safe = report.json_safe(raw)
    assert safe == {"nan": None, "inf": None, "array": [[1.5, 2.0]], "pair": [1.0, -2.0], "3": True, "count": 4,
                    "nested": [{"x": 0.5}]}
    assert type(safe["count"]) is int and type(safe["3"]) is bool
    json.dumps(safe, allow_nan=False)  # no NaN, no numpy types left
    assert report.eigenvalue_text({"real": -0.9197, "imag": 1.52}) == "-0.9197 + 1.52j"
    assert report.eigenvalue_text({"real": -1.0, "imag": -2.0}) == "-1 - 2j"
    assert report.eigenvalue_text({"real": -0.016292, "imag": 0.0}) == "-0.01629"


def test_cli_end_to_end(tmp_path):
    out = tmp_path / "hover"
    p = run("rdd2-hover", "--out", str(out), "--roa-samples", "4")
    assert p.returncode == 0, p.stdout + p.stderr
    assert sorted(f.name for f in out.iterdir()) == ["poles.png", "summary.json", "summary.md"]
    data = json.loads((out / "summary.json").read_text())
    assert data["schema"] == "flight-diagrams-analysis-v1" and data["exit_code"] == 0
    assert data["region_of_attraction"]["sampled"]["samples"] == 4
    assert data["region_of_attraction"]["assumptions"]
    assert all(v >= 0 for v in data["timings_s"].values())
    assert (out / "poles.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (out / "summary.md").read_text()
    assert "## Region of attraction" in md and "## LQR design vs shipped gains" in md
    p = run("cubs2-trim", "--out", str(tmp_path / "trim"), "--airspeed", "5.5")
    assert p.returncode == 0, p.stdout + p.stderr
    data = json.loads((tmp_path / "trim" / "summary.json").read_text())
    assert data["operating_point"]["airspeed_m_s"] == 5.5 and "region_of_attraction" not in data


@pytest.mark.parametrize("args", [
    ["no-such-case"],
    [],
    ["rdd2-hover", "--airspeed", "5"],
    ["cubs2-trim", "--roa-samples", "3"],
    ["rdd2-hover", "--roa-samples", "0"],
    ["rdd2-hover", "--roa-sos", "mosek"],
    ["cubs2-trim", "--airspeed", "2.0"],  # below the elevator's trim limit (cubs2.md §2.6)
    ["cubs2-trim", "--airspeed", "nan"],
])
def test_usage_errors_exit_2(tmp_path, args):
    out = tmp_path / "out"
    p = run(*args, "--out", str(out))
    assert p.returncode == 2, p.stdout + p.stderr
    assert "Traceback" not in p.stderr
    assert not out.exists()
    if not p.stderr.startswith("usage:"):
        assert len(p.stderr.strip().splitlines()) == 1 and p.stderr.startswith("flight-diagrams analyze: ")


def test_output_folder_that_is_a_file_exits_2(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    p = run("cubs2-trim", "--out", str(f))
    assert p.returncode == 2 and "is not a folder" in p.stderr and "Traceback" not in p.stderr


def test_an_unstable_closed_loop_exits_1(tmp_path, monkeypatch):
    real = cases.cubs2_trim

    def unstable(airspeed_m_s=cases.DEFAULT_AIRSPEED_M_S):
        summary, series = real(airspeed_m_s)
        summary["stable"] = False  # as if the regulated closed loop had a right-half-plane pole
        return summary, series

    monkeypatch.setattr(cases, "cubs2_trim", unstable)
    lines = []

    class Stream:
        def write(self, s):
            lines.append(s)

    assert an.run("cubs2-trim", tmp_path, stream=Stream()) == 1
    assert json.loads((tmp_path / "summary.json").read_text())["exit_code"] == 1
    assert "UNSTABLE" in "".join(lines)
