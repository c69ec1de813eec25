"""The lazy exact front (milpdesign.decisions.lazy_front): equal to the exhaustive front, point for
point, while simulating fewer rows; a too-high bound breaks it (the check cannot pass by luck)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import milpdesign as md
from milpdesign.decisions.lazy_front import lazy_front, solve_study_lazy, strictly_dominated
from milpdesign.decisions.study_fronts import solve_study
from milpdesign.model.catalog import load_catalog
from milpdesign.model.errors import InputError
from milpdesign.model.front import fronts_equal, read_front
from milpdesign.model.study import load_study
from milpdesign.tables.bounds import BOUND_EXTRA_COLUMNS
from milpdesign.tables.design_table import build_design_table
from milpdesign.tables.store_access import open_store, simulate_study
from milpdesign.tables.study_runs import StudyRuns

REPO = Path(__file__).resolve().parents[2]
MINI = REPO / "tests/data/mini.toml"
CATALOG = load_catalog()


def test_strict_dominance():
    by = np.array([[1.0, 1.0, 1.0]])
    points = np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 2.0], [0.5, 3.0, 3.0], [2.0, 2.0, 2.0]])
    assert strictly_dominated(points, by).tolist() == [False, True, False, True]  # a tie is not dominated


@pytest.fixture(scope="module")
def lazy_mini(tmp_path_factory):
    """The mini study solved lazily from an empty store, then simulated in full and solved exhaustively."""
    study = load_study(MINI)
    runs = StudyRuns.build(study, CATALOG)
    with open_store(tmp_path_factory.mktemp("lazy") / "cache") as store:
        lazy = solve_study_lazy(study, CATALOG, runs=runs, store=store, workers=1, cross_check=True)
        simulate_study(study, CATALOG, runs=runs, store=store, workers=1, progress=False)
        full = solve_study(study, CATALOG, runs=runs, store=store)
        tables = {t.name: build_design_table(study, t, CATALOG, store, runs=runs) for t in study.tasks}
        yield study, runs, store, lazy, full, tables


def test_lazy_fronts_equal_the_exhaustive_ones(lazy_mini):
    study, _, _, lazy, full, _ = lazy_mini
    labels = [t.name for t in study.tasks] + [c.name for c in study.comparisons]
    assert sorted(lazy.result.all_fronts) == sorted(full.all_fronts) == sorted(labels)
    assert lazy.result.cross_checked_by and not any(lazy.result.cross_check.values())  # MILP == antichain
    for label in labels:
        assert lazy.result.all_fronts[label].points
        assert fronts_equal(lazy.result.all_fronts[label], full.all_fronts[label]) == [], label


def test_lazy_simulates_fewer_rows_and_counts_them(lazy_mini):
    study, runs, _, lazy, _, _ = lazy_mini
    coverage_task = study.tasks[0].name
    f = lazy.fronts[coverage_task]
    assert f.simulated + sum(f.ruled_out.values()) == f.candidates == 3 * len(study.fleets(CATALOG))
    assert f.ruled_out["run bound"] > 0 and f.simulated < f.candidates
    detection = lazy.fronts[study.tasks[1].name]  # the run bound reads the exposure curves
    assert study.tasks[1].requirements[0].detect_k and detection.simulated < detection.candidates
    assert len(f.table) == f.simulated  # the partial design table
    assert lazy.population_runs == len(runs.nominal)
    assert lazy.simulated_runs < lazy.population_runs
    payload = lazy.to_json(CATALOG)["simulation"]
    assert payload["population_runs"] == lazy.population_runs and payload["simulated_runs"] == lazy.simulated_runs
    assert payload["fronts"][coverage_task]["ruled_out"] == f.ruled_out


def exact_bounds(table):
    """The simulated values themselves as a bound table: the tightest sound bound."""
    return table.assign(feasible=True, **dict.fromkeys(BOUND_EXTRA_COLUMNS, 0.0)).assign(
        time_s=table["time_s"].where(table["feasible"], 0.0))


def test_a_too_high_bound_breaks_exactness(lazy_mini):
    """With the simulated values as bounds the lazy front is exact and simulates little more than
    the front; raise one front row's bound and that row is ruled out, so the front differs."""
    study, runs, store, _, full, tables = lazy_mini
    task = study.tasks[0]
    table, front = tables[task.name], full.fronts[task.name]
    exact = lazy_front(study, task, CATALOG, study.constraints, runs=runs, store=store, bounds=exact_bounds(table),
                       read_stored=False)
    assert fronts_equal(exact.front, front) == []
    assert exact.simulated <= len(front.points) + 32  # the front and at most one filled batch
    rows = [(p, f) for p in study.planners for f in study.fleets(CATALOG)]
    knee = front.points[len(front.points) // 2]
    row = rows.index((knee.planner, knee.fleet))
    wrong = exact_bounds(table)
    for column in ("time_s", *(f"energy_wh_{t}" for t in CATALOG.robot_types)):
        wrong.loc[row, column] = 10 * float(table[column][row])
    broken = lazy_front(study, task, CATALOG, study.constraints, runs=runs, store=store, bounds=wrong,
                        read_stored=False, batch=1)
    assert fronts_equal(broken.front, front) != []


def test_lazy_refuses_what_it_cannot_solve_exactly():
    with pytest.raises(InputError, match="lazy"):
        md.solve(MINI, lazy=True, risk=0.9)
    study = load_study("cs1")
    from dataclasses import replace

    from milpdesign.model.side_constraints import side_constraints_from
    side = side_constraints_from({"same_battery_technology": True})
    sided = replace(study, constraints=replace(study.constraints, side=side))
    with pytest.raises(InputError, match="side constraints"):
        solve_study_lazy(sided, CATALOG)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["cs1", "harbour"])  # a rectangle and a polygon map
