"""What the commands share: their common options, and the study, catalog, fleet and outputs each
command loads and checks before any work.

Every project name comes from :mod:`milpdesign.api`, imported inside the functions: building the
parser loads the API only for the option values it needs (objectives, budgets, study names).
"""
from __future__ import annotations

import argparse
from pathlib import Path

from milpdesign.cli import args as cli_args


def command(subparsers, name: str, help: str) -> argparse.ArgumentParser:
    """A subcommand's parser with the shared options (-q / -v)."""
    p = subparsers.add_parser(name, help=help, description=help)
    add_verbosity(p, argparse.SUPPRESS)
    return p


def add_verbosity(p, default) -> None:
    """-q / -v on the main parser and on every subcommand (``default`` SUPPRESS there, so an option
    given before the subcommand is not reset by the subcommand's default)."""
    group = p.add_mutually_exclusive_group()
    group.add_argument("-q", "--quiet", action="store_true", default=default,
                       help="no progress bars and no diagnostics on stderr")
    group.add_argument("-v", "--verbose", action="store_true", default=default, help="debug diagnostics on stderr")


def study_help() -> str:
    """The study argument's help: every bundled study by name, or a file."""
    from milpdesign.api import study_names
    return f"a bundled study ({', '.join(study_names())}) or a study TOML file"


def add_study(p, default: str | None = None) -> None:
    """The study argument, required unless it has a ``default``."""
    if default is None:
        p.add_argument("study", help=study_help())
    else:
        p.add_argument("study", nargs="?", default=default, help=study_help())


def add_json(p, what: str) -> None:
    p.add_argument("--json", action="store_true", help=f"print {what} as one JSON document on stdout")


def add_data(p) -> None:
    p.add_argument("--data", type=cli_args.input_dir, default=None, metavar="DIR",
                   help="catalog folder with battery.csv, actuation.csv, sensing.csv (default: the paper's)")


def add_cache(p) -> None:
    p.add_argument("--cache", type=cli_args.cache_dir, default=None, metavar="DIR",
                   help="results store folder (default: $MILPDESIGN_CACHE, else ./.cache/milpdesign)")


def add_risk(p) -> None:
    p.add_argument("--risk", type=cli_args.fraction, default=None, metavar="Q",
                   help="meet each task in at least this fraction of the study's sampled missions "
                        "([uncertainty]; default: a task's own risk, else the nominal run)")


def add_force(p) -> None:
    """The options of every command that reads a study file: --force (size limits) and --geojson-dir."""
    p.add_argument("--force", action="store_true",
                   help="go on with a study beyond the size limits (runs, robots per fleet, raster cells, geometry) "
                        "and, for trajectory, mission and plot-*, with a fleet outside the study's design space")
    p.add_argument("--geojson-dir", type=cli_args.input_dir, default=None, metavar="DIR",
                   help="a folder the study's geojson files may lie in (default: only the study file's folder)")


def add_query(p) -> None:
    """A study, which of its tasks, and a coverage override: what store queries take."""
    add_study(p)
    p.add_argument("--task", default=None, help="task name or 1-based index (default: every task)")
    p.add_argument("--coverage", type=cli_args.fraction, default=None,
                   help="override every coverage threshold (e.g. 0.90) and re-query the store")
    add_cache(p)
    add_data(p)
    add_force(p)


def add_objective_and_budgets(p) -> None:
    """--minimize and one --max-<objective> option per budget (objectives.BUDGETS)."""
    from milpdesign.api import BUDGETS, OBJECTIVES, UNITS
    p.add_argument("--minimize", choices=OBJECTIVES, default="cost_usd", help="the objective to minimise")
    for objective, name in BUDGETS.items():
        p.add_argument("--" + name.replace("_", "-"), type=cli_args.finite_non_negative, default=None,
                       metavar=UNITS[objective], help=f"budget: {objective} at most this ({UNITS[objective]})")


def add_workers(p) -> None:
    p.add_argument("--workers", type=cli_args.workers, default=None,
                   help="local worker processes (default: as many as pay for starting, at most all cores)")


def add_sim(p) -> None:
    """The options of every command that simulates what the store lacks."""
    add_workers(p)
    p.add_argument("--scheduler", type=cli_args.scheduler, default=None, metavar="ADDRESS",
                   help="send runs to an existing Dask distributed scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--retry-failed", action="store_true", help="re-run runs recorded as failed")
    add_force(p)


def add_fleet(p) -> None:
    p.add_argument("--fleet", type=cli_args.fleet, default=None, metavar="LABEL",
                   help="e.g. '1 aerial_m V2 + 1 ground V2' (default: the study's fleet mixing the most robot "
                        "types with the fewest robots)")


def add_reports(p) -> None:
    p.add_argument("--reports", type=cli_args.output_dir, default="reports", metavar="DIR", help="reports folder")


def progress(args) -> bool:
    return not args.quiet


def load_catalog(args):
    """The catalog of ``--data`` (default: the paper's)."""
    from milpdesign.api import load_catalog
    return load_catalog(args.data)


def load_study(args, name=None):
    """The study (``name``, default the study argument) checked against the catalog and, unless
    --force, the size limits."""
    from milpdesign.api import read_study
    study = read_study(name or args.study, geojson_dir=getattr(args, "geojson_dir", None))
    study.check_size(load_catalog(args), force=args.force)
    return study


def budgets(args) -> dict[str, float]:
    """The --max-<objective> options given: budget name -> value."""
    from milpdesign.api import BUDGETS
    return {b: getattr(args, b) for b in BUDGETS.values() if getattr(args, b) is not None}


def catalog_fleet(args, study, catalog):
    """``--fleet`` (or the study's example fleet), every module checked against ``catalog``: an
    unknown one is an InputError listing the catalog's modules (and the closest to it)."""
    from milpdesign.api import InputError, example_fleet
    fleet = args.fleet or example_fleet(study, catalog)
    modules = [f"{t} {v}" for t in catalog.robot_types for v in catalog.variants(t)]
    for t, v, _ in fleet.groups:
        if f"{t} {v}" not in modules:
            import difflib

            close = difflib.get_close_matches(f"{t} {v}", modules, n=1)
            where = "" if args.data is None else f" {args.data}"
            raise InputError("--fleet", f"{fleet.label!r}: the catalog{where} has no actuation module {t} {v}"
                             + (f" (did you mean {close[0]}?)" if close else "") + f"; valid: {', '.join(modules)}")
    return fleet


def guard(args, study, files=(), trees=(), option="--out") -> None:
    """Refuse outputs that would replace an input of this command (the study, its GeoJSON files, the
    catalog, the results store); ``trees``: folders written as a whole."""
    from milpdesign.api import DEFAULT_CATALOG_DIR, cache_path, check_outputs, default_store_path
    store = default_store_path(cache_path(getattr(args, "cache", None)))
    catalog = Path(getattr(args, "data", None) or DEFAULT_CATALOG_DIR)
    inputs = [(Path(study.path), "the study file"), *((Path(g), "the GeoJSON file") for g in study.sources),
              *((catalog / n, "the catalog file") for n in ("battery.csv", "actuation.csv", "sensing.csv")),
              *((store.with_name(store.name + s), "the results store") for s in ("", "-wal", "-shm"))]
    check_outputs(inputs, files=[f for f in files if f is not None], trees=trees, option=option)
