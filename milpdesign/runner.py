"""Case-study orchestration: simulate -> design tables -> fronts (MILP, antichain check) -> report.

Each stage returns a plain value; the CLI only formats them.
"""
from __future__ import annotations

import logging
import os
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import pandas as pd
from tqdm.auto import tqdm

from simulation.store import DEFAULT_CACHE_DIR, ResultStore
from simulation.tabulation import TabulationSummary, tabulate

from .catalog import Catalog
from .design_table import build_design_table, study_runs
from .errors import InputError, NoDesignError
from .front import Front, FrontPoint, fronts_equal, point_json
from .objectives import BUDGETS, OBJECTIVES, check_objective_names, check_objectives
from .problem import DesignProblem, explain_infeasibility
from .solvers import SOLVERS, solve  # noqa: F401 (SOLVERS re-exported for the CLI)
from .study import Study, Task, load_study

log = logging.getLogger(__name__)

ALL_STUDIES = ("cs1", "cs1-hetero", "cs2", "cs3", "cs4", "harbour")


def cache_path(cache_dir=None) -> Path:
    """The results store folder: ``cache_dir`` if given, else ``$MILPDESIGN_CACHE``, else
    ``./.cache/milpdesign`` relative to the working folder. The one place the default is resolved
    (CLI and API both come through here)."""
    if cache_dir is not None:
        return Path(cache_dir)
    return Path(os.environ.get("MILPDESIGN_CACHE") or DEFAULT_CACHE_DIR)


def open_store(cache_dir=None) -> ResultStore:
    path = cache_path(cache_dir)
    log.debug("results store %s", path)
    return ResultStore.open(path)


def simulate_study(study: Study, catalog: Catalog, *, cache_dir=None, workers=None, scheduler=None,
                   retry_failed=False, progress=True) -> TabulationSummary:
    """Every planner x fleet x map the study needs, simulated once into the results store."""
    specs = [spec for *_, spec in study_runs(study, catalog)]
    with open_store(cache_dir) as store:
        return tabulate(specs, store, workers=workers, scheduler=scheduler, retry_failed=retry_failed,
                        progress=progress)


def select_task(study: Study, task: str | None) -> Task:
    """The named (or 1-based index) task of ``study``; its first task when ``task`` is None."""
    return _select_tasks(study, task)[0]


def _select_tasks(study: Study, task: str | None) -> list[Task]:
    if task is None:
        return list(study.tasks)
    for i, t in enumerate(study.tasks, start=1):
        if str(task) in (t.name, str(i)):
            return [t]
    raise InputError(study.path, f"unknown task {task!r}; tasks: " + ", ".join(
        f"{i} ({t.name})" for i, t in enumerate(study.tasks, start=1)), field="tasks")


def with_coverage(task: Task, coverage: float | None) -> Task:
    if coverage is None:
        return task
    if not 0 < coverage <= 1:
        raise InputError("--coverage", f"must be in (0, 1], got {coverage}")
    reqs = tuple(replace(r, coverage=coverage) if r.coverage is not None else r for r in task.requirements)
    return Task(f"{task.name} -> coverage {coverage:g}", reqs)


def study_tables(study: Study, catalog: Catalog, *, cache_dir=None, task=None, coverage=None) -> dict[str, pd.DataFrame]:
    """Design table per task, read from the store (no simulation)."""
    with open_store(cache_dir) as store:
        return {t.name: build_design_table(study, t, catalog, store)
                for t in (with_coverage(t, coverage) for t in _select_tasks(study, task))}


@dataclass
class StudyResult:
    """The fronts of a study and what they were computed from, as plain values.

    ``fronts`` maps task name -> Front, ``comparisons`` comparison name -> Front (posed on the
    first task). ``population``, ``sensitivity``, ``coverage_stops``, ``reachable`` and
    ``heterogeneity`` are filled by :func:`solve_fronts` (the report's extras, read from the store)
    and empty otherwise.
    """

    study: Study
    tables: dict  # task name -> design table
    fronts: dict  # task name -> co-design Front
    comparisons: dict  # comparison name -> Front (first task, extra constraints)
    cross_check: dict  # front label -> list of differences against the cross-check solver (when asked)
    population: dict = field(default_factory=dict)  # runs, cpu_s, wall_s, simulated_now, failed
    query_s: float = 0.0  # wall seconds of the main solver over every front
    # coverage threshold -> CoverageRequery for the first task, re-queried from the store
    sensitivity: dict = field(default_factory=dict)
    # planner -> {map: coverage its runs stop at} for planners that stop at a target (MRTA)
    coverage_stops: dict = field(default_factory=dict)
    reachable: object = None  # report.dual_figure.ReachableCoverage of the first task (coverage tasks)
    heterogeneity: object = None  # heterogeneity.HeterogeneityComparison when the study has non-paper planners
    solver: str = "milp"
    objectives: tuple = OBJECTIVES
    solve_s: dict = field(default_factory=dict)  # front label -> wall seconds of the main solver

    @property
    def all_fronts(self) -> dict:
        """Task fronts then comparison fronts, by label."""
        return {**self.fronts, **self.comparisons}

    def to_json(self, catalog: Catalog | None = None) -> dict:
        """A JSON-ready dict: every front (``Front.to_json``) with its solve time and cross-check."""
        def entry(label, front):
            return {**front.to_json(catalog), "solve_s": self.solve_s.get(label),
                    "cross_check": self.cross_check.get(label)}
        return {"study": self.study.name, "title": self.study.title, "solver": self.solver,
                "objectives": list(self.objectives),
                "fronts": {k: entry(k, f) for k, f in self.fronts.items()},
                "comparisons": {k: entry(k, f) for k, f in self.comparisons.items()}}


