"""The ``flight-diagrams`` command line.

Exit codes: 0 success, 1 a check failed, 2 usage or input errors. Input errors
print one line naming the problem, never a traceback.
"""

from __future__ import annotations

import argparse
import sys


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flight-diagrams",
        description="Aerial-vehicle simulation, navigation, guidance and control on Drake.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    sub.add_parser("doctor", help="versions, package location, optional tools; exit 1 if the core is unusable")
    sub.add_parser("selfcheck", help="a short numerical self-check of the geometry layer")
    plots = sub.add_parser("plots", help="the planning gallery: CSV data and PNG figures")
    plots.add_argument("--out", default="artifacts/planning", help="output folder (default: %(default)s)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "doctor":
            from . import doctor

            return doctor.run()
        if args.command == "selfcheck":
            from . import selfcheck

            return selfcheck.run()
        if args.command == "plots":
            from . import planning_plots

            for path in planning_plots.write_all(args.out):
                print(path)
            return 0
    except (ValueError, OSError) as err:
        print(f"flight-diagrams {args.command}: {err}", file=sys.stderr)
        return 2
    return 2


if __name__ == "__main__":
    sys.exit(main())
