"""The report of ``flight-diagrams analyze``: ``summary.json``, ``poles.png`` and ``summary.md`` from a case's summary.

The summaries and pole sets come from :mod:`qualification.analysis_cases`; :func:`write` puts
the three files into a folder (:mod:`qualification.artifacts`, atomically) and
:mod:`qualification.analyze` is the command line around it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from . import artifacts

__all__ = [
    "JSON_NAME",
    "MARKDOWN_NAME",
    "PNG_NAME",
    "eigenvalue_text",
    "json_safe",
    "pole_map",
    "summary_markdown",
    "write",
]

JSON_NAME, PNG_NAME, MARKDOWN_NAME = "summary.json", "poles.png", "summary.md"


def pole_map(path, series: dict, title: str) -> Path:
    """The pole map: every series on the full plane and, beside it, a zoom on the slow poles; damping rays and grid."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    styles = {"open-loop plant": dict(marker="x", color="0.35", s=46, linewidths=1.4),
              "shipped closed loop": dict(marker="o", facecolors="none", edgecolors="tab:blue", s=52, linewidths=1.4),
              "LQR closed loop": dict(marker="+", color="tab:red", s=70, linewidths=1.6)}
    every = np.concatenate([np.asarray(v) for v in series.values()])
    closed = np.concatenate([np.asarray(v) for k, v in series.items() if k != "open-loop plant"])
    slow = sorted(abs(e.real) for e in closed if abs(e.real) > 0)
    zoom = max(1.0, 4.0 * (slow[min(3, len(slow) - 1)] if slow else 1.0))
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5))
    for ax, (xmin, label) in zip(axes, ((None, "all poles"), (zoom, f"slow poles (|Re| <= {zoom:.3g} 1/s)"))):
        for name, eig in series.items():
            eig = np.asarray(eig)
            if xmin is not None:
                eig = eig[np.abs(eig.real) <= xmin]
            ax.scatter(eig.real, eig.imag, label=f"{name} ({len(series[name])})", zorder=3, **styles[name])
        if xmin is None:
            r = 1.1 * max(1.0, float(np.max(np.abs(every))))
            x_lo, x_hi = -r, max(0.1 * r, 1.1 * float(np.max(every.real)) if every.real.max() > 0 else 0.1 * r)
            y = 1.1 * max(1.0, float(np.max(np.abs(every.imag))))
        else:
            x_lo, x_hi = -1.05 * xmin, 0.25 * xmin
            inside = closed[np.abs(closed.real) <= xmin]
            y = 1.2 * max(0.1 * xmin, float(np.max(np.abs(inside.imag))) if inside.size else 0.1 * xmin)
        ray = max(abs(x_lo), y) * 2.0
        placed = []
        for zeta in (0.1, 0.3, 0.5, 0.7, 0.9):
            th = math.acos(zeta)
            for sign in (1.0, -1.0):
                ax.plot([0.0, -ray * math.cos(th)], [0.0, sign * ray * math.sin(th)], ls="--", lw=0.7, color="0.7",
                        zorder=1)
            # label where the upper ray leaves 88 % of the box, unless it would overlap a previous label
            t = min(0.88 * abs(x_lo) / max(math.cos(th), 1e-12), 0.88 * y / max(math.sin(th), 1e-12))
            lx, ly = -t * math.cos(th), t * math.sin(th)
            fx, fy = (lx - x_lo) / (x_hi - x_lo), (ly + y) / (2.0 * y)
            if all(abs(fx - px) > 0.07 or abs(fy - py) > 0.05 for px, py in placed):
                placed.append((fx, fy))
                ax.annotate(f"ζ={zeta:g}", (lx, ly), fontsize=7, color="0.45")
        ax.axvline(0.0, color="k", lw=0.8)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xlim(x_lo, x_hi)
        ax.set_ylim(-y, y)
        ax.grid(True, lw=0.4, alpha=0.6)
        ax.set_xlabel("Re λ (1/s)")
        ax.set_ylabel("Im λ (rad/s)")
        ax.set_title(label)
        ax.legend(loc="upper left", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    try:
        return artifacts.save_figure(fig, path, dpi=120)
    finally:
        plt.close(fig)


def json_safe(obj):
    """JSON-safe: non-finite floats become None, numpy scalars and arrays become Python values."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, complex):
        return [obj.real, obj.imag]
    return obj


def eigenvalue_text(m: dict) -> str:
    """``re`` or ``re +- im j`` of a :func:`controllers.lti.mode` record, 4 significant digits."""
    re, im = m["real"], m["imag"]
    return f"{re:.4g}" if im == 0.0 else f"{re:.4g} {'+' if im > 0 else '-'} {abs(im):.4g}j"


def _mode_table(ms, limit: int | None = None) -> list[str]:
    rows = ["| eigenvalue (1/s) | ωn (rad/s) | ζ | dominant states |", "|---|---|---|---|"]
    shown = [m for m in ms if m["imag"] >= 0.0]
    for m in shown[:limit]:
        zeta = "–" if m["damping_ratio"] is None else f"{m['damping_ratio']:.3f}"
        dom = ", ".join(f"{n} {s:.2f}" for n, s in m.get("dominant_states", []))
        rows.append(f"| {eigenvalue_text(m)} | {m['natural_frequency_rad_s']:.4g} | {zeta} | {dom} |")
    if limit is not None and len(shown) > limit:
        rows.append(f"| … {len(shown) - limit} more in summary.json | | | |")
    return rows


def _lost(entries) -> str:
    return "; ".join(f"{eigenvalue_text({'real': e[0][0], 'imag': e[0][1]})} ×{e[1]}" for e in entries) or "none"


def _roa_markdown(r: dict) -> list[str]:
    sos, sa, cert = r["sos"], r["sampled"], r["certified_level"]
    if sos["rho_polynomial_model"]:
        sos_text = f"{sos['status']}, ρ = {sos['rho_polynomial_model']:.4g} for the polynomial model"
    else:
        sos_text = f"{sos['status']} ({sos['reason']})"
    if cert is None:
        cert_text = "none"
    else:
        val = r["validation"]
        cert_text = (f"{cert:.4g} (inner ball radius {r['certified_inner_ball_radius']:.3g}); nonlinear check on its "
                     f"boundary: {val['converged']}/{val['samples']} converged")
    extremes = ", ".join(f"{k} {v:.3g}" for k, v in r["semi_axes"].items())
    return ["", "## Region of attraction (hover attitude loop)", "",
            f"Method: {r['method']}. Candidate: {r['lyapunov_candidate']}; state {', '.join(r['state'])}.", "",
            f"- SOS ({sos['method']}, {sos['solver']}): {sos_text}.",
            f"- Unsaturated level ρ = {r['rho_unsaturated']:.4g} ({r['saturation_binding']}); chart level "
            f"(|θ| ≤ π) ρ = {r['rho_chart']:.4g}.",
            f"- Certified level: {cert_text}.",
            f"- **Sampled estimate: V ≤ {r['level']:.4g}** ({sa['converged']}/{sa['samples']} samples converged, "
            f"up to level {sa['max_level']:.4g}; limited by {sa['limited_by']}); inner ball radius "
            f"{r['inner_ball_radius']:.3g}; extremes {extremes}; {r['converged_when']}.",
            "", "Assumptions:", ""] + [f"- {a}" for a in r["assumptions"]]


def summary_markdown(s: dict) -> str:
    """A short human summary of a case's summary (:mod:`qualification.analysis_cases`), already :func:`json_safe`."""
    cl, lqr, plant = s["closed_loop"], s["lqr"], s["plant"]
    lines = [f"# Linear analysis: {s['case']}", "", s["operating_point"]["description"] + ".", "",
             f"**Shipped closed loop: {'stable' if s['stable'] else 'UNSTABLE'}**, slowest mode "
             f"{eigenvalue_text(cl['slowest'])} 1/s.", "", "## Plant (open loop)", "", plant["what"] + ".", ""]
    lines += _mode_table(plant.get("regulated_eigenvalues", plant["eigenvalues"]))
    if "longitudinal" in plant:
        sp, ph = plant["longitudinal"]["short_period"][0], plant["longitudinal"]["phugoid"][0]
        lines += ["", f"Short period {eigenvalue_text(sp)} 1/s (ζ {sp['damping_ratio']:.3f}, ωn "
                      f"{sp['natural_frequency_rad_s']:.3g} rad/s); phugoid {eigenvalue_text(ph)} 1/s "
                      f"(ζ {ph['damping_ratio']:.3f}, "
                      f"ωn {ph['natural_frequency_rad_s']:.3g} rad/s). Neutral: {', '.join(plant['neutral_states'])}."]
    lines += ["", "| inputs | controllability rank | uncontrollable modes |", "|---|---|---|"]
    lines += [f"| {r['inputs']} | {r['rank']} / {r['of']} | {_lost(r['uncontrollable_modes'])} |"
              for r in plant["controllability"]]
    lines += ["", "| outputs | observability rank | unobservable modes |", "|---|---|---|"]
    lines += [f"| {r['outputs']} | {r['rank']} / {r['of']} | {_lost(r['unobservable_modes'])} |"
              for r in plant["observability"]]
    lines += ["", "## Shipped closed loop", "", cl["what"] + ".", ""]
    lines += _mode_table(cl["eigenvalues"], 12)
    if "sampled_data_check" in cl:
        sd = cl["sampled_data_check"]
        lines += ["", f"Sampled-data check: {'stable' if sd['stable'] else 'UNSTABLE'}, slowest "
                      f"{', '.join(eigenvalue_text(m) for m in sd['slowest'][:3])} 1/s."]
    cmp_ = lqr["comparison"]
    q = ", ".join(f"{w:g}" for w in lqr["Q"]["diagonal"])
    r_ = ", ".join(f"{w:g}" for w in lqr["R"]["diagonal"])
    lines += ["", "## LQR design vs shipped gains", "",
              f"Design model: {lqr['design_model']}. Q = diag({q}), R = diag({r_}) "
              "(Bryson: 1 / max deviation²).", "",
              f"‖K_lqr‖ = {cmp_['norm_lqr']:.4g}, ‖K_shipped‖ = {cmp_['norm_shipped']:.4g}, ‖K_lqr − K_shipped‖ = "
              f"{cmp_['norm_difference']:.4g} (relative {cmp_['relative_difference']:.3g}).", "",
              "| state group | ‖K_lqr‖ | ‖K_shipped‖ | ‖difference‖ |", "|---|---|---|---|"]
    for name, g in cmp_["by_state_group"].items():
        lines.append(f"| {name} | {g['norm_lqr']:.4g} | {g['norm_shipped']:.4g} | {g['norm_difference']:.4g} |")
    lines += ["", f"Slowest closed-loop mode: LQR {eigenvalue_text(lqr['slowest_lqr'])} 1/s, shipped "
                  f"{eigenvalue_text(lqr['slowest_shipped'])} 1/s."]
    if "note" in lqr:
        lines += ["", lqr["note"][0].upper() + lqr["note"][1:] + "."]
    if "region_of_attraction" in s:
        lines += _roa_markdown(s["region_of_attraction"])
    lines += ["", "## Assumptions", ""] + [f"- {a}" for a in s["assumptions"]]
    lines += ["", "## Timings", ""] + [f"- {k}: {v:.3f} s" for k, v in s["timings_s"].items()]
    return "\n".join(lines) + "\n"


def write(out, summary: dict, series: dict, title: str) -> list[Path]:
    """``summary.json``, ``poles.png`` (titled ``title``) and ``summary.md`` written into the folder ``out``."""
    out = Path(out)
    payload = json.dumps(json_safe(summary), indent=2, allow_nan=False) + "\n"
    return [artifacts.write_text(out / JSON_NAME, payload), pole_map(out / PNG_NAME, series, title),
            artifacts.write_text(out / MARKDOWN_NAME, summary_markdown(json_safe(summary)))]
