"""``flight-diagrams trajectory-compare``: candidate trajectory logs against a gold log.

The tool of tooling.md §10 / cubs2.md §11. It knows nothing about who produced a
log: any log in the 7-column contract of :mod:`qualification.trajectory_log`
works (extra columns are ignored).

Algorithm, per candidate (all pure functions below):

1. Both logs are re-based so that their first sample is at 0 s; a log's duration
   is its last re-based time. ``overlap = min(gold duration, candidate duration)``.
2. The evaluation times are the gold log's own timestamps ``<= overlap``.
3. The candidate is interpolated at those times (:func:`interpolate`): linearly
   for x, y, z; for roll, pitch, yaw along the *wrapped* difference between the
   neighbouring samples, the result wrapped into [-pi, pi], so a log that crosses
   +-pi is interpolated through the short way round; clamped at the candidate's
   ends.
4. Per sample: position error = 3-D distance, altitude error = |dz|, attitude
   error = degrees(norm(wrap(droll), wrap(dpitch), wrap(dyaw))) (an Euler-difference
   norm, not a geodesic rotation distance).
5. Checks (each ``metric <= limit``), with the spec's defaults:
   duration delta 0.25 s, position RMSE 1.0 m, position p95 2.0 m, altitude RMSE
   0.5 m, attitude p95 15 deg. A candidate passes iff all five hold. Percentiles
   are numpy's "linear" definition (index q (n - 1)).

Coverage: a candidate shorter than the gold log is compared over the overlap only
(the reference's clipped comparison, not an error); the missing time shows in the
duration check, and the report states the compared span. A longer candidate's
tail is ignored the same way.

Time shift: step 1 re-bases both logs, so logs at 0-20 s and at 1000-1020 s compare as
if they were simultaneous. When the start times differ by more than
:data:`TIME_SHIFT_TOLERANCE_S` (1 ms) the comparison carries a warning (stderr, the JSON
``warnings`` of that candidate and the Markdown report) and ``start_offset_s`` in its
metrics (candidate start minus gold start, in the logs' own times). ``--no-time-shift``
(``time_shift=False``) compares the logs on their own timestamps instead: the evaluation
times are the gold timestamps within both logs' spans, the duration delta is
``|start difference| + |end difference|`` (the time the two logs do not share), and logs
that share no time at all are an input error naming both files.

Plots: every plotted line is thinned to about :data:`PLOT_POINTS` points (for time series
the min and max of each run of samples, so no spike is lost); the metrics use every sample.

Outputs, in the output folder (default ``artifacts/compare/``):
``trajectory-comparison.png`` (overview), ``trajectory-position.png``,
``trajectory-attitude.png``, ``trajectory-errors.png`` (dpi 180),
``trajectory-comparison.json`` (metrics, limits, verdicts, SHA-256 of every
input), ``trajectory-comparison.md`` and ``trajectory-comparison.html`` (the
summary plus the plots, referenced by relative name as in the reference). All
inputs are read and validated, and every file rendered in memory, before the
first file is written; each file is then written atomically, so a bad input
leaves the output folder untouched.

Exit status of :func:`run`: 0 when every candidate passes, 1 when one fails a
limit; bad inputs raise ``ValueError``/``OSError`` (the CLI turns them into one
line and exit 2).
"""

from __future__ import annotations

import html
import io
import json
import math
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from geometry import checks

from . import artifacts
from .trajectory_log import TrajectoryLog, read_log, wrap_angle

DEFAULT_OUT = "artifacts/compare"
DPI = 180
GOLD_COLOUR = "#202020"

JSON_NAME = "trajectory-comparison.json"
MARKDOWN_NAME = "trajectory-comparison.md"
HTML_NAME = "trajectory-comparison.html"
PLOT_NAMES = (
    "trajectory-comparison.png",
    "trajectory-position.png",
    "trajectory-attitude.png",
    "trajectory-errors.png",
)

