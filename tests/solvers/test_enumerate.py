"""The enumeration reference: closed-form batteries, nondominated filter, tie rule, infeasibility reasons."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tests.support.synthetic import synthetic_design_table
from tests.support.tables import aerial_m, make_table

from milpdesign.model.catalog import load_catalog
from milpdesign.model.errors import NoDesignError
from milpdesign.model.front import evaluate_design
from milpdesign.model.objectives import check_objectives
from milpdesign.model.problem import Constraints, DesignProblem, limit_exclusions, row_admissible
from milpdesign.model.resources import InfeasibleRobot
from milpdesign.solvers.enumeration import candidate_points, solve_enumerate
from milpdesign.solvers.row_design import row_objectives, row_point

CATALOG = load_catalog()


# aerial_m V1: modules 500 + 100 USD, 1.0 + 0.4 kg of m_max 5 kg -> 3.6 kg for the battery.
# 100 Wh: NiH2 (10.5 Wh/USD, 45 Wh/kg) weighs 2.22 kg and is the cheapest: 100/10.5 USD.
# 200 Wh: NiH2 (4.44 kg) and SLA (6.67 kg) are too heavy; NiMH (3.41 Wh/USD, 2.0 kg) is cheapest.
# 1000 Wh: even LiPo (250 Wh/kg) weighs 4 kg > 3.6 kg; LiPo allows 900 Wh.
def test_row_point_sizes_the_least_cost_battery_in_closed_form():
    problem = DesignProblem(make_table(aerial_m(1, 100.0), aerial_m(2, 200.0, time_s=50.0)), CATALOG)
    light = row_point(problem, 0)
    assert light.types["aerial_m"].battery == "NiH2"
    assert light.cost_usd == pytest.approx(600 + 100 / 10.5, rel=1e-12)
    assert (light.energy_wh, light.time_s) == (100.0, 100.0)
    heavy = row_point(problem, 1)  # the cheapest technology per Wh is too heavy here
    assert heavy.types["aerial_m"].battery == "NiMH"
    assert heavy.cost_usd == pytest.approx(2 * (600 + 200 / 3.41), rel=1e-12)
    assert heavy.energy_wh == 400.0 and heavy.types["aerial_m"].capacity_wh == 200.0
    assert heavy.types["ground"].count == 0 and heavy.types["ground"].battery == ""
    forced = row_point(problem, 0, batteries={"aerial_m": "LiPo"})
    assert forced.cost_usd == pytest.approx(600 + 100 / 2.5, rel=1e-12)


def test_front_drops_dominated_infeasible_and_too_heavy_rows_and_keeps_first_tie():
    table = make_table(
        aerial_m(1, 100.0, planner="DARP", time_s=500.0),            # 0: cheapest
        aerial_m(2, 200.0, time_s=300.0),                             # 1: faster
        aerial_m(2, 250.0, time_s=400.0),                             # 2: dominated by 1
        aerial_m(1, 1000.0, time_s=10.0),                             # 3: no battery fits
        aerial_m(1, 10.0, feasible=False, time_s=math.inf, reason="coverage"),  # 4: not simulated feasible
        aerial_m(1, 100.0, planner="AGD", time_s=500.0),              # 5: ties with 0
    )
    front = solve_enumerate(DesignProblem(table, CATALOG))
    assert front.solver == "enumerate"
    assert [p.planner for p in front.points] == ["DARP", "AGD"]
    assert [p.time_s for p in front.points] == [500.0, 300.0]
    assert front.stats["rows_of_points"] == [0, 1]
    assert front.stats["candidates"] == 4  # rows 0, 1, 2, 5


@pytest.mark.parametrize("objectives", [("cost_usd", "energy_wh", "time_s"), ("cost_usd", "time_s"),
                                        ("energy_wh", "time_s"), ("time_s", "cost_usd")])
def test_front_is_exactly_the_nondominated_set_of_the_candidates(objectives):
    problem = DesignProblem(synthetic_design_table(CATALOG, seed=4, n_rows=250, ties=True), CATALOG)
    _, points = candidate_points(problem)
    values = np.array([p.objectives(objectives) for p in points])
    front = solve_enumerate(problem, objectives).values()
    assert len({tuple(v) for v in front}) == len(front)
    for v in values:  # every candidate is weakly dominated by (or equal to) a front point
        assert np.any(np.all(front <= v, axis=1))
    for f in front:  # no candidate dominates a front point
        assert not np.any(np.all(values <= f, axis=1) & np.any(values < f, axis=1))
    for p in solve_enumerate(problem, objectives).points:
        assert evaluate_design(CATALOG, p.planner, p.types, p.time_s) == p


def test_budgets_and_fleet_limits_apply():
    problem = DesignProblem(synthetic_design_table(CATALOG, seed=5, n_rows=200), CATALOG,
                            Constraints(fixed_planner="MRTA", max_total=3, max_time_s=1500.0))
    for p in solve_enumerate(problem).points:
        assert p.planner == "MRTA" and p.time_s <= 1500.0
        assert sum(d.count for d in p.types.values()) <= 3


def no_design_reason(table, **constraints) -> str:
    with pytest.raises(NoDesignError) as err:
        solve_enumerate(DesignProblem(table, CATALOG, Constraints(**constraints)))
    return str(err.value)


def test_no_fleet_reaching_the_task_lists_reasons_most_common_first():
    table = make_table(*[aerial_m(1, 10.0, feasible=False, time_s=math.inf, reason=r)
                         for r in ("timeout", "coverage 0.95 not reached (final 0.90)",
                                   "coverage 0.95 not reached (final 0.90)")])
    assert no_design_reason(table) == ("no fleet reaches the task: coverage 0.95 not reached (final 0.90) "
                                       "(2 fleets); timeout (1 fleet)")


def test_every_battery_too_heavy_names_type_need_and_limit():
    reason = no_design_reason(make_table(aerial_m(1, 1000.0), aerial_m(2, 1200.0)))
    assert reason == "every battery too heavy: aerial_m V1 needs 1000.0 Wh, the lightest battery (LiPo) allows 900.0 Wh"


def test_constraints_and_budgets_excluding_everything_are_named():
    table = make_table(aerial_m(1, 100.0, time_s=500.0), aerial_m(2, 200.0, time_s=300.0))
    assert no_design_reason(table, fixed_planner="MRTA").startswith("the constraints exclude every simulated fleet")
    assert no_design_reason(table, max_time_s=100.0) == (
        "budget max_time_s = 100 excludes every design (the least time_s is 300)")
    assert no_design_reason(table, max_cost_usd=1000.0, max_time_s=400.0) == (
        "the budgets max_cost_usd = 1000, max_time_s = 400 together exclude every design")


def test_objective_names_are_checked():
    assert check_objectives(["time_s", "cost_usd"]) == ("time_s", "cost_usd")
    for bad in [("cost_usd",), ("cost_usd", "cost_usd"), ("cost_usd", "mass_kg"), ()]:
        with pytest.raises(ValueError):
            check_objectives(bad)


@pytest.mark.parametrize("batteries", [None, {"aerial_m": "LiPo"}, {"ground": "NiMH", "aerial_l": "LCO"}])
def test_row_objectives_are_row_point_bit_for_bit(batteries):
    problem = DesignProblem(synthetic_design_table(CATALOG, seed=2, n_rows=400, infeasible_fraction=0.2), CATALOG)
    rows = row_objectives(problem, batteries)
    designed = 0
    for r in range(len(problem.table)):
        try:
            point = row_point(problem, r, batteries)
        except InfeasibleRobot:
            point = None
        if point is None or not problem.table.iloc[r]["feasible"]:
            assert not rows.designed[r] and all(np.isnan(rows.values[j][r]) for j in rows.values)
            continue
        designed += 1
        assert rows.designed[r] and tuple(rows.values[j][r] for j in ("cost_usd", "energy_wh", "time_s")) == (
            point.objectives())  # exact equality: the solvers compare these values with ==
    assert 50 < designed < len(problem.table)


@pytest.mark.parametrize("constraints", [
    Constraints(fixed_planner="AGD", planners=("AGD", "MRTA")), Constraints(max_total=3, homogeneous=True),
    Constraints(allowed_types=("ground", "aerial_m"), max_per_type={"aerial_m": 1}),
    Constraints(fixed_actuation={"ground": "V2", "aerial_l": "V1"}, planners=("DARP",))])
def test_limit_exclusions_are_row_admissible_vectorised(constraints):
    problem = DesignProblem(synthetic_design_table(CATALOG, seed=3, n_rows=300, infeasible_fraction=0.0), CATALOG,
                            constraints)
    excluded = np.zeros(len(problem.table), dtype=bool)
    for mask in limit_exclusions(problem).values():
        excluded |= mask
    expected = [not row_admissible(r, constraints) for r in problem.table.to_dict("records")]
    assert excluded.tolist() == expected and 0 < sum(expected) < len(expected)
