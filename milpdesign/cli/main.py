"""The ``milpdesign`` command line: a thin layer that parses arguments, calls the API
(:mod:`milpdesign.api`) and formats the values it returns.

Every subcommand has ``--help``. Bad input prints one line ``error: <file>, row N, field 'x': ...``
and exits with status 2; a task no design can meet exits with status 1. Results go to stdout;
progress bars and diagnostics go to stderr (``-q`` silences them, ``-v`` adds debug lines) through
:mod:`logging`. A new subcommand is one ``cmd_<name>(args) -> int`` function plus one parser block
in :func:`build_parser` (start it with ``_command``, which adds the shared ``-q``/``-v``).
"""
from __future__ import annotations

import argparse
import atexit
import json
import logging
import os
import shlex
import sys
from pathlib import Path

from simulation.errors import SetupError
from simulation.optional import MissingBackendError

from milpdesign.cli import args as cli_args
from milpdesign.model.errors import InputError, MissingResultsError, NoDesignError

log = logging.getLogger("milpdesign")


def _objectives(text: str) -> tuple[str, ...]:
    from milpdesign.model.objectives import OBJECTIVES
    names = tuple(n.strip() for n in text.split(","))
    if len(set(names)) != len(names) or not 2 <= len(names) <= 3 or any(n not in OBJECTIVES for n in names):
        raise argparse.ArgumentTypeError(f"need 2 or 3 distinct names from {','.join(OBJECTIVES)}, got {text!r}")
    return names


def _fleet(text: str):
    """A fleet option: the label format ``1 aerial_m V1 + 2 ground V2`` (``Fleet.parse``)."""
    from milpdesign.model.fleet import Fleet
    try:
        return Fleet.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _add_fleet(p):
    p.add_argument("--fleet", type=_fleet, default=None, metavar="LABEL",
                   help="e.g. '1 aerial_m V2 + 1 ground V2' (default: the study's fleet mixing the most robot "
                        "types with the fewest robots)")


def _catalog_fleet(args, study, catalog):
    """``--fleet`` (or the study's example fleet), every module checked against ``catalog``."""
    from milpdesign.decisions.analysis import example_fleet
    fleet = args.fleet or example_fleet(study, catalog)
    for t, v, _ in fleet.groups:
        if t not in catalog.robot_types or v not in catalog.variants(t):
            raise InputError("--fleet", f"{fleet.label!r}: the catalog {catalog.source} has no actuation module "
                             f"{t} {v}")
    return fleet


def _study_help(default: str = "") -> str:
    """The study argument's help: every bundled study by name, or a file."""
    from milpdesign.model.bundled import STUDY_DIR
    names = ", ".join(sorted(p.stem for p in STUDY_DIR.glob("*.toml")))
    return f"a bundled study ({names}) or a study TOML file" + (f" ({default})" if default else "")


def _add_json(p, what: str):
    p.add_argument("--json", action="store_true", help=f"print {what} as one JSON document on stdout")


def _add_data(p):
    p.add_argument("--data", type=cli_args.input_dir, default=None, metavar="DIR",
                   help="catalog folder with battery.csv, actuation.csv, sensing.csv (default: the paper's)")


def _add_cache(p):
    p.add_argument("--cache", type=cli_args.cache_dir, default=None, metavar="DIR",
                   help="results store folder (default: $MILPDESIGN_CACHE, else ./.cache/milpdesign)")


def _add_risk(p):
    p.add_argument("--risk", type=cli_args.fraction, default=None, metavar="Q",
                   help="meet each task in at least this fraction of the study's sampled missions "
                        "([uncertainty]; default: a task's own risk, else the nominal run)")


def _add_query(p):
    """A study, which of its tasks, and a coverage override: what store queries take."""
    p.add_argument("study", help=_study_help())
    p.add_argument("--task", default=None, help="task name or 1-based index (default: every task)")
    p.add_argument("--coverage", type=cli_args.fraction, default=None,
                   help="override every coverage threshold (e.g. 0.90) and re-query the store")
    _add_cache(p)
    _add_data(p)
    _add_force(p)


