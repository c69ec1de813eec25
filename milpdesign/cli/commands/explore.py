"""``milpdesign explore``: an interactive offline HTML page of a study's fronts."""
from __future__ import annotations

from milpdesign.cli import args as cli_args, common


def add_parser(subparsers) -> None:
    p = common.command(subparsers, "explore",
                       "interactive offline HTML page of a study's fronts (hover, filters, layers)")
    common.add_query(p)
    p.add_argument("--out", type=cli_args.output_file, default="explore.html", metavar="FILE.html", help="the page")
    p.add_argument("--plotly-js", type=cli_args.output_file, default=None, metavar="FILE.js",
                   help="write plotly.js here once and reference it (default: inline it in the page)")
    p.set_defaults(func=handle)


def handle(args) -> int:
    from milpdesign.api import explore
    study = common.load_study(args)
    common.guard(args, study, files=[args.out, args.plotly_js])
    out = explore(study, common.load_catalog(args), cache=args.cache, task=args.task,
                  coverage=args.coverage, out=args.out, plotly_js=args.plotly_js)
    print(f"wrote {out}")
    return 0
