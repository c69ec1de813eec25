"""The MILP model: exact single queries against a filter of the enumeration, extraction, re-solves."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from tests.support.synthetic import synthetic_design_table
from tests.support.tables import aerial_m, make_table

from milpdesign.model.catalog import load_catalog
from milpdesign.model.errors import InputError, NoDesignError
from milpdesign.model.front import evaluate_design
from milpdesign.model.objectives import OBJECTIVES
from milpdesign.model.problem import Constraints, DesignProblem
from milpdesign.model.resources import InfeasibleRobot
from milpdesign.solvers.antichain import solve_antichain
from milpdesign.solvers.enumeration import candidate_points, solve_enumerate
from milpdesign.solvers.epsilon_sweep import solve_milp
from milpdesign.solvers.milp_model import DesignMILP
from milpdesign.solvers.row_design import row_point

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


def test_model_is_one_binary_per_row_with_exact_objective_coefficients():
    table = synthetic_design_table(CATALOG, seed=0, max_per_type=2, infeasible_fraction=0.2)
    milp = DesignMILP(DesignProblem(table, CATALOG))
    h, n = milp.highs, len(table)
    assert h.getNumCol() == n + 3 and sorted(milp.row_index) == ["def_cost_usd", "def_energy_wh", "def_time_s",
                                                                  "one_row"]
    lp = h.getLp()
    assert all(int(x) == 1 for x in lp.integrality_[:n])  # z binary (kInteger on [0, 1])
    for r in range(0, n, 7):  # the coefficient of z_r in def_<j> is -(row r's exact value of j)
        _, rows, values = h.getColEntries(r)
        entries = dict(zip(rows.tolist(), values.tolist()))
        try:
            point = row_point(milp.problem, r)
        except InfeasibleRobot:
            point = None
        if point is None or not table.iloc[r]["feasible"]:
            assert lp.col_upper_[r] == 0.0  # no design: z_r is fixed at 0 in the model itself
            continue
        for j in OBJECTIVES:
            assert -entries[milp.row_index[f"def_{j}"]] == getattr(point, j)  # bit for bit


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
    model, queries = milp.highs, milp.n_solves + milp.n_singletons
    first = milp.minimize("cost_usd", {"time_s": 900.0})
    milp.minimize("energy_wh", {"cost_usd": 8000.0})
    again = milp.minimize("cost_usd", {"time_s": 900.0})
    assert again == first and milp.highs is model
    assert milp.n_solves + milp.n_singletons == queries + 6  # two stages per query, none empty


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
    assert milp.highs.getNumCol() == len(table) + 3  # every row is in the model
    for name in ("limit_planner_limit", "limit_allowed_types", "limit_fixed_actuation_ground", "limit_max_total",
                 "budget_time_s"):
        assert name in milp.row_index
    candidates = candidate_points(problem)[1]
    for objective in OBJECTIVES:
        assert getattr(milp.minimize(objective), objective) == pytest.approx(
            best_of(candidates, objective, {}), rel=1e-9)


def test_a_suboptimal_solver_answer_is_caught_by_the_exact_certificate(problem, candidates, monkeypatch):
    milp = DesignMILP(problem)
    honest = milp._run
    calls = []

    def worst_first(left, f_upper, w, start):  # first answer: the worst row left, as a broken solver might
        calls.append(1)
        if len(calls) == 1:
            return int(left[np.argmax(milp.values[left] @ w)])
        return honest(left, f_upper, w, start)

    monkeypatch.setattr(milp, "_run", worst_first)
    row = milp.solve_row({"cost_usd": 1.0})
    assert milp.n_retries == 1 and len(calls) == 2
    assert milp.values[row, 0] == min(p.cost_usd for p in candidates)


def test_strict_bounds_are_exact_to_the_last_bit():
    # Row 1 is one ulp faster than row 0 and dearer: min cost with time < t(row 0) must pick row 1,
    # and min cost with time < t(row 1) must find nothing. No epsilon can be used here.
    t = 500.0
    table = make_table(aerial_m(1, 100.0, time_s=t), aerial_m(1, 120.0, time_s=float(np.nextafter(t, 0))))
    milp = DesignMILP(DesignProblem(table, CATALOG))
    assert milp.solve_row({"cost_usd": 1.0}, strict={"time_s": t}) == 1
    assert milp.solve_row({"cost_usd": 1.0}, strict={"time_s": float(np.nextafter(t, 0))}) is None
    assert milp.solve_row({"cost_usd": 1.0}, upper={"time_s": t}) == 0
    front = solve_milp(DesignProblem(table, CATALOG), ("cost_usd", "time_s"))
    assert len(front.points) == 2


def test_empty_design_table_answers_like_the_other_solvers():
    problem = DesignProblem(make_table(), CATALOG)
    for solver in (solve_milp, solve_enumerate, solve_antichain):
        with pytest.raises(NoDesignError, match="the design table is empty"):
            solver(problem)
    assert DesignMILP(problem).minimize("cost_usd") is None


def test_a_catalog_value_too_large_for_the_model_is_named():
    actuation = tuple(replace(a, cost_usd=1e308) if (a.robot_type, a.variant) == ("aerial_m", "V1") else a
                      for a in CATALOG.actuation)
    catalog = replace(CATALOG, actuation=actuation)
    problem = DesignProblem(make_table(aerial_m(1, 100.0), aerial_m(1, 100.0, variant="V2")), catalog)
    with pytest.raises(InputError) as error:
        solve_milp(problem)
    message = str(error.value)
    assert "catalog value too large: aerial_m V1 cost_usd = 1e+308" in message and "actuation.csv" in message
    assert "\n" not in message
    # Within the model's range nothing is refused: 1e12 USD is a (silly but) representable cost.
    actuation = tuple(replace(a, cost_usd=1e12) if (a.robot_type, a.variant) == ("aerial_m", "V1") else a
                      for a in CATALOG.actuation)
    front = solve_milp(DesignProblem(problem.table, replace(CATALOG, actuation=actuation)))
    assert [p.types["aerial_m"].actuation for p in front.points] == ["V2"]


def test_bad_input_is_rejected():
    with pytest.raises(ValueError, match="actuation_aerial_m"):
        DesignMILP(DesignProblem(make_table(aerial_m(1, 100.0, variant="V9")), CATALOG))
    milp = DesignMILP(DesignProblem(make_table(aerial_m(1, 100.0)), CATALOG))
    with pytest.raises(ValueError, match="unknown objective"):
        milp.minimize("mass_kg")
    with pytest.raises(ValueError, match="unknown objective"):
        milp.minimize("cost_usd", {"speed": 1.0})