# (limit field, command-line option, unit, human name); defaults in ``Limits`` (tooling.md §10).
LIMIT_OPTIONS = (
    ("duration_delta_s", "--duration-delta-max-s", "s", "duration delta"),
    ("position_rmse_m", "--position-rmse-max-m", "m", "position RMSE"),
    ("position_p95_m", "--position-p95-max-m", "m", "position p95"),
    ("altitude_rmse_m", "--altitude-rmse-max-m", "m", "altitude RMSE"),
    ("attitude_p95_deg", "--attitude-p95-max-deg", "deg", "attitude p95"),
)
LIMIT_FIELDS = tuple(f for f, *_ in LIMIT_OPTIONS)
# check name -> (metric compared, limit field)
CHECKS = {
    "duration": ("duration_delta_s", "duration_delta_s"),
    "position_rmse": ("position_rmse_m", "position_rmse_m"),
    "position_p95": ("position_p95_m", "position_p95_m"),
    "altitude_rmse": ("altitude_rmse_m", "altitude_rmse_m"),
    "attitude_p95": ("attitude_p95_deg", "attitude_p95_deg"),
}


@dataclass(frozen=True)
class Limits:
    """Pass limits (every check is ``metric <= limit``); defaults from tooling.md §10 and cubs2.md §11."""

    duration_delta_s: float = 0.25
    position_rmse_m: float = 1.0
    position_p95_m: float = 2.0
    altitude_rmse_m: float = 0.5
    attitude_p95_deg: float = 15.0

    def __post_init__(self):
        for name, option, unit, _ in LIMIT_OPTIONS:
            object.__setattr__(self, name, checks.nonnegative(f"limit {option}", getattr(self, name), unit))


# --- pure numerics -----------------------------------------------------------------------


def interpolate(time_s, values, query_s, *, angle_columns=()) -> np.ndarray:
    """``values`` (n, m) sampled at increasing ``time_s`` (n,), evaluated at ``query_s`` (k,) -> (k, m).

    Right neighbour = first sample with time >= t (bisect-left); before the first
    sample the first value, after the last the last value (clamped, no
    extrapolation). Plain columns are interpolated linearly; the columns in
    ``angle_columns`` [rad] along the wrapped difference of the two neighbours,
    ``wrap(v_left + f wrap(v_right - v_left))``, so the result is in [-pi, pi] and
    never swings the long way round through 0 when the samples straddle +-pi.
    """
    t = np.asarray(time_s, dtype=float)
    v = np.asarray(values, dtype=float)
    q = np.asarray(query_s, dtype=float)
    if v.ndim == 1:
        v = v[:, None]
    n = t.shape[0]
    if n < 1 or v.shape[0] != n:
        raise ValueError(f"interpolate: {n} sample times but values of shape {v.shape}")
    angles = np.zeros(v.shape[1], dtype=bool)
    angles[list(angle_columns)] = True
    if n == 1:
        out = np.repeat(v, q.shape[0], axis=0)
    else:
        right = np.clip(np.searchsorted(t, q, side="left"), 1, n - 1)
        left = right - 1
        span = t[right] - t[left]
        f = np.zeros(q.shape)
        np.divide(q - t[left], span, out=f, where=span > 0.0)
        f = np.clip(f, 0.0, 1.0)[:, None]  # clamps the queries outside [t_0, t_n-1] to the end samples
        vl, vr = v[left], v[right]
        out = (1.0 - f) * vl + f * vr
        out[:, angles] = vl[:, angles] + f * wrap_angle(vr[:, angles] - vl[:, angles])
    out[:, angles] = wrap_angle(out[:, angles])
    return out


def rmse(errors) -> float:
    """sqrt(mean(e^2)); NaN for no samples."""
    e = np.asarray(errors, dtype=float)
    return float(np.sqrt(np.mean(e * e))) if e.size else math.nan


def percentile(errors, q: float) -> float:
    """The ``q``-quantile (0..1), linear between the sorted neighbours at index q (n - 1); NaN for none."""
    e = np.asarray(errors, dtype=float)
    return float(np.quantile(e, q, method="linear")) if e.size else math.nan


def _max(errors) -> float:
    e = np.asarray(errors, dtype=float)
    return float(np.max(e)) if e.size else math.nan


