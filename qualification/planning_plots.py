"""``flight-diagrams plots``: the planning gallery (CSV data and PNG figures).

Writes into ``out`` (default ``artifacts/planning/``) the three data files and
five figures of the reference's plots task, each sampled on the examples' grid
of 401 path fractions (step 0.0025):

* ``dubins_families_res.csv`` / ``dubins_families.png``: the six Dubins words
  from (0, 0), 0 rad to (2, 1), 1.2 rad at radius 1 m;
* ``dubins_aircraft_flightplan_res.csv`` / ``dubins_aircraft_flightplan.png``:
  the closed figure-eight flight plan (seven waypoint occurrences, six legs)
  with its smoothed trajectory; ``dubins_polynomial_continuity.png`` its
  curvature and curvature derivative over mission distance;
  ``dubins_bank_angle.png`` its coordinated bank angle at 1.5 m/s;
* ``dubins_polynomial_examples_res.csv`` / ``dubins_polynomial_paper_examples.png``:
  the four paper-style cases (Dubins reference, optimised path, nominal junctions).

CSV columns keep the reference's variable names (``lsl.x``, ``leg[3].smoothY``,
``case2.nominalSegmentIndex``) after a ``time`` column that is the path fraction.
Every file is written atomically.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from planning import dubins, dubins_polynomial as dp, envelope

from . import artifacts

FRACTIONS = np.linspace(0.0, 1.0, 401)
FAMILY_PROBLEM = ((0.0, 0.0), 0.0, (2.0, 1.0), 1.2, 1.0)
PAPER_CASES = {
    "case1": ((0.0, 0.0), -0.4, (10.0, 7.0), 1.3, 1.7),
    "case2": ((3.0, -2.0), 0.6, (2.5127, 10.1974), 2.3, 1.7),
    "case3": ((-6.0, -4.0), -0.4, (12.0, 8.6), 1.3, 3.06),
    "case4": ((-3.0, 1.0), 0.8, (-11.0, 7.0), 2.4, 1.4),
}
NOMINAL_COLOUR, SMOOTH_COLOUR = "#d95f02", "#1f78b4"
FIGSIZE, DPI = (10.0, 6.25), 160


def _path_axes(ax) -> None:
    ax.set_xlabel("east position [m]")
    ax.set_ylabel("north position [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)


def family_columns():
    """``(columns, data)`` of the six-word gallery."""
    columns, data = ["time"], [FRACTIONS]
    for family in dubins.Family:
        path = dubins.plan_family(*FAMILY_PROBLEM, family)
        x, y, heading = dubins.sample(path, FRACTIONS)
        name = family.value.lower()
        columns += [f"{name}.x", f"{name}.y", f"{name}.heading"]
        data += [x, y, heading]
    return columns, np.column_stack(data)


def smooth_columns(prefix: str, smooth: dp.SmoothPath, speed: float | None):
    """The example model's outputs for one smoothed path, as ``(columns, arrays)``."""
    nominal = dubins.sample(smooth.path, FRACTIONS)
    s = dp.sample(smooth, FRACTIONS)
    length = smooth.path.length
    cols = {
        "nominalX": nominal.x, "nominalY": nominal.y, "nominalHeading": nominal.heading,
        "smoothX": s.position[:, 0], "smoothY": s.position[:, 1], "smoothHeading": s.heading,
        "curvature": s.curvature, "curvatureDerivative": s.curvature_derivative, "metricScale": s.metric_scale,
        "nominalPathLength": np.full(FRACTIONS.shape, length), "nominalPathDistance": FRACTIONS * length,
        "nominalSegmentIndex": np.asarray(s.segment_index, dtype=float),
    }
    if speed is not None:
        cols["coordinatedBankAngle"] = dp.coordinated_roll_angle(s.curvature, speed)
        cols["coordinatedBankRate"] = dp.coordinated_roll_rate(s.curvature, s.curvature_derivative, speed)
    return [f"{prefix}.{k}" for k in cols], list(cols.values())


