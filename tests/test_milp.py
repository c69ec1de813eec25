"""The MILP model: exact single queries against a filter of the enumeration, extraction, re-solves."""
from __future__ import annotations

import math

import numpy as np
import pytest

from milpdesign.catalog import load_catalog
from milpdesign.solvers.enumeration import candidate_points
from milpdesign.front import evaluate_design
from milpdesign.solvers.milp_model import DesignMILP, model_tables
from milpdesign.problem import OBJECTIVES, Constraints, DesignProblem
from tests.synthetic import synthetic_design_table
from tests.test_enumerate import aerial_m, make_table

CATALOG = load_catalog()


@pytest.fixture(scope="module")
def problem():
    return DesignProblem(synthetic_design_table(CATALOG, seed=7, n_rows=200, infeasible_fraction=0.2), CATALOG)


@pytest.fixture(scope="module")
def milp(problem):
    return DesignMILP(problem)


@pytest.fixture(scope="module")
def candidates(problem):
    return candidate_points(problem)[1]


def best_of(candidates, objective, bounds):
    ok = [p for p in candidates if all(getattr(p, j) <= b for j, b in bounds.items())]
    return min(getattr(p, objective) for p in ok) if ok else None


def test_model_tables_one_option_per_group_and_battery():
    table = synthetic_design_table(CATALOG, seed=0, max_per_type=2)
    tables = model_tables(DesignProblem(table, CATALOG))
    assert len(tables.rows) == len(table)
    assert len(tables.groups) == 3 * 2 * 2  # types x counts x variants
    assert len(tables.options) == len(tables.groups) * len(CATALOG.batteries)
    # aerial_m V1 battery budget 3.6 kg: LiPo (250 Wh/kg) holds at most 900 Wh.
    lipo = tables.options[(tables.options.robot_type == "aerial_m") & (tables.options.variant == "V1")
                          & (tables.options.battery == "LiPo")]
    assert lipo.max_capacity_wh.to_numpy() == pytest.approx(900.0, rel=1e-8)


def test_single_queries_equal_the_filtered_enumeration(problem, milp, candidates):
    times = np.quantile([p.time_s for p in candidates], [0.05, 0.3, 0.7])
    costs = np.quantile([p.cost_usd for p in candidates], [0.2, 0.6])
    queries = [("cost_usd", {})] + [("cost_usd", {"time_s": float(t)}) for t in times]
    queries += [("energy_wh", {"cost_usd": float(c)}) for c in costs]
    queries += [("time_s", {"cost_usd": float(costs[1]), "energy_wh": 2000.0}), ("time_s", {})]
    for objective, bounds in queries:
        expected = best_of(candidates, objective, bounds)
        point = milp.minimize(objective, bounds)
        assert getattr(point, objective) == pytest.approx(expected, rel=1e-9), (objective, bounds)
        assert all(getattr(point, j) <= b for j, b in bounds.items())
        # Lexicographic second stage: no design meeting the bounds dominates the answer.
        for p in candidates:
            if all(getattr(p, j) <= b for j, b in bounds.items()):
                v, w = np.array(p.objectives()), np.array(point.objectives())
                assert not (np.all(v <= w) and np.any(v < w)), (objective, bounds, p, point)


def test_points_reproduce_through_the_resource_model(problem, milp):
    for objective in OBJECTIVES:
        point = milp.minimize(objective, {"time_s": 2000.0})
        assert evaluate_design(CATALOG, point.planner, point.types, point.time_s) == point
        row = problem.table[(problem.table.time_s == point.time_s) & (problem.table.planner == point.planner)]
        for t, d in point.types.items():  # C_t is the row's energy exactly, not a solver float
            assert d.capacity_wh == (float(row.iloc[0][f"energy_wh_{t}"]) if d.count else 0.0)


def test_query_without_a_design_returns_none(milp):
    assert milp.minimize("cost_usd", {"time_s": 1.0}) is None
    assert milp.minimize("time_s", {"cost_usd": 10.0}) is None


def test_re_solves_reuse_the_model_and_are_order_independent(milp):
    model, solves = milp.model, milp.n_solves
    first = milp.minimize("cost_usd", {"time_s": 900.0})
    milp.minimize("energy_wh", {"cost_usd": 8000.0})
    again = milp.minimize("cost_usd", {"time_s": 900.0})
    assert again == first and milp.model is model
    assert milp.n_solves == solves + 6  # two stages per query


