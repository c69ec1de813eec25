"""``milpdesign run``: the main job: simulate, tabulate, solve, cross-check and write the report."""
from __future__ import annotations

import json

from milpdesign.cli import common


def add_parser(subparsers) -> None:
    p = common.command(subparsers, "run", "the main job: simulate, tabulate, solve, cross-check and write the report")
    common.add_study(p, default="cs1")
    common.add_reports(p)
    common.add_json(p, "the fronts, the simulation summary and the report's path")
    common.add_sim(p)
    common.add_cache(p)
    common.add_data(p)
    p.set_defaults(func=handle)


def handle(args) -> int:
    from milpdesign.api import run_study
    study = common.load_study(args)
    guard_reports(args, study)
    outcome = run_study(study, common.load_catalog(args), cache_dir=args.cache, workers=args.workers,
                        scheduler=args.scheduler, retry_failed=args.retry_failed, reports_dir=args.reports,
                        progress=common.progress(args))
    if args.json:
        print(json.dumps({"report": str(outcome.report), "wall_s": outcome.wall_s,
                          "simulation": outcome.simulation.to_json(),
                          **outcome.result.to_json(common.load_catalog(args))}, indent=2))
        return 0
    print(run_summary(outcome))
    return 0


def guard_reports(args, study) -> None:
    """Refuse a --reports folder whose report files would replace an input of the study."""
    from milpdesign.api import PLOTLY_JS
    common.guard(args, study, files=[args.reports / PLOTLY_JS, args.reports / "index.md"],
                 trees=[args.reports / study.name], option="--reports")


def run_summary(outcome) -> str:
    """What one main job did: simulation, report, fronts, stored population, query and wall time."""
    sim, result, population = outcome.simulation, outcome.result, outcome.extras.population
    main = result.fronts[result.study.tasks[0].name]
    agree = "agree" if not any(result.cross_check.values()) else "DISAGREE (see report)"
    return "\n".join([
        sim.report(),
        f"{result.study.title}: report {outcome.report}",
        f"  front: {len(main.points)} nondominated designs" + "".join(
            f"; {k}: {len(f.points)}" for k, f in result.all_fronts.items() if f is not main),
        (f"  population: {population.cpu_s:,.0f} CPU-s stored for {population.runs} runs "
         f"({sim.wall_s:,.0f} s wall now)"),
        (f"  query: {result.query_s:.1f} s (MILP sweeps); MILP and "
         f"{' and '.join(sorted(set(result.cross_checked_by.values()) or {'antichain'}))} fronts {agree}"),
        f"  total wall: {outcome.wall_s:,.0f} s"])