def solve_study(study: Study, catalog: Catalog, *, cache_dir=None, solver="milp", objectives=OBJECTIVES,
                cross_check=False, task=None, coverage=None, progress=False) -> StudyResult:
    """Every front of the study: one per task and, when the first task is among them, one per comparison.

    ``cross_check`` solves each again with the antichain solver (or the MILP when ``solver`` is
    antichain); ``StudyResult.cross_check`` lists the differences point by point (empty: identical).
    """
    objectives = check_objectives(objectives)
    tables = study_tables(study, catalog, cache_dir=cache_dir, task=task, coverage=coverage)
    jobs = [(name, table, study.constraints) for name, table in tables.items()]
    comparisons_posed = _select_tasks(study, task)[0] is study.tasks[0]
    if comparisons_posed:
        jobs += [(c.name, next(iter(tables.values())), c.constraints) for c in study.comparisons]
    result = StudyResult(study, tables, {}, {}, {}, solver=solver, objectives=objectives)
    for i, (label, table, constraints) in enumerate(tqdm(jobs, desc="solving fronts", unit="front",
                                                         disable=not progress, file=sys.stderr, dynamic_ncols=True)):
        problem = DesignProblem(table, catalog, constraints)
        t0 = time.perf_counter()
        front = solve(problem, solver, objectives)
        result.solve_s[label] = time.perf_counter() - t0
        log.debug("%s: %d nondominated designs (%s, %.2f s)", label, len(front.points), solver, result.solve_s[label])
        if cross_check:
            other = "antichain" if solver != "antichain" else "milp"
            result.cross_check[label] = fronts_equal(front, solve(problem, other, objectives))
        (result.fronts if i < len(tables) else result.comparisons)[label] = front
    result.query_s = sum(result.solve_s.values())
    return result


@dataclass(frozen=True)
class Design:
    """One query answer: the least ``minimize`` design for ``task`` within ``budgets``."""

    study: str
    task: str
    minimize: str
    budgets: dict  # budget name (max_cost_usd, ...) -> bound
    point: FrontPoint

    def to_json(self, catalog: Catalog | None = None) -> dict:
        """A JSON-ready dict; with ``catalog`` the robots carry cost and mass breakdowns."""
        return {"study": self.study, "task": self.task, "minimize": self.minimize, "budgets": dict(self.budgets),
                "design": point_json(self.point, catalog)}


def query_study(study: Study, catalog: Catalog, *, minimize: str, budgets: dict, cache_dir=None, task=None,
                coverage=None) -> dict[str, Design]:
    """Single MILP queries per task, e.g. the cheapest design with time_s <= 300.

    ``budgets`` maps budget names (``max_time_s``, ...) to bounds. Raises NoDesignError (with
    the reason) when no design meets a task within the budgets.
    """
    from .solvers.milp_model import DesignMILP

    check_objective_names([minimize])
    unknown = sorted(set(budgets) - set(BUDGETS.values()))
    if unknown:
        raise InputError("budgets", f"unknown budget {unknown[0]!r}; expected one of {', '.join(BUDGETS.values())}")
    designs = {}
    for name, table in study_tables(study, catalog, cache_dir=cache_dir, task=task, coverage=coverage).items():
        problem = DesignProblem(table, catalog, study.constraints.with_budgets(**budgets))
        point = DesignMILP(problem).minimize(minimize)
        if point is None:
            raise NoDesignError(f"{name}: {explain_infeasibility(problem)}")
        designs[name] = Design(study.name, name, minimize, dict(budgets), point)
    return designs


@dataclass
class RunOutcome:
    """What the main job did: the simulation summary, the fronts and where the report is."""

    simulation: TabulationSummary
    result: StudyResult
    report: Path  # the study's README.md
    wall_s: float


