"""Campaign statistics from the rows: pass rates with Wilson intervals, percentiles, pooled NEES/NIS, worst runs.

* **Pass rates** (:func:`wilson`): ``k`` of ``n`` runs passed; the Wilson score interval at 95 %,
  ``(p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)``, which stays inside [0, 1] and keeps its
  coverage at small ``n`` and at ``p`` near 0 or 1 (where the normal interval collapses). Per criterion over
  the runs that evaluated it; overall over every run (a run that raised counts as failed).
* **Percentiles** of the navigation error (the largest and the RMS of each run), the landing error and the
  tilt over the runs that flew.
* **Pooled consistency**: run ``i`` reports the mean NEES ``m_i`` of ``n`` dof over ``N_i`` effectively
  independent ticks (:func:`qualification.rdd2.consistency_checks`), ``m_i ~ chi2(n N_i) / N_i``; the
  pooled mean ``sum N_i m_i / sum N_i`` is then ``chi2(n sum N_i) / sum N_i``: its band is the chi-square
  band of the pooled ``n sum N_i`` degrees of freedom (:func:`qualification.consistency.chi_square_mean_band`,
  two-sided 95 %). The same for the NIS per dof (``N_i`` corrections) and the velocity NEES.
* **Drivers**: Spearman's rank correlation of every dispersed parameter (but the noise seed) with failure and with the error
  metrics (which parameters drive failures).
* **Worst runs**: failed first (most failed criteria), then by navigation error; each with its replay command.
"""

from __future__ import annotations

import math
import shlex

import numpy as np

from qualification import consistency

from .parameters import PARAMETERS

Z_95 = 1.959963984540054
"""The two-sided 95 % standard normal quantile."""
BAND_ALPHA = 0.05
"""The pooled consistency bands are two-sided 95 %."""
PERCENTILES = (5, 25, 50, 75, 95, 99, 100)
QUANTITIES = {
    "max_navigation_error_m": "metric.max_navigation_error_m",
    "rms_navigation_error_m": "metric.rms_navigation_error_m",
    "landing_error_m": "criterion.landing_position.value",
    "max_tilt_deg": "metric.max_tilt_deg",
}
"""The percentile table: quantity -> row column."""
POOLED = {
    "nees": ("criterion.nees_mean.value", "metric.consistency_samples.nees", 6, False),
    "nees_velocity": ("metric.velocity_consistency.nees_velocity_mean",
                      "metric.velocity_consistency.effective_ticks", 3, False),
}
"""Pooled statistics: name -> (mean column, samples column, dof, per-dof mean); the NIS per dimension is added
from the columns present (``criterion.nis_mean_dof<m>.value``)."""
WORST = 10