@dataclass(frozen=True)
class Comparison:
    """One candidate against the gold log: metrics, checks, verdict and the per-sample series (not serialised).

    Series are at the gold timestamps used for the comparison (re-based unless ``time_shift=False``):
    ``position_delta_m`` and ``attitude_delta_rad`` are candidate minus gold
    (angles wrapped), shape (k, 3).
    """

    metrics: dict
    checks: dict
    passed: bool
    time_s: np.ndarray = field(repr=False)
    position_delta_m: np.ndarray = field(repr=False)
    attitude_delta_rad: np.ndarray = field(repr=False)
    position_error_m: np.ndarray = field(repr=False)
    horizontal_error_m: np.ndarray = field(repr=False)
    altitude_error_m: np.ndarray = field(repr=False)
    attitude_error_deg: np.ndarray = field(repr=False)
    notes: tuple = ()
    """Warnings, one sentence each (see :attr:`warnings`)."""

    @property
    def warnings(self) -> list[str]:
        """What the comparison could not judge by its checks (a start-time shift)."""
        return list(self.notes)

    @property
    def failed(self) -> list[str]:
        return [name for name, ok in self.checks.items() if not ok]


TIME_SHIFT_TOLERANCE_S = 1e-3
"""Start times further apart than this are reported when the logs are re-based (see the module notes)."""


def compare(reference: TrajectoryLog, candidate: TrajectoryLog, limits: Limits = Limits(), *,
            time_shift: bool = True) -> Comparison:
    """Compare ``candidate`` with the gold ``reference`` (tooling.md §10 steps 1-6, plus extra metrics);
    ``time_shift=False`` compares them on their own timestamps (see the module notes)."""
    start_offset = float(candidate.time_s[0] - reference.time_s[0])
    end_offset = float(candidate.time_s[-1] - reference.time_s[-1])
    notes = []
    if time_shift:
        ref, cand = reference.rebased(), candidate.rebased()
        ref_duration, cand_duration = ref.duration_s, cand.duration_s
        lo, hi = 0.0, min(ref_duration, cand_duration)
        duration_delta = abs(cand_duration - ref_duration)
        if abs(start_offset) > TIME_SHIFT_TOLERANCE_S:
            notes.append(f"starts {_g(abs(start_offset))} s {'after' if start_offset > 0 else 'before'} the gold log "
                         f"({_g(float(candidate.time_s[0]))} s against "
                         f"{_g(float(reference.time_s[0]))} s); both were shifted to start at 0 s, so their times "
                         f"were compared as simultaneous (--no-time-shift compares their own times)")
    else:
        ref, cand = reference, candidate
        ref_duration, cand_duration = ref.duration_s, cand.duration_s
        lo, hi = max(ref.time_s[0], cand.time_s[0]), min(ref.time_s[-1], cand.time_s[-1])
        duration_delta = abs(start_offset) + abs(end_offset)
        if not hi >= lo or not np.any((ref.time_s >= lo) & (ref.time_s <= hi)):
            raise ValueError(f"{candidate.source} ({_g(float(cand.time_s[0]))} to {_g(float(cand.time_s[-1]))} s) and "
                             f"the gold log {reference.source} ({_g(float(ref.time_s[0]))} to "
                             f"{_g(float(ref.time_s[-1]))} s) share no time: without --no-time-shift both are "
                             f"shifted to start at 0 s")
    overlap = float(hi - lo)
    used = (ref.time_s >= lo) & (ref.time_s <= hi)
    t = ref.time_s[used]
    at = interpolate(cand.time_s, np.column_stack([cand.position_m, cand.euler_rad]), t, angle_columns=(3, 4, 5))
    dp = at[:, :3] - ref.position_m[used]
    da = wrap_angle(at[:, 3:] - ref.euler_rad[used])
    position = np.linalg.norm(dp, axis=1)
    horizontal = np.hypot(dp[:, 0], dp[:, 1])
    altitude = np.abs(dp[:, 2])
    attitude = np.degrees(np.linalg.norm(da, axis=1))
    da_deg = np.degrees(da)
    metrics = {
        # the reference's metrics (tooling.md §10 step 5)
        "reference_duration_s": ref_duration,
        "candidate_duration_s": cand_duration,
        "duration_delta_s": duration_delta,
        "start_offset_s": start_offset,
        "overlap_s": overlap,
        "samples_compared": int(t.shape[0]),
        "position_rmse_m": rmse(position),
        "position_p95_m": percentile(position, 0.95),
        "position_max_m": _max(position),
        "altitude_rmse_m": rmse(altitude),
        "attitude_p95_deg": percentile(attitude, 0.95),
        "attitude_max_deg": _max(attitude),
        # additions: horizontal and per-axis errors, signed mean offsets (candidate - gold)
        "horizontal_rmse_m": rmse(horizontal),
        "horizontal_max_m": _max(horizontal),
        "altitude_max_m": _max(altitude),
        "x_mean_offset_m": float(np.mean(dp[:, 0])),
        "y_mean_offset_m": float(np.mean(dp[:, 1])),
        "z_mean_offset_m": float(np.mean(dp[:, 2])),
    }
    for k, axis in enumerate(("roll", "pitch", "yaw")):
        metrics[f"{axis}_rmse_deg"] = rmse(da_deg[:, k])
        metrics[f"{axis}_max_deg"] = _max(np.abs(da_deg[:, k]))
        metrics[f"{axis}_mean_offset_deg"] = float(np.mean(da_deg[:, k]))
    verdicts = {name: bool(metrics[metric] <= getattr(limits, limit)) for name, (metric, limit) in CHECKS.items()}
    return Comparison(
        metrics=metrics, checks=verdicts, passed=all(verdicts.values()), time_s=t,
        position_delta_m=dp, attitude_delta_rad=da, position_error_m=position, horizontal_error_m=horizontal,
        altitude_error_m=altitude, attitude_error_deg=attitude, notes=tuple(notes),
    )


