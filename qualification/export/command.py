"""``flight-diagrams export TARGET|all [--out DIR] [--c]``: write the FMUs (and the RDD2 controller's C).

Without ``--out`` each FMU goes to the folder of the export table (tooling.md §3.1):
``artifacts/vehicles/<vehicle>/<controller|estimator|plant>/<ModelName>.fmu``; with ``--out DIR``
every file goes to ``DIR``. ``--c`` also writes the C99 header and source of the RDD2 controller's
sampled law (:mod:`qualification.export.c_law`) beside its FMU (only with ``rdd2-controller`` or
``all``). An unknown target is a usage error naming the valid ones (exit 2).
"""

from __future__ import annotations

from pathlib import Path

from .targets import TARGETS, target as find_target

C_TARGET = "rdd2-controller"
"""The target whose law ``--c`` writes as C."""


def add_parser(sub) -> None:
    """The ``export`` subcommand on the CLI's subparsers."""
    parser = sub.add_parser(
        "export", allow_abbrev=False,
        help="write FMI 3.0 co-simulation FMUs of the controllers, estimator and plants (and the RDD2 law as C)",
        description="Build one FMI 3.0 Co-Simulation FMU per target with pythonfmu3 (running it needs a Python "
        "with flight-diagrams installed). Targets: " + ", ".join(TARGETS) + ", all.",
    )
    parser.add_argument("target", metavar="TARGET", help=f"one of {', '.join(TARGETS)}, or all")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="write every file here (default: artifacts/vehicles/<vehicle>/<kind>/)")
    parser.add_argument("--c", dest="c_code", action="store_true",
                        help=f"also write the C99 header and source of the {C_TARGET} law")


def default_folder(name: str) -> Path:
    """``artifacts/vehicles/<vehicle>/<controller|estimator|plant>`` of target ``name``."""
    t = find_target(name)
    return Path("artifacts") / "vehicles" / t.vehicle / name.split("-", 1)[1]


def run(args) -> int:
    """Build the requested target(s); print every path written; 0 on success (ValueError: exit 2)."""
    from .builder import build_fmu, build_provenance

    names = list(TARGETS) if args.target == "all" else [find_target(args.target).name]
    if args.c_code and C_TARGET not in names:
        raise ValueError(f"--c writes the {C_TARGET} law; target {args.target!r} does not include it")
    prov = build_provenance()
    for name in names:
        folder = Path(args.out) if args.out else default_folder(name)
        print(build_fmu(TARGETS[name], folder, prov))
        if args.c_code and name == C_TARGET:
            from . import c_law

            for path in c_law.write(folder, prov):
                print(path)
    return 0
