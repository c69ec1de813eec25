"""The Python API: load a study, simulate it into the results store, solve its fronts, query one design.

Re-exported by ``milpdesign`` (``import milpdesign as md; md.solve("cs1")``) and used by the
command line, so a script and ``milpdesign solve`` compute the same values. Every function takes
a study as a :class:`~milpdesign.model.study.Study` or as what :func:`load_study` accepts, and
``catalog=None`` (the paper's catalogs) and ``cache=None`` (the results store: ``$MILPDESIGN_CACHE``
or ``./.cache/milpdesign``, see :func:`milpdesign.tables.store_access.cache_path`).

>>> import milpdesign as md
>>> study = md.load_study("cs1")
>>> study.name, len(study.fleets(md.load_catalog()))
('cs1', 342)
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias

if TYPE_CHECKING:  # the types the signatures name; the modules are imported where the functions run, so
    # that importing the API (as the command line does to build its parser) loads no pandas or numpy
    import pandas as pd

    from simulation.tabulation import TabulationSummary

    from milpdesign.decisions.dual_query import DualAnswer
    from milpdesign.decisions.lazy_front import LazyStudyResult
    from milpdesign.decisions.study_fronts import Design, StudyResult
    from milpdesign.model.catalog import Catalog
    from milpdesign.model.fleet import Fleet
    from milpdesign.model.front import FrontPoint
    from milpdesign.model.side_constraints import SideConstraints
    from milpdesign.model.study import Study
    from milpdesign.report.mission_files import MissionFiles

    FilePath: TypeAlias = str | Path
    StudyLike: TypeAlias = Study | FilePath  # a Study, a bundled study's name or a study file
    CatalogLike: TypeAlias = Catalog | FilePath | None  # a Catalog, a catalog folder, or None: the paper's


def load_study(name_or_path: StudyLike, data: FilePath | None = None) -> Study:
    """A validated study: a bundled name (``cs1``..``cs4``) or a TOML path. ``data`` is a folder
    to look names up in instead of the bundled studies (``<data>/<name>.toml``)."""
    from milpdesign.model.study import Study, load_study as _read_study

    if isinstance(name_or_path, Study):
        return name_or_path
    path = Path(name_or_path)
    if data is not None and not path.suffix and not path.exists():
        return _read_study(Path(data) / f"{name_or_path}.toml")
    return _read_study(name_or_path)


def load_catalog(data: FilePath | None = None) -> Catalog:
    """The module catalogs of folder ``data`` (battery.csv, actuation.csv, sensing.csv); default the paper's."""
    from milpdesign.model.catalog import DEFAULT_CATALOG_DIR, load_catalog as _read_catalog
    return _read_catalog(DEFAULT_CATALOG_DIR if data is None else data)


def _catalog(catalog: CatalogLike) -> Catalog:
    from milpdesign.model.catalog import Catalog
    return catalog if isinstance(catalog, Catalog) else load_catalog(catalog)


def simulate(study: StudyLike, catalog: CatalogLike = None, cache: FilePath | None = None, workers: int | None = None,
             scheduler: str | None = None, progress: bool = True, retry_failed: bool = False) -> TabulationSummary:
    """Simulate every run the study needs that the store lacks; returns the
    :class:`~simulation.tabulation.TabulationSummary`. ``scheduler``: a Dask scheduler address
    (needs the ``[dask]`` extra); ``workers``: local processes (default: as many as pay for
    starting, at most all cores)."""
    from milpdesign.tables.store_access import simulate_study
    return simulate_study(load_study(study), _catalog(catalog), cache_dir=cache, workers=workers,
                          scheduler=scheduler, retry_failed=retry_failed, progress=progress)


def design_tables(study: StudyLike, catalog: CatalogLike = None, cache: FilePath | None = None, task: str | None = None,
                  coverage: float | None = None) -> dict[str, pd.DataFrame]:
    """Design table per task (pandas DataFrames) from the store; ``coverage`` overrides every threshold."""
    from milpdesign.tables.store_access import study_tables
    return study_tables(load_study(study), _catalog(catalog), cache_dir=cache, task=task, coverage=coverage)