def finite(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def wilson(passed: int, runs: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of ``passed`` successes in ``runs`` trials (module docstring)."""
    if runs <= 0:
        return 0.0, 1.0
    p = passed / runs
    denominator = 1.0 + z * z / runs
    centre = (p + z * z / (2 * runs)) / denominator
    half = z / denominator * math.sqrt(p * (1.0 - p) / runs + z * z / (4.0 * runs * runs))
    return max(0.0, centre - half), min(1.0, centre + half)


def criteria_names(rows) -> list[str]:
    """Every criterion of the rows, in order of first appearance."""
    names = {}
    for row in rows:
        for key in row:
            if key.startswith("criterion.") and key.endswith(".passed"):
                names.setdefault(key[len("criterion."):-len(".passed")], None)
    return list(names)


def parameter_columns(rows) -> list[str]:
    """The drawn parameters' columns, in order of first appearance, without the noise seeds (a seed's value
    has no order that could drive anything)."""
    names = {}
    for row in rows:
        for key in row:
            if key.startswith("param.") and not _is_seed(key):
                names.setdefault(key, None)
    return list(names)


def _is_seed(column: str) -> bool:
    parameter = PARAMETERS.get(column[len("param."):].split("[", 1)[0])
    return parameter is not None and parameter.integer


def _rate(passed: int, runs: int) -> dict:
    lo, hi = wilson(passed, runs)
    return {"passed": passed, "runs": runs, "rate": passed / runs if runs else float("nan"), "wilson_95": [lo, hi]}


def pass_rates(rows) -> dict:
    """``{"overall": ..., "criteria": {name: ...}}``: passed, runs, rate and the Wilson 95 % interval."""
    criteria = {}
    for name in criteria_names(rows):
        verdicts = [row[f"criterion.{name}.passed"] for row in rows if f"criterion.{name}.passed" in row]
        criteria[name] = _rate(sum(bool(v) for v in verdicts), len(verdicts))
    return {"overall": _rate(sum(row["status"] == "passed" for row in rows), len(rows)), "criteria": criteria,
            "errors": sum(row["status"] == "error" for row in rows)}


def percentiles(rows) -> dict:
    """Per quantity of :data:`QUANTITIES`: the runs it was measured in and its :data:`PERCENTILES`."""
    out = {}
    for quantity, column in QUANTITIES.items():
        values = np.array([row[column] for row in rows if finite(row.get(column))], dtype=float)
        out[quantity] = {"runs": int(values.size),
                         **{f"p{q}": (float(np.percentile(values, q)) if values.size else None) for q in PERCENTILES}}
    return out


def pooled(rows) -> dict:
    """The pooled NEES, velocity NEES and NIS per dimension with their 95 % chi-square bands (module docstring)."""
    specs = dict(POOLED)
    for name in criteria_names(rows):
        if name.startswith("nis_mean_dof"):
            m = int(name[len("nis_mean_dof"):])
            specs[f"nis_dof{m}"] = (f"criterion.{name}.value", f"metric.consistency_samples.nis_dof{m}", m, True)
    out = {}
    for name, (mean_column, samples_column, dof, per_dof) in specs.items():
        pairs = [(row[mean_column], row[samples_column]) for row in rows
                 if finite(row.get(mean_column)) and finite(row.get(samples_column)) and row[samples_column] > 0]
        if not pairs:
            continue
        means, samples = np.array(pairs, dtype=float).T
        total = float(np.sum(samples))
        mean = float(np.sum(means * samples) / total)
        lo, hi = consistency.chi_square_mean_band(dof, total, BAND_ALPHA)
        if per_dof:
            lo, hi = lo / dof, hi / dof
        out[name] = {"runs": len(pairs), "dof": dof, "pooled_samples": total, "pooled_dof": dof * total,
                     "mean": mean, "band_95": [lo, hi], "inside": bool(lo <= mean <= hi),
                     "per_dof": per_dof}
    return out


def drivers(rows) -> list[dict]:
    """Spearman's rho of every parameter column with failure and the :data:`QUANTITIES` (finite pairs, >= 3,
    neither side constant), sorted by the strength of the link with failure, then with the errors."""
    from scipy.stats import spearmanr

    flown = [row for row in rows if row["status"] != "error"]
    targets = {"failed": lambda row: float(row["status"] != "passed"),
               **{q: (lambda row, c=c: row.get(c)) for q, c in QUANTITIES.items()}}
    out = []
    for column in parameter_columns(rows):
        entry = {"parameter": column[len("param."):]}
        for target, get in targets.items():
            pairs = np.array([(row[column], get(row)) for row in flown
                              if finite(row.get(column)) and finite(get(row))], dtype=float).reshape(-1, 2)
            rho = None
            if len(pairs) >= 3 and np.ptp(pairs[:, 0]) > 0 and np.ptp(pairs[:, 1]) > 0:
                rho = float(spearmanr(pairs[:, 0], pairs[:, 1]).statistic)
            entry[target] = rho
        out.append(entry)
    def strength(entry):
        failed = entry["failed"]
        others = [abs(v) for k, v in entry.items() if k not in ("parameter", "failed") and v is not None]
        return (-abs(failed) if failed is not None else 0.0, -max(others, default=0.0))

    return sorted(out, key=strength)


def replay_command(vehicle: str, out, mission_label: str) -> str:
    """The command that flies one run's mission file alone."""
    return f"flight-diagrams qualify {vehicle} --mission {shlex.quote(str(out / mission_label))}"


def worst(rows, vehicle: str, out, count: int = WORST) -> list[dict]:
    """The ``count`` worst runs (module docstring) with their replay commands."""
    def key(row):
        error = row.get("metric.max_navigation_error_m")
        failed = len([f for f in row.get("failed_criteria", "").split(",") if f])
        return (row["status"] == "passed", row["status"] != "error", -failed, -(error if finite(error) else math.inf))

    out_rows = []
    for row in sorted(rows, key=key)[:count]:
        out_rows.append({"run": row["run"], "status": row["status"],
                         "failed": row["error"] if row["status"] == "error" else row.get("failed_criteria", ""),
                         "max_navigation_error_m": row.get("metric.max_navigation_error_m"),
                         "landing_error_m": row.get("criterion.landing_position.value"),
                         "command": replay_command(vehicle, out, row["mission_file"])})
    return out_rows


def summary(rows, vehicle: str, out) -> dict:
    """Every aggregate of the rows (the campaign's ``summary.json``)."""
    rows = sorted(rows, key=lambda r: r["run"])
    walls = [row["wall_time_s"] for row in rows if finite(row.get("wall_time_s"))]
    return {"runs": len(rows), "pass_rates": pass_rates(rows), "percentiles": percentiles(rows),
            "consistency": pooled(rows), "drivers": drivers(rows), "worst": worst(rows, vehicle, out),
            "wall_time_s": {"total": float(np.sum(walls)) if walls else 0.0,
                            "mean": float(np.mean(walls)) if walls else None}}
