"""The ``milpdesign`` command line.

Every subcommand has ``--help``. Bad input prints one line ``error: <file>, row N, field 'x': ...``
and exits with status 2; a task no design can meet exits with status 1.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from simulation.errors import SetupError

from .errors import InputError, MissingResultsError, NoDesignError

DEFAULT_CACHE = Path(".cache") / "milpdesign"


def _objectives(text: str) -> tuple[str, ...]:
    from .problem import OBJECTIVES
    names = tuple(n.strip() for n in text.split(","))
    if len(set(names)) != len(names) or not 2 <= len(names) <= 3 or any(n not in OBJECTIVES for n in names):
        raise argparse.ArgumentTypeError(f"need 2 or 3 distinct names from {','.join(OBJECTIVES)}, got {text!r}")
    return names


def _non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def _add_data(p):
    p.add_argument("--data", type=Path, default=None, metavar="DIR",
                   help="catalog folder with battery.csv, actuation.csv, sensing.csv (default: the paper's)")


def _add_cache(p):
    p.add_argument("--cache", type=Path, default=DEFAULT_CACHE, metavar="DIR",
                   help=f"results store folder (default: {DEFAULT_CACHE})")


def _add_query(p):
    """A study, which of its tasks, and a coverage override: what store queries take."""
    p.add_argument("study", help="cs1..cs4 or a study TOML file")
    p.add_argument("--task", default=None, help="task name or 1-based index (default: every task)")
    p.add_argument("--coverage", type=float, default=None,
                   help="override every coverage threshold (e.g. 0.90) and re-query the store")
    _add_cache(p)
    _add_data(p)


def _add_sim(p):
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="send runs to an existing Dask distributed scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--retry-failed", action="store_true", help="re-run runs recorded as failed")


def _catalog(args):
    from .catalog import DEFAULT_CATALOG_DIR, load_catalog
    return load_catalog(args.data or DEFAULT_CATALOG_DIR)


def cmd_catalog(args) -> int:
    from .report.tables import catalog_tables
    print(catalog_tables(_catalog(args)))
    return 0


def cmd_robot(args) -> int:
    from .resources import InfeasibleRobot, design_robot
    catalog = _catalog(args)
    try:
        catalog.actuation_module(args.type, args.variant)
    except KeyError:
        raise InputError(catalog.source, f"no actuation module {args.type} {args.variant}; known: " + ", ".join(
            f"{a.robot_type} {a.variant}" for a in catalog.actuation)) from None
    try:
        r = design_robot(catalog, args.type, args.variant, args.energy_wh)
    except InfeasibleRobot as exc:
        print(str(exc), file=sys.stderr)
        return 1
    result = {"robot_type": r.robot_type, "variant": r.variant, "battery": r.battery,
              "capacity_wh": r.capacity_wh, "cost_usd": r.cost_usd, "mass_kg": r.mass_kg, "m_max_kg": r.m_max_kg}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"{r.robot_type} {r.variant} carrying {r.capacity_wh:g} Wh: battery {r.battery} "
              f"{r.capacity_wh:g} Wh, cost {r.cost_usd:.2f} USD, mass {r.mass_kg:.3f} kg (m_max {r.m_max_kg:g} kg)")
    return 0


def cmd_simulate(args) -> int:
    from .runner import simulate_study
    from .study import load_study
    summary = simulate_study(load_study(args.study), _catalog(args), cache_dir=args.cache, workers=args.workers,
                             scheduler=args.scheduler, retry_failed=args.retry_failed)
    print(summary.report())
    return 0 if summary.failed == 0 else 1


def cmd_table(args) -> int:
    from .runner import study_tables
    from .study import load_study
    study = load_study(args.study)
    tables = study_tables(study, _catalog(args), cache_dir=args.cache, task=args.task, coverage=args.coverage)
    for name, table in tables.items():
        if args.out:
            out = args.out if len(tables) == 1 else args.out.with_name(f"{args.out.stem}_{_slug(name)}.csv")
            table.to_csv(out, index=False)
            print(f"{name}: {len(table)} rows, {int(table['feasible'].sum())} feasible -> {out}")
        else:
            print(f"# {name}\n{table.to_string(index=False)}")
    return 0


def cmd_solve(args) -> int:
    from .runner import solve_study
    from .study import load_study
    study = load_study(args.study)
    outcome = solve_study(study, _catalog(args), cache_dir=args.cache, solver=args.solver, objectives=args.objectives,
                          cross_check=args.cross_check, out_dir=args.out, task=args.task, coverage=args.coverage)
    print(outcome)
    return 0


def cmd_query(args) -> int:
    from .runner import query_study
    from .study import load_study
    from .objectives import BUDGETS
    budgets = {b: getattr(args, b) for b in BUDGETS.values() if getattr(args, b) is not None}
    print(query_study(load_study(args.study), _catalog(args), minimize=args.minimize, budgets=budgets,
                      cache_dir=args.cache, task=args.task, coverage=args.coverage))
    return 0


def cmd_run(args) -> int:
    from .runner import run_study
    from .study import load_study
    summary = run_study(load_study(args.study), _catalog(args), cache_dir=args.cache, workers=args.workers,
                        scheduler=args.scheduler, retry_failed=args.retry_failed, reports_dir=args.reports)
    print(summary)
    return 0


def cmd_report(args) -> int:
    from .runner import report_studies
    print(report_studies(args.study, _catalog(args), cache_dir=args.cache, reports_dir=args.reports,
                         workers=args.workers))
    return 0


def cmd_plot_trajectory(args) -> int:
    from .report.examples import plot_example_trajectory
    from .study import load_study
    out = plot_example_trajectory(load_study(args.study), _catalog(args), args.planner, args.out)
    print(f"wrote {out}")
    return 0


def cmd_plot_plan(args) -> int:
    from .report.examples import plot_planner_comparison
    from .study import load_study
    out = plot_planner_comparison(load_study(args.study), _catalog(args), args.out)
    print(f"wrote {out}")
    return 0


def cmd_store(args) -> int:
    from simulation.store import check_store, default_store_path, salvage
    path = default_store_path(args.cache)
    if args.action == "check":
        print(check_store(path))
        return 0
    out = args.out if args.out is not None else args.cache.with_name(args.cache.name + "-salvaged")
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise InputError(out, "--out must be a new or empty folder")
    if not path.exists():
        raise InputError(path, "no results store to salvage")
    copied, lost = salvage(path, default_store_path(out))
    print(f"salvaged {copied} runs into {out} ({lost} unreadable records lost); `milpdesign simulate STUDY "
          f"--cache {out}` re-runs only what is missing")
    return 0 if lost == 0 else 1


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in text.lower()).strip("_")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="milpdesign", description=(
        "Exact Pareto fronts of cost, energy and mission time for heterogeneous robot fleets: robots, "
        "modules, batteries and planner chosen together."))
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("catalog", help="print the battery, actuation and sensing catalogs")
    _add_data(p)
    p.set_defaults(func=cmd_catalog)

    p = sub.add_parser("robot", help="least-cost battery for one robot carrying a given energy")
    p.add_argument("type", help="robot type: aerial_m, aerial_l or ground")
    p.add_argument("variant", help="actuation variant, e.g. V1")
    p.add_argument("--energy-wh", type=_non_negative, required=True, help="energy the robot must carry (Wh)")
    p.add_argument("--json", action="store_true", help="print JSON")
    _add_data(p)
    p.set_defaults(func=cmd_robot)

    p = sub.add_parser("simulate", help="tabulate every planner x fleet x map of a study into the results store")
    p.add_argument("study", help="cs1..cs4 or a study TOML file")
    _add_sim(p)
    _add_cache(p)
    _add_data(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("table", help="design table(s) of a study from the results store (no new simulation)")
    _add_query(p)
    p.add_argument("--out", type=Path, default=None, metavar="FILE.csv", help="write CSV instead of printing")
    p.set_defaults(func=cmd_table)

    p = sub.add_parser("solve", help="Pareto front(s) of a study from its design tables")
    _add_query(p)
    p.add_argument("--solver", choices=("milp", "antichain", "enumerate"), default="milp")
    p.add_argument("--objectives", type=_objectives, default="cost_usd,energy_wh,time_s",
                   help="comma-separated subset of cost_usd,energy_wh,time_s (default: all three)")
    p.add_argument("--cross-check", action="store_true",
                   help="also solve with the antichain solver and report any difference point by point")
    p.add_argument("--out", type=Path, default=None, metavar="DIR", help="write front.csv / front.json here")
    p.set_defaults(func=cmd_solve)

    p = sub.add_parser("query", help="one design: least cost, energy or time under budgets (MILP)")
    _add_query(p)
    p.add_argument("--minimize", choices=("cost_usd", "energy_wh", "time_s"), default="cost_usd")
    p.add_argument("--max-cost-usd", type=_non_negative, default=None)
    p.add_argument("--max-energy-wh", type=_non_negative, default=None)
    p.add_argument("--max-time-s", type=_non_negative, default=None)
    p.set_defaults(func=cmd_query)

    p = sub.add_parser("run", help="the main job: simulate, tabulate, solve, cross-check and write the report")
    p.add_argument("study", nargs="?", default="cs1", help="cs1..cs4 or a study TOML file (default: cs1)")
    p.add_argument("--reports", type=Path, default=Path("reports"), metavar="DIR", help="reports folder")
    _add_sim(p)
    _add_cache(p)
    _add_data(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("report", help="regenerate reports (runs what is missing from the store)")
    p.add_argument("study", help="'all' or cs1..cs4 or a study TOML file")
    p.add_argument("--reports", type=Path, default=Path("reports"), metavar="DIR", help="reports folder")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores)")
    _add_cache(p)
    _add_data(p)
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("store", help="check the results store, or salvage its readable runs into a new one")
    p.add_argument("action", choices=("check", "salvage"),
                   help="check: full integrity check and decode of every record (read-only); "
                        "salvage: copy every readable run into a new store (--out)")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="salvage: new store folder (default: the --cache folder's name + '-salvaged')")
    _add_cache(p)
    p.set_defaults(func=cmd_store)

    p = sub.add_parser("plot-trajectory", help="one executed trajectory coloured by speed, and coverage(t)")
    p.add_argument("study", nargs="?", default="cs1")
    p.add_argument("--planner", default="DARP")
    p.add_argument("--out", type=Path, default=Path("trajectory.png"))
    _add_data(p)
    p.set_defaults(func=cmd_plot_trajectory)

    p = sub.add_parser("plot-plan", help="waypoints of the three planners for one heterogeneous fleet")
    p.add_argument("study", nargs="?", default="cs1")
    p.add_argument("--out", type=Path, default=Path("planners.png"))
    _add_data(p)
    p.set_defaults(func=cmd_plot_plan)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (InputError, MissingResultsError, SetupError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except NoDesignError as exc:
        print(f"no design meets the task: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted: finished runs are in the store; re-run the same command to resume", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
