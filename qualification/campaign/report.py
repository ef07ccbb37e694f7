"""Campaign outputs: the rows as Parquet and CSV, the figures, ``summary.json`` and a self-contained HTML report.

Every file is written atomically (:mod:`qualification.artifacts`). Rows are sorted by run; columns in the
order ``run, status, error, failed_criteria, wall_time_s, mission_file``, the parameters, the criteria, the
metrics (a column a run lacks, e.g. a fault criterion of a run without the fault, is null). Figures: the
histograms of the error quantities (passed and failed runs stacked), the dispersed parameters most linked with
failure and the errors (at most eight, by Spearman rank correlation) against the
navigation error, the landing error and the mean NEES (failed runs marked), and the pass rate of every
criterion with its Wilson interval. The HTML page embeds them (base64 PNG, as the mission reports do).
"""

from __future__ import annotations

import base64
import csv
import html
import io
import json
import math
from pathlib import Path

import numpy as np

from qualification import artifacts
from qualification.reports import STYLE

from . import aggregate

LEADING = ("run", "status", "error", "failed_criteria", "wall_time_s", "mission_file")
SCATTER_TARGETS = {"max navigation error [m]": "metric.max_navigation_error_m",
                   "landing error [m]": "criterion.landing_position.value",
                   "mean NEES": "criterion.nees_mean.value"}
MAX_SCATTER_PARAMETERS = 8
"""The scatter figure shows the parameters most linked with failure and the errors (Spearman, aggregate.drivers)."""


def column_order(rows) -> list[str]:
    seen = {}
    for row in rows:
        for key in row:
            seen.setdefault(key, None)
    rank = {"param": 1, "criterion": 2, "metric": 3}
    rest = sorted((k for k in seen if k not in LEADING), key=lambda k: rank.get(k.split(".", 1)[0], 4))
    return [k for k in LEADING if k in seen] + rest


def _array(values):
    import pyarrow as pa

    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError, OverflowError):
        return pa.array([None if v is None else str(v) for v in values], type=pa.string())


