"""``milpdesign plot-plan``: the waypoints of the three planners for one heterogeneous fleet."""
from __future__ import annotations

from milpdesign.cli import args as cli_args, common


def add_parser(subparsers) -> None:
    p = common.command(subparsers, "plot-plan", "waypoints of the three planners for one heterogeneous fleet")
    common.add_study(p, default="cs1")
    p.add_argument("--out", type=cli_args.figure_file, default="planners.png", metavar="FILE.png", help="figure file")
    common.add_fleet(p)
    common.add_data(p)
    common.add_force(p)
    p.set_defaults(func=handle)


def handle(args) -> int:
    from milpdesign.api import plot_planners
    study, catalog = common.load_study(args), common.load_catalog(args)
    common.guard(args, study, files=[args.out])
    out = plot_planners(study, args.out, common.catalog_fleet(args, study, catalog), catalog, force=args.force)
    print(f"wrote {out}")
    return 0
