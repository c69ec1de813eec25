"""The fronts of a study: one per task and comparison, single-design queries, and the report's
analyses around them (coverage sensitivity, the planners' coverage stops, the dual query's
reachable coverage, the heterogeneity comparison). Values only: the report layer formats them.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field

import pandas as pd

from simulation.progress import progress_bar
from simulation.store import ResultStore
from simulation.tabulation import TabulationSummary

from milpdesign.decisions import solve_memo
from milpdesign.decisions.dual_query import reachable_coverage
from milpdesign.decisions.robust import assess, robust_analysis, tables_at_risk
from milpdesign.model.catalog import Catalog
from milpdesign.model.errors import InputError, NoDesignError
from milpdesign.model.front import Front, FrontPoint, point_json
from milpdesign.model.objectives import BUDGETS, OBJECTIVES, check_objective_names, check_objectives
from milpdesign.model.problem import DesignProblem, explain_infeasibility
from milpdesign.model.study import Study
from milpdesign.solvers import cross_check_solver
from milpdesign.tables.design_table import build_design_table, study_runs
from milpdesign.tables.risk_table import study_specs
from milpdesign.tables.store_access import cache_path, open_store, select_tasks, with_coverage

log = logging.getLogger(__name__)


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
    query_s: float = 0.0  # wall seconds of the main solver over every front (sum of solve_s)
    # coverage threshold -> CoverageRequery for the first task, re-queried from the store
    sensitivity: dict = field(default_factory=dict)
    # planner -> {map: coverage its runs stop at} for planners that stop at a target (MRTA)
    coverage_stops: dict = field(default_factory=dict)
    reachable: object = None  # report.dual_figure.ReachableCoverage of the first task (coverage tasks)
    heterogeneity: object = None  # heterogeneity.HeterogeneityComparison when the study has non-paper planners
    solver: str = "milp"
    objectives: tuple = OBJECTIVES
    # front label -> wall seconds of the main solver; a remembered front (decisions.solve_memo) keeps its solve's
    solve_s: dict = field(default_factory=dict)
    risk: dict = field(default_factory=dict)  # front label -> robust.RiskAssessment (fronts solved at a risk level)
    robust: object = None  # robust.RobustAnalysis of the first task when the study samples missions
    cross_checked_by: dict = field(default_factory=dict)  # front label -> the cross-check's solver
    side_costs: object = None  # side_costs.SideCosts of the first task when the study has [constraints]

    @property
    def all_fronts(self) -> dict:
        """Task fronts then comparison fronts, by label."""
        return {**self.fronts, **self.comparisons}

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
                cross_check=False, task=None, coverage=None, progress=False, risk=None) -> StudyResult:
    """Every front of the study: one per task and, when the first task is among them, one per comparison.

    ``risk`` (or a task's own ``risk``) solves on the study's sampled missions (decisions.robust);
    ``StudyResult.risk`` then rates each front design over them.
    ``cross_check`` solves each again with an independent solver (solvers.cross_check_solver: the
    antichain solver, or the MILP when ``solver`` is antichain, or the enumeration under side
    constraints the antichain solver does not take); ``StudyResult.cross_check`` lists the
    differences point by point (empty: identical), ``cross_checked_by`` the solver used.
    """
    objectives = check_objectives(objectives)
    tables, at_risk = tables_at_risk(study, catalog, cache_dir=cache_dir, task=task, coverage=coverage, risk=risk)
    jobs = [(name, table, study.constraints) for name, table in tables.items()]
    comparisons_posed = select_tasks(study, task)[0] is study.tasks[0]
    if comparisons_posed:
        jobs += [(c.name, next(iter(tables.values())), c.constraints) for c in study.comparisons]
    result = StudyResult(study, tables, {}, {}, {}, solver=solver, objectives=objectives)
    folder = cache_path(cache_dir)
    desc = "solving fronts" + (" + cross-check" if cross_check else "")
    for i, (label, table, constraints) in enumerate(progress_bar(jobs, desc=desc, unit="front", disable=not progress)):
        problem = DesignProblem(table, catalog, constraints)
        digest = solve_memo.problem_digest(problem)  # fronts and verdicts are remembered while it is unchanged
        front, result.solve_s[label] = solve_memo.solve(folder, problem, solver, objectives, digest)
        log.debug("%s: %d nondominated designs (%s, %.2f s)", label, len(front.points), solver, result.solve_s[label])
        if cross_check:
            other = cross_check_solver(problem, solver)
            result.cross_checked_by[label] = other
            result.cross_check[label] = solve_memo.cross_check(folder, problem, front, solver, other, objectives,
                                                               digest)
        (result.fronts if i < len(tables) else result.comparisons)[label] = front
        level = at_risk.get(label if i < len(tables) else next(iter(tables)))
        if level is not None:
            result.risk[label] = assess(front, level, catalog.robot_types)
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
                coverage=None, risk=None) -> dict[str, Design]:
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
    tables, _ = tables_at_risk(study, catalog, cache_dir=cache_dir, task=task, coverage=coverage, risk=risk)
    for name, table in tables.items():
        problem = DesignProblem(table, catalog, study.constraints.with_budgets(**budgets))
        point = DesignMILP(problem).minimize(minimize)
        if point is None:
            raise NoDesignError(f"{name}: {explain_infeasibility(problem)}")
        designs[name] = Design(study.name, name, minimize, dict(budgets), point)
    return designs


def solve_fronts(study: Study, catalog: Catalog, *, cache_dir=None, simulation: TabulationSummary,
                 progress=True) -> StudyResult:
    """Design tables, MILP fronts for every task and comparison, each cross-checked by the antichain
    solver, plus the report's extras: population figures, coverage sensitivity and the planners'
    coverage stops, the dual query's reachable coverage (first task with a coverage requirement),
    the heterogeneity comparison (studies with planners beyond the paper's) and the robustness
    analysis (studies with sampled missions)."""
    result = solve_study(study, catalog, cache_dir=cache_dir, solver="milp", cross_check=True, progress=progress)
    first = study.tasks[0]
    runs = study_runs(study, catalog)
    specs = study_specs(study, catalog)
    for _, planner, map_name, spec in runs:
        if spec.coverage_target is not None:
            result.coverage_stops.setdefault(planner, {})[map_name] = spec.coverage_target
    with open_store(cache_dir) as store:
        cpu_s = store.cpu_seconds(spec.key for spec in specs)
        result.sensitivity = coverage_sensitivity(study, catalog, store, result.tables[first.name],
                                                  result.fronts[first.name])
        if any(r.coverage is not None for r in first.requirements):
            result.reachable = reachable_coverage(study, catalog, store, task=first)
    result.heterogeneity = heterogeneity_comparison(study, catalog, result.tables[first.name])
    if study.uncertainty.scenarios:
        result.robust = robust_analysis(study, catalog, result.fronts[first.name], cache_dir=cache_dir)
    if study.constraints.side:
        from milpdesign.decisions.side_costs import side_costs

        result.side_costs = side_costs(result.tables[first.name], catalog, study.constraints,
                                       folder=cache_path(cache_dir))
    result.population = {"runs": len(specs), "cpu_s": cpu_s, "wall_s": simulation.wall_s,
                         "simulated_now": simulation.done, "failed": simulation.failed}
    return result


def heterogeneity_comparison(study: Study, catalog: Catalog, first_table: pd.DataFrame):
    """``heterogeneity.compare`` of the paper's planners against the study's others on the first
    task's design table (the table ``study_comparison`` would build); None when the study has only
    the paper's planners."""
    from simulation.planners import PAPER_PLANNERS

    from milpdesign.decisions.heterogeneity import compare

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


def coverage_sensitivity(study: Study, catalog: Catalog, store: ResultStore, task_table: pd.DataFrame,
                         task_front: Front | None = None) -> dict:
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
    for coverage in COVERAGE_SENSITIVITY:
        reuse = own == {coverage}
        table = task_table if reuse else build_design_table(study, with_coverage(task, coverage), catalog, store)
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
