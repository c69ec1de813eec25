"""Robust fronts: the design tables of a study at a risk level, and how reliable each front design is.

A task is solved at risk level q when ``--risk q`` (``solve(..., risk=q)``) or the task's own
``risk = q`` asks for it and the study samples missions (``[uncertainty] scenarios = N > 0``); its
design table is then :func:`milpdesign.solvers.risk.risk_design_table` over the task's
:class:`~milpdesign.tables.risk_table.ScenarioTables`, and the solvers run unchanged on it. Without
a risk level, or with ``scenarios = 0``, the tables are the nominal ones (the fronts of today,
bit for bit).

:func:`assess` rates every point of a front over the N missions: how many it meets with its
time budget and batteries, the rate's Wilson interval, and a warning when N is too small for q
(fewer than :func:`~milpdesign.model.uncertainty.min_scenarios`).

A task with ``tolerate_failures = k`` is solved on its fault-tolerant table
(:mod:`milpdesign.tables.fault_table`, applied to the nominal or the risk table by
:func:`tolerant_table`); :func:`fault_analysis` sets its front beside the same task's front
without failures and names each design's critical failure. In a study whose missions replan,
:func:`robust_analysis` also counts the missions each nominal-front design meets without
replanning.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from simulation.store import ResultStore

from milpdesign.model.catalog import Catalog
from milpdesign.model.errors import InputError
from milpdesign.model.front import Front
from milpdesign.model.problem import DesignProblem
from milpdesign.model.study import Study, Task
from milpdesign.model.uncertainty import CONFIDENCE, RISK, check_risk_sampled, min_scenarios
from milpdesign.solvers import solve
from milpdesign.solvers.risk import design_row, mission_success, needed_successes, risk_design_table, wilson_interval
from milpdesign.tables.fault_table import FaultTable, fault_tolerant_table, with_tolerance, without_replanning
from milpdesign.tables.risk_table import ScenarioTables, scenario_tables
from milpdesign.tables.store_access import select_tasks, store_for, with_coverage
from milpdesign.tables.study_runs import StudyRuns

log = logging.getLogger(__name__)
RISK_LEVELS = (0.5, 0.9, 1.0)  # the report's fronts side by side
FAIL_LEVEL = 0.9  # the level the nominal front's designs are checked at


def check_risk(study: Study, risk: float | None) -> float | None:
    """``risk`` itself, or InputError (field '--risk') outside (0, 1] or on a study that samples no
    missions (milpdesign.model.uncertainty.check_risk_sampled)."""
    if risk is not None and RISK.problem(risk):
        raise InputError("--risk", RISK.problem(risk))
    if risk is not None:
        check_risk_sampled(study.uncertainty.scenarios, f"risk {risk:g}", "--risk")
    return risk


def task_risk(study: Study, task: Task, risk: float | None) -> float | None:
    """The risk level ``task`` is solved at: ``risk`` if given (:func:`check_risk`), else the
    task's own (None: the nominal run), refused on a study that samples no missions (as load_study
    refuses it in a study file)."""
    if risk is not None:
        return risk
    if task.risk is not None:
        check_risk_sampled(study.uncertainty.scenarios, f"risk {task.risk:g}", study.path, "risk")
    return task.risk


def sample_warning(risk: float, n_scenarios: int) -> str:
    """Why ``n_scenarios`` missions cannot support risk level ``risk`` ("" when they can)."""
    needed = min_scenarios(risk)
    if n_scenarios >= needed:
        return ""
    if risk >= 1.0:
        return (f"risk 1 is the worst case over the {n_scenarios} sampled missions, not a guarantee for "
                "unsampled ones")
    return (f"{n_scenarios} missions are too few for risk {risk:g}: meeting all of them shows a success "
            f"probability of {risk:g} with {CONFIDENCE:.0%} confidence only from {needed} missions on")


@dataclass(frozen=True)
class TableAtRisk:
    """A task's design table at a risk level and the mission tables it was chosen over."""

    risk: float
    table: pd.DataFrame
    scenarios: ScenarioTables


