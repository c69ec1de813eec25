"""Lower bounds per design-table row (milpdesign.tables.bounds): never above the simulated value.

Checked against every committed design table of the bundled studies (physics bound: no
simulation), against the simulated runs of the mini study (both bounds), against fleets and maps
drawn by hypothesis (both bounds), and, slow, the run bound on every Case Study I row.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from simulation.model import MapSpec
from simulation.run import RunSpec, execute_plan, plan_run, simulate

from milpdesign.api.jobs import ALL_STUDIES
from milpdesign.decisions.lazy_front import lower_bound_points
from milpdesign.model.catalog import load_catalog
from milpdesign.model.problem import DesignProblem
from milpdesign.model.study import Requirement, load_study
from milpdesign.solvers.row_design import row_objectives
from milpdesign.tables.bounds import (
    coarse_coverage_time_bound_s,
    coverage_time_bound_s,
    physics_bounds,
    run_bound_parts,
    run_bounds,
)
from milpdesign.tables.design_table import build_design_table
from milpdesign.tables.store_access import open_store, simulate_study
from milpdesign.tables.study_runs import StudyRuns

REPO = Path(__file__).resolve().parents[2]
CATALOG = load_catalog()
TYPES = CATALOG.robot_types


def committed_table(name: str) -> pd.DataFrame:
    table = pd.read_csv(REPO / "reports" / name / "design_table.csv", keep_default_na=False,
                        dtype={f"actuation_{t}": str for t in TYPES})
    table["time_s"] = table["time_s"].astype(float)
    table["feasible"] = table["feasible"].astype(str) == "True"
    return table


def violations(bounds: pd.DataFrame, table: pd.DataFrame, constraints) -> list[str]:
    """Rows where a bound exceeds the simulated value: time, a type's energy, or an objective."""
    assert list(bounds["planner"]) == list(table["planner"])
    for t in TYPES:
        assert (bounds[f"n_{t}"].to_numpy() == table[f"n_{t}"].to_numpy()).all()
    feasible = table["feasible"].to_numpy()
    out = [f"row {i}: time bound {bounds['time_s'][i]} > {table['time_s'][i]}"
           for i in np.flatnonzero(feasible & (bounds["time_s"].to_numpy() > table["time_s"].to_numpy()))]
    for t in TYPES:
        above = feasible & (bounds[f"energy_wh_{t}"].to_numpy() > table[f"energy_wh_{t}"].to_numpy())
        out += [f"row {i}: energy bound of {t} above the simulated one" for i in np.flatnonzero(above)]
    lb, _ = lower_bound_points(bounds, CATALOG, constraints)
    truth = row_objectives(DesignProblem(table, CATALOG, constraints)).matrix()
    built = np.isfinite(truth).all(axis=1)
    above = built & (lb > truth).any(axis=1)
    out += [f"row {i}: lower-bound point {lb[i]} not below {truth[i]}" for i in np.flatnonzero(above)]
    return out


@pytest.mark.parametrize("name", ALL_STUDIES)
def test_physics_bound_below_every_committed_row(name):
    study = load_study(name)
    table = committed_table(name)
    rows = [(p, f) for p in study.planners for f in study.fleets(CATALOG)]
    assert violations(physics_bounds(study, study.tasks[0], CATALOG, rows), table, study.constraints) == []


def test_a_too_high_bound_is_caught():
    """The check above can fail: the simulated table itself, one time raised by 1 %, is flagged."""
    study, table = load_study("cs1"), committed_table("cs1")
    bounds = table.assign(fleet_energy_wh=0.0, fleet_battery_usd=0.0)
    assert violations(bounds, table, study.constraints) == []  # the simulated values bound themselves
    bounds.loc[7, "time_s"] *= 1.01
    assert len(violations(bounds, table, study.constraints)) == 2  # the time and the time objective


@pytest.fixture(scope="module")
def mini(tmp_path_factory):
    study = load_study(REPO / "tests/data/mini.toml")
    runs = StudyRuns.build(study, CATALOG)
    store = open_store(tmp_path_factory.mktemp("bounds") / "cache")
    simulate_study(study, CATALOG, runs=runs, store=store, workers=1, progress=False)
    yield study, runs, store
    store.close()


