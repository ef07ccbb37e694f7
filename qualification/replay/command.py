"""``flight-diagrams replay LOG`` : the argparse set-up and the run (the CLI touches only these two names).

``LOG`` is a PX4 ULog file or a folder in the replay's CSV schema (:mod:`qualification.replay.csv_reader`).
Everything that can be refused is checked before anything runs or is written: the log (readable, with
IMU and GPS), the options and the window (inside the log).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

ESTIMATORS = {"eskf": ("eskf",), "ukf": ("ukf",), "both": ("eskf", "ukf")}
_WINDOW = re.compile(r"^\s*([-+0-9.eE]+)\s*:\s*([-+0-9.eE]+)\s*$")


def add_parser(sub) -> None:
    p = sub.add_parser(
        "replay", allow_abbrev=False,
        help="replay a flight log (PX4 ULog, or the CSV schema) through the ESKF/UKF and compare with the "
             "autopilot's estimate and truth",
        description="Feed the IMU samples and GPS fixes of a flight log through the project's estimators and compare "
                    "them with the autopilot's own estimate (PX4 EKF2) and with simulator truth where logged: "
                    "7-column trajectory logs, replay.json, plots and a self-contained report.html.")
    p.add_argument("log", metavar="LOG", help="a PX4 .ulg file, or a folder with imu.csv and gps.csv (see README)")
    p.add_argument("--estimator", choices=sorted(ESTIMATORS), default="both", help="default: %(default)s")
    p.add_argument("--fixed-lag", type=float, default=None, metavar="S",
                   help="fixed-lag window in s (default: the GPS delay + 0.05 s + 2 IMU periods, at least 0.2 s)")
    p.add_argument("--gps-delay", type=float, default=None, metavar="S",
                   help="GPS delay in s (default: the log's EKF2_GPS_DELAY, else 0); 0 fuses fixes on arrival")
    p.add_argument("--window", default=None, metavar="T0:T1",
                   help="compare over log time T0..T1 s, or 'airborne' (the first airborne interval where the "
                        "autopilot's estimate is valid); default: from the start of the replay to the end")
    p.add_argument("--initial-yaw", type=float, default=None, metavar="DEG",
                   help="level the initial attitude from the IMU with this heading (ENU, deg from East) instead of "
                        "seeding it from the autopilot's attitude")
    p.add_argument("--no-baseline", action="store_true",
                   help="skip the uncompensated ESKF run (GPS fused on arrival) shown beside the compensated one")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default: artifacts/replay/<log name>)")


def _read(path: Path):
    from . import csv_reader, ulog_reader

    if path.is_dir():
        return csv_reader.read(path)
    if not path.exists():
        raise OSError(f"{path}: no such file or folder")
    return ulog_reader.read(path)


def _window(text, log, start_s: float):
    """``(t0, t1)`` or the string ``airborne``; ValueError when outside the log."""
    if text is None:
        return start_s, log.duration_s
    if text.strip() == "airborne":
        if not log.airborne_s:
            raise ValueError(f"--window airborne: {log.source} has no airborne interval (no land detector data)")
        return "airborne"
    m = _WINDOW.match(text)
    if not m:
        raise ValueError(f"--window must be T0:T1 in seconds of log time (or 'airborne'), got {text!r}")
    t0, t1 = float(m.group(1)), float(m.group(2))
    if not (math.isfinite(t0) and math.isfinite(t1) and t0 < t1):
        raise ValueError(f"--window {text}: T0 must be below T1, got {t0:g} and {t1:g}")
    if t0 < log.start_s - 1e-9 or t1 > log.duration_s + 1e-9:
        raise ValueError(f"--window {text}: outside the log, which runs from {log.start_s:g} to {log.duration_s:g} s")
    if t1 <= start_s:
        raise ValueError(f"--window {text}: ends before the replay starts at the first 3-D GPS fix ({start_s:g} s)")
    return t0, t1


def _jsonable(d):
    if isinstance(d, dict):
        return {k: _jsonable(v) for k, v in d.items() if k != "series"}
    if isinstance(d, (list, tuple)):
        return [_jsonable(v) for v in d]
    if isinstance(d, float) and not math.isfinite(d):
        return None
    return d


def _innovations(run) -> dict:
    nis = np.array([f.nis for f in run.fixes if math.isfinite(f.nis)])
    if nis.size == 0:
        return {"attempts": 0}
    rows = [f.rows for f in run.fixes if math.isfinite(f.nis)]
    return {"attempts": int(nis.size), "nis_mean": float(nis.mean()), "nis_median": float(np.median(nis)),
            "nis_max": float(nis.max()), "rows": int(np.median(rows)),
            "nis_mean_expected": float(np.median(rows)),  # a consistent filter with honest accuracies: E[NIS] = rows
            "nis_ratio_note": "NIS far below the rows means the receiver reports pessimistic accuracies",
            "largest_residual_sigma_max": float(np.nanmax([f.largest_sigma for f in run.fixes]))}


def _print_survey(log) -> None:
    s = log.survey
    print(f"replay: {log.source}: {s.get('format')}, {log.duration_s - log.start_s:.1f} s")
    imu, gps = s.get("imu", {}), s.get("gps", {})
    print(f"  IMU  {imu.get('topic', 'imu.csv')}: {imu.get('samples')} samples, {imu.get('rate_hz', '')} Hz, "
          f"intervals {imu.get('interval_s', '')}")
    print(f"  GPS  {gps.get('topic', 'gps.csv')}: {gps.get('fixes')} fixes ({gps.get('fixes_3d')} 3-D, first at "
          f"{gps.get('first_3d_fix_s')} s), timestamp_sample {gps.get('timestamp_sample', 'n/a')}, "
          f"eph {gps.get('eph_m')} m, epv {gps.get('epv_m')} m, s_variance {gps.get('s_variance_m_s')} m/s")
    if s.get("raw_imu_topics"):
        print(f"  raw IMU topics (Hz; {imu.get('topic')} is replayed): {s['raw_imu_topics']}")
    print(f"  reference: {log.autopilot if log.estimate is not None else 'none'}; truth: "
          f"{'logged' if log.truth is not None else 'none'}; missing topics: {s.get('missing_topics', [])}")
    if s.get("parameters"):
        print("  parameters: " + ", ".join(f"{k}={v:g}" for k, v in s["parameters"].items()))
    if log.airborne_s:
        print(f"  airborne: {[(round(a, 2), round(b, 2)) for a, b in log.airborne_s]} s")


def _inputs(args):
    """``(log, delay, window, out)`` once everything that can be refused has been checked (nothing run yet)."""
    from .. import artifacts
    from . import feed

    path = Path(args.log)
    for name in ("fixed_lag", "gps_delay"):
        v = getattr(args, name)
        if v is not None and not (math.isfinite(v) and (v > 0 if name == "fixed_lag" else v >= 0)):
            raise ValueError(f"--{name.replace('_', '-')} must be a finite number "
                             f"{'> 0' if name == 'fixed_lag' else '>= 0'} (s), got {v:g}")
    log = _read(path)
    delay = args.gps_delay if args.gps_delay is not None else (log.gps_delay_s or 0.0)
    k0 = feed.first_fix(log)
    g = log.gps
    start = float(g.capture_times(delay)[k0])
    window = _window(args.window, log, start)
    if delay > 0:  # the window must cover the delay: refuse now, not after a long run
        horizon = feed.fusion_horizon(delay, log.imu.period_s, args.fixed_lag)
        if horizon < delay + feed.HORIZON_JITTER_MARGIN_S + log.imu.period_s - 1e-12:
            raise ValueError(f"--fixed-lag {horizon:g} s is shorter than the GPS delay {delay:g} s + "
                             f"{feed.HORIZON_JITTER_MARGIN_S:g} s margin + one IMU period ({log.imu.period_s:g} s)")
    out = Path(args.out) if args.out else Path("artifacts") / "replay" / path.stem
    artifacts.check_replaceable(out.parent, [out.name])  # before the run, not after it
    return log, delay, window, out


def run(args) -> int:
    from .. import provenance
    from . import compare, feed, outputs

    log, delay, window, out = _inputs(args)
    path = Path(args.log)
    _print_survey(log)
    yaw = None if args.initial_yaw is None else math.radians(args.initial_yaw)
    runs = [feed.replay(log, b, delay, args.fixed_lag, yaw) for b in ESTIMATORS[args.estimator]]
    if delay > 0 and not args.no_baseline:
        runs.append(feed.replay(log, "eskf", 0.0, None, yaw, name="eskf-uncompensated"))
    origin = runs[0].origin
    refs = [compare.align(r, log, origin, delay) for r in (log.estimate, log.truth) if r is not None]
    estimate = next((r for r in refs if log.estimate is not None and r.name == log.estimate.name), None)
    truth = next((r for r in refs if log.truth is not None and r.name == log.truth.name), None)
    if window == "airborne":
        window = compare.airborne_window(log, estimate)
    tracks = [compare.run_track(r) for r in runs]
    pairs = {}
    for tr in tracks:
        for ref in (estimate, truth):
            if ref is not None:
                pairs[f"{tr.name} vs {ref.name}"] = compare.differences(tr, ref, window)
    if estimate is not None and truth is not None:
        pairs[f"{estimate.name} vs {truth.name}"] = compare.differences(estimate, truth, window)
    fix_t, fix_p = compare.gps_in_frame(log, origin, delay)
    residuals = {tr.name: compare.gps_residuals(tr, fix_t, fix_p) for tr in tracks}
    not_used = {r.name: [f.as_dict() for f in r.fixes if f.status in ("rejected", "refused", "partial")]
                for r in runs}
    skipped = {}
    for f in runs[0].fixes:
        if f.status == "not presented":
            skipped[f.reason] = skipped.get(f.reason, 0) + 1
    payload = {
        "log": str(path), "description": (
            f"{', '.join(r.name for r in runs)} replayed over {log.source} and compared with "
            f"{' and '.join(r.name for r in refs) or 'no reference'} over {window[0]:.3f}..{window[1]:.3f} s of log "
            f"time (differences: candidate minus reference, RMS and maximum of the 3-D distance or rotation angle)."),
        "survey": log.survey, "window_s": list(window), "airborne_s": [list(a) for a in log.airborne_s],
        "gps_delay_s": delay, "gps_delay_source": "--gps-delay" if args.gps_delay is not None else
        ("EKF2_GPS_DELAY" if log.gps_delay_s is not None else "none (0)"),
        "origin": {"lat_deg": origin.lat_deg, "lon_deg": origin.lon_deg, "alt_m": origin.alt_m,
                   "note": "the first 3-D fix"},
        "runs": {r.name: {"backend": r.backend, "gps_delay_s": r.gps_delay_s, "fusion_horizon_s": r.fusion_horizon_s,
                          "start_s": r.start_s, "wall_s": r.wall_s, "configuration": r.config_notes} for r in runs},
        "alignment": [dict(a, track=r.name) for r in refs for a in r.alignment],
        "resets": {r.name: list(r.resets) for r in (log.estimate, log.truth) if r is not None},
        "differences": _jsonable(pairs),
        "gps": {"runs": {r.name: r.counts() for r in runs}, "not_used": not_used, "not_presented": skipped},
        "innovations": {r.name: _innovations(r) for r in runs},
        "git": provenance.git_state(),
    }
    written = outputs.write(out, _jsonable(payload), tracks, refs, pairs, residuals, window, (fix_t, fix_p),
                            {r.name: r.fixes for r in runs})
    print(f"  window {window[0]:.2f}..{window[1]:.2f} s, GPS delay {delay:g} s")
    for name, d in pairs.items():
        cells = [f"{key} " + ("n/a" if d[key]["rms"] is None else f"{d[key]['rms']:.3f} (max {d[key]['max']:.3f})")
                 for key in ("position_m", "velocity_m_s", "attitude_deg")]
        print(f"  {name:32s} RMS " + ", ".join(cells))
    for r in runs:
        c = r.counts()
        print(f"  {r.name}: {c['used']} of {c['presented']} GPS fixes fused, {r.wall_s:.1f} s")
    print(f"replay: wrote {len(written)} files to {out}")
    return 0
