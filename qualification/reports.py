"""Reports: per-mission JSON and self-contained HTML, vehicle summaries, and the console table.

HTML reports embed their PNG plots (base64), so a report is one file that opens
anywhere; every file is written atomically (qualification.artifacts).
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

from . import artifacts, provenance
from .checks import Check


def _json(path, payload) -> Path:
    return artifacts.write_text(path, json.dumps(payload, indent=2, sort_keys=False, default=str) + "\n")


def _check_rows(checks) -> str:
    rows = []
    for c in checks:
        verdict = '<td class="pass">PASS</td>' if c.passed else '<td class="fail">FAIL</td>'
        rows.append(f"<tr><td>{html.escape(c.stage)}</td><td>{html.escape(c.name)}</td>{verdict}"
                    f"<td>{html.escape(c.describe())}</td></tr>")
    return "\n".join(rows)


STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em; max-width: 72em; color: #202020; }
table { border-collapse: collapse; margin: 1em 0; } td, th { border: 1px solid #ccc; padding: 0.3em 0.6em; text-align: left; }
th { background: #f0f0f0; } .pass { color: #1a7f37; font-weight: bold; } .fail { color: #c0392b; font-weight: bold; }
img { max-width: 100%; border: 1px solid #ddd; margin: 0.5em 0; } .meta { color: #555; font-size: 0.9em; }
"""


def html_page(title: str, intro: str, checks, metrics: dict, images: dict, links: dict | None = None, meta: dict | None = None) -> str:
    """A self-contained page: title, verdict, checks table, metrics, links, embedded PNGs."""
    passed = all(c.passed for c in checks)
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
             f"<style>{STYLE}</style></head><body>", f"<h1>{html.escape(title)}</h1>",
             f"<p>{html.escape(intro)}</p>",
             f"<p>Verdict: {'<span class=pass>PASS</span>' if passed else '<span class=fail>FAIL</span>'} "
             f"({sum(c.passed for c in checks)} of {len(checks)} checks passed)</p>",
             "<h2>Checks</h2><table><tr><th>stage</th><th>check</th><th>result</th><th>measured</th></tr>",
             _check_rows(checks), "</table>"]
    if metrics:
        parts.append("<h2>Metrics</h2><table><tr><th>metric</th><th>value</th></tr>")
        parts += [f"<tr><td>{html.escape(k)}</td><td>{html.escape(f'{v:.6g}' if isinstance(v, float) else str(v))}</td></tr>"
                  for k, v in metrics.items()]
        parts.append("</table>")
    if links:
        parts.append("<h2>Files</h2><ul>" + "".join(f"<li><a href='{html.escape(href)}'>{html.escape(text)}</a></li>"
                                                    for text, href in links.items()) + "</ul>")
    for name, path in images.items():
        data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
        parts.append(f"<h2>{html.escape(name)}</h2><img alt='{html.escape(name)}' src='data:image/png;base64,{data}'>")
    if meta:
        parts.append("<h2>Provenance</h2><pre class=meta>" + html.escape(json.dumps(meta, indent=2, default=str)) + "</pre>")
    parts.append("</body></html>")
    return "\n".join(parts)


def write_mission(out_dir, vehicle: str, mission: str, checks: list[Check], metrics: dict, trace=None,
                  trajectory=None, figures: dict | None = None, description: str = "", extra_files=(),
                  playback_html: str | None = None) -> list[Path]:
    """Write one mission's artifacts (architecture.md §4) into ``out_dir``; returns the paths written.

    trace.csv, trajectory.csv, plots/*.png, report.json, report.html and provenance.json (last,
    with the SHA-256 of all the others and of ``extra_files``, vehicle-specific files the caller
    already wrote into the folder). ``playback_html``, when given (:func:`qualification.playback.for_report`),
    is written as playback.html, linked from report.html and listed in the provenance.
    """
    import matplotlib.pyplot as plt

    from .trajectory_log import write_log

    out = Path(out_dir)
    written = []
    if trace is not None:
        written.append(trace.write_csv(out / "trace.csv"))
    if trajectory is not None:
        written.append(write_log(out / "trajectory.csv", trajectory))
    images = {}
    for name, fig in (figures or {}).items():
        path = artifacts.save_figure(fig, out / "plots" / f"{name}.png")
        plt.close(fig)
        images[name] = path
        written.append(path)
    state = provenance.git_state()
    payload = {"vehicle": vehicle, "mission": mission, "description": description,
               "passed": all(c.passed for c in checks), "checks": [c.as_dict() for c in checks],
               "metrics": metrics, "git": state}
    written.append(_json(out / "report.json", payload))
    links = {"trace.csv": "trace.csv", "trajectory.csv": "trajectory.csv"} if trace is not None else {}
    if playback_html is not None:
        written.append(artifacts.write_text(out / "playback.html", playback_html))
        links["playback.html (3-D flight playback)"] = "playback.html"
    page = html_page(f"{vehicle.upper()} mission {mission}", description, checks, metrics, images, links, {"git": state})
    written.append(artifacts.write_text(out / "report.html", page))
    record = provenance.record(written + [Path(p) for p in extra_files], {"vehicle": vehicle, "mission": mission})
    written.append(_json(out / "provenance.json", record))
    return written