def test_both_bounds_below_every_mini_row(mini):
    study, runs, store = mini
    specs = {(p, f, m): s for f, p, m, s in runs.nominal}
    rows = [(p, f) for p in study.planners for f in study.fleets(CATALOG)]
    for task in study.tasks:
        table = build_design_table(study, task, CATALOG, store, runs=runs)
        maps = [r.map for r in task.requirements]
        physics = physics_bounds(study, task, CATALOG, rows)
        sharp = run_bounds(study, task, CATALOG, rows, lambda p, f, maps=maps: {m: specs[(p, f, m)] for m in maps})
        assert violations(physics, table, study.constraints) == []
        assert violations(sharp, table, study.constraints) == []
        assert (sharp["time_s"] >= physics["time_s"]).all()  # the run bound is the sharper one
        assert (sharp["time_s"] > 1.5 * physics["time_s"]).mean() > 0.5


PLANNERS = ("AGD", "DARP", "MRTA")
ROBOTS = [(t, v) for t in TYPES for v in CATALOG.variants(t)]


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(width=st.integers(40, 160), height=st.integers(40, 160), cell=st.sampled_from([2.0, 3.0, 4.0]),
       planner=st.sampled_from(PLANNERS), picks=st.lists(st.sampled_from(ROBOTS), min_size=1, max_size=3),
       coverage=st.sampled_from([0.5, 0.8, 0.9, 0.95, 0.99, 1.0]),
       targets=st.lists(st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0)), max_size=3),
       detect=st.tuples(st.integers(0, 3), st.sampled_from([0.5, 0.9, 0.99])))
def test_bounds_below_simulated_runs_on_drawn_maps_and_fleets(width, height, cell, planner, picks, coverage, targets,
                                                              detect):
    world = MapSpec("drawn", float(width), float(height), targets_xy=tuple((x * width, y * height) for x, y in targets))
    robots = [CATALOG.robot_spec(t, v) for t, v in picks]
    target = min(1.0, coverage + 0.02) if planner == "MRTA" else None
    spec = RunSpec.build(world, planner, robots, cell_m=cell, coverage_target=target)
    result = simulate(spec)
    assert result.ok, result.error
    k, delta = min(detect[0], len(targets)), detect[1]
    simulated_s = max(result.evaluation.time_to_coverage_s(coverage), result.evaluation.time_to_detect_s(k, delta))
    requirement = Requirement("drawn", coverage=coverage, detect_k=k or None, detect_delta=delta if k else None)
    assert coverage_time_bound_s(robots, world, cell, coverage) <= simulated_s
    trajectories = execute_plan(spec, plan_run(spec))
    time_s, energy, _, _ = run_bound_parts(robots, trajectories, world, cell, requirement)
    assert time_s <= simulated_s
    if math.isinf(time_s):
        assert math.isinf(simulated_s)
    for t, e in energy.items():
        assert e <= max(r.energy_at_wh(simulated_s) for r in result.robots if r.robot_type == t)


def test_coarse_bound_is_the_raster_time_when_no_coarser_raster_tiles():
    """An odd raster cannot tile into 2 x 2 blocks: the bound falls back to the raster itself
    with slightly grown disks, so it is at most the simulated time and close to it."""
    world = MapSpec("odd", 62.0, 50.0)  # 31 x 25 cells of 2 m
    robots = [CATALOG.robot_spec("ground", "V1")]
    spec = RunSpec.build(world, "AGD", robots)
    simulated_s = simulate(spec).evaluation.time_to_coverage_s(0.9)
    bound_s = coarse_coverage_time_bound_s(robots, execute_plan(spec, plan_run(spec)), world, 2.0, 0.9)
    assert 0.9 * simulated_s <= bound_s <= simulated_s


@pytest.mark.slow
@pytest.mark.parametrize("name", ["cs1", "harbour", "great-lawn"])
def test_run_bound_below_every_committed_row(name):
    """The run bound (plan + execute every row) under the committed design table of a rectangle
    (2 x 2 blocks) and of two polygon maps (great-lawn's raster does not tile: blocks of one cell)."""
    study = load_study(name)
    task = study.tasks[0]
    specs = {(p, f): s for f, p, m, s in StudyRuns.build(study, CATALOG).nominal if m == task.requirements[0].map}
    rows = [(p, f) for p in study.planners for f in study.fleets(CATALOG)]
    bounds = run_bounds(study, task, CATALOG, rows, lambda p, f: {task.requirements[0].map: specs[(p, f)]})
    assert violations(bounds, committed_table(name), study.constraints) == []
