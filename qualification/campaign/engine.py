"""Run a campaign: draw every run, write its mission file, fly the runs on an executor, journal, aggregate, report.

:func:`run` is what ``flight-diagrams campaign`` does. Before anything flies: the campaign file is
validated (:mod:`qualification.campaign.spec`), the folder is claimed by its journal
(:mod:`qualification.campaign.journal`; ``resume`` continues a journal of the same campaign and redoes no
run it holds, a run that raised included), and each remaining run's mission file is written
(:mod:`qualification.campaign.draw`). The runs go to the executor (:mod:`qualification.campaign.executors`)
with their mission text, so a worker on another machine needs no shared folder; each row is journaled the
moment it arrives. When every run has a row, the outputs are written (:mod:`qualification.campaign.report`).
Exit code: 0 when the fraction of runs passing every criterion is at least the campaign's ``min_pass_rate``
(default 0: the campaign is evidence, not a verdict), 1 otherwise.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from . import aggregate, draw, executors, journal, report
from .progress import ProgressBar
from .spec import Campaign


def tasks(campaign: Campaign, out: Path, total: int, finished) -> list[dict]:
    """The tasks of the runs ``0 .. total - 1`` not in ``finished``, each mission file written."""
    out_tasks = []
    for run in range(total):
        if run in finished:
            continue
        values = draw.draw(campaign, run)
        path = draw.mission_path(out, run)
        data = draw.mission_table(campaign, run, values)
        draw.write_mission(path, data)
        out_tasks.append({"run": run, "mission_file": str(path.resolve()), "mission_label": str(path.relative_to(out)),
                          "mission_text": path.read_text(encoding="utf-8"), "parameters": draw.columns(values)})
    return out_tasks


def console_summary(summary: dict, folder: Path) -> str:
    rates = summary["pass_rates"]
    o = rates["overall"]
    lines = [f"passed {o['passed']} of {o['runs']} runs ({100 * o['rate']:.1f} %, Wilson 95 % "
             f"[{100 * o['wilson_95'][0]:.1f}, {100 * o['wilson_95'][1]:.1f}] %); {rates['errors']} raised"]
    failing = {n: r for n, r in rates["criteria"].items() if r["passed"] < r["runs"]}
    for name, r in failing.items():
        lines.append(f"  {name:<40} {r['passed']:>5}/{r['runs']:<5} [{r['wilson_95'][0]:.3f}, {r['wilson_95'][1]:.3f}]")
    for q, v in summary["percentiles"].items():
        if v["runs"]:
            lines.append(f"  {q:<28} p50 {v['p50']:.4g}  p95 {v['p95']:.4g}  max {v['p100']:.4g}")
    for name, v in summary["consistency"].items():
        lines.append(f"  pooled {name:<21} {v['mean']:.4g} in [{v['band_95'][0]:.4g}, {v['band_95'][1]:.4g}]: "
                     f"{'inside' if v['inside'] else 'OUTSIDE'} ({v['runs']} runs, {v['pooled_dof']:.0f} dof)")
    worst = [w for w in summary["worst"] if w["status"] != "passed"][:5]
    if worst:
        lines.append("worst runs:")
        lines += [f"  run {w['run']}: {w['failed'][:100]}\n    {w['command']}" for w in worst]
    lines.append(f"report: {folder / 'report.html'}")
    return "\n".join(lines)


def run(campaign: Campaign, out, executor: str = "local", workers: int | None = None, address: str | None = None,
        runs: int | None = None, resume: bool = False, stream=None, progress_stream=None) -> int:
    """Run ``campaign`` into the folder ``out`` (module docstring); returns the exit code."""
    stream = stream or sys.stdout
    out = Path(out)
    total = campaign.runs if runs is None else runs
    if isinstance(total, bool) or not isinstance(total, int) or not 1 <= total <= 100_000:
        raise ValueError(f"--runs must be an integer in [1, 100000], got {total!r}")
    executors.check(executor, workers, address)
    pool = None
    identity = {"name": campaign.name, "fingerprint": campaign.fingerprint}
    book, earlier = journal.open_journal(out, identity, resume)
    rows = {r["run"]: r for r in earlier}
    try:
        todo = tasks(campaign, out, total, set(rows))
        done = [r for i, r in rows.items() if i < total]
        print(f"campaign {campaign.name}: {total} runs of {campaign.base.mission.vehicle}/{campaign.base.mission.name}"
              f" ({len(done)} already done, {len(todo)} to fly) on the {executor} executor", file=stream, flush=True)
        start = time.perf_counter()
        if todo:
            pool = executors.executor(executor, workers, address)
            bar = ProgressBar(total, len(done), sum(r["status"] == "passed" for r in done), progress_stream)
            try:
                for row in pool.rows(todo):
                    book.append(row)
                    rows[row["run"]] = row
                    bar.update(row)
            finally:
                pool.close()
        wall = time.perf_counter() - start
    finally:
        book.close()
    selected = [rows[i] for i in range(total)]
    vehicle = campaign.base.mission.vehicle
    summary = aggregate.summary(selected, vehicle, out)
    meta = {"campaign": campaign.name, "description": campaign.description, "file": campaign.source,
            "mission": f"{vehicle}/{campaign.base.mission.name} ({campaign.base.path})", "runs": total,
            "campaign seed": campaign.seed, "duration_s": campaign.base.duration_s, "executor": executor,
            "workers": pool.workers if pool else workers, "wall time of this session [s]": round(wall, 3),
            "resumed rows": len(earlier), "fingerprint": campaign.fingerprint}
    report.write(out, selected, summary, meta, f"Campaign {campaign.name}")
    print(console_summary(summary, out), file=stream, flush=True)
    return 0 if summary["pass_rates"]["overall"]["rate"] >= campaign.min_pass_rate else 1