def _table(groups):
    columns, data = ["time"], [FRACTIONS]
    for cols, arrays in groups:
        columns += cols
        data += arrays
    return columns, np.column_stack(data)


def flight_plan_columns(legs):
    return _table(smooth_columns(f"leg[{i}]", leg, envelope.FIGURE_EIGHT_LIMITS.speed) for i, leg in enumerate(legs, 1))


def paper_columns(cases):
    return _table(smooth_columns(name, smooth, None) for name, smooth in cases.items())


def _column(columns, data, name):
    return data[:, columns.index(name)]


def plot_families(columns, data):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=FIGSIZE, dpi=DPI, layout="constrained")
    for family in dubins.Family:
        name = family.value.lower()
        ax.plot(_column(columns, data, f"{name}.x"), _column(columns, data, f"{name}.y"), label=family.value, linewidth=2)
    (x0, y0), th0, (x1, y1), th1, _ = FAMILY_PROBLEM
    for (x, y, th), label in (((x0, y0, th0), "start"), ((x1, y1, th1), "goal")):
        ax.annotate("", xy=(x + 0.5 * math.cos(th), y + 0.5 * math.sin(th)), xytext=(x, y),
                    arrowprops=dict(arrowstyle="->", color="black"))
        ax.plot(x, y, "ko")
        ax.annotate(label, (x, y), textcoords="offset points", xytext=(6, -12))
    _path_axes(ax)
    ax.set_title("All Six Dubins Path Families")
    ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5))
    return fig


def plot_flight_plan(columns, data, legs):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=FIGSIZE, dpi=DPI, layout="constrained")
    for i, leg in enumerate(legs, 1):
        p = f"leg[{i}]"
        ax.plot(_column(columns, data, f"{p}.nominalX"), _column(columns, data, f"{p}.nominalY"), "--",
                color=NOMINAL_COLOUR, linewidth=2.5, label="Dubins plan (RLR/LRL disabled)" if i == 1 else None)
        ax.plot(_column(columns, data, f"{p}.smoothX"), _column(columns, data, f"{p}.smoothY"), "-",
                color=SMOOTH_COLOUR, linewidth=1.8, label="flyable Dubins-polynomial flight plan" if i == 1 else None)
    closed = math.dist(legs[0].path.start[:2], legs[-1].path.goal[:2]) < 1e-8
    labelled = {}
    for i, leg in enumerate(legs, 1):
        x, y, th = leg.path.start
        ax.plot(x, y, "ko", markersize=5)
        ax.annotate("", xy=(x + 1.5 * math.cos(th), y + 1.5 * math.sin(th)), xytext=(x, y),
                    arrowprops=dict(arrowstyle="->", color="black", linewidth=1.2))
        text = "WP1 / WP7" if (i == 1 and closed) else f"WP{i}"
        key = (round(x, 6), round(y, 6))
        labelled[key] = f"{labelled[key]}, {text}" if key in labelled else text
    if not closed:
        x, y, _ = legs[-1].path.goal
        labelled[(round(x, 6), round(y, 6))] = f"WP{len(legs) + 1}"
    for (x, y), text in labelled.items():
        below = "," in text  # the shared centre: label it below the crossing, clear of the paths
        ax.annotate(text, (x, y), textcoords="offset points", xytext=(0, -22) if below else (8, 8),
                    ha="center" if below else "left", fontsize=9)
    _path_axes(ax)
    ax.set_title("Figure-Eight Flight Plan with Coincident Center Waypoints")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2)
    return fig


def _mission_distance(columns, data, n_legs):
    distances, waypoints, offset = [], [], 0.0
    for i in range(1, n_legs + 1):
        d = _column(columns, data, f"leg[{i}].nominalPathDistance")
        distances.append(d + offset)
        offset += d[-1]
        waypoints.append(offset)
    return distances, waypoints[:-1]


