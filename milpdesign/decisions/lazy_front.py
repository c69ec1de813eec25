"""A lazy exact front: simulate only the (planner, fleet) rows that a lower bound cannot rule out.

Every row of a task's design table realises at most one design worth keeping (least-cost
batteries, C_t = E_t; milpdesign.solvers.row_design), whose objectives are increasing in the
row's mission time and per-type energies. A lower bound on those (milpdesign.tables.bounds)
therefore gives a lower-bound point: no design of the row is better in any objective. A row
whose lower-bound point is strictly dominated (<= everywhere, < somewhere) by a design already
simulated cannot enter the front, nor tie with a front point, so the front of the simulated rows
equals the front of the whole table, point for point, designs included.

The loop (:func:`lazy_front`), best first:

1. candidates: every (planner, fleet) of the task; rows the fleet limits exclude are ruled out
   at once, rows whose runs are in the store are read, not simulated;
2. bounds: the physics bound of every row (tables.bounds.physics_bounds), then, for the rows it
   leaves open, the run bound (tables.bounds.run_bounds: the row's plan and execution, in this
   process); a row whose run bound shows the task is never met, whose bound energies fit no
   battery, or whose bound exceeds a budget is ruled out;
3. simulate, in one tabulation (the workers, or Dask), the open rows whose lower-bound points
   are nondominated among the open rows (at least ``batch`` of them, the smallest by the sum of
   normalised bounds added);
4. read the simulated rows' designs (a store query), rule out every open row whose bound is
   strictly dominated by one of them; repeat from 3 until no row is open.

The design table it returns is partial: the simulated rows only (in the study's row order).
Side constraints and risk levels are not supported (their row points are not increasing in the
row's energies in closed form); :func:`check_lazy` says so in one line.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from simulation.tabulation import tabulate

from milpdesign.decisions.study_fronts import StudyResult
from milpdesign.model.catalog import Catalog
from milpdesign.model.errors import InputError
from milpdesign.model.front import Front, fronts_equal
from milpdesign.model.objectives import BUDGETS, OBJECTIVES, check_objectives, nondominated_mask
from milpdesign.model.problem import Constraints, DesignProblem, limit_exclusions
from milpdesign.model.study import Study, Task
from milpdesign.solvers.row_design import candidate_mask, row_objectives
from milpdesign.tables.bounds import physics_bounds, run_bounds
from milpdesign.tables.design_table import build_design_table
from milpdesign.tables.store_access import select_tasks, store_for, with_coverage
from milpdesign.tables.study_runs import StudyRuns

log = logging.getLogger(__name__)

BATCH = 32  # least candidates simulated per round: fewer rounds, and the workers stay busy


@dataclass(frozen=True)
class LazyFront:
    """One lazily solved front and what it rests on.

    ``table``: the partial design table (simulated rows); ``candidates``: the task's
    (planner, fleet) rows; ``simulated``: rows whose runs the front rests on (stored before or
    simulated now); ``ruled_out``: reason -> rows not simulated (``fleet limits``;
    ``unreachable``: the run bound shows the task is never met; ``battery mass``; ``budget``;
    ``physics bound``, ``run bound`` or ``given bound``: the bound whose point a simulated design
    strictly dominates); ``rounds``: tabulation rounds; ``solve_s``: wall seconds of the final
    solve on the partial table.
    """

    front: Front
    table: pd.DataFrame
    candidates: int
    simulated: int
    ruled_out: dict[str, int]
    rounds: int
    solve_s: float = 0.0
    simulated_keys: frozenset[str] = field(default_factory=frozenset, repr=False)


def check_lazy(study: Study, constraints: Constraints, risk=None) -> None:
    """InputError when a lazy solve cannot be exact for these constraints or this risk level."""
    if risk is not None or any(t.risk is not None for t in study.tasks):
        raise InputError(study.path, "a lazy solve reads the nominal runs only; solve at a risk level exhaustively",
                         field="risk")
    if constraints.side:
        raise InputError(study.path, "a lazy solve does not take side constraints ([constraints]); "
                         "solve exhaustively", field="constraints")


def lower_bound_points(bounds: pd.DataFrame, catalog: Catalog, constraints: Constraints,
                       objectives=OBJECTIVES) -> tuple[np.ndarray, np.ndarray]:
    """(lower-bound points, one row per bound-table row and a column per objective; designed):
    the resource model on the bound energies (row_objectives: cost and feasibility increase
    with a type's energy), raised to the fleet energy and battery-cost bounds. Rows whose bound
    energies fit no battery are not designed (their points are inf)."""
    rows = row_objectives(DesignProblem(bounds, catalog, constraints))
    values = dict(rows.values)
    modules = np.zeros(len(bounds))
    for t in catalog.robot_types:
        n = bounds[f"n_{t}"].to_numpy(dtype=float)
        variants = bounds[f"actuation_{t}"].astype(str).to_numpy()
        for v in catalog.variants(t):
            unit = catalog.actuation_module(t, v).cost_usd + catalog.sensing_module(t).cost_usd
            modules += np.where((n > 0) & (variants == v), n * unit, 0.0)
    values["cost_usd"] = np.maximum(values["cost_usd"], modules + bounds["fleet_battery_usd"].to_numpy())
    values["energy_wh"] = np.maximum(values["energy_wh"], bounds["fleet_energy_wh"].to_numpy())
    points = np.column_stack([values[o] for o in objectives])
    points[~rows.designed] = np.inf
    return points, rows.designed


def strictly_dominated(points: np.ndarray, by: np.ndarray) -> np.ndarray:
    """Mask of ``points`` rows strictly dominated (<= in every column, < in one) by a row of ``by``.
    O(len(points) x len(by))."""
    if len(by) == 0 or len(points) == 0:
        return np.zeros(len(points), bool)
    out = np.zeros(len(points), bool)
    for chunk in range(0, len(points), 512):
        p = points[chunk:chunk + 512, None, :]
        out[chunk:chunk + 512] = np.any(np.all(by[None] <= p, axis=2) & np.any(by[None] < p, axis=2), axis=1)
    return out


def lazy_front(study: Study, task: Task, catalog: Catalog, constraints: Constraints, *, runs: StudyRuns, store,
               objectives=OBJECTIVES, solver: str = "milp", workers=None, scheduler=None, batch: int = BATCH,
               progress: bool = False, bounds: pd.DataFrame | None = None, run_bound: bool = True,
               read_stored: bool = True) -> LazyFront:
    """The front of ``task`` under ``constraints``, equal to the exhaustive one (module docstring),
    simulating into ``store`` only what the bounds cannot rule out.

    Bounds: the physics bound of every row, then (``run_bound``) the run bound of every row the
    physics bound leaves open (tables.bounds.run_bounds: the row's plan and execution, in this
    process). ``bounds``: a bound table aligned with the task's rows used instead of both (the
    tests pass a wrong one to see exactness fail). ``read_stored``: start from the rows already in
    the store (they cost nothing); False runs the loop as on an empty store (stored runs are still
    not run again). Raises NoDesignError when no design meets the task.
    """
    from milpdesign.solvers import solve

    check_lazy(study, constraints)
    objectives = tuple(objectives)
    columns = [OBJECTIVES.index(o) for o in objectives]
    maps = {r.map for r in task.requirements}
    listed = runs.on_maps(maps)
    rows = list(dict.fromkeys((p, f) for f, p, _, _ in listed))
    runs_of: dict = {}
    for f, p, m, s in listed:
        runs_of.setdefault((p, f), []).append((f, p, m, s))
    given = bounds is not None
    tight = given or not run_bound  # no run bound left to compute
    if bounds is None:
        bounds = physics_bounds(study, task, catalog, rows)
    if len(bounds) != len(rows):
        raise ValueError(f"bound table has {len(bounds)} rows, task {task.name!r} has {len(rows)}")
    full, designed = lower_bound_points(bounds, catalog, constraints)
    reachable = np.isfinite(bounds["time_s"].to_numpy(dtype=float))
    limited = np.zeros(len(rows), bool)
    for excluded in limit_exclusions(DesignProblem(bounds, catalog, constraints)).values():
        limited |= excluded
    tier = "given bound" if given else "physics bound"  # the bound in force, for ruled_out
    ruled = {"fleet limits": int(limited.sum()), "unreachable": 0, "battery mass": 0, "budget": 0, tier: 0}
    if not tight:
        ruled["run bound"] = 0
    open_rows = ~limited
    stored = store.finished(s.key for *_, s in listed) if read_stored else set()
    simulated = open_rows & np.array([all(s.key in stored for *_, s in runs_of[r]) for r in rows])
    open_rows &= ~simulated
    rounds = 0
    while True:
        _rule_out(open_rows, full, designed, reachable, constraints, ruled)
        points = _simulated_points(study, task, catalog, constraints, store, runs_of, rows, simulated, objectives)
        beaten = open_rows & strictly_dominated(full[:, columns], points)
        ruled[tier] += int(beaten.sum())
        open_rows &= ~beaten
        if not tight and open_rows.any():  # the run bound of every row still open, once
            idx = np.flatnonzero(open_rows)
            sharper = run_bounds(study, task, catalog, [rows[i] for i in idx],
                                 lambda p, f: {m: s for _, _, m, s in runs_of[(p, f)]}, progress=progress)
            full[idx], designed[idx] = lower_bound_points(sharper, catalog, constraints)
            reachable[idx] = np.isfinite(sharper["time_s"].to_numpy(dtype=float))
            tight, tier = True, "run bound"
            continue
        if not open_rows.any():
            break
        idx = np.flatnonzero(open_rows)
        lb = full[np.ix_(idx, columns)]
        pick = idx[nondominated_mask(lb)]
        if len(pick) < batch:
            scale = np.maximum(np.max(np.abs(lb), axis=0), 1e-12)
            rest = np.setdiff1d(idx, pick)
            order = rest[np.argsort(np.sum(full[np.ix_(rest, columns)] / scale, axis=1), kind="stable")]
            pick = np.concatenate([pick, order[:batch - len(pick)]])
        rounds += 1
        log.debug("lazy %s: round %d simulates %d rows (%d open)", task.name, rounds, len(pick), len(idx))
        tabulate([s for r in pick for *_, s in runs_of[rows[r]]], store, workers=workers, scheduler=scheduler,
                 progress=progress)
        simulated[pick] = True
        open_rows[pick] = False
    table = _table(study, task, catalog, store, runs_of, rows, simulated)
    start = time.perf_counter()
    front = solve(DesignProblem(table, catalog, constraints), solver, objectives)
    solve_s = time.perf_counter() - start
    keys = frozenset(s.key for r in np.flatnonzero(simulated) for *_, s in runs_of[rows[r]])
    return LazyFront(front, table, len(rows), int(simulated.sum()), ruled, rounds, solve_s, keys)


def _rule_out(open_rows: np.ndarray, full: np.ndarray, designed: np.ndarray, reachable: np.ndarray,
              constraints: Constraints, ruled: dict) -> None:
    """Close (in place) the open rows whose bound time is infinite (their trajectories can never
    meet the task), whose bound energies fit no battery, or whose bound exceeds a budget,
    counting them in ``ruled``."""
    never = open_rows & ~reachable
    ruled["unreachable"] += int(never.sum())
    mass = open_rows & reachable & ~designed
    ruled["battery mass"] += int(mass.sum())
    open_rows &= ~never & ~mass
    over = np.zeros(len(open_rows), bool)
    for objective, name in BUDGETS.items():
        budget = getattr(constraints, name)
        if budget is not None:
            over |= full[:, OBJECTIVES.index(objective)] > budget
    ruled["budget"] += int((open_rows & over).sum())
    open_rows &= ~over


def _table(study, task, catalog, store, runs_of, rows, simulated) -> pd.DataFrame:
    """The partial design table of the simulated rows, in the study's row order."""
    chosen = [run for r in np.flatnonzero(simulated) for run in runs_of[rows[r]]]
    return build_design_table(study, task, catalog, store, runs=chosen)