def tables_at_risk(study: Study, catalog: Catalog, *, cache_dir=None, task=None, coverage=None,
                   risk: float | None = None, runs: StudyRuns | None = None, store: ResultStore | None = None
                   ) -> tuple[dict[str, pd.DataFrame], dict[str, TableAtRisk]]:
    """(design table per task, TableAtRisk per task solved at a risk level) from the store: the
    nominal table for tasks without a level (:func:`milpdesign.tables.store_access.study_tables`).
    A job passes its ``runs`` and open ``store``."""
    from milpdesign.tables.design_table import build_design_table

    check_risk(study, risk)
    tables, at_risk = {}, {}
    runs = runs or StudyRuns.build(study, catalog)
    with store_for(store, cache_dir) as store:
        for t in (with_coverage(t, coverage) for t in select_tasks(study, task)):
            nominal = build_design_table(study, t, catalog, store, runs=runs)
            level = task_risk(study, t, risk)
            if level is None:
                tables[t.name] = tolerant_table(study, t, catalog, store, nominal, nominal, runs)
                continue
            missions = scenario_tables(study, t, catalog, store, nominal, runs=runs)
            at_risk[t.name] = table_at_risk(study, t, catalog, store, nominal, missions, level, runs)
            tables[t.name] = at_risk[t.name].table
    return tables, at_risk


def table_at_risk(study: Study, task: Task, catalog: Catalog, store, nominal: pd.DataFrame,
                  missions: ScenarioTables, level: float, runs: StudyRuns) -> TableAtRisk:
    """``task``'s design table at risk ``level`` over its mission tables ``missions`` (built from its
    ``nominal`` table), under its ``tolerate_failures``; logs the sample warning
    (:func:`sample_warning`) when the missions are too few for the level."""
    table = tolerant_table(study, task, catalog, store, nominal,
                           risk_design_table(missions, level, catalog.robot_types), runs)
    warning = sample_warning(level, missions.n_scenarios)
    if warning:
        log.warning("%s: %s", task.name, warning)
    return TableAtRisk(level, table, missions)


def tolerant_table(study: Study, task: Task, catalog: Catalog, store, nominal: pd.DataFrame,
                   table: pd.DataFrame, runs: StudyRuns) -> pd.DataFrame:
    """``table`` (the task's nominal or risk table) under the task's ``tolerate_failures``
    (milpdesign.tables.fault_table); ``table`` itself when the task tolerates none."""
    if not task.tolerate_failures:
        return table
    fault = fault_tolerant_table(study, task, catalog, store, nominal, runs)
    return with_tolerance(table, fault, catalog.robot_types)


def task_table(study: Study, task: Task, catalog: Catalog, store, *, runs: StudyRuns | None = None) -> pd.DataFrame:
    """The design table of ``task`` at its own risk level (the nominal one without), under its
    ``tolerate_failures``."""
    from milpdesign.tables.design_table import build_design_table

    runs = runs or StudyRuns.build(study, catalog)
    nominal = build_design_table(study, task, catalog, store, runs=runs)
    level = task_risk(study, task, None)
    if level is None:
        return tolerant_table(study, task, catalog, store, nominal, nominal, runs)
    return tolerant_table(study, task, catalog, store, nominal, risk_design_table(
        scenario_tables(study, task, catalog, store, nominal, runs=runs), level, catalog.robot_types), runs)


@dataclass(frozen=True)
class RiskAssessment:
    """How reliable each point of a front is over the sampled missions (points in front order)."""

    risk: float
    n_scenarios: int
    needed: int  # missions a design must meet: ceil(q N)
    successes: tuple[int, ...]
    intervals: tuple[tuple[float, float], ...]  # 95 % Wilson interval of each point's success rate
    warning: str  # "" when N supports q

    def to_json(self) -> dict:
        return {"risk": self.risk, "scenarios": self.n_scenarios, "needed": self.needed,
                "successes": list(self.successes), "confidence": CONFIDENCE,
                "intervals": [list(i) for i in self.intervals], "warning": self.warning}


def assess(front: Front, at_risk: TableAtRisk, robot_types) -> RiskAssessment:
    """Every front point's missions met (its time budget and battery capacities) and its interval."""
    n = at_risk.scenarios.n_scenarios
    successes = tuple(int(mission_success(at_risk.scenarios, p, robot_types).sum()) for p in front.points)
    return RiskAssessment(at_risk.risk, n, needed_successes(at_risk.risk, n), successes,
                          tuple(wilson_interval(s, n) for s in successes), sample_warning(at_risk.risk, n))