def _add_objective_and_budgets(p):
    """--minimize and one --max-<objective> option per budget (objectives.BUDGETS)."""
    from milpdesign.model.objectives import BUDGETS, OBJECTIVES, UNITS
    p.add_argument("--minimize", choices=OBJECTIVES, default="cost_usd",
                   help="the objective to minimise (default: cost_usd)")
    for objective, name in BUDGETS.items():
        p.add_argument("--" + name.replace("_", "-"), type=cli_args.finite_non_negative, default=None,
                       metavar=UNITS[objective], help=f"budget: {objective} at most this ({UNITS[objective]})")


def _add_sim(p):
    p.add_argument("--workers", type=cli_args.workers, default=None, help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", type=cli_args.scheduler, default=None, metavar="ADDRESS",
                   help="send runs to an existing Dask distributed scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--retry-failed", action="store_true", help="re-run runs recorded as failed")
    _add_force(p)


def _catalog(args):
    from milpdesign.api import load_catalog
    return load_catalog(args.data)


def _progress(args) -> bool:
    return not args.quiet


def _add_force(p):
    """The options of every command that reads a study file: --force (size limits) and --geojson-dir."""
    p.add_argument("--force", action="store_true",
                   help="go on with a study beyond the size limits (runs, robots per fleet, raster cells, geometry)")
    p.add_argument("--geojson-dir", type=cli_args.input_dir, default=None, metavar="DIR",
                   help="a folder the study's geojson files may lie in (default: only the study file's folder)")


def _study(args, name=None):
    """The study checked against the catalog and, unless --force, the size limits."""
    from milpdesign.model.study import load_study
    study = load_study(name or args.study, geojson_dir=getattr(args, "geojson_dir", None))
    study.check_size(_catalog(args), force=args.force)
    return study


def _guard(args, study, files=(), trees=(), option="--out") -> None:
    """Refuse outputs that would replace an input of this command (milpdesign.model.outputs)."""
    from simulation.store import default_store_path

    from milpdesign.model.catalog import DEFAULT_CATALOG_DIR
    from milpdesign.model.outputs import check_outputs
    from milpdesign.tables.store_access import cache_path
    store = default_store_path(cache_path(getattr(args, "cache", None)))
    catalog = Path(getattr(args, "data", None) or DEFAULT_CATALOG_DIR)
    inputs = [(Path(study.path), "the study file"), *((Path(g), "the GeoJSON file") for g in study.sources),
              *((catalog / n, "the catalog file") for n in ("battery.csv", "actuation.csv", "sensing.csv")),
              *((store.with_name(store.name + s), "the results store") for s in ("", "-wal", "-shm"))]
    check_outputs(inputs, files=[f for f in files if f is not None], trees=trees, option=option)


def cmd_catalog(args) -> int:
    from milpdesign.report.tables import catalog_tables
    print(catalog_tables(_catalog(args)))
    return 0


def cmd_robot(args) -> int:
    from milpdesign.model.resources import InfeasibleRobot, design_robot
    catalog = _catalog(args)
    catalog.actuation_module(args.type, args.variant)  # InputError naming what the catalog has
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
    from milpdesign.api import simulate
    summary = simulate(_study(args), _catalog(args), cache=args.cache, workers=args.workers, scheduler=args.scheduler,
                       retry_failed=args.retry_failed, progress=_progress(args))
    print(json.dumps(summary.to_json(), indent=2) if args.json else summary.report())
    return 0 if summary.failed == 0 else 1


def cmd_table(args) -> int:
    from milpdesign.api import design_tables
    from milpdesign.model.text import csv_safe_frame, unique_slugs
    from milpdesign.tables.store_access import select_tasks
    study = _study(args)
    names = [t.name for t in select_tasks(study, args.task)]
    words = unique_slugs(names)
    outs = {name: args.out if len(names) == 1 else args.out.with_name(f"{args.out.stem}_{words[name]}.csv")
            for name in names} if args.out else {}
    _guard(args, study, files=outs.values())
    found = design_tables(study, _catalog(args), cache=args.cache, task=args.task, coverage=args.coverage)
    if args.json:  # pandas writes NaN as null: strict JSON
        print(json.dumps({"study": study.name, "tables": {name: json.loads(table.to_json(orient="records"))
                                                          for name, table in found.items()}}, indent=2))
        return 0
    for name, table in found.items():
        if args.out:
            out = outs[name]
            csv_safe_frame(table).to_csv(out, index=False)
            print(f"{name}: {len(table)} rows, {int(table['feasible'].sum())} feasible -> {out}")
        else:
            print(f"# {name}\n{table.to_string(index=False)}")
    return 0


