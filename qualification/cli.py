"""The ``flight-diagrams`` command line.

Exit codes: 0 success, 1 a check failed, 2 usage or input errors, 130 interrupted
(Ctrl-C). Input errors print one line naming the problem, never a traceback; an
interrupt prints one line too, and the commands leave nothing half written (every
artifact is written atomically, and ``qualify`` stages its folders).
"""

from __future__ import annotations

import argparse
import sys

from .replay import command as replay_command
from .export import command as export_command
from .campaign import command as campaign_command


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flight-diagrams",
        description="Aerial-vehicle simulation, navigation, guidance and control on Drake.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    sub.add_parser("doctor", help="versions, package location, optional tools; exit 1 if the core is unusable")
    sub.add_parser("selfcheck", help="a short numerical self-check of the geometry layer")
    qualify = sub.add_parser("qualify", help="fly and qualify the missions of a vehicle (or all)")
    qualify.add_argument("vehicle", metavar="VEHICLE", help="a registered vehicle (rdd2, cubs2, ...) or all")
    qualify.add_argument("--mission", help="fly only this mission: a name, or the path of a mission file "
                         "(default: all of the vehicle's)")
    qualify.add_argument("--out", default="artifacts", help="artifact root (default: %(default)s)")
    qualify.add_argument("--no-noise", action="store_true", help="fly every mission without sensor noise (diagnostic)")
    qualify.add_argument("--seed", type=int, help="override every mission's noise seed")
    qualify.add_argument("--workers", type=int, help="processes flying the missions (default: the CPUs available)")
    plots = sub.add_parser("plots", help="the planning gallery: CSV data and PNG figures")
    plots.add_argument("--out", default="artifacts/planning", help="output folder (default: %(default)s)")
    compare = sub.add_parser(
        "trajectory-compare",
        help="compare 7-column trajectory logs with a gold log; exit 1 if a candidate fails a limit",
        description="Interpolate each candidate log (time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad) at the gold "
        "log's timestamps, check it against the limits, and write plots and a report. A log is LABEL=PATH or "
        "PATH (label = file stem).",
    )
    compare.add_argument("gold", metavar="GOLD", help="the gold-standard log, [LABEL=]PATH")
    compare.add_argument("candidates", metavar="CANDIDATE", nargs="+", help="a candidate log, [LABEL=]PATH")
    compare.add_argument("--out", "--output", default="artifacts/compare", help="output folder (default: %(default)s)")
    compare.add_argument("--no-time-shift", action="store_true",
                         help="compare the logs on their own timestamps (default: both shifted to start at 0 s, "
                         "with a warning when their start times differ)")
    for option, dest, default in (
        ("--duration-delta-max-s", "duration_delta_s", "0.25 s"),
        ("--position-rmse-max-m", "position_rmse_m", "1.0 m"),
        ("--position-p95-max-m", "position_p95_m", "2.0 m"),
        ("--altitude-rmse-max-m", "altitude_rmse_m", "0.5 m"),
        ("--attitude-p95-max-deg", "attitude_p95_deg", "15.0 deg"),
    ):
        compare.add_argument(option, dest=dest, type=float, default=None, metavar="LIMIT",
                             help=f"pass limit (default: {default})")
    report = sub.add_parser(
        "mission-report", allow_abbrev=False,
        help="the RDD2 trace report of one mission (live, or replayed from a receipted trace); not acceptance",
        description="Fly the optical-flow or GPS mission, or a multirotor mission file of your own (or replay a "
        "receipted trace CSV), validate the trace and write the PNG, self-contained HTML, JSON observation report, "
        "selected CSV and its receipt. A trace report, not flight acceptance or mission qualification.",
    )
    report.add_argument("mode", metavar="MODE|FILE.toml",
                        help="optical, gps, or the path of a multirotor mission file (its navigation source picks "
                        "the mode)")
    report.add_argument("--stop-time", type=float, default=None, metavar="S",
                        help="stop time in s, a multiple of the step, at most 3600 (default: the mission's, 45)")
    report.add_argument("--step", type=float, default=None, metavar="S",
                        help="output step in s, a multiple of 0.005 (default: the mission's, 0.005)")
    report.add_argument("--out", "--output-dir", dest="out", default=None, metavar="DIR",
                        help="output folder (default: artifacts/vehicles/rdd2/mission-report/<mode>; a file: "
                        "artifacts/vehicles/<vehicle>/mission-report/<mission>)")
    report.add_argument("--drake-csv", "--replay", dest="drake_csv", default=None, metavar="TRACE.csv",
                        help="replay this receipted trace instead of simulating (needs --drake-receipt)")
    report.add_argument("--drake-receipt", "--receipt", dest="drake_receipt", default=None, metavar="RECEIPT.json",
                        help="the receipt of --drake-csv")
    playback = sub.add_parser(
        "playback", allow_abbrev=False,
        help="a mission's flight as a self-contained 3-D Meshcat page (flown now, or replayed from a trace.csv)",
        description="Fly MISSION (or replay the trace.csv that qualify wrote for it) and write one self-contained "
        "HTML page from Drake's Meshcat recording: the vehicle, the flown trail, the reference and waypoints, the "
        "ground and the timeline controls.",
    )
    playback.add_argument("mission", metavar="MISSION", help="VEHICLE/NAME (rdd2/truth, cubs2/pattern) or a bare NAME")
    playback.add_argument("--duration", type=float, default=None, metavar="S",
                          help="fly (or replay) only the first S seconds (default: the whole mission)")
    playback.add_argument("--trace", default=None, metavar="TRACE.csv", help="replay this trace instead of flying")
    playback.add_argument("--out", default=None, metavar="FILE",
                          help="the page to write (default: artifacts/playback/<vehicle>/<mission>.html)")
    playback.add_argument("--fps", type=float, default=30.0, help="animation frames per second (default: 30)")
    playback.add_argument("--vehicle-scale", type=float, default=None, metavar="S",
                          help="draw the vehicle S times its size (default: enlarged only as the scene needs)")
    analyze = sub.add_parser(
        "analyze", allow_abbrev=False,
        help="linear analysis of a shipped loop: modes, ranks, LQR vs shipped gains, pole map; exit 1 if unstable",
        description="Linearise the plant and the shipped closed loop with Drake (rdd2-hover: at hover, with a region "
        "of attraction of the hover attitude loop; cubs2-trim: at a level-flight trim) and write summary.json, "
        "poles.png and summary.md.",
    )
    analyze.add_argument("case", metavar="CASE", help="<vehicle>-<case> of a registered vehicle: rdd2-hover, cubs2-trim")
    analyze.add_argument("--out", default=None, metavar="DIR", help="output folder (default: artifacts/analysis/<case>)")
    analyze.add_argument("--airspeed", type=float, default=None, metavar="M/S",
                         help="cubs2-trim: trim airspeed in m/s (default: 5.0)")
    analyze.add_argument("--roa-samples", type=int, default=None, metavar="N",
                         help="rdd2-hover: sampled initial states of the attitude loop (default: 48)")
    analyze.add_argument("--roa-sos", choices=("fast", "drake", "off"), default=None,
                         help="rdd2-hover: the SOS certificate (default: fast; drake = Drake's RegionOfAttraction, slow)")
    replay_command.add_parser(sub)
    export_command.add_parser(sub)
    campaign_command.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "analyze":
            from . import analyze

            return analyze.run(args.case, args.out, args.airspeed, args.roa_samples, args.roa_sos)
        if args.command == "doctor":
            from . import doctor

            return doctor.run()
        if args.command == "selfcheck":
            from . import selfcheck

            return selfcheck.run()
        if args.command == "qualify":
            from . import qualify

            options = qualify.Options(noise=not args.no_noise, seed=args.seed)
            return qualify.run(args.vehicle, args.mission, args.out, options, workers=args.workers)
        if args.command == "plots":
            from . import planning_plots

            for path in planning_plots.write_all(args.out):
                print(path)
            return 0
        if args.command == "trajectory-compare":
            from . import trajectory_compare

            limits = {k: v for k in trajectory_compare.LIMIT_FIELDS if (v := getattr(args, k)) is not None}
            return trajectory_compare.run(args.gold, args.candidates, args.out, limits,
                                          time_shift=not args.no_time_shift)
        if args.command == "mission-report":
            from . import mission_report

            return mission_report.run(args.mode, args.stop_time, args.step, args.out, args.drake_csv,
                                      args.drake_receipt)
        if args.command == "replay":
            return replay_command.run(args)
        if args.command == "export":
            return export_command.run(args)
        if args.command == "campaign":
            return campaign_command.run(args)
        if args.command == "playback":
            from . import playback

            return playback.run(args.mission, args.out, args.duration, args.trace, args.fps, args.vehicle_scale)
    except (ValueError, OSError) as err:
        print(f"flight-diagrams {args.command}: {' '.join(str(err).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"flight-diagrams {args.command}: interrupted; nothing half-written was left behind", file=sys.stderr)
        return 130
    return 2


if __name__ == "__main__":
    sys.exit(main())
