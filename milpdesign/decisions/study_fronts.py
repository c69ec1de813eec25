"""The fronts of a study (:class:`StudyResult`: one per task and comparison), single-design
queries, and the report's extras around them (:class:`ReportExtras`: population, coverage
sensitivity, the planners' coverage stops, the dual query's reachable coverage, the heterogeneity
comparison, robustness, side-constraint costs). Values only: the report layer formats them.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import pandas as pd

from simulation.progress import progress_bar
from simulation.store import ResultStore
from simulation.tabulation import TabulationSummary

from milpdesign.decisions import solve_memo
from milpdesign.decisions.dual_query import ReachableCoverage, reachable_coverage
from milpdesign.decisions.robust import (
    FaultAnalysis,
    RiskAssessment,
    RobustAnalysis,
    assess,
    fault_analysis,
    robust_analysis,
    tables_at_risk,
)
from milpdesign.model.catalog import Catalog
from milpdesign.model.errors import InputError, NoDesignError
from milpdesign.model.front import Front, FrontPoint, point_json
from milpdesign.model.objectives import BUDGETS, OBJECTIVES, check_objective_names, check_objectives
from milpdesign.model.problem import DesignProblem, explain_infeasibility
from milpdesign.model.study import Study
from milpdesign.solvers import cross_check_solver
from milpdesign.tables.design_table import build_design_table
from milpdesign.tables.fault_table import fault_specs, mission_specs
from milpdesign.tables.store_access import select_tasks, store_for, with_coverage
from milpdesign.tables.study_runs import StudyRuns

if TYPE_CHECKING:  # imported where they are computed, only for studies that need them
    from milpdesign.decisions.heterogeneity import HeterogeneityComparison
    from milpdesign.decisions.side_costs import SideCosts

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class StudyResult:
    """The fronts of a study and what they were computed from, as plain values.

    ``fronts``: task name -> Front; ``comparisons``: comparison name -> Front (posed on the first
    task); ``tables``: task name -> design table. ``solve_s``: front label -> wall seconds of the
    main solver (a remembered front, decisions.solve_memo, keeps its solve's); ``cross_check``:
    front label -> differences against the cross-check solver named in ``cross_checked_by``
    (empty: identical; both empty when no cross-check was asked); ``risk``: front label ->
    RiskAssessment for fronts solved at a risk level.
    """

    study: Study
    tables: dict[str, pd.DataFrame]
    fronts: dict[str, Front]
    comparisons: dict[str, Front]
    solver: str = "milp"
    objectives: tuple[str, ...] = OBJECTIVES
    solve_s: dict[str, float] = field(default_factory=dict)
    cross_check: dict[str, list] = field(default_factory=dict)
    cross_checked_by: dict[str, str] = field(default_factory=dict)
    risk: dict[str, RiskAssessment] = field(default_factory=dict)

    @property
    def all_fronts(self) -> dict[str, Front]:
        """Task fronts then comparison fronts, by label."""
        return {**self.fronts, **self.comparisons}

    @property
    def query_s(self) -> float:
        """Wall seconds of the main solver over every front (the sum of ``solve_s``)."""
        return sum(self.solve_s.values())

    def to_json(self, catalog: Catalog | None = None) -> dict:
        """A JSON-ready dict: every front (``Front.to_json``) with its solve time and cross-check."""
        def entry(label, front):
            out = {**front.to_json(catalog), "solve_s": self.solve_s.get(label),
                   "cross_check": self.cross_check.get(label)}
            if label in self.risk:
                out["risk"] = self.risk[label].to_json()
            return out
        return {"study": self.study.name, "title": self.study.title, "solver": self.solver,
                "objectives": list(self.objectives),
                "fronts": {k: entry(k, f) for k, f in self.fronts.items()},
                "comparisons": {k: entry(k, f) for k, f in self.comparisons.items()}}


def solve_study(study: Study, catalog: Catalog, *, cache_dir=None, solver="milp", objectives=OBJECTIVES,
                cross_check=False, task=None, coverage=None, progress=False, risk=None,
                runs: StudyRuns | None = None, store: ResultStore | None = None) -> StudyResult:
    """Every front of the study: one per task and, when the first task is among them, one per comparison.

    ``risk`` (or a task's own ``risk``) solves on the study's sampled missions (decisions.robust);
    ``StudyResult.risk`` then rates each front design over them.
    ``cross_check`` solves each again with an independent solver (solvers.cross_check_solver: the
    antichain solver, or the MILP when ``solver`` is antichain, or the enumeration under side
    constraints the antichain solver does not take); ``StudyResult.cross_check`` lists the
    differences point by point (empty: identical), ``cross_checked_by`` the solver used.
    A job passes its ``runs`` and open ``store``; without them they are built and opened here.
    """
    objectives = check_objectives(objectives)
    with store_for(store, cache_dir) as store:
        tables, at_risk = tables_at_risk(study, catalog, task=task, coverage=coverage, risk=risk, runs=runs,
                                         store=store)
        folder = store.path.parent
    jobs = [(name, table, study.constraints) for name, table in tables.items()]
    comparisons_posed = select_tasks(study, task)[0] is study.tasks[0]
    if comparisons_posed:
        jobs += [(c.name, next(iter(tables.values())), c.constraints) for c in study.comparisons]
    fronts, comparisons, solve_s, checks, checked_by, rated = {}, {}, {}, {}, {}, {}
    desc = "solving fronts" + (" + cross-check" if cross_check else "")
    for i, (label, table, constraints) in enumerate(progress_bar(jobs, desc=desc, unit="front", disable=not progress)):
        problem = DesignProblem(table, catalog, constraints)
        digest = solve_memo.problem_digest(problem)  # fronts and verdicts are remembered while it is unchanged
        front, solve_s[label] = solve_memo.solve(folder, problem, solver, objectives, digest)
        log.debug("%s: %d nondominated designs (%s, %.2f s)", label, len(front.points), solver, solve_s[label])
        if cross_check:
            other = cross_check_solver(problem, solver)
            checked_by[label] = other
            checks[label] = solve_memo.cross_check(folder, problem, front, solver, other, objectives, digest)
        (fronts if i < len(tables) else comparisons)[label] = front
        level = at_risk.get(label if i < len(tables) else next(iter(tables)))
        if level is not None:
            rated[label] = assess(front, level, catalog.robot_types)
    return StudyResult(study, tables, fronts, comparisons, solver, objectives, solve_s, checks, checked_by, rated)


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
                coverage=None, risk=None, runs: StudyRuns | None = None, store: ResultStore | None = None
                ) -> dict[str, Design]:
    """Single MILP queries per task, e.g. the cheapest design with time_s <= 300.

    ``budgets`` maps budget names (``max_time_s``, ...) to bounds. Raises NoDesignError (with
    the reason) when no design meets a task within the budgets. ``risk``: as in :func:`solve_study`.
    """
    from milpdesign.solvers.milp_model import DesignMILP

    check_objective_names([minimize])
    unknown = sorted(set(budgets) - set(BUDGETS.values()))
    if unknown:
        raise InputError("budgets", f"unknown budget {unknown[0]!r}; expected one of {', '.join(BUDGETS.values())}")
    designs = {}
    with store_for(store, cache_dir) as store:
        tables, _ = tables_at_risk(study, catalog, task=task, coverage=coverage, risk=risk, runs=runs, store=store)
    for name, table in tables.items():
        problem = DesignProblem(table, catalog, study.constraints.with_budgets(**budgets))
        point = DesignMILP(problem).minimize(minimize)
        if point is None:
            raise NoDesignError(f"{name}: {explain_infeasibility(problem)}")
        designs[name] = Design(study.name, name, minimize, dict(budgets), point)
    return designs


COVERAGE_SENSITIVITY = (0.90, 0.95, 0.98)


@dataclass(frozen=True)
class CoverageRequery:
    """The first task's design table re-queried at another coverage threshold."""

    feasible_rows: int
    front: Front | None  # None when no design meets the threshold
    rows_by_planner: dict  # planner -> rows of the table
    feasible_by_planner: dict  # planner -> feasible rows


@dataclass(frozen=True)
class Population:
    """The simulation a study's fronts rest on: its runs, their stored CPU time, what this job simulated."""

    runs: int
    cpu_s: float  # stored CPU seconds of every run (simulated now or before)
    wall_s: float  # wall seconds of this job's simulation
    simulated_now: int
    failed: int


@dataclass(frozen=True)
class ReportExtras:
    """What a study report says beyond the fronts, as values (each None or empty when it does not apply).

    ``sensitivity``: coverage threshold -> CoverageRequery of the first task; ``coverage_stops``:
    planner -> {map: coverage its runs stop at} for planners that stop at a target (MRTA);
    ``reachable``: the dual query's reachable coverage of the first task (coverage tasks);
    ``heterogeneity``: the comparison of the paper's planners with the study's others;
    ``robust``: the robustness analysis (studies with sampled missions); ``side_costs``: what the
    side constraints cost (studies with [constraints]); ``faults``: the fault-tolerance analysis
    (studies with a task that tolerates failures).
    """

    population: Population
    sensitivity: dict[float, CoverageRequery]
    coverage_stops: dict[str, dict[str, float]]
    reachable: ReachableCoverage | None
    heterogeneity: HeterogeneityComparison | None
    robust: RobustAnalysis | None
    side_costs: SideCosts | None
    faults: FaultAnalysis | None = None


def report_extras(result: StudyResult, runs: StudyRuns, store: ResultStore, simulation: TabulationSummary
                  ) -> ReportExtras:
    """The report's extras of a solved study, from the job's runs and store: population figures,
    coverage sensitivity and the planners' coverage stops, the dual query's reachable coverage
    (first task with a coverage requirement), the heterogeneity comparison (studies with planners
    beyond the paper's), the robustness analysis (studies with sampled missions) and the side
    constraints' costs."""
    study, catalog = result.study, runs.catalog
    first = study.tasks[0]
    stops: dict[str, dict[str, float]] = {}
    for _, planner, map_name, spec in runs.nominal:
        if spec.coverage_target is not None:
            stops.setdefault(planner, {})[map_name] = spec.coverage_target
    specs = mission_specs(runs) + fault_specs(study, catalog, store, runs)
    cpu_s = store.cpu_seconds(spec.key for spec in specs)
    sensitivity = coverage_sensitivity(study, catalog, store, result.tables[first.name], result.fronts[first.name],
                                       runs=runs)
    reachable = (reachable_coverage(study, catalog, store, task=first, runs=runs)
                 if any(r.coverage is not None for r in first.requirements) else None)
    robust = (robust_analysis(study, catalog, result.fronts[first.name], runs=runs, store=store)
              if study.uncertainty.scenarios else None)
    costs = None
    if study.constraints.side:
        from milpdesign.decisions.side_costs import side_costs

        costs = side_costs(result.tables[first.name], catalog, study.constraints, folder=store.path.parent)
    population = Population(len(specs), cpu_s, simulation.wall_s, simulation.done, simulation.failed)
    return ReportExtras(population, sensitivity, stops, reachable,
                        heterogeneity_comparison(study, catalog, result.tables[first.name]), robust, costs,
                        fault_analysis(study, catalog, result.fronts, runs=runs, store=store))


def heterogeneity_comparison(study: Study, catalog: Catalog, first_table: pd.DataFrame):
    """``heterogeneity.compare`` of the paper's planners against the study's others on the first
    task's design table (the table ``study_comparison`` would build); None when the study has only
    the paper's planners."""
    from simulation.planners import PAPER_PLANNERS

    from milpdesign.decisions.heterogeneity import compare

    new_planners = [p for p in study.planners if p not in PAPER_PLANNERS]
    return compare(first_table, catalog, study.constraints, new_planners) if new_planners else None


def coverage_sensitivity(study: Study, catalog: Catalog, store: ResultStore, task_table: pd.DataFrame,
                         task_front: Front | None = None, *, runs: StudyRuns | None = None
                         ) -> dict[float, CoverageRequery]:
    """The first task's front at other coverage thresholds: a store re-query, no simulation.

    ``task_table`` is the first task's own design table, reused for the threshold it already has,
    and ``task_front`` (when given) its MILP front under the study's constraints, the one
    :func:`solve_study` solved: that problem is not solved twice. Fronts by the MILP sweep (the
    main front is the one cross-checked against the antichain solver). Empty when the task has no
    coverage requirement.
    """
    task = study.tasks[0]
    if not any(r.coverage is not None for r in task.requirements):
        return {}
    out = {}
    own = {r.coverage for r in task.requirements if r.coverage is not None}
    runs = runs or StudyRuns.build(study, catalog)
    for coverage in COVERAGE_SENSITIVITY:
        reuse = own == {coverage}
        table = task_table if reuse else build_design_table(study, with_coverage(task, coverage), catalog, store,
                                                            runs=runs)
        try:
            front = task_front if reuse and task_front is not None else solve_memo.solve(
                store.path.parent, DesignProblem(table, catalog, study.constraints), "milp", OBJECTIVES)[0]
        except NoDesignError:
            front = None
        by_planner = table.groupby("planner", sort=False)["feasible"]
        out[coverage] = CoverageRequery(int(table["feasible"].sum()), front,
                                        {p: int(n) for p, n in by_planner.size().items()},
                                        {p: int(n) for p, n in by_planner.sum().items()})
    return out


@dataclass(frozen=True)
class ExplorerFronts:
    """What the explorer page shows: the main ``task``'s front and its layers (label -> Front)."""

    task: str
    front: Front
    layers: dict[str, Front]


def explorer_fronts(study: Study, catalog: Catalog, *, cache_dir=None, task: str | None = None,
                    coverage: float | None = None) -> ExplorerFronts:
    """The study's fronts for the explorer, from the results store (no simulation).

    The main front is ``task`` (default the first task); the layers are the study's comparisons
    (posed on the first task, so only when it is the main one) and its other tasks. Fronts by the
    MILP sweep. NoDesignError when no design meets the main task.
    """
    from milpdesign.solvers import solve

    main = select_tasks(study, task)[0]
    tasks = [with_coverage(t, coverage) for t in study.tasks]
    main_task = tasks[study.tasks.index(main)]
    runs = StudyRuns.build(study, catalog)
    with store_for(None, cache_dir) as store:
        tables = {t.name: build_design_table(study, t, catalog, store, runs=runs) for t in tasks}

    def front_of(table, constraints) -> Front:
        try:
            return solve(DesignProblem(table, catalog, constraints), "milp")
        except NoDesignError:
            return Front(OBJECTIVES, [])

    front = front_of(tables[main_task.name], study.constraints)
    if not front.points:
        raise NoDesignError(f"{main_task.name}: no design meets the task, nothing to explore")
    layers = {}
    if main is study.tasks[0]:
        layers.update({c.name: front_of(tables[main_task.name], c.constraints) for c in study.comparisons})
    layers.update({f"task: {t.name}": front_of(tables[t.name], study.constraints) for t in tasks if t is not main_task})
    return ExplorerFronts(main_task.name, front, layers)