# --- inputs ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Entry:
    """A labelled log as given on the command line."""

    label: str
    path: Path
    log: TrajectoryLog


def parse_labelled(text: str, role: str) -> tuple[str, Path]:
    """``LABEL=PATH`` (split at the first ``=``) or a bare ``PATH`` (label = the file's stem); path user-expanded."""
    if "=" in text:
        label, _, path = text.partition("=")
        label, path = label.strip(), path.strip()
        if not label or not path:
            raise ValueError(f"{role} {text!r}: expected LABEL=PATH with a non-blank label and path")
    else:
        path = text.strip()
        if not path:
            raise ValueError(f"{role}: the path is blank")
        label = Path(path).stem or path
    return label, Path(path).expanduser()


def load(gold: str, candidates) -> tuple[Entry, list[Entry]]:
    """Parse the labels, refuse duplicates, read and validate every log (nothing is written)."""
    candidates = list(candidates)
    if not candidates:
        raise ValueError("at least one candidate log is required")
    specs = [parse_labelled(gold, "gold")] + [parse_labelled(c, f"candidate {i}") for i, c in enumerate(candidates, 1)]
    seen = {}
    for label, path in specs:
        if label in seen:
            raise ValueError(
                f"labels must be unique: {label!r} names both {seen[label]} and {path}; "
                "name the logs with LABEL=PATH"
            )
        seen[label] = path
    entries = [Entry(label, path, read_log(path)) for label, path in specs]
    return entries[0], entries[1:]


# --- plots -------------------------------------------------------------------------------


PLOT_POINTS = 4_000
"""A plotted line has at most about this many points: two (the min and max) per pixel column of a figure
about 2000 pixels wide."""