def solve(study: StudyLike, catalog: CatalogLike = None, cache: FilePath | None = None, solver: str = "milp",
          objectives: tuple[str, ...] | list[str] | None = None, coverage: float | None = None, task: str | None = None,
          cross_check: bool = False, progress: bool = False, risk: float | None = None,
          constraints: dict[str, Any] | SideConstraints | None = None, lazy: bool = False
          ) -> StudyResult | LazyStudyResult:
    """The study's fronts from the store (no simulation): a :class:`~milpdesign.decisions.study_fronts.StudyResult`
    whose ``.fronts`` maps task name -> Front and ``.comparisons`` comparison name -> Front.

    ``solver``: milp, pyomo (the structured model; ``pyomo:cbc`` etc. for another Pyomo solver),
    antichain or enumerate (same fronts); ``objectives``: 2 or 3 of cost_usd, energy_wh, time_s
    (default all three); ``constraints``: side constraints replacing the study's ``[constraints]``
    (a dict with the study file's keys, e.g. ``{"same_battery_technology": True}``, or a
    :class:`~milpdesign.model.side_constraints.SideConstraints`). Raises MissingResultsError when
    the store lacks runs (call :func:`simulate` first) and NoDesignError when no design meets a task.
    ``risk=0.9``: fronts that meet each task in at least 90 % of the study's sampled missions
    (``[uncertainty]``), each design rated in ``.risk``; without it a task's own ``risk`` applies.
    ``lazy=True``: :func:`solve_lazy` (simulates what its bounds leave open; no risk level or
    constraints).
    """
    from milpdesign.decisions.study_fronts import solve_study
    if lazy:
        if risk is not None or constraints is not None:
            from milpdesign.model.errors import InputError
            raise InputError("lazy", "a lazy solve takes no risk level or side constraints; solve exhaustively")
        return solve_lazy(study, catalog, cache, solver, objectives, coverage, task, progress=progress,
                              cross_check=cross_check)
    from milpdesign.model.objectives import OBJECTIVES
    catalog = _catalog(catalog)
    return solve_study(with_constraints(load_study(study), constraints, catalog), catalog, cache_dir=cache,
                       solver=solver, objectives=OBJECTIVES if objectives is None else objectives,
                       cross_check=cross_check, task=task, coverage=coverage, progress=progress, risk=risk)


def with_constraints(study: StudyLike, constraints: dict[str, Any] | SideConstraints | None, catalog: Catalog) -> Study:
    """``study`` with its side constraints replaced by ``constraints`` (None: unchanged), checked
    against ``catalog``; comparisons take them too."""
    if constraints is None:
        return load_study(study)
    from dataclasses import replace

    from milpdesign.model.side_constraints import side_constraints_from
    study, side = load_study(study), side_constraints_from(constraints)
    side.check(catalog)
    return replace(study, constraints=replace(study.constraints, side=side), comparisons=tuple(
        replace(c, constraints=replace(c.constraints, side=side)) for c in study.comparisons))


def write_model(study: StudyLike, path: FilePath, catalog: CatalogLike = None, cache: FilePath | None = None,
                task: str | None = None, coverage: float | None = None,
                constraints: dict[str, Any] | SideConstraints | None = None) -> list[Path]:
    """Write the structured (Pyomo) model of each task's front to ``path`` (.lp or .mps; with several
    tasks, one file per task named ``<stem>_<task>``); returns the files written."""
    from milpdesign.model.problem import DesignProblem
    from milpdesign.report import slug
    from milpdesign.solvers.pyomo_model import write_model as write
    from milpdesign.tables.store_access import study_tables
    catalog = _catalog(catalog)
    study = with_constraints(study, constraints, catalog)
    path = Path(path)
    found = study_tables(study, catalog, cache_dir=cache, task=task, coverage=coverage)
    out = []
    for name, table in found.items():
        target = path if len(found) == 1 else path.with_name(f"{path.stem}_{slug(name)}{path.suffix}")
        out.append(write(DesignProblem(table, catalog, study.constraints), target))
    return out


def query(study: StudyLike, minimize: str = "cost_usd", *, max_cost_usd: float | None = None,
          max_energy_wh: float | None = None, max_time_s: float | None = None, task: str | None = None,
          catalog: CatalogLike = None, cache: FilePath | None = None, coverage: float | None = None,
          risk: float | None = None) -> Design:
    """The least-``minimize`` design of one task (default: the first) within the budgets, by one
    MILP solve: a :class:`~milpdesign.decisions.study_fronts.Design`. NoDesignError (with the reason) when
    none exists."""
    from milpdesign.decisions.study_fronts import query_study
    from milpdesign.model.objectives import BUDGETS
    study = load_study(study)
    given = {"max_cost_usd": max_cost_usd, "max_energy_wh": max_energy_wh, "max_time_s": max_time_s}
    budgets = {b: given[b] for b in BUDGETS.values() if given[b] is not None}
    designs = query_study(study, _catalog(catalog), minimize=minimize, budgets=budgets, cache_dir=cache,
                          task=1 if task is None else task, coverage=coverage, risk=risk)
    return next(iter(designs.values()))