def plot_continuity(columns, data, n_legs):
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=FIGSIZE, dpi=DPI, layout="constrained")
    distances, waypoints = _mission_distance(columns, data, n_legs)
    for i, d in enumerate(distances, 1):
        top.plot(d, _column(columns, data, f"leg[{i}].curvature"), color=SMOOTH_COLOUR)
        bottom.plot(d, _column(columns, data, f"leg[{i}].curvatureDerivative"), color=SMOOTH_COLOUR)
    for ax, title, label in ((top, "Continuous curvature", "curvature [1/m]"),
                             (bottom, "Continuous curvature derivative", "curvature derivative [1/m²]")):
        for w in waypoints:
            ax.axvline(w, color="grey", linestyle=":", linewidth=1)
        ax.set_title(title)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    bottom.set_xlabel("nominal mission distance [m] (dotted: waypoints)")
    fig.suptitle("6-Leg Flyable Trajectory Continuity")
    return fig


def plot_bank_angle(columns, data, n_legs):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=FIGSIZE, dpi=DPI, layout="constrained")
    distances, waypoints = _mission_distance(columns, data, n_legs)
    for i, d in enumerate(distances, 1):
        ax.plot(d, np.degrees(_column(columns, data, f"leg[{i}].coordinatedBankAngle")), color=SMOOTH_COLOUR,
                label="coordinated bank angle at 1.5 m/s" if i == 1 else None)
    ax.axhline(0.0, color="black", linewidth=0.8)
    for w in waypoints:
        ax.axvline(w, color="grey", linestyle=":", linewidth=1)
    ax.set_xlabel("nominal mission distance [m] (dotted: waypoints)")
    ax.set_ylabel("bank angle [deg]")
    ax.set_title("Coordinated Bank-Angle Command (Positive Left, Negative Right)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right")
    return fig


def plot_paper_examples(columns, data, names):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10.0, 8.0), dpi=DPI, layout="constrained")
    for ax, name, letter in zip(axes.ravel(), names, "abcd"):
        ax.plot(_column(columns, data, f"{name}.nominalX"), _column(columns, data, f"{name}.nominalY"), "--",
                color="#202020", label="Dubins reference")
        ax.plot(_column(columns, data, f"{name}.smoothX"), _column(columns, data, f"{name}.smoothY"),
                color="#2040d0", linewidth=1.8, label="optimized polynomial")
        index = _column(columns, data, f"{name}.nominalSegmentIndex")
        first = True
        for seg in (2, 3):
            hits = np.flatnonzero(index == seg)
            if hits.size:
                k = hits[0]
                ax.plot(_column(columns, data, f"{name}.nominalX")[k], _column(columns, data, f"{name}.nominalY")[k],
                        "kx", markersize=9, markeredgewidth=2, label="nominal junction" if first else None)
                first = False
        _path_axes(ax)
        ax.set_title(f"({letter}) {name}")
        if letter == "a":
            ax.legend(loc="best", fontsize=8)
    fig.suptitle("Jointly Optimized Dubins-Polynomial Examples")
    return fig


def write_all(out) -> list[Path]:
    """Compute, write and return the eight gallery files under ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    legs = envelope.figure_eight_flight_plan()
    cases = {name: dp.smooth(dubins.plan(*problem)) for name, problem in PAPER_CASES.items()}
    fam = family_columns()
    plan = flight_plan_columns(legs)
    paper = paper_columns(cases)
    written = [
        artifacts.write_csv(out / "dubins_families_res.csv", *fam),
        artifacts.write_csv(out / "dubins_aircraft_flightplan_res.csv", *plan),
        artifacts.write_csv(out / "dubins_polynomial_examples_res.csv", *paper),
    ]
    figures = {
        "dubins_families.png": plot_families(*fam),
        "dubins_aircraft_flightplan.png": plot_flight_plan(*plan, legs),
        "dubins_polynomial_continuity.png": plot_continuity(*plan, len(legs)),
        "dubins_bank_angle.png": plot_bank_angle(*plan, len(legs)),
        "dubins_polynomial_paper_examples.png": plot_paper_examples(*paper, list(cases)),
    }
    for name, fig in figures.items():
        written.append(artifacts.save_figure(fig, out / name))
        plt.close(fig)
    return written
