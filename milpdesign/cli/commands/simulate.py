"""``milpdesign simulate``: every planner x fleet x map of a study into the results store."""
from __future__ import annotations

import json

from milpdesign.cli import common


def add_parser(subparsers) -> None:
    p = common.command(subparsers, "simulate", "tabulate every planner x fleet x map of a study into the results store")
    common.add_study(p)
    common.add_json(p, "the tabulation summary")
    common.add_sim(p)
    common.add_cache(p)
    common.add_data(p)
    p.set_defaults(func=handle)


def handle(args) -> int:
    from milpdesign.api import simulate
    summary = simulate(common.load_study(args), common.load_catalog(args), cache=args.cache, workers=args.workers,
                       scheduler=args.scheduler, retry_failed=args.retry_failed, progress=common.progress(args))
    print(json.dumps(summary.to_json(), indent=2) if args.json else summary.report())
    return 0 if summary.failed == 0 else 1