def write_rows(folder: Path, rows) -> tuple[Path, Path]:
    """``rows.parquet`` and ``rows.csv`` of the rows (sorted by run)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = sorted(rows, key=lambda r: r["run"])
    names = column_order(rows)
    table = pa.table({name: _array([row.get(name) for row in rows]) for name in names})
    parquet, text = folder / "rows.parquet", folder / "rows.csv"
    with artifacts.atomic_path(parquet) as tmp:
        pq.write_table(table, tmp)
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(names)
    for row in rows:
        writer.writerow(["" if row.get(n) is None else repr(row[n]) if isinstance(row[n], float) else row[n]
                         for n in names])
    artifacts.write_text(text, buffer.getvalue())
    return parquet, text


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _values(rows, column):
    ok = [r for r in rows if aggregate.finite(r.get(column))]
    return (np.array([r[column] for r in ok], dtype=float), np.array([r["status"] == "passed" for r in ok], dtype=bool))


def histograms(rows):
    plt = _pyplot()
    targets = {**{k.replace("_", " "): c for k, c in aggregate.QUANTITIES.items()}, "mean NEES": "criterion.nees_mean.value"}
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5), dpi=90, layout="constrained")
    for ax, (label, column) in zip(axes.flat, targets.items()):
        values, passed = _values(rows, column)
        if values.size:
            bins = np.histogram_bin_edges(values, bins=min(30, max(5, values.size // 3)))
            ax.hist([values[passed], values[~passed]], bins=bins, stacked=True, color=["#1a7f37", "#c0392b"],
                    label=["passed", "failed"])
            ax.legend()
        ax.set_title(label), ax.set_ylabel("runs"), ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(targets):]:
        ax.axis("off")
    fig.suptitle("distributions over the runs")
    return fig


def scatter(rows, parameters):
    plt = _pyplot()
    parameters = parameters[:MAX_SCATTER_PARAMETERS]
    n = max(1, len(parameters))
    fig, axes = plt.subplots(n, len(SCATTER_TARGETS), figsize=(12, 2.4 * n), dpi=80, squeeze=False,
                             layout="constrained")
    for i, column in enumerate(parameters):
        for j, (label, target) in enumerate(SCATTER_TARGETS.items()):
            ax = axes[i, j]
            pts = [(r[column], r[target], r["status"] == "passed") for r in rows
                   if aggregate.finite(r.get(column)) and aggregate.finite(r.get(target))]
            if pts:
                x, y, ok = (np.array(v) for v in zip(*pts))
                ax.scatter(x[ok], y[ok], s=12, color="#1a7f37", label="passed")
                ax.scatter(x[~ok], y[~ok], s=18, marker="x", color="#c0392b", label="failed")
            ax.set_xlabel(column[len("param."):]), ax.set_ylabel(label), ax.grid(alpha=0.3)
    if axes[0, 0].get_legend_handles_labels()[0]:
        axes[0, 0].legend()
    fig.suptitle("criteria against the dispersed parameters")
    return fig


def pass_rate_figure(rates: dict):
    plt = _pyplot()
    names = list(rates["criteria"])
    fig, ax = plt.subplots(figsize=(12, max(3, 0.28 * len(names) + 1)), dpi=100, layout="constrained")
    y = np.arange(len(names))
    rate = np.array([rates["criteria"][n]["rate"] for n in names])
    lo = np.array([rates["criteria"][n]["wilson_95"][0] for n in names])
    hi = np.array([rates["criteria"][n]["wilson_95"][1] for n in names])
    ax.barh(y, rate, color="#4c78a8")
    ax.errorbar(rate, y, xerr=[rate - lo, hi - rate], fmt="none", color="black", capsize=3)
    ax.set_yticks(y, names), ax.invert_yaxis(), ax.set_xlim(0, 1.02), ax.set_xlabel("pass rate (Wilson 95 %)")
    ax.grid(alpha=0.3, axis="x")
    return fig


def _png(fig, path: Path) -> Path:
    artifacts.save_figure(fig, path, dpi=fig.dpi)
    _pyplot().close(fig)
    return path


def _fmt(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _table(header, rows) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{cell}</td>" for cell in row) + "</tr>" for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def html_report(title: str, meta: dict, summary: dict, images: dict) -> str:
    e = html.escape
    rates = summary["pass_rates"]
    overall = rates["overall"]
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(title)}</title><style>{STYLE}</style>"
             f"</head><body><h1>{e(title)}</h1>",
             _table(["", ""], [[e(k), e(_fmt(v))] for k, v in meta.items()]),
             f"<p>Overall: <b>{overall['passed']} of {overall['runs']}</b> runs passed every criterion "
             f"({_fmt(overall['rate'])}, Wilson 95 % [{_fmt(overall['wilson_95'][0])}, "
             f"{_fmt(overall['wilson_95'][1])}]); {rates['errors']} runs raised.</p>",
             "<h2>Pass rate per criterion</h2>",
             _table(["criterion", "passed", "runs", "rate", "Wilson 95 %"],
                    [[e(n), r["passed"], r["runs"], _fmt(r["rate"]),
                      f"[{_fmt(r['wilson_95'][0])}, {_fmt(r['wilson_95'][1])}]"] for n, r in rates["criteria"].items()]),
             "<h2>Percentiles</h2>",
             _table(["quantity", "runs"] + [f"p{q}" for q in aggregate.PERCENTILES],
                    [[e(q), v["runs"]] + [_fmt(v[f"p{p}"]) for p in aggregate.PERCENTILES]
                     for q, v in summary["percentiles"].items()]),
             "<h2>Consistency across runs (pooled)</h2>",
             _table(["statistic", "runs", "pooled dof", "pooled mean", "chi-square 95 % band", "inside"],
                    [[e(n), v["runs"], _fmt(v["pooled_dof"]), _fmt(v["mean"]) + (" (per dof)" if v["per_dof"] else ""),
                      f"[{_fmt(v['band_95'][0])}, {_fmt(v['band_95'][1])}]",
                      "<span class=pass>yes</span>" if v["inside"] else "<span class=fail>no</span>"]
                     for n, v in summary["consistency"].items()]),
             "<h2>What drives failures (Spearman rank correlation)</h2>",
             _table(["parameter", "failed"] + list(aggregate.QUANTITIES),
                    [[e(d["parameter"])] + [_fmt(d[k]) for k in ["failed", *aggregate.QUANTITIES]]
                     for d in summary["drivers"]]),
             "<h2>Worst runs</h2>",
             _table(["run", "status", "failed criteria / error", "max nav error [m]", "landing error [m]", "replay"],
                    [[w["run"], e(w["status"]), e(w["failed"]), _fmt(w["max_navigation_error_m"]),
                      _fmt(w["landing_error_m"]), f"<code>{e(w['command'])}</code>"] for w in summary["worst"]]),
             "<p>Rows: <a href='rows.parquet'>rows.parquet</a>, <a href='rows.csv'>rows.csv</a>; "
             "aggregates: <a href='summary.json'>summary.json</a>.</p>"]
    for name, path in images.items():
        data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
        parts.append(f"<h2>{e(name)}</h2><img alt='{e(name)}' src='data:image/png;base64,{data}'>")
    parts.append("</body></html>")
    return "\n".join(parts)


def _strict(value):
    """``value`` with every NaN or infinity as None (strict JSON has neither)."""
    if isinstance(value, dict):
        return {k: _strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write(folder: Path, rows, summary: dict, meta: dict, title: str) -> dict:
    """Every output of a finished campaign in ``folder``; returns ``{what: path}``."""
    folder = Path(folder)
    parquet, text = write_rows(folder, rows)
    plots = folder / "plots"
    strength = {f"param.{d['parameter']}": max([abs(v) for k, v in d.items() if k != "parameter" and v is not None],
                                                default=0.0) for d in summary["drivers"]}
    params = sorted(aggregate.parameter_columns(rows), key=lambda c: -strength.get(c, 0.0))
    images = {"distributions": _png(histograms(rows), plots / "histograms.png"),
              "pass rates": _png(pass_rate_figure(summary["pass_rates"]), plots / "pass_rates.png")}
    if params:
        images["parameters against criteria"] = _png(scatter(rows, params), plots / "scatter.png")
    summary_path = artifacts.write_text(folder / "summary.json",
                                        json.dumps(_strict({"campaign": meta, **summary}), indent=2,
                                                   default=str, allow_nan=False) + "\n")
    page = artifacts.write_text(folder / "report.html", html_report(title, meta, summary, images))
    return {"rows.parquet": parquet, "rows.csv": text, "summary.json": summary_path, "report.html": page, **images}