def test_fix_pins_design_fields(problem, milp, candidates):
    agd = milp.minimize("time_s", fix={"planner": "AGD", "n_ground": 0})
    expected = min(p.time_s for p in candidates if p.planner == "AGD" and p.types["ground"].count == 0)
    assert agd.planner == "AGD" and agd.types["ground"].count == 0 and agd.time_s == expected
    v2 = milp.minimize("cost_usd", fix={"actuation_aerial_l": "V2", "n_aerial_l": 2})
    assert (v2.types["aerial_l"].count, v2.types["aerial_l"].actuation) == (2, "V2")
    with pytest.raises(ValueError):
        milp.minimize("cost_usd", fix={"colour_ground": "red"})
    assert milp.minimize("cost_usd") == milp.minimize("cost_usd", fix={})  # fixes are undone


def test_fixed_battery_is_used_and_priced():
    milp = DesignMILP(DesignProblem(make_table(aerial_m(1, 100.0)), CATALOG))
    assert milp.minimize("cost_usd").types["aerial_m"].battery == "NiH2"
    lipo = milp.minimize("cost_usd", fix={"battery_aerial_m": "LiPo"})
    assert lipo.types["aerial_m"].battery == "LiPo" and lipo.cost_usd == pytest.approx(640.0, rel=1e-12)


def test_cheapest_battery_too_heavy_and_no_battery_at_all():
    # Row 0 needs 200 Wh: NiH2 (cheapest per Wh) weighs 4.4 kg > 3.6 kg, NiMH fits. Row 1 would be
    # the fastest but 1000 Wh fit no battery under m_max; row 2 is infeasible in simulation.
    table = make_table(aerial_m(1, 200.0, time_s=300.0), aerial_m(1, 1000.0, time_s=100.0),
                       aerial_m(1, 5.0, time_s=math.inf, feasible=False, reason="coverage"))
    milp = DesignMILP(DesignProblem(table, CATALOG))
    fastest = milp.minimize("time_s")
    assert fastest.time_s == 300.0 and fastest.types["aerial_m"].battery == "NiMH"
    assert fastest.cost_usd == pytest.approx(600 + 200 / 3.41, rel=1e-12)
    assert milp.minimize("cost_usd") == fastest


def test_fleet_limits_are_model_constraints_not_a_row_filter():
    table = synthetic_design_table(CATALOG, seed=8, n_rows=150)
    constraints = Constraints(fixed_planner="DARP", max_total=4, allowed_types=("aerial_m", "ground"),
                              fixed_actuation={"ground": "V2"}, max_time_s=3000.0)
    problem = DesignProblem(table, CATALOG, constraints)
    milp = DesignMILP(problem)
    assert len(milp.model.z) == len(table)  # every row is in the model
    for name in ("planner_limit", "allowed_types", "fixed_actuation_ground", "max_total", "budget_time_s"):
        assert hasattr(milp.model, name)
    candidates = candidate_points(problem)[1]
    for objective in OBJECTIVES:
        assert getattr(milp.minimize(objective), objective) == pytest.approx(
            best_of(candidates, objective, {}), rel=1e-9)


def test_rejected_answers_are_barred_and_re_solved(problem, milp, candidates):
    cheapest = min(candidates, key=lambda p: p.cost_usd)
    retries = milp.n_retries
    row, point = milp.best_row({"cost_usd": 1.0}, accept=lambda p: p.planner != cheapest.planner)
    assert point.planner != cheapest.planner and milp.n_retries > retries
    assert point.cost_usd == pytest.approx(
        min(p.cost_usd for p in candidates if p.planner != cheapest.planner), rel=1e-9)
    assert milp.minimize("cost_usd").planner == cheapest.planner  # barred rows are released


def test_bad_input_is_rejected():
    with pytest.raises(ValueError, match="actuation_aerial_m"):
        DesignMILP(DesignProblem(make_table(aerial_m(1, 100.0, variant="V9")), CATALOG))
    milp = DesignMILP(DesignProblem(make_table(aerial_m(1, 100.0)), CATALOG))
    with pytest.raises(ValueError, match="unknown objective"):
        milp.minimize("mass_kg")
    with pytest.raises(ValueError, match="unknown objective"):
        milp.minimize("cost_usd", {"speed": 1.0})