def maximize(study: StudyLike, measure: str = "coverage", *, max_cost_usd: float | None = None,
             max_time_s: float | None = None, max_energy_wh: float | None = None, task: str | None = None,
             catalog: CatalogLike = None, cache: FilePath | None = None) -> DualAnswer:
    """The dual query on one task (default: the first): the design reaching the most ``measure``
    (coverage or targets) within the cost and time budgets (and optionally energy), read from the
    store: a :class:`~milpdesign.decisions.dual_query.DualAnswer`. NoBudgetDesign when none fits."""
    from milpdesign.decisions.dual_query import maximize_study
    budgets = {"max_cost_usd": max_cost_usd, "max_time_s": max_time_s, "max_energy_wh": max_energy_wh}
    return maximize_study(load_study(study), _catalog(catalog), measure=measure, cache_dir=cache, task=task,
                          budgets={k: v for k, v in budgets.items() if v is not None})


def mission(study: StudyLike, planner: str | None = None, fleet: Fleet | str | None = None, *, out: FilePath,
            point: FrontPoint | None = None, map: str | None = None, altitude_m: float = 40.0,
            max_waypoints: int = 500, tolerance_m: float = 0.5, catalog: CatalogLike = None,
            force: bool = False) -> MissionFiles:
    """Write the missions of one design into folder ``out``: per aerial robot a QGroundControl
    ``.plan`` and a ``QGC WPL 110`` waypoint file, and for the fleet ``mission.geojson`` and
    ``waypoints.csv`` (:mod:`milpdesign.report.mission_files`); returns the
    :class:`~milpdesign.report.mission_files.MissionFiles` (``.mission``: the values, ``.paths``).

    The design is ``planner`` + ``fleet`` (a Fleet or its label) or a front point (``point=front.knee()``),
    flown on ``map`` (default: the first task map), which must be georeferenced (an area in
    longitude/latitude). Each robot's executed path is thinned to at most ``max_waypoints``
    waypoints, starting from ``tolerance_m`` (:mod:`milpdesign.decisions.mission`); a fleet outside
    the study's design space is refused unless ``force``. Needs no results store: the run is
    re-planned and re-executed (about a second)."""
    from milpdesign.decisions.mission import plan_mission
    from milpdesign.model.errors import InputError
    from milpdesign.model.fleet import Fleet
    from milpdesign.report.mission_files import write_mission
    study, catalog = load_study(study), _catalog(catalog)
    if point is not None:
        planner, fleet = point.planner, point.fleet
    if planner is None or fleet is None:
        raise InputError(study.path, "a mission needs a design: planner and fleet, or point=")
    if not isinstance(fleet, Fleet):
        try:
            fleet = Fleet.parse(fleet)
        except ValueError as exc:
            raise InputError(study.path, str(exc), field="fleet") from None
    return write_mission(plan_mission(study, catalog, planner, fleet, map, altitude_m=altitude_m,
                                      max_waypoints=max_waypoints, tolerance_m=tolerance_m, force=force), out)


def explore(study: StudyLike, catalog: CatalogLike = None, cache: FilePath | None = None, *, task: str | None = None,
            coverage: float | None = None, out: FilePath = "explore.html", plotly_js: FilePath | None = None) -> Path:
    """Solve the study's fronts from the results store (no simulation) and write its explorer page
    to ``out`` (``plotly_js``: a shared plotly.min.js to reference instead of inlining it); returns
    the page's path. The main front is ``task`` (default the first), its layers the comparisons
    and the other tasks."""
    from milpdesign.decisions.study_fronts import explorer_fronts
    from milpdesign.report.explore import write_study_page
    study, catalog = load_study(study), _catalog(catalog)
    fronts = explorer_fronts(study, catalog, cache_dir=cache, task=task, coverage=coverage)
    return write_study_page(study, catalog, fronts, out, plotly_js=plotly_js)


def plot_planners(study: StudyLike, out: FilePath, fleet: Fleet | None = None, catalog: CatalogLike = None,
                  force: bool = False) -> Path:
    """Every planner's waypoints and regions for ``fleet`` (default: the study's example fleet)
    on the example map, planned now; writes the PNG ``out`` and returns its path. A fleet outside
    the study's design space is refused unless ``force``."""
    from milpdesign.decisions.examples import example_runs, plan_examples
    from milpdesign.report.examples import plot_planner_comparison
    study, catalog = load_study(study), _catalog(catalog)
    example = example_runs(study, catalog, study.planners[0], fleet, force=force)
    return plot_planner_comparison(example, plan_examples(example), Path(out))


def plot_trajectory(study: StudyLike, planner: str, out: FilePath, fleet: Fleet | None = None,
                    catalog: CatalogLike = None, force: bool = False) -> Path:
    """``planner``'s plan for ``fleet`` (default: the study's example fleet) executed on the
    example map, with the fleet's coverage over time; writes the PNG ``out`` and returns its path.
    A fleet outside the study's design space is refused unless ``force``."""
    from milpdesign.decisions.examples import example_runs, plan_examples
    from milpdesign.report.examples import plot_example_trajectory
    study, catalog = load_study(study), _catalog(catalog)
    example = example_runs(study, catalog, planner, fleet, planners=[planner], force=force)
    return plot_example_trajectory(example, plan_examples(example), Path(out))