def thin(t, y, most: int = PLOT_POINTS):
    """``(t, y)`` for a line plot of at most about ``most`` points: the first and last sample and, in each of
    ``most / 2`` equal runs of samples, its smallest and largest value (an envelope: no spike is lost)."""
    t, y = np.asarray(t), np.asarray(y, dtype=float)
    n = y.shape[0]
    if n <= most:
        return t, y
    bins = most // 2
    width = -(-n // bins)
    padded = np.full(bins * width, np.nan)
    padded[:n] = y
    runs = padded.reshape(bins, width)
    used = ~np.all(np.isnan(runs), axis=1)
    offsets = np.arange(bins)[used] * width
    runs = runs[used]
    keep = np.unique(np.concatenate([[0, n - 1], offsets + np.nanargmin(runs, axis=1),
                                     offsets + np.nanargmax(runs, axis=1)]))
    return t[keep], y[keep]


def stride(n: int, most: int = PLOT_POINTS) -> np.ndarray:
    """Evenly spaced sample indices (first and last included) for a path plot of at most ``most`` points."""
    return np.arange(n) if n <= most else np.unique(np.linspace(0, n - 1, most).round().astype(int))


def _colours(n: int) -> list[str]:
    import matplotlib

    cycle = matplotlib.colormaps["tab10"].colors
    return [matplotlib.colors.to_hex(cycle[i % len(cycle)]) for i in range(n)]


def _display_angles_deg(log: TrajectoryLog, anchor_rad=None) -> np.ndarray:
    """Unwrapped roll, pitch, yaw in degrees for plotting, shifted by whole turns so the first sample is
    nearest ``anchor_rad`` (the gold log's first sample), so two logs either side of +-pi plot together."""
    a = np.unwrap(log.euler_rad, axis=0)
    if anchor_rad is not None:
        a = a + 2.0 * np.pi * np.round((np.asarray(anchor_rad) - a[0]) / (2.0 * np.pi))
    return np.degrees(a)


def _from_zero(ax, *series) -> None:
    """y from 0 to a little above the largest value (a constant error stays visible, not on the frame)."""
    top = max((float(np.max(s)) for s in series if np.size(s)), default=0.0)
    ax.set_ylim(0.0, 1.08 * top if top > 0.0 else 1.0)


class _Plotter:
    """Figures for one comparison run; every log keeps one colour across all panels."""

    def __init__(self, gold: Entry, candidates: list[Entry], comparisons: list[Comparison], limits: Limits,
                 time_shift: bool = True):
        self.gold, self.candidates, self.comparisons, self.limits = gold, candidates, comparisons, limits
        shown = (lambda log: log.rebased()) if time_shift else (lambda log: log)
        self.logs = [shown(gold.log)] + [shown(c.log) for c in candidates]
        self.colours = [GOLD_COLOUR] + _colours(len(candidates))
        self.labels = [f"gold: {gold.label}"] + [
            f"{c.label} ({'PASS' if r.passed else 'FAIL'})" for c, r in zip(candidates, comparisons)
        ]
        gold_angles = np.unwrap(self.logs[0].euler_rad, axis=0)[0]
        self.angles = [np.degrees(np.unwrap(self.logs[0].euler_rad, axis=0))] + [
            _display_angles_deg(log, gold_angles) for log in self.logs[1:]
        ]
        self.widths = [2.4] + [1.5] * len(candidates)

    def _lines(self, ax, ys, style="-", labelled=True):
        for i, (log, y) in enumerate(zip(self.logs, ys)):
            ax.plot(*thin(log.time_s, y), style, color=self.colours[i], linewidth=self.widths[i],
                    label=self.labels[i] if labelled else None)

    @staticmethod
    def _style_key(ax, styles):
        from matplotlib.lines import Line2D

        handles = [Line2D([], [], color="grey", linestyle=s, label=name) for name, s in styles]
        return ax.legend(handles=handles, loc="upper right", fontsize=8, title="line style", title_fontsize=8)

    def _time_axis(self, ax, ylabel, title=None):
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if title:
            ax.set_title(title)

    def overview(self):
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(15.0, 13.0), dpi=DPI, layout="constrained")
        axes = [fig.add_subplot(3, 2, k) if k != 2 else fig.add_subplot(3, 2, k, projection="3d") for k in range(1, 7)]
        track, space, alt, horiz, att, err = axes
        for i, log in enumerate(self.logs):
            x, y, z = log.position_m[stride(log.rows)].T
            track.plot(x, y, color=self.colours[i], linewidth=self.widths[i], label=self.labels[i])
            track.plot(x[0], y[0], "o", color=self.colours[i], markersize=5)
            space.plot(x, y, z, color=self.colours[i], linewidth=self.widths[i])
        track.set_aspect("equal", adjustable="datalim")
        track.set_xlabel("east x [m]")
        track.set_ylabel("north y [m]")
        track.set_title("Ground track (top-down, equal axes; dot = start)")
        track.grid(True, alpha=0.3)
        track.legend(loc="best", fontsize=8)
        space.set_xlabel("east x [m]")
        space.set_ylabel("north y [m]")
        space.set_zlabel("up z [m]")
        space.set_title("3-D trajectory")
        self._lines(alt, [log.position_m[:, 2] for log in self.logs])
        self._time_axis(alt, "altitude z [m]", "Altitude")
        alt.legend(loc="best", fontsize=8)
        self._lines(horiz, [log.position_m[:, 0] for log in self.logs], "-", labelled=False)
        self._lines(horiz, [log.position_m[:, 1] for log in self.logs], "--", labelled=False)
        self._time_axis(horiz, "horizontal position [m]", "Horizontal position")
        self._style_key(horiz, (("east x", "-"), ("north y", "--")))
        for k, style in enumerate(("-", "--", ":")):
            self._lines(att, [a[:, k] for a in self.angles], style, labelled=False)
        self._time_axis(att, "attitude [deg] (unwrapped)", "Attitude")
        self._style_key(att, (("roll", "-"), ("pitch", "--"), ("yaw", ":")))
        for i, r in enumerate(self.comparisons, 1):
            err.plot(*thin(r.time_s, r.position_error_m), color=self.colours[i], linewidth=1.5, label=self.labels[i])
        self._time_axis(err, "position error [m]", "3-D position error at the gold timestamps")
        _from_zero(err, *(r.position_error_m for r in self.comparisons))
        err.legend(loc="best", fontsize=8)
        for ax in (alt, horiz, att, err):
            ax.set_xlabel("elapsed time [s]")
        verdict = "PASS" if all(r.passed for r in self.comparisons) else "FAIL"
        fig.suptitle(f"Trajectory comparison against gold log {self.gold.label!r}: {verdict}")
        return fig

    def position(self):
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(11.0, 10.0), dpi=DPI, layout="constrained")
        for k, (ax, name) in enumerate(zip(axes, ("east x [m]", "north y [m]", "up z [m]"))):
            self._lines(ax, [log.position_m[:, k] for log in self.logs])
            self._time_axis(ax, name)
        axes[0].legend(loc="best", fontsize=8)
        axes[-1].set_xlabel("elapsed time [s]")
        fig.suptitle("Position")
        return fig

    def attitude(self):
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(11.0, 10.0), dpi=DPI, layout="constrained")
        for k, (ax, name) in enumerate(zip(axes, ("roll", "pitch", "yaw"))):
            self._lines(ax, [a[:, k] for a in self.angles])
            self._time_axis(ax, f"{name} [deg]")
        axes[0].legend(loc="best", fontsize=8)
        axes[-1].set_xlabel("elapsed time [s]")
        fig.suptitle("Attitude (Euler angles, unwrapped for display)")
        return fig

    def errors(self):
        import matplotlib.pyplot as plt

        fig, (pos, alt, att) = plt.subplots(3, 1, sharex=True, figsize=(11.0, 10.0), dpi=DPI, layout="constrained")
        for i, r in enumerate(self.comparisons, 1):
            c = self.colours[i]
            pos.plot(*thin(r.time_s, r.position_error_m), color=c, linewidth=1.5, label=f"{self.labels[i]} 3-D")
            pos.plot(*thin(r.time_s, r.horizontal_error_m), "--", color=c, linewidth=1.2, label=f"{self.labels[i]} horizontal")
            alt.plot(*thin(r.time_s, r.altitude_error_m), color=c, linewidth=1.5, label=self.labels[i])
            att.plot(*thin(r.time_s, r.attitude_error_deg), color=c, linewidth=1.5, label=self.labels[i])
        pos.axhline(self.limits.position_p95_m, color="grey", linestyle=":",
                    label=f"position p95 limit {self.limits.position_p95_m:g} m")
        att.axhline(self.limits.attitude_p95_deg, color="grey", linestyle=":",
                    label=f"attitude p95 limit {self.limits.attitude_p95_deg:g} deg")
        rs = self.comparisons
        for ax, name, series in (
            (pos, "position error [m]", [r.position_error_m for r in rs] + [[self.limits.position_p95_m]]),
            (alt, "altitude error |dz| [m]", [r.altitude_error_m for r in rs]),
            (att, "attitude error [deg]", [r.attitude_error_deg for r in rs] + [[self.limits.attitude_p95_deg]]),
        ):
            self._time_axis(ax, name)
            _from_zero(ax, *series)
            ax.legend(loc="best", fontsize=8)
        att.set_xlabel("elapsed time at the gold timestamps [s]")
        fig.suptitle(f"Errors of each candidate against gold log {self.gold.label!r}")
        return fig