def cmd_solve(args) -> int:
    from milpdesign.api import solve
    from milpdesign.model.text import unique_slugs
    from milpdesign.report.robust import risk_lines
    catalog = _catalog(args)
    study = _study(args)
    if args.write_model is not None:
        from milpdesign.api import write_model
        for path in write_model(study, args.write_model, catalog, cache=args.cache, task=args.task,
                                coverage=args.coverage):
            log.info("wrote the structured model to %s", path)
    result = solve(study, catalog, cache=args.cache, solver=args.solver, objectives=args.objectives,
                   cross_check=args.cross_check, task=args.task, coverage=args.coverage, progress=_progress(args),
                   risk=args.risk)
    fronts = result.all_fronts
    if args.out is not None:
        words = unique_slugs(fronts)
        targets = {label: args.out if len(fronts) == 1 else args.out / words[label] for label in fronts}
        _guard(args, study, files=[t / n for t in targets.values() for n in ("front.csv", "front.json")])
        for label, front in fronts.items():
            target = targets[label]
            front.write(target, catalog)
            log.info("wrote %s and front.json", target / "front.csv")
    if args.json:
        print(json.dumps(result.to_json(catalog), indent=2))
        return 0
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


def cmd_query(args) -> int:
    from milpdesign.api import query
    from milpdesign.model.front import Front
    from milpdesign.model.objectives import BUDGETS, OBJECTIVES
    study, catalog = _study(args), _catalog(args)
    budgets = {b: getattr(args, b) for b in BUDGETS.values() if getattr(args, b) is not None}
    if args.maximize:
        return _query_maximize(args, study, catalog, budgets)
    tasks = [args.task] if args.task is not None else [t.name for t in study.tasks]
    designs = [query(study, args.minimize, task=t, catalog=catalog, cache=args.cache, coverage=args.coverage,
                     risk=args.risk, **budgets) for t in tasks]
    if args.json:
        print(json.dumps({"study": study.name, "designs": [d.to_json(catalog) for d in designs]}, indent=2))
        return 0
    for d in designs:
        print(f"# {d.task}: least {d.minimize} with " + (", ".join(f"{k} <= {v:g}" for k, v in budgets.items())
                                                         or "no budget") +
              f"\n{Front(OBJECTIVES, [d.point]).to_frame().to_string(index=False)}")
    return 0


def _run_summary(outcome) -> str:
    sim, result = outcome.simulation, outcome.result
    main = result.fronts[result.study.tasks[0].name]
    agree = "agree" if not any(result.cross_check.values()) else "DISAGREE (see report)"
    return "\n".join([
        sim.report(),
        f"{result.study.title}: report {outcome.report}",
        f"  front: {len(main.points)} nondominated designs" + "".join(
            f"; {k}: {len(f.points)}" for k, f in result.all_fronts.items() if f is not main),
        f"  population: {outcome.extras.population.cpu_s:,.0f} CPU-s stored for {outcome.extras.population.runs} runs "
        f"({sim.wall_s:,.0f} s wall now)",
        f"  query: {result.query_s:.1f} s (MILP sweeps); MILP and "
        f"{' and '.join(sorted(set(result.cross_checked_by.values()) or {'antichain'}))} fronts {agree}",
        f"  total wall: {outcome.wall_s:,.0f} s"])