__all__ = [
    "design_tables",
    "explore",
    "load_catalog",
    "load_study",
    "maximize",
    "mission",
    "plot_planners",
    "plot_trajectory",
    "query",
    "simulate",
    "solve",
    "solve_lazy",
    "write_model",
]


# --- the command line's door: milpdesign.cli reaches the project only through this module -------
# (an import-linter contract in pyproject.toml). Each name below is imported on first use, so that
# building the parser loads no solver, table or report module.
_CLI_NAMES = {name: module for module, names in {
    "milpdesign.api.jobs": "ALL_STUDIES report_studies run_study",
    "milpdesign.decisions.dual_query": "NoBudgetDesign",
    "milpdesign.decisions.phase": "Axis describe phase",
    "milpdesign.decisions.trajectory": "run_trajectories write_trajectory_csv",
    "milpdesign.model.bundled": "study_names",
    "milpdesign.model.catalog": "DEFAULT_CATALOG_DIR",
    "milpdesign.model.errors": "InputError MissingResultsError NoDesignError",
    "milpdesign.model.fleet": "Fleet",
    "milpdesign.model.front": "Front",
    "milpdesign.model.objectives": "BUDGETS OBJECTIVES UNITS",
    "milpdesign.model.outputs": "check_outputs",
    "milpdesign.model.resources": "InfeasibleRobot design_robot",
    "milpdesign.model.text": "csv_safe_frame unique_slugs",
    "milpdesign.decisions.analysis": "example_fleet",
    "milpdesign.report.phase_report": "write_phase_diagram",
    "milpdesign.report.robust": "risk_lines",
    "milpdesign.report.study_report": "PLOTLY_JS",
    "milpdesign.report.tables": "catalog_tables",
    "milpdesign.tables.store_access": "cache_path select_task select_tasks",
    "simulation.errors": "SetupError",
    "simulation.optional": "MissingBackendError",
    "simulation.planners": "PLANNER_MODULES",
    "simulation.store": "check_store default_store_path salvage",
}.items() for name in names.split()}


def __getattr__(name: str):
    if name not in _CLI_NAMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = globals()[name] = getattr(importlib.import_module(_CLI_NAMES[name]), name)
    return value


def read_study(path_or_name: FilePath, *, geojson_dir: FilePath | None = None) -> Study:
    """The study file's parser behind :func:`load_study`, with ``geojson_dir``: a folder the study's
    GeoJSON files may lie in besides the study file's own (the CLI's ``--geojson-dir``)."""
    from milpdesign.model.study import load_study as _read_study
    return _read_study(path_or_name, geojson_dir=geojson_dir)


# --- the lazy exact solve: simulate only what the lower bounds cannot rule out --------------------

def solve_lazy(study: StudyLike, catalog: CatalogLike = None, cache: FilePath | None = None, solver: str = "milp",
               objectives: tuple[str, ...] | list[str] | None = None, coverage: float | None = None,
               task: str | None = None, workers: int | None = None, scheduler: str | None = None,
               progress: bool = False, run_bound: bool = True, cross_check: bool = False) -> LazyStudyResult:
    """The study's fronts, equal point for point to :func:`solve`'s after :func:`simulate`, simulating
    only the (planner, fleet) rows whose lower bounds (:mod:`milpdesign.tables.bounds`) a simulated
    design does not already beat (:mod:`milpdesign.decisions.lazy_front`): a
    :class:`~milpdesign.decisions.lazy_front.LazyStudyResult` (``.result``: the StudyResult with
    partial design tables; ``.population_runs``, ``.simulated_runs``; per front what each bound
    ruled out). Simulates into the store (``workers``, ``scheduler`` as in :func:`simulate`).
    ``run_bound=False`` uses the physics bound alone (no planning outside the simulation);
    ``cross_check`` solves each partial table again with the independent solver (as :func:`solve`).
    InputError for studies with side constraints or risk levels (solve those exhaustively)."""
    from milpdesign.decisions.lazy_front import solve_study_lazy
    from milpdesign.model.objectives import OBJECTIVES
    return solve_study_lazy(load_study(study), _catalog(catalog), cache_dir=cache, solver=solver,
                            objectives=OBJECTIVES if objectives is None else objectives, task=task, coverage=coverage,
                            workers=workers, scheduler=scheduler, progress=progress, run_bound=run_bound,
                            cross_check=cross_check)