def render_plots(gold: Entry, candidates: list[Entry], comparisons: list[Comparison], limits: Limits,
                 time_shift: bool = True) -> dict:
    """``{file name: PNG bytes}`` of the four figures (rendered in memory, nothing written)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plotter = _Plotter(gold, candidates, comparisons, limits, time_shift)
    out = {}
    for name, make in zip(PLOT_NAMES, (plotter.overview, plotter.position, plotter.attitude, plotter.errors)):
        fig = make()
        try:
            buffer = io.BytesIO()
            fig.savefig(buffer, format="png", dpi=DPI)
            out[name] = buffer.getvalue()
        finally:
            plt.close(fig)
    return out


# --- reports -----------------------------------------------------------------------------


def _g(x) -> str:
    return f"{x:.6g}"


def report_dict(gold: Entry, candidates: list[Entry], comparisons: list[Comparison], limits: Limits,
                time_shift: bool = True) -> dict:
    """The machine-readable report (the per-sample series are not serialised)."""
    try:
        from importlib.metadata import version

        tool_version = version("flight-diagrams")
    except Exception:  # not installed as a distribution: the report says so rather than failing
        tool_version = "unknown"

    def log_info(entry: Entry) -> dict:
        return {
            "label": entry.label, "path": str(entry.path.resolve()), "sha256": entry.log.sha256,
            "rows": entry.log.rows, "duration_s": entry.log.duration_s, "start_time_s": float(entry.log.time_s[0]),
        }

    return {
        "passed": all(r.passed for r in comparisons),
        "time_shift": time_shift,
        "reference": log_info(gold),
        "limits": asdict(limits),
        "comparisons": [
            {**log_info(c), "passed": r.passed, "checks": dict(r.checks), "failed": r.failed, "metrics": dict(r.metrics),
             "warnings": r.warnings}
            for c, r in zip(candidates, comparisons)
        ],
        "plots": list(PLOT_NAMES),
        "generator": {"tool": "flight-diagrams trajectory-compare", "version": tool_version,
                      "spec": "tooling.md §10 (trajectory comparison), §12 (7-column log)"},
    }


def report_markdown(gold: Entry, candidates: list[Entry], comparisons: list[Comparison], limits: Limits,
                    time_shift: bool = True) -> str:
    passed = all(r.passed for r in comparisons)
    lines = [
        "# Trajectory comparison",
        "",
        f"Gold standard: `{gold.label}` — `{gold.path.resolve()}` ({gold.log.rows} rows, "
        f"{_g(gold.log.duration_s)} s, sha256 `{gold.log.sha256}`)",
        "",
        f"Result: **{'PASS' if passed else 'FAIL'}**",
        "",
        "Limits (each metric <= limit): " + "; ".join(
            f"{name} {_g(getattr(limits, f))} {unit}" for f, _, unit, name in LIMIT_OPTIONS),
        "",
        "| log | result | duration delta [s] | position RMSE [m] | position p95 [m] | altitude RMSE [m] | attitude p95 [deg] |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c, r in zip(candidates, comparisons):
        m = r.metrics
        lines.append(
            f"| {c.label} | {'PASS' if r.passed else 'FAIL'} | {_g(m['duration_delta_s'])} | {_g(m['position_rmse_m'])} "
            f"| {_g(m['position_p95_m'])} | {_g(m['altitude_rmse_m'])} | {_g(m['attitude_p95_deg'])} |"
        )
    failures = [f"`{c.label}`: " + ", ".join(
        f"{name} {_g(r.metrics[CHECKS[name][0]])} > {_g(getattr(limits, CHECKS[name][1]))}" for name in r.failed)
        for c, r in zip(candidates, comparisons) if not r.passed]
    if failures:
        lines += ["", "Failed checks:", ""] + [f"- {f}" for f in failures]
    warnings = [f"`{c.label}` {w}" for c, r in zip(candidates, comparisons) for w in r.warnings]
    if warnings:
        lines += ["", "Warnings:", ""] + [f"- {w}" for w in warnings]
    lines += [
        "",
        "## Offsets and spans (candidate minus gold, mean over the compared samples)",
        "",
        "| log | compared [s] | samples | x [m] | y [m] | z [m] | roll [deg] | pitch [deg] | yaw [deg] "
        "| horizontal max [m] | position max [m] | attitude max [deg] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c, r in zip(candidates, comparisons):
        m = r.metrics
        lines.append(
            f"| {c.label} | {_g(m['overlap_s'])} of {_g(m['reference_duration_s'])} | {m['samples_compared']} "
            f"| {_g(m['x_mean_offset_m'])} | {_g(m['y_mean_offset_m'])} | {_g(m['z_mean_offset_m'])} "
            f"| {_g(m['roll_mean_offset_deg'])} | {_g(m['pitch_mean_offset_deg'])} | {_g(m['yaw_mean_offset_deg'])} "
            f"| {_g(m['horizontal_max_m'])} | {_g(m['position_max_m'])} | {_g(m['attitude_max_deg'])} |"
        )
    lines += [
        "",
        ("Each candidate is interpolated at the gold log's timestamps (both re-based to start at 0 s) over the "
         "overlap of the two durations: " if time_shift else
         "Each candidate is interpolated at the gold log's own timestamps (not re-based: --no-time-shift) over the "
         "time both logs cover: ")
        + "linearly for position, along the wrapped difference for roll, pitch and yaw. "
        "A shorter candidate is compared over the overlap only; the missing time is judged by the duration check"
        + ("" if time_shift else " (|start difference| + |end difference|)") + ". "
        "Attitude error is the norm of the wrapped Euler-angle differences.",
        "",
        "## Plots",
        "",
    ] + [f"- `{name}`" for name in PLOT_NAMES]
    return "\n".join(lines) + "\n"


def report_html(markdown: str) -> str:
    """The markdown in a ``<pre>``, then one section per plot referencing the PNG beside it."""
    sections = "\n".join(
        f"<h2>{html.escape(Path(name).stem.replace('-', ' ').title())}</h2>\n"
        f'<img src="{html.escape(name)}" alt="{html.escape(name)}">'
        for name in PLOT_NAMES
    )
    return (
        "<!doctype html>\n<html>\n<head>\n<meta charset=\"utf-8\">\n<title>Trajectory comparison</title>\n"
        "<style>body{font-family:system-ui,sans-serif;margin:2rem}"
        "img{max-width:100%;border:1px solid #ccc}pre{white-space:pre-wrap}</style>\n"
        f"</head>\n<body>\n<pre>{html.escape(markdown)}</pre>\n{sections}\n</body>\n</html>\n"
    )


def _write_bytes(path: Path, data: bytes) -> Path:
    with artifacts.atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return path


def run(gold: str, candidates, out=DEFAULT_OUT, limits=None, *, stream=None, time_shift: bool = True,
        warn_stream=None) -> int:
    """Compare, write the report into ``out``, print what was written; 0 if every candidate passes, else 1.

    ``gold`` and each of ``candidates`` are ``LABEL=PATH`` or ``PATH``; ``limits`` a
    :class:`Limits` or a mapping of some of its fields; ``time_shift=False`` compares the
    logs' own times (``--no-time-shift``). Warnings go to ``warn_stream`` (default stderr).
    Input errors raise ``ValueError`` / ``OSError`` before anything is written.
    """
    stream = stream or sys.stdout
    warn_stream = warn_stream or sys.stderr
    limits = limits if isinstance(limits, Limits) else Limits(**dict(limits or {}))
    out = Path(out).expanduser()
    if out.exists() and not out.is_dir():
        raise ValueError(f"output folder {out} exists and is not a folder")
    gold_entry, entries = load(gold, candidates)
    comparisons = [compare(gold_entry.log, e.log, limits, time_shift=time_shift) for e in entries]
    try:
        files = render_plots(gold_entry, entries, comparisons, limits, time_shift)
    except (ValueError, ArithmeticError) as err:
        names = ", ".join(str(e.path) for e in [gold_entry, *entries])
        raise ValueError(f"cannot plot {names}: {err}") from None
    report = report_dict(gold_entry, entries, comparisons, limits, time_shift)
    markdown = report_markdown(gold_entry, entries, comparisons, limits, time_shift)
    files[JSON_NAME] = (json.dumps(report, indent=2, allow_nan=False) + "\n").encode()
    files[MARKDOWN_NAME] = markdown.encode()
    files[HTML_NAME] = report_html(markdown).encode()
    for name, data in files.items():
        print(f"wrote {_write_bytes(out / name, data)}", file=stream)
    for e, r in zip(entries, comparisons):
        for w in r.warnings:
            print(f"flight-diagrams trajectory-compare: warning: {e.label!r} {w}", file=warn_stream, flush=True)
    for e, r in zip(entries, comparisons):
        m = r.metrics
        detail = ", ".join(f"{name} {_g(m[CHECKS[name][0]])}" for name in CHECKS)
        failed = f"; failed: {', '.join(r.failed)}" if r.failed else ""
        print(f"{'PASS' if r.passed else 'FAIL'} {e.label}: {detail}{failed}", file=stream)
    passed = report["passed"]
    print(f"trajectory comparison against {gold_entry.label!r}: {'PASS' if passed else 'FAIL'}", file=stream)
    return 0 if passed else 1