def _query_maximize(args, study, catalog, budgets) -> int:
    """The dual query (``query --maximize``): most coverage / targets within the budgets."""
    from milpdesign.api import maximize
    from milpdesign.decisions.dual_query import NoBudgetDesign
    try:
        answer = maximize(study, args.maximize, catalog=catalog, cache=args.cache, task=args.task, **budgets)
    except NoBudgetDesign as exc:
        print(f"no design meets the budgets: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(answer.to_json(catalog), indent=2) if args.json else answer)
    return 0


def cmd_run(args) -> int:
    from milpdesign.api.jobs import run_study
    study = _study(args)
    _guard_reports(args, study)
    outcome = run_study(study, _catalog(args), cache_dir=args.cache, workers=args.workers,
                        scheduler=args.scheduler, retry_failed=args.retry_failed, reports_dir=args.reports,
                        progress=_progress(args))
    if args.json:
        print(json.dumps({"report": str(outcome.report), "wall_s": outcome.wall_s,
                          "simulation": outcome.simulation.to_json(), **outcome.result.to_json(_catalog(args))},
                         indent=2))
        return 0
    print(_run_summary(outcome))
    return 0


def cmd_report(args) -> int:
    from milpdesign.api.jobs import ALL_STUDIES, report_studies
    for name in ALL_STUDIES if args.study == "all" else (args.study,):
        _guard_reports(args, _study(args, name))
    outcomes, index = report_studies(args.study, _catalog(args), cache_dir=args.cache, reports_dir=args.reports,
                                     workers=args.workers, progress=_progress(args))
    print("\n\n".join([_run_summary(o) for o in outcomes] + ([f"index: {index}"] if index else [])))
    return 0


def _guard_reports(args, study) -> None:
    from milpdesign.report.study_report import PLOTLY_JS
    _guard(args, study, files=[args.reports / PLOTLY_JS, args.reports / "index.md"],
           trees=[args.reports / study.name], option="--reports")


def cmd_plot_trajectory(args) -> int:
    from milpdesign.api import plot_trajectory
    study, catalog = _study(args), _catalog(args)
    _guard(args, study, files=[args.out])
    out = plot_trajectory(study, args.planner, args.out, _catalog_fleet(args, study, catalog), catalog)
    print(f"wrote {out}")
    return 0


def cmd_plot_plan(args) -> int:
    from milpdesign.api import plot_planners
    study, catalog = _study(args), _catalog(args)
    _guard(args, study, files=[args.out])
    out = plot_planners(study, args.out, _catalog_fleet(args, study, catalog), catalog)
    print(f"wrote {out}")
    return 0


def _add_verbosity(p, default):
    """-q / -v on the main parser and on every subcommand (``default`` SUPPRESS there, so an option
    given before the subcommand is not reset by the subcommand's default)."""
    group = p.add_mutually_exclusive_group()
    group.add_argument("-q", "--quiet", action="store_true", default=default,
                       help="no progress bars and no diagnostics on stderr")
    group.add_argument("-v", "--verbose", action="store_true", default=default, help="debug diagnostics on stderr")


def _command(sub, name: str, help: str) -> argparse.ArgumentParser:
    """A subcommand's parser with the shared options."""
    p = sub.add_parser(name, help=help, description=help)
    _add_verbosity(p, argparse.SUPPRESS)
    return p


def cmd_store(args) -> int:
    from simulation.store import check_store, default_store_path, salvage

    from milpdesign.tables.store_access import cache_path
    cache = cache_path(args.cache)
    path = default_store_path(cache)
    if args.action == "check":
        print(check_store(path))
        return 0
    out = args.out if args.out is not None else cache.with_name(cache.name + "-salvaged")
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise InputError(out, "--out must be a new or empty folder")
    if not path.exists():
        raise InputError(path, "no results store to salvage")
    copied, lost = salvage(path, default_store_path(out))
    print(f"salvaged {copied} runs into {out} ({lost} unreadable records lost); `milpdesign simulate STUDY "
          f"--cache {out}` re-runs only what is missing")
    return 0 if lost == 0 else 1


def cmd_explore(args) -> int:
    from milpdesign.api import explore
    study = _study(args)
    _guard(args, study, files=[args.out, args.plotly_js])
    out = explore(study, _catalog(args), cache=args.cache, task=args.task,
                  coverage=args.coverage, out=args.out, plotly_js=args.plotly_js)
    print(f"wrote {out}")
    return 0


def cmd_trajectory(args) -> int:
    from milpdesign.decisions.trajectory import run_trajectories, write_trajectory_csv
    study, catalog = _study(args), _catalog(args)
    _guard(args, study, files=[args.csv], option="--csv")
    run = run_trajectories(study, catalog, args.planner, _catalog_fleet(args, study, catalog), args.map)
    out = write_trajectory_csv(run, args.csv)
    print(f"wrote {out}: {sum(len(t.t_s) for t in run.trajectories)} samples of {len(run.trajectories)} robots "
          f"(run {run.spec.key[:12]})")
    return 0


def cmd_mission(args) -> int:
    from milpdesign.api import mission
    study, catalog = _study(args), _catalog(args)
    fleet = _catalog_fleet(args, study, catalog)
    robots = [f"robot{i}_{t}.{ext}" for i, (t, _) in enumerate(fleet.robots()) for ext in ("plan", "waypoints")]
    _guard(args, study, files=[args.out / n for n in ("mission.geojson", "waypoints.csv", *robots)])
    written = mission(study, args.planner, fleet, out=args.out, map=args.map,
                      altitude_m=args.altitude_m, max_waypoints=args.max_waypoints, tolerance_m=args.tolerance_m,
                      catalog=catalog)
    for robot in written.mission.robots:
        print(f"robot {robot.index} {robot.robot_type} {robot.variant}: {len(robot.keep)} waypoints, within "
              f"{robot.max_deviation_m:.2f} m of the executed path ({len(robot.executed_xy)} samples)")
    print(f"wrote {len(written.paths)} files to {args.out} (run {written.mission.run_key[:12]})")
    return 0


def cmd_phase(args) -> int:
    from milpdesign.decisions.phase import Axis, describe, phase
    from milpdesign.model.objectives import BUDGETS
    from milpdesign.report.phase_report import write_phase_diagram
    from milpdesign.tables.store_access import select_task
    study = _study(args)
    _guard(args, study, files=[args.out / n for n in ("phase.csv", "phase.png", "README.md")])
    budgets = {b: getattr(args, b) for b in BUDGETS.values() if getattr(args, b) is not None}
    diagram = phase(study, _catalog(args), axes=[Axis.parse(v) for v in args.vary],
                    task=select_task(study, args.task), minimize=args.minimize, budgets=budgets,
                    classify=args.classify, cache_dir=args.cache, workers=args.workers, scheduler=args.scheduler,
                    progress=_progress(args))
    paths = write_phase_diagram(diagram, args.out)
    if args.json:
        print(json.dumps({"study": diagram.study, "summary": describe(diagram),
                          "files": {k: str(v) for k, v in paths.items()},
                          "cells": json.loads(diagram.to_frame().to_json(orient="records"))}, indent=2))
        return 0
    print(describe(diagram))
    print(f"wrote {paths['csv']}, {paths['figure']} and {paths['summary']}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = cli_args.OneLineParser(prog="milpdesign", description=(
        "Exact Pareto fronts of cost, energy and mission time for heterogeneous robot fleets: robots, "
        "modules, batteries and planner chosen together."))
    parser.add_argument("--version", action=_Version)
    _add_verbosity(parser, False)
    sub = parser.add_subparsers(dest="command", required=True)

    p = _command(sub, "catalog", "print the battery, actuation and sensing catalogs")
    _add_data(p)
    p.set_defaults(func=cmd_catalog)

    p = _command(sub, "robot", "least-cost battery for one robot carrying a given energy")
    p.add_argument("type", help="a robot type of the catalog, e.g. aerial_m")
    p.add_argument("variant", help="actuation variant, e.g. V1")
    p.add_argument("--energy-wh", type=cli_args.finite_non_negative, required=True,
                   help="energy the robot must carry (Wh)")
    _add_json(p, "the battery, cost and mass")
    _add_data(p)
    p.set_defaults(func=cmd_robot)

    p = _command(sub, "simulate", "tabulate every planner x fleet x map of a study into the results store")
    p.add_argument("study", help=_study_help())
    _add_json(p, "the tabulation summary")
    _add_sim(p)
    _add_cache(p)
    _add_data(p)
    p.set_defaults(func=cmd_simulate)

    p = _command(sub, "table", "design table(s) of a study from the results store (no new simulation)")
    _add_query(p)
    p.add_argument("--out", type=cli_args.output_file, default=None, metavar="FILE.csv",
                   help="write CSV instead of printing")
    _add_json(p, "the design table(s)")
    p.set_defaults(func=cmd_table)

    p = _command(sub, "solve", "Pareto front(s) of a study from its design tables")
    _add_query(p)
    p.add_argument("--solver", type=cli_args.solver_name, default="milp",
                   help="milp (default: the exact model for the constraints), pyomo (the structured model; "
                        "pyomo:cbc etc. for another Pyomo solver), antichain or enumerate")
    p.add_argument("--objectives", type=_objectives, default="cost_usd,energy_wh,time_s",
                   help="comma-separated subset of cost_usd,energy_wh,time_s (default: all three)")
    p.add_argument("--cross-check", action="store_true",
                   help="also solve with an independent solver (antichain, or enumerate under side constraints "
                        "it does not take) and report any difference point by point")
    p.add_argument("--write-model", type=cli_args.model_file, default=None, metavar="FILE.lp|FILE.mps",
                   help="also write the structured (Pyomo) model for other tools")
    p.add_argument("--out", type=cli_args.output_dir, default=None, metavar="DIR",
                   help="write front.csv / front.json here")
    _add_json(p, "every front")
    _add_risk(p)
    p.set_defaults(func=cmd_solve)

    p = _command(sub, "query", "one design: least cost, energy or time under budgets (MILP)")
    _add_query(p)
    _add_objective_and_budgets(p)
    _add_json(p, "the design(s)")
    _add_risk(p)
    p.add_argument("--maximize", choices=("coverage", "targets"), default=None,
                   help="the dual query: most coverage (or targets detected) within --max-cost-usd and "
                        "--max-time-s (and --max-energy-wh), read from the stored runs")
    p.set_defaults(func=cmd_query)

    p = _command(sub, "run", "the main job: simulate, tabulate, solve, cross-check and write the report")
    p.add_argument("study", nargs="?", default="cs1", help=_study_help("default: cs1"))
    p.add_argument("--reports", type=cli_args.output_dir, default="reports", metavar="DIR", help="reports folder")
    _add_json(p, "the fronts, the simulation summary and the report's path")
    _add_sim(p)
    _add_cache(p)
    _add_data(p)
    p.set_defaults(func=cmd_run)

    p = _command(sub, "report", "regenerate reports (runs what is missing from the store)")
    p.add_argument("study", help="'all' (every bundled study and the phase diagrams) or " + _study_help())
    p.add_argument("--reports", type=cli_args.output_dir, default="reports", metavar="DIR", help="reports folder")
    p.add_argument("--workers", type=cli_args.workers, default=None, help="local worker processes (default: all cores)")
    _add_cache(p)
    _add_data(p)
    _add_force(p)
    p.set_defaults(func=cmd_report)

    p = _command(sub, "explore", "interactive offline HTML page of a study's fronts (hover, filters, layers)")
    _add_query(p)
    p.add_argument("--out", type=cli_args.output_file, default="explore.html", metavar="FILE.html",
                   help="the page (default: ./explore.html)")
    p.add_argument("--plotly-js", type=cli_args.output_file, default=None, metavar="FILE.js",
                   help="write plotly.js here once and reference it (default: inline it in the page)")
    p.set_defaults(func=cmd_explore)

    p = _command(sub, "phase", "phase diagram: the optimal design's class over a grid of task parameters")
    p.add_argument("study", help=_study_help())
    p.add_argument("--vary", action="append", required=True, metavar="PARAM=START:STOP:N",
                   help="parameter grid (1 or 2 of them): area_km2, coverage, targets_required, delta, risk, "
                        "max_time_s, max_cost_usd, max_energy_wh")
    p.add_argument("--task", default=None, help="task name or 1-based index (default: the first)")
    _add_objective_and_budgets(p)
    p.add_argument("--classify", choices=("fleet-mix", "planner", "design"), default="fleet-mix",
                   help="what colours a cell: the optimal design's fleet mix (default), planner or whole design")
    p.add_argument("--out", type=cli_args.output_dir, default="phase", metavar="DIR",
                   help="folder for phase.csv, phase.png and README.md (default: ./phase)")
    _add_json(p, "the cells and the summary")
    _add_sim(p)
    _add_cache(p)
    _add_data(p)
    p.set_defaults(func=cmd_phase)

    p = _command(sub, "store", "check the results store, or salvage its readable runs into a new one")
    p.add_argument("action", choices=("check", "salvage"),
                   help="check: full integrity check and decode of every record (read-only); "
                        "salvage: copy every readable run into a new store (--out)")
    p.add_argument("--out", type=cli_args.output_dir, default=None, metavar="DIR",
                   help="salvage: new store folder (default: the cache folder's name + '-salvaged')")
    _add_cache(p)
    p.set_defaults(func=cmd_store)

    p = _command(sub, "plot-trajectory", "one executed trajectory coloured by speed, and coverage(t)")
    p.add_argument("study", nargs="?", default="cs1", help=_study_help("default: cs1"))
    p.add_argument("--planner", type=cli_args.planner, default="DARP", help="one of the study's planners (default: DARP)")
    p.add_argument("--out", type=cli_args.figure_file, default="trajectory.png", metavar="FILE.png",
                   help="figure file (default: ./trajectory.png)")
    _add_fleet(p)
    _add_data(p)
    _add_force(p)
    p.set_defaults(func=cmd_plot_trajectory)

    p = _command(sub, "plot-plan", "waypoints of the three planners for one heterogeneous fleet")
    p.add_argument("study", nargs="?", default="cs1", help=_study_help("default: cs1"))
    p.add_argument("--out", type=cli_args.figure_file, default="planners.png", metavar="FILE.png",
                   help="figure file (default: ./planners.png)")
    _add_fleet(p)
    _add_data(p)
    _add_force(p)
    p.set_defaults(func=cmd_plot_plan)

    p = _command(sub, "trajectory", "every trajectory sample of one run as CSV")
    p.add_argument("study", help=_study_help())
    p.add_argument("--planner", type=cli_args.planner, required=True, help="one of the study's planners")
    _add_fleet(p)
    p.add_argument("--map", default=None, help="map name (default: the first task map)")
    p.add_argument("--csv", type=cli_args.output_file, required=True, metavar="FILE", help="output CSV")
    _add_data(p)
    _add_force(p)
    p.set_defaults(func=cmd_trajectory)

    p = _command(sub, "mission", "one design's missions: QGroundControl .plan, QGC WPL 110, GeoJSON, CSV")
    p.add_argument("study", help="a study whose map is georeferenced (an area in longitude/latitude)")
    p.add_argument("--planner", type=cli_args.planner, required=True, help="one of the study's planners")
    _add_fleet(p)
    p.add_argument("--map", default=None, help="map name (default: the first task map)")
    p.add_argument("--out", type=cli_args.output_dir, required=True, metavar="DIR", help="folder for the files")
    p.add_argument("--altitude-m", type=cli_args.positive, default=40.0, help="flight altitude above home (aerial)")
    p.add_argument("--max-waypoints", type=cli_args.waypoint_budget, default=500,
                   help="waypoint budget per robot (default 500)")
    p.add_argument("--tolerance-m", type=cli_args.positive, default=0.5,
                   help="deviation from the executed path the thinning starts from (default 0.5 m)")
    _add_data(p)
    _add_force(p)
    p.set_defaults(func=cmd_mission)
    return parser


