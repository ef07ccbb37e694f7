"""Write a replay's outputs: trajectory logs, the JSON report, PNG plots, the self-contained HTML page.

Everything is written into a staging folder and committed whole (:mod:`qualification.artifacts`): the
output folder appears complete or not at all, and a folder holding files no run wrote is refused.

``trajectory-<track>.csv`` is the 7-column log of :mod:`qualification.trajectory_log` over the compared
window (the replay's ENU frame, roll/pitch/yaw B321), one per estimator run, for the autopilot's estimate
and for truth, so
``flight-diagrams trajectory-compare trajectory-ekf2.csv trajectory-eskf.csv`` works on them unchanged.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .. import artifacts, provenance, reports
from ..checks import compare as check
from ..trajectory_log import TrajectoryLog, write_log
from . import frames

MINIMUM_USED_FRACTION = 0.9
"""The share of presented GPS fixes a run should fuse (checked in the report)."""


def trajectory(track, window) -> TrajectoryLog | None:
    """The 7-column log of a track over ``window`` at its position samples with valid attitude (None: fewer than 2
    rows). Every log covers the compared window, so ``trajectory-compare`` sees equal durations."""
    q = frames.interpolate_attitude(track.attitude_time_s, track.attitude, track.time_s)
    rows = np.column_stack([track.time_s, track.position_world, frames.euler_b321(q)])
    inside = (track.time_s >= window[0]) & (track.time_s <= window[1])
    rows = rows[np.all(np.isfinite(rows), axis=1) & inside]
    if rows.shape[0]:
        rows = rows[np.concatenate([[True], np.diff(rows[:, 0]) > 0])]
    return TrajectoryLog.from_table(rows, track.name) if rows.shape[0] >= 2 else None


def _figures(tracks, pairs, fixes, residuals, window, gps):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = {}
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for ax, i, label in zip(axes, range(3), ("east (m)", "north (m)", "up (m)")):
        ax.plot(gps[0], gps[1][:, i], ".", ms=2, color="0.6", label="GPS fixes")
        for tr in tracks:
            ax.plot(tr.time_s, tr.position_world[:, i], lw=1, label=tr.name)
        ax.axvspan(*window, color="C2", alpha=0.07)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, ncol=4)
    axes[-1].set_xlabel("log time (s); shaded: the compared window")
    fig.suptitle("Tracks in the replay frame (ENU about the first 3-D fix)")
    figs["tracks"] = fig

    fig, axes = plt.subplots(3, 3, figsize=(13, 8), sharex=True)
    for name, d in pairs.items():
        for col, (key, unit) in enumerate((("position_m", "m"), ("velocity_m_s", "m/s"), ("attitude_deg", "deg"))):
            t, v = d["series"][key]
            for row in range(3):
                axes[row, col].plot(t, v[:, row], lw=0.8, label=name)
    titles = (("east", "north", "up"), ("east", "north", "up"), ("roll", "pitch", "yaw"))
    for col, (what, unit) in enumerate((("position", "m"), ("velocity", "m/s"), ("attitude", "deg"))):
        for row in range(3):
            axes[row, col].set_ylabel(f"{titles[col][row]} {what} ({unit})", fontsize=8)
            axes[row, col].grid(alpha=0.3)
    if pairs:
        axes[0, 0].legend(fontsize=7)
    fig.suptitle("Per-axis differences (candidate minus reference) over the window"
                 + ("" if pairs else ": no reference track in this log"))
    figs["errors"] = fig

    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for name, fx in fixes.items():
        att = [f for f in fx if math.isfinite(f.nis)]
        if att:
            axes[0].semilogy([f.capture_s for f in att], [max(f.nis, 1e-3) for f in att], ".", ms=3, label=f"{name} NIS")
            gates = [f.gate for f in att if math.isfinite(f.gate) and f.gate > 0]
            if gates:
                axes[0].axhline(gates[0], color="C3", lw=0.8, ls="--")
        t, r = residuals[name]
        axes[1].plot(t, np.linalg.norm(r, axis=1), ".", ms=2, label=f"{name} |fix - estimate|")
    axes[0].set_ylabel("NIS (dashed: gate)")
    axes[1].set_ylabel("position residual (m)")
    axes[1].set_xlabel("capture time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.suptitle("GPS innovations")
    figs["innovations"] = fig
    return figs


def _metrics_rows(payload) -> dict:
    rows = {}
    for pair, d in payload["differences"].items():
        for key in ("position_m", "velocity_m_s", "attitude_deg"):
            s = d[key]
            rows[f"{pair}: {key} RMS / max"] = ("n/a" if s["rms"] is None else f"{s['rms']:.4g} / {s['max']:.4g}")
    for name, c in payload["gps"]["runs"].items():
        rows[f"{name}: GPS fixes used / presented"] = f"{c['used']} / {c['presented']} ({c['by_status']})"
    for name, rejected in payload["gps"]["not_used"].items():
        for f in rejected:
            rows[f"{name}: fix {f['index']} at {f['arrival_s']:.3f} s {f['status']}"] = f["reason"]
    for track, resets in payload["resets"].items():
        for r in resets:
            delta = "" if r["delta"] is None else f" by {[round(x, 4) for x in r['delta']]}"
            rows[f"{track} reset at {r['time_s']:.3f} s"] = f"{r['what']}{delta}"
    for a in payload["alignment"]:
        offset = None if a["offset_m"] is None else [round(x, 4) for x in a["offset_m"]]
        published = a.get("published_origin_offset_m")
        also = "" if published is None else f" (its published origin implies {[round(x, 4) for x in published]})"
        rows[f"alignment offset of {a['track']} frame {a['frame']} at {a['time_s']:.3f} s (m)"] = \
            f"{offset}{also} {a.get('note', '')}"
    return rows


def write(out, payload: dict, runs, references, pairs, residuals, window, gps, fixes) -> list[Path]:
    """Write every output into the folder ``out`` (module docstring); returns the files written.

    ``payload`` is the JSON report, ``runs`` and ``references`` the tracks (replay frame), ``pairs`` the
    :func:`~qualification.replay.compare.differences` by pair name, ``residuals`` the GPS residuals by run,
    ``gps`` the fixes' ``(capture_s, position)``, ``fixes`` each run's fix outcomes."""
    import matplotlib.pyplot as plt

    out = Path(out)
    with artifacts.staged(out.parent) as stage:
        folder = stage / out.name
        written = []
        tracks = [*references, *runs]
        for tr in tracks:
            log = trajectory(tr, window)
            if log is not None:
                written.append(write_log(folder / f"trajectory-{tr.name.lower()}.csv", log))
        images = {}
        for name, fig in _figures(tracks, pairs, fixes, residuals, window, gps).items():
            images[name] = artifacts.save_figure(fig, folder / "plots" / f"{name}.png", dpi=110)
            plt.close(fig)
            written.append(images[name])
        written.append(artifacts.write_text(folder / "replay.json", json.dumps(payload, indent=2, default=str) + "\n"))
        checks = [check("gps", f"{name}: share of presented GPS fixes fused whole", c["used_fraction"], ">=",
                        MINIMUM_USED_FRACTION, "", f"{c['used']} of {c['presented']}")
                  for name, c in payload["gps"]["runs"].items()]
        page = reports.html_page(f"Replay of {Path(payload['log']).name}", payload["description"], checks,
                                 _metrics_rows(payload), images,
                                 {p.name: p.name for p in written if p.suffix == ".csv"} | {"replay.json": "replay.json"},
                                 {"git": payload["git"]})
        written.append(artifacts.write_text(folder / "report.html", page))
        record = provenance.record(written, {"log": payload["log"]})
        written.append(artifacts.write_text(folder / artifacts.PROVENANCE_NAME, json.dumps(record, indent=2) + "\n"))
        artifacts.commit(stage, out.parent)
    return [out / p.relative_to(folder) for p in written]

