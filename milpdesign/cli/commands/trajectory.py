"""``milpdesign trajectory``: every trajectory sample of one run as CSV."""
from __future__ import annotations

from milpdesign.cli import args as cli_args, common


def add_parser(subparsers) -> None:
    p = common.command(subparsers, "trajectory", "every trajectory sample of one run as CSV")
    common.add_study(p)
    p.add_argument("--planner", type=cli_args.planner, required=True, help="one of the study's planners")
    common.add_fleet(p)
    p.add_argument("--map", default=None, help="map name (default: the first task map)")
    p.add_argument("--csv", type=cli_args.output_file, required=True, metavar="FILE", help="output CSV")
    common.add_data(p)
    common.add_force(p)
    p.set_defaults(func=handle)


def handle(args) -> int:
    from milpdesign.api import run_trajectories, write_trajectory_csv
    study, catalog = common.load_study(args), common.load_catalog(args)
    common.guard(args, study, files=[args.csv], option="--csv")
    run = run_trajectories(study, catalog, args.planner, common.catalog_fleet(args, study, catalog), args.map,
                           force=args.force)
    out = write_trajectory_csv(run, args.csv)
    print(f"wrote {out}: {sum(len(t.t_s) for t in run.trajectories)} samples of {len(run.trajectories)} robots "
          f"(run {run.spec.key[:12]})")
    return 0