class _Version(argparse.Action):
    """``--version``: argparse's version action, with the version read only when asked for (reading
    the installed metadata costs every other command ~30 ms)."""

    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS,
                         help="show program's version number and exit")

    def __call__(self, parser, namespace, values, option_string=None):
        from milpdesign import __version__

        print(f"{parser.prog} {__version__}")
        parser.exit()


def _simulate_hint(args) -> str:
    """The simulate command for the user's own study, catalog and store."""
    words = ["milpdesign", "simulate", str(args.study)]
    for option in ("data", "cache"):
        if getattr(args, option, None) is not None:
            words += [f"--{option}", str(getattr(args, option))]
    return shlex.join(words)


def _configure_logging(args) -> None:
    level = logging.WARNING if args.quiet else logging.DEBUG if args.verbose else logging.INFO
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s" if args.verbose else "%(message)s"))
    log.handlers[:] = [handler]
    log.setLevel(level)
    log.propagate = False


def console() -> None:
    """The ``milpdesign`` console script: :func:`main`, then a fast exit. The exit handlers run and
    the streams are flushed as on a normal exit; only the interpreter's teardown of every module
    and object is skipped (about 0.1 s after a warm ``run``; the OS frees the memory anyway)."""
    try:
        code = main()
    except SystemExit as exc:  # argparse's --help, --version and usage errors
        code = exc.code if isinstance(exc.code, int) else 0 if exc.code is None else 1
        if not isinstance(exc.code, int | None):
            print(exc.code, file=sys.stderr)
    atexit._run_exitfuncs()
    try:
        sys.stdout.flush()
    except BrokenPipeError:  # the reader left while the last output was buffered
        code = 141
    sys.stderr.flush()
    os._exit(code)


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    _configure_logging(args)
    try:
        return args.func(args)
    except MissingResultsError as exc:
        print(f"error: {exc}; run `{_simulate_hint(args)}` first", file=sys.stderr)
        return 2
    except (InputError, MissingBackendError, SetupError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except NoDesignError as exc:
        print(f"no design meets the task: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted: finished runs are in the store; re-run the same command to resume", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `milpdesign ... | head`: the reader left; say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141

