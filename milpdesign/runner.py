"""Case-study orchestration: simulate -> design tables -> fronts (MILP, antichain check) -> report.

Each stage returns a plain value; the CLI only formats them.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import pandas as pd
from tqdm.auto import tqdm

from simulation.store import ResultStore
from simulation.tabulation import TabulationSummary, tabulate

from .catalog import Catalog
from .design_table import build_design_table, study_runs
from .errors import InputError, NoDesignError
from .front import Front, fronts_equal
from .problem import OBJECTIVES, DesignProblem, explain_infeasibility
from .report import slug
from .solvers import solve
from .study import Study, Task, load_study

ALL_STUDIES = ("cs1", "cs2", "cs3", "cs4")


def simulate_study(study: Study, catalog: Catalog, *, cache_dir=None, workers=None, scheduler=None,
                   retry_failed=False, progress=True) -> TabulationSummary:
    """Every planner x fleet x map the study needs, simulated once into the results store."""
    specs = [spec for *_, spec in study_runs(study, catalog)]
    with ResultStore.open(cache_dir) as store:
        return tabulate(specs, store, workers=workers, scheduler=scheduler, retry_failed=retry_failed,
                        progress=progress)


def _select_tasks(study: Study, task: str | None) -> list[Task]:
    if task is None:
        return list(study.tasks)
    for i, t in enumerate(study.tasks, start=1):
        if task in (t.name, str(i)):
            return [t]
    raise InputError(study.path, f"unknown task {task!r}; tasks: " + ", ".join(
        f"{i} ({t.name})" for i, t in enumerate(study.tasks, start=1)), field="tasks")


def _with_coverage(task: Task, coverage: float | None) -> Task:
    if coverage is None:
        return task
    if not 0 < coverage <= 1:
        raise InputError("--coverage", f"must be in (0, 1], got {coverage}")
    reqs = tuple(replace(r, coverage=coverage) if r.coverage is not None else r for r in task.requirements)
    return Task(f"{task.name} -> coverage {coverage:g}", reqs)


def study_tables(study: Study, catalog: Catalog, *, cache_dir=None, task=None, coverage=None) -> dict[str, pd.DataFrame]:
    """Design table per task, read from the store (no simulation)."""
    with ResultStore.open(cache_dir) as store:
        return {t.name: build_design_table(study, t, catalog, store)
                for t in (_with_coverage(t, coverage) for t in _select_tasks(study, task))}


def solve_study(study: Study, catalog: Catalog, *, cache_dir=None, solver="milp", objectives=OBJECTIVES,
                cross_check=False, out_dir=None, task=None, coverage=None) -> str:
    """Every front of the study as text: one per task and, on the first task, one per comparison.

    ``cross_check`` solves each again with the antichain solver (or the MILP when ``solver`` is
    antichain) and lists differences point by point; ``out_dir`` writes front.csv / front.json
    (in a sub-folder per front when there are several).
    """
    tables = study_tables(study, catalog, cache_dir=cache_dir, task=task, coverage=coverage)
    jobs = [(name, table, study.constraints) for name, table in tables.items()]
    if _select_tasks(study, task)[0] is study.tasks[0]:  # comparisons are posed on the first task
        jobs += [(c.name, next(iter(tables.values())), c.constraints) for c in study.comparisons]
    lines = []
    for label, table, constraints in jobs:
        problem = DesignProblem(table, catalog, constraints)
        t0 = time.perf_counter()
        front = solve(problem, solver, objectives)
        lines.append(f"# {label}: {len(front.points)} nondominated designs ({solver}, "
                     f"{time.perf_counter() - t0:.2f} s)\n{front.to_frame().to_string(index=False)}")
        if cross_check:
            other = "antichain" if solver != "antichain" else "milp"
            diffs = fronts_equal(front, solve(problem, other, objectives))
            lines.append(f"cross-check {solver} vs {other}: " + ("identical" if not diffs else "\n  ".join(diffs)))
        if out_dir is not None:
            target = Path(out_dir) if len(jobs) == 1 else Path(out_dir) / slug(label)
            front.write(target, catalog)
            lines.append(f"wrote {target / 'front.csv'} and front.json")
    return "\n".join(lines)


def query_study(study: Study, catalog: Catalog, *, minimize: str, budgets: dict, cache_dir=None, task=None,
                coverage=None) -> str:
    """Single MILP queries, e.g. the cheapest design with time_s <= 300, per task.

    Raises NoDesignError (with the reason) when no design meets a task within the budgets.
    """
    from .solvers.milp_model import DesignMILP

    lines = []
    for name, table in study_tables(study, catalog, cache_dir=cache_dir, task=task, coverage=coverage).items():
        problem = DesignProblem(table, catalog, study.constraints.with_budgets(**budgets))
        point = DesignMILP(problem).minimize(minimize)
        if point is None:
            raise NoDesignError(f"{name}: {explain_infeasibility(problem)}")
        lines.append(f"# {name}: least {minimize} with " + (", ".join(f"{k} <= {v:g}" for k, v in budgets.items())
                                                            or "no budget") +
                     f"\n{Front(OBJECTIVES, [point]).to_frame().to_string(index=False)}")
    return "\n".join(lines)


@dataclass
class StudyResult:
    """Everything a report needs, as plain values."""

    study: Study
    tables: dict  # task name -> design table
    fronts: dict  # task name -> co-design Front
    comparisons: dict  # comparison name -> Front (first task, extra constraints)
    cross_check: dict  # front label -> list of MILP vs antichain differences
    population: dict  # runs, cpu_s, wall_s, simulated_now, failed
    query_s: float
    # coverage threshold -> (feasible rows, Front or None) for the first task, re-queried from the store
    sensitivity: dict = field(default_factory=dict)


def run_study(study: Study, catalog: Catalog, *, cache_dir=None, workers=None, scheduler=None, retry_failed=False,
              reports_dir: Path | str = "reports", progress=True) -> str:
    """The main job. Returns the final summary text."""
    from .report.study_report import write_study_report

    wall0 = time.perf_counter()
    sim = simulate_study(study, catalog, cache_dir=cache_dir, workers=workers, scheduler=scheduler,
                         retry_failed=retry_failed, progress=progress)
    result = solve_fronts(study, catalog, cache_dir=cache_dir, simulation=sim, progress=progress)
    readme = write_study_report(result, catalog, Path(reports_dir) / study.name)
    main = result.fronts[study.tasks[0].name]
    agree = "agree" if not any(result.cross_check.values()) else "DISAGREE (see report)"
    return "\n".join([
        sim.report(),
        f"{study.title}: report {readme}",
        f"  front: {len(main.points)} nondominated designs" + "".join(
            f"; {k}: {len(f.points)}" for k, f in {**result.fronts, **result.comparisons}.items()
            if f is not main),
        f"  population: {result.population['cpu_s']:,.0f} CPU-s stored for {result.population['runs']} runs "
        f"({sim.wall_s:,.0f} s wall now)",
        f"  query: {result.query_s:.1f} s (MILP sweeps); MILP and antichain fronts {agree}",
        f"  total wall: {time.perf_counter() - wall0:,.0f} s"])


def solve_fronts(study: Study, catalog: Catalog, *, cache_dir=None, simulation: TabulationSummary,
                 progress=True) -> StudyResult:
    """Design tables, MILP fronts for every task and comparison, each cross-checked by the antichain solver."""
    tables, fronts, comparisons, checks = {}, {}, {}, {}
    query_s = 0.0
    with ResultStore.open(cache_dir) as store:
        for task in study.tasks:
            tables[task.name] = build_design_table(study, task, catalog, store)
        cpu_s = store.cpu_seconds(spec.key for *_, spec in study_runs(study, catalog))
        sensitivity = coverage_sensitivity(study, catalog, store, tables[study.tasks[0].name])
    jobs = [(t.name, t.name, study.constraints) for t in study.tasks]
    jobs += [(c.name, study.tasks[0].name, c.constraints) for c in study.comparisons]
    for label, task_name, constraints in tqdm(jobs, desc="solving fronts", unit="front", disable=not progress,
                                              file=sys.stderr, dynamic_ncols=True):
        problem = DesignProblem(tables[task_name], catalog, constraints)
        t0 = time.perf_counter()
        front = solve(problem, "milp")
        query_s += time.perf_counter() - t0
        checks[label] = fronts_equal(front, solve(problem, "antichain"))
        (fronts if label == task_name else comparisons)[label] = front
    population = {"runs": len(study_runs(study, catalog)), "cpu_s": cpu_s, "wall_s": simulation.wall_s,
                  "simulated_now": simulation.done, "failed": simulation.failed}
    return StudyResult(study, tables, fronts, comparisons, checks, population, query_s, sensitivity)


COVERAGE_SENSITIVITY = (0.90, 0.95, 0.98)


def coverage_sensitivity(study: Study, catalog: Catalog, store: ResultStore, task_table: pd.DataFrame) -> dict:
    """The first task's front at other coverage thresholds: a store re-query, no simulation.

    ``task_table`` is the first task's own design table, reused for the threshold it already has.
    Fronts by the antichain solver (cross-validated against the MILP, and ~25x faster here).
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
            table = build_design_table(study, _with_coverage(task, coverage), catalog, store)
        try:
            front = solve(DesignProblem(table, catalog, study.constraints), "antichain")
        except NoDesignError:
            front = None
        out[coverage] = (int(table["feasible"].sum()), front)
    return out


def report_studies(which: str, catalog: Catalog, *, cache_dir=None, reports_dir: Path | str = "reports",
                   workers=None) -> str:
    """Regenerate the reports of one study or of all four, and reports/index.md."""
    names = ALL_STUDIES if which == "all" else (which,)
    outputs = [run_study(load_study(n), catalog, cache_dir=cache_dir, workers=workers, reports_dir=reports_dir)
               for n in names]
    if which == "all":
        from .report.index import write_index
        outputs.append(f"index: {write_index(reports_dir)}")
    return "\n\n".join(outputs)

