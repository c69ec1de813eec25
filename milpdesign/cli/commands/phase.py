"""``milpdesign phase``: a phase diagram, the optimal design's class over a grid of task parameters."""
from __future__ import annotations

import json

from milpdesign.cli import args as cli_args, common


def add_parser(subparsers) -> None:
    p = common.command(subparsers, "phase", "phase diagram: the optimal design's class over a grid of task parameters")
    common.add_study(p)
    p.add_argument("--vary", action="append", required=True, metavar="PARAM=START:STOP:N",
                   help="parameter grid (1 or 2 of them): area_km2, coverage, targets_required, delta, risk, "
                        "max_time_s, max_cost_usd, max_energy_wh")
    p.add_argument("--task", default=None, help="task name or 1-based index (default: the first)")
    common.add_objective_and_budgets(p)
    p.add_argument("--classify", choices=("fleet-mix", "planner", "design"), default="fleet-mix",
                   help="what colours a cell: the optimal design's fleet mix, planner or whole design")
    p.add_argument("--out", type=cli_args.output_dir, default="phase", metavar="DIR",
                   help="folder for phase.csv, phase.png and README.md")
    common.add_json(p, "the cells and the summary")
    common.add_sim(p)
    common.add_cache(p)
    common.add_data(p)
    p.set_defaults(func=handle)


def handle(args) -> int:
    from milpdesign.api import Axis, describe, phase, select_task, write_phase_diagram
    study = common.load_study(args)
    common.guard(args, study, files=[args.out / n for n in ("phase.csv", "phase.png", "README.md")])
    diagram = phase(study, common.load_catalog(args), axes=[Axis.parse(v) for v in args.vary],
                    task=select_task(study, args.task), minimize=args.minimize, budgets=common.budgets(args),
                    classify=args.classify, cache_dir=args.cache, workers=args.workers, scheduler=args.scheduler,
                    progress=common.progress(args))
    paths = write_phase_diagram(diagram, args.out)
    if args.json:
        print(json.dumps({"study": diagram.study, "summary": describe(diagram),
                          "files": {k: str(v) for k, v in paths.items()},
                          "cells": json.loads(diagram.to_frame().to_json(orient="records"))}, indent=2))
        return 0
    print(describe(diagram))
    print(f"wrote {paths['csv']}, {paths['figure']} and {paths['summary']}")
    return 0
