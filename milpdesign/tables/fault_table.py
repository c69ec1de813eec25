"""Fault-tolerant design tables: a design meets a task only if it still meets it when any k of its
robots fail (a task's ``tolerate_failures = k``).

Failure cases of a design (planner x fleet of n robots): every set of k of its robots failing
together at each time f T, f in :data:`FAILURE_FRACTIONS` (0, 1/4, 1/2, 3/4), T the design's
nominal mission time (``time_s`` of its row in the nominal design table): C(n, k) x 4 cases. A
case is flown on each of the task's maps as a commanded failure of the nominal run
(:func:`simulation.scenarios.commanded_failure`: nominal speeds and draw, the failed robots stop
at f T, the survivors re-plan the uncovered remainder, :mod:`simulation.planners.replan`).

The fault-tolerant row of a design (:func:`fault_tolerant_table`): feasible when its nominal row
and every case meet the task; its time the largest of their times and each robot type's energy
the largest of theirs, the least time budget and batteries that meet every case (the worst case,
exact over the set, as the risk solver at q = 1). A fleet of k robots or fewer has no survivor
in some case and cannot tolerate k failures (infeasible, not simulated), nor can a design whose
nominal row is infeasible (no cases). The critical case of a row (:class:`FaultTable`): the first
case that fails, else the slowest (first in case order on ties).

Failure times come from the nominal table, so the cases are simulated after the nominal runs
(:func:`fault_specs`, called by :func:`milpdesign.tables.store_access.simulate_study`). O(rows x
C(n, k) x 4 x maps) runs.

A study whose sampled missions replan (``[uncertainty] replan = true``) also flies them without
replanning (:func:`without_replanning`, :func:`mission_specs`), so that its report can say what
replanning buys each design.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from simulation.run import RunSpec
from simulation.scenarios import commanded_failure

from milpdesign.model.catalog import Catalog
from milpdesign.model.study import Study, Task
from milpdesign.tables.design_table import build_design_table
from milpdesign.tables.study_runs import Run, StudyRuns

FAILURE_FRACTIONS = (0.0, 0.25, 0.5, 0.75)  # failure times, as fractions of the design's nominal time


@dataclass(frozen=True)
class FailureCase:
    """The robots at fleet positions ``failed`` stop at ``fraction`` x the nominal time (``time_s``)."""

    failed: tuple[int, ...]
    fraction: float
    time_s: float

    def label(self, robots) -> str:
        """``"robot 2 (ground V1) at T/2"`` for the run's ``robots`` (RobotSpec, fleet order)."""
        who = ", ".join(f"{j} ({robots[j].robot_type} {robots[j].variant})" for j in self.failed)
        when = {0.0: "0", 0.25: "T/4", 0.5: "T/2", 0.75: "3T/4"}.get(self.fraction, f"{self.fraction:g} T")
        return f"robot{'s' if len(self.failed) > 1 else ''} {who} at {when}"


def failure_cases(n_robots: int, k: int, nominal_time_s: float) -> list[FailureCase]:
    """Every set of ``k`` of ``n_robots`` robots (combinations in lexicographic order) at every
    fraction of :data:`FAILURE_FRACTIONS`; none when there is no survivor (n <= k) or the nominal
    mission fails (time inf) or k = 0.

    >>> [(c.failed, c.time_s) for c in failure_cases(2, 1, 100.0)][:3]
    [((0,), 0.0), ((0,), 25.0), ((0,), 50.0)]
    >>> len(failure_cases(3, 1, 100.0)), failure_cases(1, 1, 100.0)
    (12, [])
    """
    if k == 0 or n_robots <= k or not math.isfinite(nominal_time_s):
        return []
    return [FailureCase(failed, f, f * nominal_time_s)
            for failed in itertools.combinations(range(n_robots), k) for f in FAILURE_FRACTIONS]


def _rows(runs: list[Run]) -> list[tuple]:
    return list(dict.fromkeys((p, f) for f, p, _, _ in runs))


def case_runs(task: Task, nominal: pd.DataFrame, runs: list[Run]) -> dict[tuple, list[tuple[FailureCase, list[Run]]]]:
    """(planner, fleet) -> its failure cases, each with its runs (one per map of the task).
    ``nominal``: the task's nominal design table over ``runs`` (the nominal runs on its maps)."""
    time_of = dict(zip(_rows(runs), nominal["time_s"].to_numpy(float), strict=True))
    by_row: dict[tuple, list[Run]] = {}
    for run in runs:
        by_row.setdefault((run[1], run[0]), []).append(run)
    out = {}
    for row, row_runs in by_row.items():
        n = len(row_runs[0][3].robots)
        out[row] = [(case, [(f, p, m, replace(s, scenario=commanded_failure(n, case.failed, case.time_s)))
                            for f, p, m, s in row_runs])
                    for case in failure_cases(n, task.tolerate_failures, time_of[row])]
    return out


def without_replanning(runs: StudyRuns) -> StudyRuns | None:
    """The study's runs with its sampled missions flown without replanning: what replanning is
    compared with in a study with ``[uncertainty] replan = true`` (None in one without)."""
    if not runs.study.uncertainty.replan:
        return None

    def unreplanned(spec: RunSpec) -> RunSpec:
        assert spec.scenario is not None  # every run of a mission carries its perturbations
        return replace(spec, scenario=replace(spec.scenario, replan=False))
    return replace(runs, missions=tuple(tuple((f, p, m, unreplanned(s)) for f, p, m, s in mission)
                                        for mission in runs.missions))