@dataclass(frozen=True)
class NominalVerdict:
    """A nominal-front design flown in the sampled missions with its own time budget and batteries."""

    label: str  # planner: fleet
    cost_usd: float
    time_s: float
    met: int
    n: int
    failed_dropout: int  # failed missions in which a robot dropped out
    failed_wind: int  # failed missions without a dropout (slower robots, heavier draw)
    robots: int


@dataclass(frozen=True)
class RobustAnalysis:
    """What the robustness section reports, as values."""

    risk_fronts: dict  # risk level -> Front (None: no design meets it)
    assessments: dict  # risk level -> RiskAssessment
    nominal: Front
    verdicts: list  # NominalVerdict per nominal front design
    spread: dict  # label -> sorted mission times over the missions (inf: not met) of the q = FAIL_LEVEL designs
    redundancy: list  # (robots in the fleet, nominal designs, of them failing at FAIL_LEVEL)
    mixed_share: dict  # risk level -> share of front designs with more than one robot type
    n_scenarios: int
    replanning: ReplanComparison | None = None  # studies whose missions replan


def _label(point) -> str:
    return f"{point.planner}: {point.fleet_label}"


@dataclass(frozen=True)
class ReplanVerdict:
    """A robust-front design (q = FAIL_LEVEL, chosen over the replanned missions) flown with its
    time budget and batteries in the same missions with and without replanning."""

    label: str
    cost_usd: float
    time_s: float
    met: int  # replanning
    met_without: int
    n: int


@dataclass(frozen=True)
class ReplanComparison:
    """What replanning buys: the fronts at each risk level solved over the missions flown
    without replanning (beside RobustAnalysis.risk_fronts, flown with it), and the q =
    FAIL_LEVEL front's designs flown both ways."""

    fronts_without: dict  # risk level -> Front (None: no design meets it)
    designs: list  # ReplanVerdict per q = FAIL_LEVEL front design


def replan_comparison(study: Study, catalog: Catalog, task: Task, fronts: dict, missions: ScenarioTables,
                      plain: StudyRuns, store: ResultStore) -> ReplanComparison:
    """``fronts``: the task's fronts at RISK_LEVELS over the replanned ``missions``; ``plain``: the
    runs with the missions flown without replanning (milpdesign.tables.fault_table)."""
    from milpdesign.model.errors import NoDesignError

    without: dict = {}
    for level in RISK_LEVELS:
        _, at_risk = tables_at_risk(study, catalog, task=task.name, risk=level, runs=plain, store=store)
        try:
            without[level] = solve(DesignProblem(at_risk[task.name].table, catalog, study.constraints), "milp")
        except NoDesignError:
            without[level] = None
    unreplanned = scenario_tables(study, task, catalog, store, missions.nominal, runs=plain)
    robust = fronts.get(FAIL_LEVEL)
    types = catalog.robot_types
    designs = [ReplanVerdict(_label(p), p.cost_usd, p.time_s, int(mission_success(missions, p, types).sum()),
                             int(mission_success(unreplanned, p, types).sum()), missions.n_scenarios)
               for p in (robust.points if robust is not None else [])]
    return ReplanComparison(without, designs)


def robust_analysis(study: Study, catalog: Catalog, nominal_front: Front, *, cache_dir=None,
                    runs: StudyRuns | None = None, store: ResultStore | None = None) -> RobustAnalysis:
    """The first task's fronts at RISK_LEVELS (each rated by :func:`assess`), the nominal front's
    designs flown in the missions with their own time budgets and batteries, the mission-time
    spread of the q = FAIL_LEVEL front's designs, failures by fleet size, and the share of mixed
    fleets per level."""
    from milpdesign.model.errors import NoDesignError
    from milpdesign.tables.design_table import build_design_table

    task = study.tasks[0]
    check_risk(study, RISK_LEVELS[0])  # refused on a study that samples no missions, as tables_at_risk does
    fronts, assessments = {}, {}
    runs = runs or StudyRuns.build(study, catalog)
    with store_for(store, cache_dir) as opened:  # the mission tables are the same at every level
        nominal = build_design_table(study, task, catalog, opened, runs=runs)
        missions = scenario_tables(study, task, catalog, opened, nominal, runs=runs)
        entries = [table_at_risk(study, task, catalog, opened, nominal, missions, level, runs)
                   for level in RISK_LEVELS]
    for entry in entries:
        level = entry.risk
        try:
            front = solve(DesignProblem(entry.table, catalog, study.constraints), "milp")
        except NoDesignError:
            fronts[level] = None
            continue
        fronts[level], assessments[level] = front, assess(front, entry, catalog.robot_types)
    verdicts = [_verdict(missions, p, catalog.robot_types) for p in nominal_front.points]
    plain = without_replanning(runs)
    replanning = None
    if plain is not None:
        with store_for(store, cache_dir) as opened:
            replanning = replan_comparison(study, catalog, task, fronts, missions, plain, opened)
    spread = {}
    times = missions.times_s()
    for p in (fronts.get(FAIL_LEVEL) or Front(nominal_front.objectives, [])).points:
        spread.setdefault(_label(p), np.sort(times[design_row(missions, p)]))
    sizes = sorted({v.robots for v in verdicts})
    redundancy = [(n, sum(v.robots == n for v in verdicts),
                   sum(v.robots == n and v.met < math.ceil(FAIL_LEVEL * v.n - 1e-9) for v in verdicts)) for n in sizes]
    mixed = {level: (float(np.mean([sum(d.count > 0 for d in p.types.values()) > 1 for p in f.points]))
                     if f is not None and f.points else 0.0) for level, f in fronts.items()}
    return RobustAnalysis(fronts, assessments, nominal_front, verdicts, spread, redundancy, mixed,
                          missions.n_scenarios, replanning)


