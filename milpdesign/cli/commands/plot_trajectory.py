"""``milpdesign plot-trajectory``: one executed trajectory coloured by speed, and coverage(t)."""
from __future__ import annotations

from milpdesign.cli import args as cli_args, common


def add_parser(subparsers) -> None:
    p = common.command(subparsers, "plot-trajectory", "one executed trajectory coloured by speed, and coverage(t)")
    common.add_study(p, default="cs1")
    p.add_argument("--planner", type=cli_args.planner, default="DARP", help="one of the study's planners")
    p.add_argument("--out", type=cli_args.figure_file, default="trajectory.png", metavar="FILE.png", help="figure file")
    common.add_fleet(p)
    common.add_data(p)
    common.add_force(p)
    p.set_defaults(func=handle)


def handle(args) -> int:
    from milpdesign.api import plot_trajectory
    study, catalog = common.load_study(args), common.load_catalog(args)
    common.guard(args, study, files=[args.out])
    out = plot_trajectory(study, args.planner, args.out, common.catalog_fleet(args, study, catalog), catalog,
                          force=args.force)
    print(f"wrote {out}")
    return 0