def mission_specs(runs: StudyRuns) -> list[RunSpec]:
    """:meth:`StudyRuns.specs` and, in a study that replans, each nominal run's missions once more
    without replanning right after them (the same plan: a worker plans it once)."""
    plain = without_replanning(runs)
    return runs.specs() if plain is None else replace(runs, missions=runs.missions + plain.missions).specs()


def fault_specs(study: Study, catalog: Catalog, store, runs: StudyRuns) -> list[RunSpec]:
    """The failure-case runs of every task with ``tolerate_failures`` (none without), from the
    nominal tables in ``store`` (the nominal runs must be stored)."""
    specs: dict[str, RunSpec] = {}
    for task in (t for t in study.tasks if t.tolerate_failures):
        listed = runs.on_maps({r.map for r in task.requirements})
        nominal = build_design_table(study, task, catalog, store, runs=listed)
        for cases in case_runs(task, nominal, listed).values():
            specs.update((s.key, s) for _, case_list in cases for *_, s in case_list)
    return list(specs.values())


@dataclass(frozen=True)
class FaultTable:
    """A task's fault-tolerant design table, the nominal table it was built from (same rows) and,
    per row, its critical case's label ("" for a row without cases) and the number of cases it
    was judged over."""

    k: int
    nominal: pd.DataFrame
    table: pd.DataFrame
    critical: tuple[str, ...]
    cases: tuple[int, ...]


def fault_tolerant_table(study: Study, task: Task, catalog: Catalog, store, nominal: pd.DataFrame,
                         runs: StudyRuns) -> FaultTable:
    """The task's table under ``tolerate_failures`` (module doc) from the stored case runs
    (MissingResultsError names what is missing). ``nominal``: its nominal design table."""
    listed = runs.on_maps({r.map for r in task.requirements})
    rows = _rows(listed)
    robots_of = {(p, f): s.robots for f, p, _, s in listed}
    cases = case_runs(task, nominal, listed)
    table = nominal.copy()
    energy_cols = [f"energy_wh_{t}" for t in catalog.robot_types]
    critical = [""] * len(rows)
    k = task.tolerate_failures
    # Case c of every row that has one, as one run list: one design table per case index.
    depth = max((len(c) for c in cases.values()), default=0)
    per_case = [{row: i for i, row in enumerate(row for row in rows if c < len(cases[row]))} for c in range(depth)]
    case_tables = [build_design_table(study, task, catalog, store, runs=[r for row in level for r in cases[row][c][1]])
                   for c, level in enumerate(per_case)]
    for r, row in enumerate(rows):
        robots = robots_of[row]
        if not table.at[r, "feasible"]:
            continue
        if len(robots) <= k:
            table.loc[r, ["feasible", "time_s", "reason"]] = [False, math.inf,
                                                              f"a fleet of {len(robots)} cannot tolerate {k} failures"]
            continue
        worst_s = -math.inf
        for c, level in enumerate(per_case):
            if c >= len(cases[row]):
                break
            case = cases[row][c][0]
            got = case_tables[c].iloc[level[row]]
            if not got["feasible"]:
                table.loc[r, ["feasible", "time_s", "reason"]] = [False, math.inf,
                                                                  f"fails when {case.label(robots)}: {got['reason']}"]
                critical[r] = case.label(robots)
                break
            if got["time_s"] > worst_s:
                worst_s, critical[r] = float(got["time_s"]), case.label(robots)
            table.loc[r, energy_cols] = np.maximum(table.loc[r, energy_cols].to_numpy(float),
                                                   got[energy_cols].to_numpy(float))
        if table.at[r, "feasible"]:
            table.at[r, "time_s"] = max(float(table.at[r, "time_s"]), worst_s)
    return FaultTable(k, nominal, table, tuple(critical), tuple(len(cases[row]) for row in rows))


def with_tolerance(table: pd.DataFrame, fault: FaultTable, robot_types) -> pd.DataFrame:
    """``table`` (a task's design table: nominal, or at a risk level with one row per candidate
    budget of a design) restricted to what ``fault`` allows: each row matched to its design's
    fault-tolerant row (planner, counts and variants), feasible only where both are, its time and
    energies the larger of the two (a budget meeting both). O(rows)."""
    key_cols = ["planner", *(f"n_{t}" for t in robot_types), *(f"actuation_{t}" for t in robot_types)]
    energy_cols = [f"energy_wh_{t}" for t in robot_types]
    tolerant = {tuple(row): r for r, row in enumerate(fault.table[key_cols].itertuples(index=False, name=None))}
    out = table.copy()
    for r, key in enumerate(table[key_cols].itertuples(index=False, name=None)):
        other = fault.table.iloc[tolerant[key]]
        if not other["feasible"]:
            reason = out.at[r, "reason"]
            out.loc[r, ["feasible", "time_s", "reason"]] = [False, math.inf,
                                                            "; ".join(x for x in (reason, other["reason"]) if x)]
            continue
        if out.at[r, "feasible"]:
            out.at[r, "time_s"] = max(float(out.at[r, "time_s"]), float(other["time_s"]))
            out.loc[r, energy_cols] = np.maximum(out.loc[r, energy_cols].to_numpy(float),
                                                 other[energy_cols].to_numpy(float))
    return out