def _verdict(missions: ScenarioTables, point, robot_types) -> NominalVerdict:
    ok = mission_success(missions, point, robot_types)
    r = design_row(missions, point)
    dropped = missions.dropped[r] > 0
    return NominalVerdict(_label(point), point.cost_usd, point.time_s, int(ok.sum()), len(ok),
                          int((~ok & dropped).sum()), int((~ok & ~dropped).sum()),
                          sum(d.count for d in point.types.values()))


@dataclass(frozen=True)
class ToleranceVerdict:
    """One design under a task's ``tolerate_failures``: its times with and without failures and
    the failure case that decides it (milpdesign.tables.fault_table)."""

    label: str  # planner: fleet
    cost_usd: float
    time_s: float  # the design's time budget on the front it belongs to
    nominal_time_s: float  # its time without failures
    tolerant_time_s: float  # its worst time over the failure cases (inf: some case fails)
    critical: str  # the failing case, else the slowest


@dataclass(frozen=True)
class FaultAnalysis:
    """What the fault-tolerance section reports for the first task with ``tolerate_failures``:
    its front beside the same task's front without failures, the critical case of each tolerant
    design, and the nominal-front designs that do not tolerate the loss."""

    task: str
    k: int
    tolerant: Front
    nominal: Front
    designs: list  # ToleranceVerdict per tolerant front point
    fragile: list  # ToleranceVerdict per nominal front point that does not tolerate k failures
    cases: int  # failure cases judged in all


def _tolerance_verdict(fault: FaultTable, point) -> ToleranceVerdict:
    r = design_row(fault, point)
    return ToleranceVerdict(_label(point), point.cost_usd, point.time_s, float(fault.nominal.at[r, "time_s"]),
                            float(fault.table.at[r, "time_s"]), fault.critical[r])


def fault_analysis(study: Study, catalog: Catalog, fronts: dict, *, runs: StudyRuns,
                   store: ResultStore) -> FaultAnalysis | None:
    """The first task with ``tolerate_failures`` (None without one, or when it was not solved):
    ``fronts`` maps task names to their solved fronts; the nominal front is solved here from the
    task's nominal table."""
    from milpdesign.model.errors import NoDesignError
    from milpdesign.tables.design_table import build_design_table

    task = next((t for t in study.tasks if t.tolerate_failures), None)
    if task is None or task.name not in fronts:
        return None
    tolerant_front = fronts[task.name]
    nominal = build_design_table(study, task, catalog, store, runs=runs)
    fault = fault_tolerant_table(study, task, catalog, store, nominal, runs)
    try:
        nominal_front = solve(DesignProblem(nominal, catalog, study.constraints), "milp")
    except NoDesignError:
        nominal_front = Front(tolerant_front.objectives, [])
    designs = [_tolerance_verdict(fault, p) for p in tolerant_front.points]
    fragile = [v for v in (_tolerance_verdict(fault, p) for p in nominal_front.points)
               if not math.isfinite(v.tolerant_time_s)]
    return FaultAnalysis(task.name, task.tolerate_failures, tolerant_front, nominal_front, designs, fragile,
                         sum(fault.cases))