def _simulated_points(study, task, catalog, constraints, store, runs_of, rows, simulated, objectives) -> np.ndarray:
    """The designs of the simulated rows the constraints admit, as objective points."""
    if not simulated.any():
        return np.zeros((0, len(objectives)))
    problem = DesignProblem(_table(study, task, catalog, store, runs_of, rows, simulated), catalog, constraints)
    values = row_objectives(problem)
    return values.matrix(objectives)[candidate_mask(problem, values)]


@dataclass(frozen=True)
class LazyStudyResult:
    """A study's fronts solved lazily: ``result`` is the :class:`StudyResult` the exhaustive solve
    gives (same fronts, point for point) with partial design tables; ``fronts``: front label ->
    its :class:`LazyFront`; ``population_runs``: the runs an exhaustive solve of these tasks
    simulates; ``simulated_runs``: the runs the answers rest on (stored before or simulated now)."""

    result: StudyResult
    fronts: dict[str, LazyFront]
    population_runs: int
    simulated_runs: int

    def to_json(self, catalog: Catalog | None = None) -> dict:
        """``StudyResult.to_json`` plus a ``simulation`` object: population_runs, simulated_runs and,
        per front, its candidates, simulated rows, rows ruled out by reason and rounds."""
        out = self.result.to_json(catalog)
        out["simulation"] = {"population_runs": self.population_runs, "simulated_runs": self.simulated_runs,
                             "fronts": {label: {"candidates": f.candidates, "simulated": f.simulated,
                                                "ruled_out": dict(f.ruled_out), "rounds": f.rounds}
                                        for label, f in self.fronts.items()}}
        return out