def test_lazy_bundled_study_equals_the_committed_front(tmp_path, name):
    """From an empty store: the lazy front of the first task is the committed (exhaustive)
    front.csv, point for point, with at most 40 % of the runs simulated."""
    lazy = md.solve_lazy(name, cache=tmp_path / "cache", workers=2)
    committed = read_front(REPO / "reports" / name / "front.csv")
    assert fronts_equal(lazy.result.fronts[md.load_study(name).tasks[0].name], committed) == []
    assert lazy.simulated_runs <= 0.4 * lazy.population_runs


@pytest.mark.parametrize("objectives, budgets", [(("cost_usd", "time_s"), {}), (("energy_wh", "time_s"), {}),
                                                 (("cost_usd", "energy_wh", "time_s"), {"max_time_s": 300.0}),
                                                 (("cost_usd", "energy_wh", "time_s"), {"max_cost_usd": 2500.0})])
def test_lazy_equals_exhaustive_on_two_objectives_and_under_budgets(lazy_mini, objectives, budgets):
    from milpdesign.model.problem import DesignProblem
    from milpdesign.solvers import solve

    study, runs, store, _, _, tables = lazy_mini
    constraints = study.constraints.with_budgets(**budgets)
    for task in study.tasks:
        exhaustive = solve(DesignProblem(tables[task.name], CATALOG, constraints), "milp", objectives)
        lazy = lazy_front(study, task, CATALOG, constraints, runs=runs, store=store, objectives=objectives,
                          read_stored=False)
        assert fronts_equal(lazy.front, exhaustive) == [], (task.name, objectives, budgets)
        assert lazy.simulated < lazy.candidates


def test_solve_lazy_on_the_command_line_answers_the_exhaustive_fronts(lazy_mini, tmp_path, capsys):
    """``milpdesign solve --lazy --json`` on an empty store: the same fronts as the exhaustive solve,
    and the simulation object with the population and the runs the answer rests on."""
    import json

    from milpdesign.cli import main

    _study, runs, _, _, full, _ = lazy_mini
    assert main(["solve", str(MINI), "--lazy", "--json", "-q", "--workers", "1", "--cache", str(tmp_path / "c")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["simulation"]["population_runs"] == len(runs.nominal) > out["simulation"]["simulated_runs"]
    for label, front in full.all_fronts.items():
        entry = out["fronts"].get(label) or out["comparisons"][label]
        assert [(p["cost_usd"], p["time_s"]) for p in entry["points"]] == [(p.cost_usd, p.time_s) for p in front.points]
    assert main(["solve", str(MINI), "--lazy", "--risk", "0.9", "--cache", str(tmp_path / "c")]) == 2
    assert "--lazy" in capsys.readouterr().err
