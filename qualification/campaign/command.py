"""``flight-diagrams campaign CAMPAIGN.toml [--runs N] [--executor local|ray] [--address ADDR] [--workers K]
[--out DIR] [--resume]``: the argparse set-up (:func:`add_parser`) and the command (:func:`run`)."""

from __future__ import annotations

from qualification import artifacts


def add_parser(sub) -> None:
    p = sub.add_parser(
        "campaign", allow_abbrev=False,
        help="a Monte Carlo campaign: one mission under dispersions and faults, many runs (local pool or Ray)",
        description="Fly the campaign's mission once per run, each run with its own draws of the dispersed "
        "parameters (written into a mission file that `flight-diagrams qualify VEHICLE --mission FILE` replays "
        "alone), and write the rows (Parquet, CSV), the aggregates and a self-contained HTML report.")
    p.add_argument("campaign", metavar="CAMPAIGN.toml", help="the campaign file")
    p.add_argument("--runs", type=int, default=None, help="number of runs (default: the campaign file's)")
    p.add_argument("--executor", default="local", metavar="local|ray",
                   help="local process pool (default) or ray")
    p.add_argument("--address", default=None,
                   help="Ray cluster address, e.g. ray://head:10001 or auto (default: a local Ray instance)")
    p.add_argument("--workers", type=int, default=None,
                   help="runs in parallel (default: the CPUs available; Ray at an address: the cluster's CPUs)")
    p.add_argument("--out", default=None, help="campaign folder (default: artifacts/campaigns/<campaign name>)")
    p.add_argument("--resume", action="store_true",
                   help="continue the campaign in --out: runs with a row in its journal are not flown again")


def run(args) -> int:
    from . import engine, spec

    campaign = spec.load(args.campaign)
    out = args.out if args.out is not None else artifacts.under("artifacts", "campaigns", campaign.name)
    return engine.run(campaign, out, args.executor, args.workers, args.address, args.runs, args.resume)