def solve_study_lazy(study: Study, catalog: Catalog, *, cache_dir=None, solver: str = "milp", objectives=OBJECTIVES,
                     task=None, coverage=None, workers=None, scheduler=None, progress: bool = False,
                     runs: StudyRuns | None = None, store=None, run_bound: bool = True,
                     cross_check: bool = False) -> LazyStudyResult:
    """Every front :func:`~milpdesign.decisions.study_fronts.solve_study` solves (each task, and
    each comparison when the first task is among them), each by :func:`lazy_front`, simulating
    into the store what the bounds leave open. A comparison reuses the rows its task simulated.
    ``cross_check``: each front solved again on its partial table by the independent solver
    (solvers.cross_check_solver), the differences in ``result.cross_check`` (empty: identical).
    InputError for side constraints or risk levels (:func:`check_lazy`)."""
    from milpdesign.solvers import cross_check_solver, solve

    objectives = check_objectives(objectives)
    check_lazy(study, study.constraints)
    runs = runs or StudyRuns.build(study, catalog)
    chosen = [with_coverage(t, coverage) for t in select_tasks(study, task)]
    jobs = [(t.name, t, study.constraints) for t in chosen]
    posed = select_tasks(study, task)[0] is study.tasks[0]
    if posed:
        jobs += [(c.name, chosen[0], c.constraints) for c in study.comparisons]
    lazy: dict[str, LazyFront] = {}
    checks: dict[str, list] = {}
    checked_by: dict[str, str] = {}
    with store_for(store, cache_dir) as opened:
        for label, t, constraints in jobs:
            lazy[label] = lazy_front(study, t, catalog, constraints, runs=runs, store=opened, objectives=objectives,
                                     solver=solver, workers=workers, scheduler=scheduler, progress=progress,
                                     run_bound=run_bound)
            if cross_check:
                problem = DesignProblem(lazy[label].table, catalog, constraints)
                checked_by[label] = cross_check_solver(problem, solver)
                checks[label] = fronts_equal(lazy[label].front, solve(problem, checked_by[label], objectives))
    solve_s = {label: f.solve_s for label, f in lazy.items()}
    n_tasks = len(chosen)
    labels = [label for label, *_ in jobs]
    result = StudyResult(study, {label: lazy[label].table for label in labels[:n_tasks]},
                         {label: lazy[label].front for label in labels[:n_tasks]},
                         {label: lazy[label].front for label in labels[n_tasks:]}, solver, tuple(objectives), solve_s,
                         checks, checked_by)
    maps = {r.map for t in chosen for r in t.requirements}
    keys = frozenset().union(*(f.simulated_keys for f in lazy.values()))
    return LazyStudyResult(result, lazy, len(runs.on_maps(maps)), len(keys))
