"""``milpdesign query``: one design, least cost, energy or time under budgets (MILP), or with
``--maximize`` the dual query: most coverage or targets within budgets."""
from __future__ import annotations

import json
import sys

from milpdesign.cli import common


def add_parser(subparsers) -> None:
    p = common.command(subparsers, "query", "one design: least cost, energy or time under budgets (MILP)")
    common.add_query(p)
    common.add_objective_and_budgets(p)
    common.add_json(p, "the design(s)")
    common.add_risk(p)
    p.add_argument("--maximize", choices=("coverage", "targets"), default=None,
                   help="the dual query: most coverage (or targets detected) within --max-cost-usd and "
                        "--max-time-s (and --max-energy-wh), read from the stored runs")
    p.set_defaults(func=handle)


def handle(args) -> int:
    from milpdesign.api import OBJECTIVES, Front, query
    study, catalog = common.load_study(args), common.load_catalog(args)
    budgets = common.budgets(args)
    if args.maximize:
        return _maximize(args, study, catalog, budgets)
    tasks = [args.task] if args.task is not None else [t.name for t in study.tasks]
    designs = [query(study, args.minimize, task=t, catalog=catalog, cache=args.cache, coverage=args.coverage,
                     risk=args.risk, **budgets) for t in tasks]
    if args.json:
        print(json.dumps({"study": study.name, "designs": [d.to_json(catalog) for d in designs]}, indent=2))
        return 0
    for d in designs:
        carried = [t for t, design in d.point.types.items() if design.count]  # no empty columns of absent types
        print(f"# {d.task}: least {d.minimize} with " + (", ".join(f"{k} <= {v:g}" for k, v in budgets.items())
                                                         or "no budget") +
              f"\n{Front(OBJECTIVES, [d.point]).to_frame(carried).to_string(index=False)}")
    return 0


def _maximize(args, study, catalog, budgets) -> int:
    """The dual query (``query --maximize``): most coverage / targets within the budgets."""
    from milpdesign.api import NoBudgetDesign, maximize
    try:
        answer = maximize(study, args.maximize, catalog=catalog, cache=args.cache, task=args.task, **budgets)
    except NoBudgetDesign as exc:
        print(f"no design meets the budgets: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(answer.to_json(catalog), indent=2) if args.json else answer)
    return 0
