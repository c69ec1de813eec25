"""Design tables over sampled missions: the runs of every scenario and one table per scenario.

A study with ``[uncertainty] scenarios = N`` (milpdesign.model.uncertainty) simulates, for every
nominal run, N sampled missions (:class:`milpdesign.tables.study_runs.StudyRuns`).

:func:`scenario_tables` reads the store back as a :class:`ScenarioTables`: the nominal design
table and, per scenario, the design table of that mission (same columns and row order, built by
:func:`~milpdesign.tables.design_table.build_design_table` from the scenario's runs), plus per
row and scenario what happened to the fleet: how many of its robots dropped out before the
mission ended and its slowest robot's speed factor (the report's "why": dropout or wind). The
risk solver (milpdesign.solvers.risk) picks time budgets and batteries over these tables.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from milpdesign.model.catalog import Catalog
from milpdesign.model.study import Study, Task
from milpdesign.tables.design_table import build_design_table
from milpdesign.tables.study_runs import StudyRuns


@dataclass(frozen=True)
class ScenarioTables:
    """A task's nominal design table and its tables over the N sampled missions.

    ``tables[i]`` is mission i's design table (rows aligned with ``nominal``); ``dropped[r, i]``
    the robots of row r that stopped (dropout) before mission i ended, or, when it failed, before
    the nominal mission time stretched by the slowest robot's speed factor (when it would have
    ended: an attribution for the report, not part of any decision); ``speed_min[r, i]`` the
    lowest speed factor of row r's robots in mission i (over the task's maps)."""

    task: Task
    nominal: pd.DataFrame
    tables: tuple[pd.DataFrame, ...]
    dropped: np.ndarray
    speed_min: np.ndarray
    _stacked: dict = field(default_factory=dict, init=False, repr=False, compare=False)  # the arrays below

    @property
    def n_scenarios(self) -> int:
        return len(self.tables)

    def times_s(self) -> np.ndarray:
        """(rows, N) mission time per row and scenario (inf where the mission fails); read-only,
        stacked once (every front point's rating reads it)."""
        return self._stack("time_s", lambda t: t["time_s"].to_numpy(float))

    def energies_wh(self, robot_types) -> np.ndarray:
        """(rows, N, types) energy per robot of each type per row and scenario; read-only, stacked
        once per ``robot_types``."""
        robot_types = tuple(robot_types)
        return self._stack(("energy_wh", robot_types), lambda t: np.column_stack(
            [t[f"energy_wh_{rt}"].to_numpy(float) for rt in robot_types]))

    def _stack(self, key, column) -> np.ndarray:
        """``column`` of every mission table, stacked along axis 1 (scenarios), once per ``key``."""
        if key not in self._stacked:
            stacked = np.stack([column(t) for t in self.tables], axis=1)
            stacked.setflags(write=False)
            self._stacked[key] = stacked
        return self._stacked[key]


def scenario_tables(study: Study, task: Task, catalog: Catalog, store, nominal: pd.DataFrame | None = None, *,
                    runs: StudyRuns | None = None) -> ScenarioTables:
    """The task's tables over every scenario of the study (no simulation: MissingResultsError
    names what is missing). ``nominal`` reuses an already built nominal table; ``runs``: the
    job's runs (None builds them)."""
    maps = sorted({r.map for r in task.requirements})
    runs = runs or StudyRuns.build(study, catalog)
    if nominal is None:
        nominal = build_design_table(study, task, catalog, store, runs=runs)
    per_scenario = runs.missions_on_maps(maps)
    tables = tuple(build_design_table(study, task, catalog, store, runs=runs) for runs in per_scenario)
    row_of = {key: r for r, key in enumerate(dict.fromkeys((p, f) for f, p, _, _ in per_scenario[0]))} \
        if per_scenario else {}
    shape = (len(nominal), len(tables))
    nominal_s = nominal["time_s"].to_numpy(float)
    dropped, speed_min = np.zeros(shape, int), np.ones(shape)
    for i, (mission, table) in enumerate(zip(per_scenario, tables)):
        times = table["time_s"].to_numpy(float)
        for fleet, planner, _, spec in mission:
            assert spec.scenario is not None  # every run of a mission carries its perturbations
            r = row_of[(planner, fleet)]
            speed_min[r, i] = min(speed_min[r, i], min(spec.scenario.speed_factors))
        for fleet, planner, _, spec in mission:
            r = row_of[(planner, fleet)]
            end_s = times[r] if math.isfinite(times[r]) else nominal_s[r] / speed_min[r, i]
            assert spec.scenario is not None
            dropped[r, i] = max(dropped[r, i], sum(d < end_s for d in spec.scenario.dropout_s))
    return ScenarioTables(task, nominal, tables, dropped, speed_min)
