"""Design tables over sampled missions: the runs of every scenario and one table per scenario.

A study with ``[uncertainty] scenarios = N`` (milpdesign.model.uncertainty) simulates, for every
(planner, fleet, map) of :func:`milpdesign.tables.design_table.study_runs`, the nominal run and N
sampled missions (:func:`simulation.scenarios.sample_scenario` on the run's robots and nominal
starts). :func:`study_specs` lists them nominal first, then its scenarios, so the runs that fly
one plan arrive together and a worker plans once (``simulation.run.plan_run``).

:func:`scenario_tables` reads the store back as a :class:`ScenarioTables`: the nominal design
table and, per scenario, the design table of that mission (same columns and row order, built by
:func:`~milpdesign.tables.design_table.build_design_table` from the scenario's runs), plus per
row and scenario what happened to the fleet: how many of its robots dropped out before the
mission ended and its slowest robot's speed factor (the report's "why": dropout or wind). The
risk solver (milpdesign.solvers.risk) picks time budgets and batteries over these tables.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from simulation.run import RunSpec
from simulation.scenarios import sample_scenario

from milpdesign.model.catalog import Catalog
from milpdesign.model.study import Study, Task
from milpdesign.tables.design_table import build_design_table, study_runs


def scenario_spec(study: Study, spec: RunSpec, index: int) -> RunSpec:
    """Mission ``index`` of the nominal run ``spec``: its map (targets resampled when asked), the
    starts the planner gets, and the execution perturbations."""
    draw = sample_scenario(study.uncertainty, index, spec.world, [r.kind for r in spec.robots], spec.starts_xy)
    return replace(spec, world=draw.world, starts_xy=draw.starts_xy, scenario=draw.scenario)


def scenario_runs(study: Study, catalog: Catalog, maps: list[str] | None = None) -> list[list[tuple]]:
    """Per scenario index, the (fleet, planner, map, spec) of that mission, in study_runs order."""
    nominal = study_runs(study, catalog, maps)
    return [[(f, p, m, scenario_spec(study, s, i)) for f, p, m, s in nominal]
            for i in range(study.uncertainty.scenarios)]


def study_specs(study: Study, catalog: Catalog) -> list[RunSpec]:
    """Every run the study needs: each nominal run followed by its N missions (N = 0: exactly the
    nominal runs, in today's order)."""
    out = []
    for *_, spec in study_runs(study, catalog):
        out.append(spec)
        out.extend(scenario_spec(study, spec, i) for i in range(study.uncertainty.scenarios))
    return out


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

    @property
    def n_scenarios(self) -> int:
        return len(self.tables)

    def times_s(self) -> np.ndarray:
        """(rows, N) mission time per row and scenario (inf where the mission fails)."""
        return np.column_stack([t["time_s"].to_numpy(float) for t in self.tables])

    def energies_wh(self, robot_types) -> np.ndarray:
        """(rows, N, types) energy per robot of each type per row and scenario."""
        return np.stack([np.column_stack([t[f"energy_wh_{rt}"].to_numpy(float) for rt in robot_types])
                         for t in self.tables], axis=1)


def scenario_tables(study: Study, task: Task, catalog: Catalog, store, nominal: pd.DataFrame | None = None
                    ) -> ScenarioTables:
    """The task's tables over every scenario of the study (no simulation: MissingResultsError
    names what is missing). ``nominal`` reuses an already built nominal table."""
    maps = sorted({r.map for r in task.requirements})
    if nominal is None:
        nominal = build_design_table(study, task, catalog, store)
    per_scenario = scenario_runs(study, catalog, maps)
    tables = tuple(build_design_table(study, task, catalog, store, runs=runs) for runs in per_scenario)
    row_of = {key: r for r, key in enumerate(dict.fromkeys((p, f) for f, p, _, _ in per_scenario[0]))} \
        if per_scenario else {}
    shape = (len(nominal), len(tables))
    nominal_s = nominal["time_s"].to_numpy(float)
    dropped, speed_min = np.zeros(shape, int), np.ones(shape)
    for i, (runs, table) in enumerate(zip(per_scenario, tables)):
        times = table["time_s"].to_numpy(float)
        for fleet, planner, _, spec in runs:
            r = row_of[(planner, fleet)]
            speed_min[r, i] = min(speed_min[r, i], min(spec.scenario.speed_factors))
        for fleet, planner, _, spec in runs:
            r = row_of[(planner, fleet)]
            end_s = times[r] if math.isfinite(times[r]) else nominal_s[r] / speed_min[r, i]
            dropped[r, i] = max(dropped[r, i], sum(1 for d in spec.scenario.dropout_s if d < end_s))
    return ScenarioTables(task, nominal, tables, dropped, speed_min)