def run_study(study: Study, catalog: Catalog, *, cache_dir=None, workers=None, scheduler=None, retry_failed=False,
              reports_dir: Path | str = "reports", progress=True) -> RunOutcome:
    """The main job: simulate, solve every front (MILP, cross-checked by the antichain solver), write the report."""
    from .report.study_report import write_study_report

    wall0 = time.perf_counter()
    sim = simulate_study(study, catalog, cache_dir=cache_dir, workers=workers, scheduler=scheduler,
                         retry_failed=retry_failed, progress=progress)
    result = solve_fronts(study, catalog, cache_dir=cache_dir, simulation=sim, progress=progress)
    readme = write_study_report(result, catalog, Path(reports_dir) / study.name)
    return RunOutcome(sim, result, Path(readme), time.perf_counter() - wall0)


def solve_fronts(study: Study, catalog: Catalog, *, cache_dir=None, simulation: TabulationSummary,
                 progress=True) -> StudyResult:
    """Design tables, MILP fronts for every task and comparison, each cross-checked by the antichain
    solver, plus the report's extras: population figures, coverage sensitivity and the planners'
    coverage stops, the dual query's reachable coverage (first task with a coverage requirement) and
    the heterogeneity comparison (studies with planners beyond the paper's)."""
    from .report.dual_figure import reachable_coverage

    result = solve_study(study, catalog, cache_dir=cache_dir, solver="milp", cross_check=True, progress=progress)
    first = study.tasks[0]
    runs = study_runs(study, catalog)
    for _, planner, map_name, spec in runs:
        if spec.coverage_target is not None:
            result.coverage_stops.setdefault(planner, {})[map_name] = spec.coverage_target
    with open_store(cache_dir) as store:
        cpu_s = store.cpu_seconds(spec.key for *_, spec in runs)
        result.sensitivity = coverage_sensitivity(study, catalog, store, result.tables[first.name])
        if any(r.coverage is not None for r in first.requirements):
            result.reachable = reachable_coverage(study, catalog, store, task=first)
    result.heterogeneity = heterogeneity_comparison(study, catalog, result.tables[first.name])
    result.population = {"runs": len(runs), "cpu_s": cpu_s, "wall_s": simulation.wall_s,
                         "simulated_now": simulation.done, "failed": simulation.failed}
    return result


def heterogeneity_comparison(study: Study, catalog: Catalog, first_table: pd.DataFrame):
    """``heterogeneity.compare`` of the paper's planners against the study's others on the first
    task's design table (the table ``study_comparison`` would build); None when the study has only
    the paper's planners."""
    from simulation.planners import PAPER_PLANNERS

    from .heterogeneity import compare

    new_planners = [p for p in study.planners if p not in PAPER_PLANNERS]
    return compare(first_table, catalog, study.constraints, new_planners) if new_planners else None


COVERAGE_SENSITIVITY = (0.90, 0.95, 0.98)


@dataclass(frozen=True)
class CoverageRequery:
    """The first task's design table re-queried at another coverage threshold."""

    feasible_rows: int
    front: Front | None  # None when no design meets the threshold
    rows_by_planner: dict  # planner -> rows of the table
    feasible_by_planner: dict  # planner -> feasible rows


def coverage_sensitivity(study: Study, catalog: Catalog, store: ResultStore, task_table: pd.DataFrame) -> dict:
    """The first task's front at other coverage thresholds: a store re-query, no simulation.

    ``task_table`` is the first task's own design table, reused for the threshold it already has.
    Fronts by the MILP sweep (the main front is the one cross-checked against the antichain solver).
    Empty when the task has no coverage requirement.
    """
    task = study.tasks[0]
    if not any(r.coverage is not None for r in task.requirements):
        return {}
    out = {}
    own = {r.coverage for r in task.requirements if r.coverage is not None}
    for coverage in COVERAGE_SENSITIVITY:
        if own == {coverage}:
            table = task_table
        else:
            table = build_design_table(study, with_coverage(task, coverage), catalog, store)
        try:
            front = solve(DesignProblem(table, catalog, study.constraints), "milp")
        except NoDesignError:
            front = None
        by_planner = table.groupby("planner", sort=False)["feasible"]
        out[coverage] = CoverageRequery(int(table["feasible"].sum()), front,
                                        {p: int(n) for p, n in by_planner.size().items()},
                                        {p: int(n) for p, n in by_planner.sum().items()})
    return out


def report_studies(which: str, catalog: Catalog, *, cache_dir=None, reports_dir: Path | str = "reports",
                   workers=None, progress=True) -> tuple[list[RunOutcome], Path | None]:
    """Regenerate the reports of one study or of every bundled study (ALL_STUDIES); with "all" also
    reports/index.md (its path)."""
    names = ALL_STUDIES if which == "all" else (which,)
    outcomes = [run_study(load_study(n), catalog, cache_dir=cache_dir, workers=workers, reports_dir=reports_dir,
                          progress=progress) for n in names]
    index = None
    if which == "all":
        from .report.index import write_index
        from .report.phase_report import write_phase_report
        log.info("phase diagrams: %s", write_phase_report(catalog, reports_dir, cache_dir=cache_dir, workers=workers,
                                                          progress=progress))
        index = Path(write_index(reports_dir))
    return outcomes, index

