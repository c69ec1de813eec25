"""``milpdesign solve``: a study's Pareto fronts from its design tables."""
from __future__ import annotations

import json
import logging

from milpdesign.cli import args as cli_args, common

log = logging.getLogger("milpdesign")


def add_parser(subparsers) -> None:
    p = common.command(subparsers, "solve", "Pareto front(s) of a study from its design tables")
    common.add_query(p)
    p.add_argument("--solver", type=cli_args.solver_name, default="milp",
                   help="milp (the exact model for the constraints), pyomo (the structured model; "
                        "pyomo:cbc etc. for another Pyomo solver), antichain or enumerate")
    p.add_argument("--objectives", type=cli_args.objectives, default="cost_usd,energy_wh,time_s",
                   help="comma-separated subset of cost_usd,energy_wh,time_s (2 or 3 of them)")
    p.add_argument("--cross-check", action="store_true",
                   help="also solve with an independent solver (antichain, or enumerate under side constraints "
                        "it does not take) and report any difference point by point")
    p.add_argument("--write-model", type=cli_args.model_file, default=None, metavar="FILE.lp|FILE.mps",
                   help="also write the structured (Pyomo) model for other tools")
    p.add_argument("--out", type=cli_args.output_dir, default=None, metavar="DIR",
                   help="write front.csv / front.json here")
    p.add_argument("--lazy", action="store_true",
                   help="simulate only the runs lower bounds cannot rule out (the same exact fronts; the store "
                        "may be empty), and say how many of the population's runs the answer rests on")
    p.add_argument("--workers", type=cli_args.workers, default=None,
                   help="local worker processes for --lazy's simulations (default: chosen for the runs)")
    common.add_json(p, "every front")
    common.add_risk(p)
    p.set_defaults(func=handle)


def handle(args) -> int:
    from milpdesign.api import risk_lines, solve, unique_slugs
    catalog = common.load_catalog(args)
    study = common.load_study(args)
    if args.write_model is not None:
        from milpdesign.api import write_model
        for path in write_model(study, args.write_model, catalog, cache=args.cache, task=args.task,
                                coverage=args.coverage):
            log.info("wrote the structured model to %s", path)
    lazy = None
    if args.lazy:
        from milpdesign.api import InputError, solve_lazy
        if args.risk is not None:
            raise InputError("--lazy", "takes no --risk: solve exhaustively at a risk level")
        lazy = solve_lazy(study, catalog, cache=args.cache, solver=args.solver, objectives=args.objectives,
                          task=args.task, coverage=args.coverage, workers=args.workers,
                          progress=common.progress(args), cross_check=args.cross_check)
        result = lazy.result
    else:
        result = solve(study, catalog, cache=args.cache, solver=args.solver, objectives=args.objectives,
                       cross_check=args.cross_check, task=args.task, coverage=args.coverage,
                       progress=common.progress(args), risk=args.risk)
    fronts = result.all_fronts
    if args.out is not None:
        words = unique_slugs(fronts)
        targets = {label: args.out if len(fronts) == 1 else args.out / words[label] for label in fronts}
        common.guard(args, study, files=[t / n for t in targets.values() for n in ("front.csv", "front.json")])
        for label, front in fronts.items():
            target = targets[label]
            front.write(target, catalog)
            log.info("wrote %s and front.json", target / "front.csv")
    if args.json:
        print(json.dumps((lazy or result).to_json(catalog), indent=2))
        return 0
    if lazy is not None:
        print(f"lazy: {lazy.simulated_runs:,} of the population's {lazy.population_runs:,} runs simulated")
    for label, front in fronts.items():
        print(f"# {label}: {len(front.points)} nondominated designs ({args.solver}, {result.solve_s[label]:.2f} s)\n"
              f"{front.to_frame().to_string(index=False)}")
        if label in result.cross_check:
            diffs = result.cross_check[label]
            other = result.cross_checked_by[label]
            print(f"cross-check {args.solver} vs {other}: " + ("identical" if not diffs else "\n  ".join(diffs)))
        if label in result.risk:
            print(risk_lines(result.risk[label], front))
    return 0
