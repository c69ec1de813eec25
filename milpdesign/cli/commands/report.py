"""``milpdesign report``: regenerate the reports of one study or of every bundled one (``all``),
running what the store lacks."""
from __future__ import annotations

from milpdesign.cli import common
from milpdesign.cli.commands.run import guard_reports, run_summary


def add_parser(subparsers) -> None:
    p = common.command(subparsers, "report", "regenerate reports (runs what is missing from the store)")
    p.add_argument("study", help="'all' (every bundled study and the phase diagrams) or " + common.study_help())
    common.add_reports(p)
    common.add_workers(p)
    common.add_cache(p)
    common.add_data(p)
    common.add_force(p)
    p.set_defaults(func=handle)


def handle(args) -> int:
    from milpdesign.api import ALL_STUDIES, report_studies
    for name in ALL_STUDIES if args.study == "all" else (args.study,):
        guard_reports(args, common.load_study(args, name))
    outcomes, index = report_studies(args.study, common.load_catalog(args), cache_dir=args.cache,
                                     reports_dir=args.reports, workers=args.workers, progress=common.progress(args))
    print("\n\n".join([run_summary(o) for o in outcomes] + ([f"index: {index}"] if index else [])))
    return 0