def write_summary(out_dir, vehicle: str, results: dict, checks: list[Check], metrics: dict, title: str, intro: str,
                  figures: dict | None = None) -> list[Path]:
    """The vehicle summary (summary.json, summary.html, summary.md) over its missions' ``results``."""
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    images, written = {}, []
    for name, fig in (figures or {}).items():
        images[name] = artifacts.save_figure(fig, out / f"{name}.png")
        plt.close(fig)
        written.append(images[name])
    links = {f"{name}: report": f"{name}/report.html" for name in results}
    payload = {"vehicle": vehicle, "passed": all(c.passed for c in checks), "missions": results,
               "checks": [c.as_dict() for c in checks], "metrics": metrics, "git": provenance.git_state()}
    written.append(_json(out / "summary.json", payload))
    written.append(artifacts.write_text(out / "summary.html", html_page(title, intro, checks, metrics, images, links)))
    lines = [f"# {title}", "", intro, "", "| stage | check | result | measured |", "|---|---|---|---|"]
    lines += [f"| {c.stage} | {c.name} | {'PASS' if c.passed else 'FAIL'} | {c.describe()} |" for c in checks]
    written.append(artifacts.write_text(out / "summary.md", "\n".join(lines) + "\n"))
    return written


def earlier_entry(path) -> dict:
    """What an entry of a vehicle folder that a run did not rewrite holds: a mission folder's verdict and
    revision (from its report.json), or just its kind, and when it was last written."""
    import datetime

    path = Path(path)
    info = {"kind": "folder" if path.is_dir() else "file",
            "modified": datetime.datetime.fromtimestamp(path.stat().st_mtime, datetime.timezone.utc)
            .isoformat(timespec="seconds")}
    try:
        report = json.loads((path / "report.json").read_text())
        info.update(passed=report.get("passed"), revision=(report.get("git") or {}).get("revision"))
    except (OSError, ValueError, AttributeError):
        pass
    return info


def note_not_rewritten(out_dir, kept: dict) -> None:
    """Mark, in the summary files of ``out_dir`` (those present), the ``kept`` entries
    (``{name: earlier_entry(...)}``) of the vehicle folder: left from earlier runs, not rewritten by this one."""
    if not kept:
        return
    out = Path(out_dir)
    lines = [f"{name}{'/' if e['kind'] == 'folder' else ''}: from an earlier run ({e['modified']}"
             + (f", {'PASS' if e['passed'] else 'FAIL'}" if isinstance(e.get("passed"), bool) else "")
             + (f", revision {e['revision']}" if e.get("revision") else "") + ")" for name, e in kept.items()]
    heading = "Not rewritten by this run"
    intro = "These entries of the folder were not rewritten by this run; this summary does not cover them:"
    if (out / "summary.json").is_file():
        payload = json.loads((out / "summary.json").read_text())
        payload["not_rewritten"] = kept
        _json(out / "summary.json", payload)
    if (out / "summary.md").is_file():
        text = (out / "summary.md").read_text().rstrip("\n")
        artifacts.write_text(out / "summary.md", text + f"\n\n## {heading}\n\n{intro}\n\n"
                             + "".join(f"- {line}\n" for line in lines))
    if (out / "summary.html").is_file():
        page = (out / "summary.html").read_text()
        section = (f"<h2>{heading}</h2><p>{html.escape(intro)}</p><ul>"
                   + "".join(f"<li>{html.escape(line)}</li>" for line in lines) + "</ul>")
        artifacts.write_text(out / "summary.html", page.replace("</body>", section + "\n</body>", 1))


def console_table(checks: list[Check]) -> str:
    """A fixed-width table of the checks for the terminal."""
    w_stage = max([5] + [len(c.stage) for c in checks])
    w_name = max([5] + [len(c.name) for c in checks])
    lines = [f"{'stage':<{w_stage}}  {'check':<{w_name}}  result  measured"]
    for c in checks:
        lines.append(f"{c.stage:<{w_stage}}  {c.name:<{w_name}}  {'PASS  ' if c.passed else 'FAIL  '}  {c.describe()}")
    failed = sum(not c.passed for c in checks)
    lines.append(f"{len(checks) - failed} passed, {failed} failed")
    return "\n".join(lines)
