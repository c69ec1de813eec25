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
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import pandas as pd

from milpdesign.model.catalog import Catalog
from milpdesign.model.errors import InputError
from milpdesign.model.front import Front
from milpdesign.model.study import Study, Task
from milpdesign.model.uncertainty import CONFIDENCE, RISK, min_scenarios
from milpdesign.solvers.risk import mission_success, needed_successes, risk_design_table, wilson_interval
from milpdesign.tables.risk_table import ScenarioTables, scenario_tables
from milpdesign.tables.store_access import open_store, select_tasks, with_coverage

log = logging.getLogger(__name__)


def check_risk(risk: float | None) -> float | None:
    """``risk`` itself, or InputError (field '--risk') outside (0, 1]."""
    if risk is not None and RISK.problem(risk):
        raise InputError("--risk", RISK.problem(risk))
    return risk


def task_risk(study: Study, task: Task, risk: float | None) -> float | None:
    """The risk level ``task`` is solved at: ``risk`` if given, else the task's own; None (nominal)
    when the study samples no missions (a level asked for is then reported and ignored)."""
    level = task.risk if risk is None else risk
    if level is not None and study.uncertainty.scenarios == 0:
        log.warning("%s: risk %g ignored: the study samples no missions ([uncertainty] scenarios = 0)",
                    task.name, level)
        return None
    return level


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
                   risk: float | None = None) -> tuple[dict, dict]:
    """(design table per task, TableAtRisk per task solved at a risk level) from the store: the
    nominal table for tasks without a level (:func:`milpdesign.tables.store_access.study_tables`)."""
    from milpdesign.tables.design_table import build_design_table

    check_risk(risk)
    tables, at_risk = {}, {}
    with open_store(cache_dir) as store:
        for t in (with_coverage(t, coverage) for t in select_tasks(study, task)):
            nominal = build_design_table(study, t, catalog, store)
            level = task_risk(study, t, risk)
            if level is None:
                tables[t.name] = nominal
                continue
            missions = scenario_tables(study, t, catalog, store, nominal)
            table = risk_design_table(missions, level, catalog.robot_types)
            tables[t.name] = table
            at_risk[t.name] = TableAtRisk(level, table, missions)
            warning = sample_warning(level, missions.n_scenarios)
            if warning:
                log.warning("%s: %s", t.name, warning)
    return tables, at_risk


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
